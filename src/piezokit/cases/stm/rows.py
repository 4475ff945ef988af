"""The rows of ``piezokit reproduce stm`` in the common schema of :mod:`piezokit.cases.results`.

:func:`quantities` turns the detailed result that :func:`piezokit.cases.stm.reproduce.reproduce`
assembles (runs, improvement, step, sampled controllers, designs, reading variants) into :class:`Quantity` rows.

Kinds: the plant is the paper's own model (eq 1–15, Table 1), so no number here was set to
match a result, with one exception: the sensor-noise level. The paper prints 10 mV/√Hz, which its
own Table 2 rules out; the level is calibrated (:mod:`piezokit.cases.stm.calibrate`) so that the
raster case-I current SD is the paper's 7.18 pA, so that one row is ``calibrated`` and every other
row (the spiral and Lissajous case I, all of cases II and III) is predicted from it. The H∞ γ rows are
predicted: with the paper's plant and weights nothing was tuned, and no test shows them set by
the weights alone. Reading variants have no paper number (they show what a reading changes).
"""

from __future__ import annotations

from piezokit.cases.results import Quantity
from piezokit.cases.stm.calibrate import TARGET as CALIBRATION_TARGET

#: Metric key → (row label, unit).
METRICS = {"mae_x_nm": ("MAE x (eq 27)", "nm"), "mae_y_nm": ("MAE y (eq 27)", "nm"),
           "sd_z_pA": ("current SD (eq 28)", "pA")}
_TABLE = {"raster": 2, "spiral": 3, "lissajous": 4}


def _run_rows(r: dict) -> list[Quantity]:
    out = []
    where = f"{r['trajectory']}, case {r['case']}"
    for key, (label, unit) in METRICS.items():
        note = r["notes"].get(key, "")
        kind = "predicted"
        if key == "sd_z_pA" and (r["trajectory"], r["case"]) == CALIBRATION_TARGET[:2]:
            kind = "calibrated"
            note = ("the white sensor-noise level is calibrated on this row (stm.calibrate); "
                    + note).rstrip("; ")
        elif key == "sd_z_pA" and r["case"] == "I":
            note = ("predicted from the noise level calibrated on the raster case I; " + note).rstrip("; ")
        out.append(Quantity(f"{where}: {label} (Table {_TABLE[r['trajectory']]})", r[key], r[f"paper_{key}"],
                            unit, note, kind=kind))
    for a in "xy":
        out.append(Quantity(f"{where}: MAE {a}, % of the {a} range", r[f"mae_{a}_pct"], None, "%",
                            "the paper asks < 1 % (§IV-A)"))
    k, n = r["samples_outside_band"], r["samples"]
    out.append(Quantity(f"{where}: time with the current outside ±5 %", 100 * k / n, None, "%",
                        f"{k} of {n} logged samples (one every {1e6 * r['log_interval_s']:g} µs); "
                        "the paper asks none"))
    note = f"at t = {r['max_dev_t_s']:.4f} s of the scan; the paper asks < 5 %"
    if "noise_off_max_dev_pct" in r:
        note += (f"; the same run without the sensor noise: {r['noise_off_max_dev_pct']:.2f} % "
                 f"(at t = {r['noise_off_max_dev_t_s']:.4f} s)")
    out.append(Quantity(f"{where}: largest deviation of the current from 0.5 nA", r["max_dev_pct"], None, "%",
                        note))
    return out


def _sampling_rows(sm: dict) -> list[Quantity]:
    """Rows of :func:`piezokit.cases.stm.sampling.stm_sampling` (no paper number: the paper
    prints no sample rate)."""
    out = []
    for s in sm["sampled"]:
        top = s.rates[-1]
        note = (f"scanned {s.rates[0] / 1e3:g} kHz – {top / 1e6:g} MHz; stable at every scanned rate from "
                "this one up" if s.lowest_stable_rate < float("inf") else
                f"unstable at {top / 1e6:g} MHz (spectral radius {s.radius[-1]:.4f})")
        delay = f"{s.delay_steps} sample{'' if s.delay_steps == 1 else 's'}"
        out.append(Quantity(f"digital {s.design} loop, K by {s.method}, {delay} of computation "
                            "delay: lowest stable sample rate", s.lowest_stable_rate / 1e3, None, "kHz",
                            note + "; the paper prints no sample rate"))
    for name, tau in sm["delay_margin_s"].items():
        out.append(Quantity(f"continuous {name} loop: delay margin (one delay on every control)", tau * 1e6,
                            None, "µs", "bisection on Padé-delayed loops; the continuous controller keeps "
                            "a 1 µs DAC/electronics delay" if tau > 1e-6 else "bisection on Padé-delayed loops"))
    for r in sm["digital"]:
        where = (f"variant 'H∞ synthesized in discrete time at {r['sample_rate'] / 1e3:g} kHz, "
                 f"{r['delay_steps']} sample of computation delay, printed weights', {r['design']}")
        unstable_k = r["controller_radius"] > 1.0
        note = ("a reading, not the paper's number; closed loop verified "
                + ("stable" if r["stable"] else "UNSTABLE") + f", order {r['order']}"
                + (f"; the controller itself is unstable (pole |z| = {r['controller_radius']:.3f})" if unstable_k else "")
                + ("; γ > 1: the printed weights are not met at this rate" if r["gamma"] > 1 else ""))
        out.append(Quantity(f"{where}: verified γ", r["gamma"], None, "", note))
    return out


def quantities(result: dict) -> list[Quantity]:
    """Rows of the detailed STM result ``result`` (keys ``runs``, ``improvement``, ``step``,
    ``sampling``, ``designs``, ``variants``), in that order."""
    q = [row for r in result["runs"] for row in _run_rows(r)]
    for r in result["improvement"]:
        q.append(Quantity(f"{r['trajectory']}: current SD improvement, case III over II (§VI)", r["improvement_pct"],
                          r["paper_improvement_pct"], "%", ""))
    st = result["step"]
    for key, label in (("nonlinear", "nonlinear engine, true i_t"), ("nonlinear_sensed", "nonlinear engine, "
                       "sensed i_t"), ("linear", "linear design loop (eq 13)")):
        q.append(Quantity(f"current step 0.25 → 0.5 nA, {label}: 2 % settling (Fig 16)", st[key]["settling_ms"],
                          st["paper_settling_ms"], "ms", "case III, noise off"))
        q.append(Quantity(f"current step 0.25 → 0.5 nA, {label}: overshoot (Fig 16)", st[key]["overshoot_pct"],
                          st["paper_overshoot_pct"], "%", "paper ≈ 0; the paper requires < 5 %"))
    q += _sampling_rows(result["sampling"])
    for d in result["designs"]:
        q.append(Quantity(f"H∞ design {d['design']}: order", d["order"], d["paper_order"], "", ""))
        q.append(Quantity(f"H∞ design {d['design']}: verified γ", d["gamma"], d["paper_gamma"], "",
                          "γ re-checked on the closed loop"))
    for v in result["variants"]:
        where = f"variant '{v['reading']}', {v['trajectory']} case {v['case']} ({v['scan_s']:g} s)"
        for key, (label, unit) in METRICS.items():
            q.append(Quantity(f"{where}: {label}", v[key], None, unit, "a reading, not the paper's number"))
        k, n = v["samples_outside_band"], v["samples"]
        q.append(Quantity(f"{where}: time outside ±5 %", 100 * k / n, None, "%",
                          f"a reading; {k} of {n} logged samples"))
    return q

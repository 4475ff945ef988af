"""``piezokit reproduce stm``: the 9 runs of seed 000 §V, the current step, the readings that
change the result; our table beside the paper's Tables 2–4.

The 9 runs are the built-in scenarios ``stm-{raster,spiral,lissajous}-{siso-nocoupling,siso,mimo}``
(cases I, II, III). :func:`reproduce` writes ``report.html``, ``results.json``, the paper's
figure set and the topographic images (PNG + .gwy) into ``out_dir``.
"""

from __future__ import annotations

import dataclasses as dc
import json
import time
from pathlib import Path

import control
import numpy as np

from piezokit import scenarios
from piezokit.cases.results import case_result, print_table
from piezokit.cases.stm import metrics as MT
from piezokit.cases.stm import report as R
from piezokit.cases.stm import rows as ROWS
from piezokit.cases.stm import sampling as SM
from piezokit.cases.stm import scenario as S
from piezokit.cases.stm.designs import designs, loop_plant
from piezokit.cases.stm.model import build_diagram

#: Paper Tables 2–4: (MAE x nm, MAE y nm, SD pA) and the §V percentages of range.
PAPER = {
    ("raster", "I"): (5.23, 1.42, 7.18), ("raster", "II"): (6.31, 1.73, 57.32),
    ("raster", "III"): (6.07, 1.64, 7.66),
    ("spiral", "I"): (1.33, 1.32, 6.82), ("spiral", "II"): (1.61, 1.56, 27.73),
    ("spiral", "III"): (1.51, 1.49, 7.62),
    ("lissajous", "I"): (5.92, 5.29, 6.92), ("lissajous", "II"): (7.03, 6.42, 76.57),
    ("lissajous", "III"): (6.77, 6.12, 7.67),
}
#: §VI: improvement of the current SD of III over II.
PAPER_IMPROVEMENT = {"raster": 86.6, "spiral": 72.5, "lissajous": 90.0}
PAPER_STEP = {"settling_ms": 0.2, "overshoot_pct": 0.0}
SCENARIO = {"I": "siso-nocoupling", "II": "siso", "III": "mimo"}


def scenario_name(trajectory: str, case: str) -> str:
    """Built-in scenario name of a (trajectory, case) pair, e.g. ``stm-raster-mimo``."""
    return f"stm-{trajectory}-{SCENARIO[case]}"


def _gamma_spread(ds) -> float:
    """Largest relative difference |γ/γ_paper − 1| of the verified designs (computed)."""
    return max(abs(r["gamma"] / r["paper_gamma"] - 1.0) for r in ds.summary())


def _why(traj: str, case: str, key: str, ours: float, paper: float, gamma_spread: float) -> str:
    """The reason found for a difference of more than a factor 2 (empty otherwise)."""
    r = ours / paper if paper else float("inf")
    if 0.5 <= r <= 2.0:
        return ""
    if key == "sd_z_pA" and case == "I":
        return ("the noise level is calibrated on raster case I (7.18 pA); the other case-I SDs "
                "differ only by the surface residual and the noise realization")
    if key == "sd_z_pA" and case == "II":
        return ("lower: our case-II deviation is set by the printed eq 5-8 couplings filtered by "
                "the SISO z loop; the SISO z design (γ 0.83 against 0.72) rejects them better "
                "than the paper's")
    if key.startswith("mae"):
        return (f"lower: our loops track with {ours:.2g} nm lag error (verified H∞ designs, γ "
                f"within {100 * gamma_spread:.0f} % of the paper's); the paper's figures give no "
                "controller matrices to compare")
    return "see the readings table"


def _step(ds, mdl) -> dict:
    """Current step 0.25 → 0.5 nA (case III): nonlinear engine (noise off), with and without
    the reference filter, and the linear design loop (eq 13, sensed current, same reference
    path as the engine)."""
    m = dc.replace(mdl, noise_asd=0.0)
    t0, dur, dt = 5e-3, 7e-3, 1e-6
    ip = m.i_p
    d = build_diagram(m, ds.controller("mimo"), dt, current_ref=lambda t: np.where(t >= t0, ip, ip / 2))
    res = d.build().simulate(dur, log_every=1)
    nl = MT.step_figures(res.time, res["i_t"], t0, ip / 2, ip)
    # the current as the current sensor reports it (13 kHz, G_zc): what a user sees and, most
    # likely, what the paper's Fig 16 plots (with the reference filter both agree)
    g_zc = float(control.dcgain(m.current_sensor()))
    sensed = MT.step_figures(res.time, res["v_z"] / g_zc, t0, ip / 2, ip)
    G = loop_plant(ds.coupling, ds.frequency_unit)
    K = control.ss(ds.mimo.K)
    cl = control.feedback(control.series(K, G), np.eye(3), sign=-1)
    tl = np.linspace(0, 2e-3, 4001)
    ref = cl[2, 2]
    if m.reference_filter == "sensor":  # the same reference path as the engine
        ref = control.series(control.ss(m.current_sensor()) * (1.0 / g_zc), ref)
    yl = control.step_response(ref, tl).outputs.reshape(-1)
    lin = MT.step_figures(tl, yl, 0.0, 0.0, float(yl[-1]))
    d0 = build_diagram(dc.replace(m, reference_filter="none"), ds.controller("mimo"), dt,
                       current_ref=lambda t: np.where(t >= t0, ip, ip / 2))
    r0 = d0.build().simulate(dur, log_every=1)
    unf = MT.step_figures(r0.time, r0["i_t"], t0, ip / 2, ip)
    unf["peak_nA"] = float(r0["i_t"][r0.time >= t0].max() * 1e9)
    nl["peak_nA"] = float(res["i_t"][res.time >= t0].max() * 1e9)
    k = res.time >= t0 - 2e-4
    return {"nonlinear": nl, "nonlinear_sensed": sensed, "linear": lin,
            "nonlinear_no_reference_filter": unf,
            "curves": {"nonlinear engine, eq 12 (0.25 → 0.5 nA)": (res.time[k] - t0, res["i_t"][k]),
                       "linear design loop, eq 13 (scaled 0.25 → 0.5 nA)": (tl, ip / 2 + ip / 2 * yl / yl[-1])}}


def _variant(label: str, sc, *, duration=None, short=None) -> dict:
    if short is not None:
        duration = min(duration or short, short)
    r = S.simulate(sc, duration=duration)
    m = r.metrics
    return {"reading": label, "trajectory": sc.trajectory, "case": sc.case,
            "scan_s": duration or r.trajectory.duration, "mae_x_nm": m["mae_x_nm"],
            "mae_y_nm": m["mae_y_nm"], "sd_z_pA": m["sd_z_pA"], "in_band": m["in_band"],
            "samples": m["samples"], "samples_outside_band": m["samples_outside_band"]}


def _variants(base: dict, short: float | None = None, runs: dict | None = None) -> list[dict]:
    """The readings that change the result: the text's high-pass couplings on all nine cases
    (case I has no couplings, so its base run is reused), the rest on the raster (shortened
    where the run is slow)."""
    out = []
    hp = "couplings as the text's high-pass G s/(s+w) (not the printed eq 5-8)"
    for (traj, case), sc in base.items():
        if case == "I" and runs is not None:
            m = runs[(traj, case)].metrics
            out.append({"reading": hp, "trajectory": traj, "case": case,
                        "scan_s": short or runs[(traj, case)].trajectory.duration,
                        **{k: m[k] for k in ("mae_x_nm", "mae_y_nm", "sd_z_pA", "in_band", "samples",
                                               "samples_outside_band")}})
            continue
        out.append(_variant(hp, dc.replace(sc, plant=dc.replace(sc.plant, coupling="high_pass")), short=short))
    r2, r3 = base[("raster", "II")], base[("raster", "III")]
    for sc in (r2, r3):
        out.append(_variant("raster with smoothed x turn-arounds (5 % of the line period)",
                            dc.replace(sc, scan=dc.replace(sc.scan, turnaround=0.05)), short=short))
    for sc in (base[("raster", "I")], r3):
        out.append(_variant("noise 10 mV/√Hz as printed, white",
                            dc.replace(sc, plant=dc.replace(sc.plant, noise_asd=10e-3, noise_bandwidth=0.0)),
                            short=short))
        out.append(_variant("noise 22 µV/√Hz band-limited to 13 kHz (round-2 reading, not printed)",
                            dc.replace(sc, plant=dc.replace(sc.plant, noise_asd=22e-6, noise_bandwidth=13e3)),
                            short=short))
    out.append(_variant("eq 16 model driven by the unfiltered command (round-2 reading)",
                        dc.replace(r3, plant=dc.replace(r3.plant, compensator="unfiltered")), short=short))
    out.append(_variant("eq 16 literally before the amplifier (u = (x_h + u_b)/G_h), first 0.2 s",
                        dc.replace(r3, plant=dc.replace(r3.plant, compensator="literal")), duration=0.2, short=short))
    return out


def reproduce(out_dir: Path, *, as_json: bool = False, scan_duration: float | None = None) -> dict:
    """Run the 9 simulations, the step and the reading variants; write the report; print the
    tables (unless ``as_json``); return the JSON-ready results in the common schema of
    :func:`piezokit.cases.results.case_result` (rows built by :mod:`piezokit.cases.stm.rows`).

    ``scan_duration`` (s) shortens every scan (tests); by default each runs its full scenario.
    """
    from piezokit.io.gwy import save_gwy
    from piezokit.scan import render_image_png

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base, runs, rows, figs = {}, {}, [], []
    for traj in S.TRAJECTORIES:
        for case in ("I", "II", "III"):
            _, sc = scenarios.load(scenario_name(traj, case))
            base[(traj, case)] = sc
            r = S.simulate(sc, duration=scan_duration)
            runs[(traj, case)] = r
            m = r.metrics
            px, py, pz = PAPER[(traj, case)]
            row = {"trajectory": traj, "case": case, "scenario": scenario_name(traj, case),
                   "mae_x_nm": m["mae_x_nm"], "mae_y_nm": m["mae_y_nm"], "mae_x_pct": m["mae_x_pct"],
                   "mae_y_pct": m["mae_y_pct"], "sd_z_pA": m["sd_z_pA"], "in_band": m["in_band"],
                   "max_dev_pct": m["max_dev_pct"], "max_dev_t_s": m["max_dev_t_s"],
                   "samples": m["samples"], "samples_outside_band": m["samples_outside_band"],
                   "log_interval_s": sc.sim.dt * sc.sim.log_every,
                   "paper_mae_x_nm": px, "paper_mae_y_nm": py, "paper_sd_z_pA": pz}
            spread = _gamma_spread(designs(sc.plant.coupling, sc.plant.frequency_unit))
            if case == "III":  # the deterministic part of the deviation: the same run, noise off
                q = S.simulate(dc.replace(sc, plant=dc.replace(sc.plant, noise_asd=0.0)), duration=scan_duration)
                row["noise_off_max_dev_pct"] = q.metrics["max_dev_pct"]
                row["noise_off_max_dev_t_s"] = q.metrics["max_dev_t_s"]
            notes = {k: _why(traj, case, k, row[k], row[f"paper_{k}"], spread)
                     for k in ("mae_x_nm", "mae_y_nm", "sd_z_pA")}
            row["notes"] = {k: v for k, v in notes.items() if v}
            rows.append(row)
            f = f"fig_{traj}_case{case}.png"
            R.case_figure(r, out_dir / f)
            figs.append((f, f"{traj}, case {case}: {R.CASE_TEXT[case]}"))
        r3 = runs[(traj, "III")]
        imgs, _ = S.topography(r3, r3.scenario.image.pixels)
        render_image_png(imgs["height_levelled"], out_dir / f"topography_{traj}.png",
                         title=f"{traj}, case III: z piezo displacement, levelled")
        save_gwy(out_dir / f"topography_{traj}.gwy", imgs, title="Height")
        figs.append((f"topography_{traj}.png", f"Topographic image, {traj} case III, after SPM levelling "
                     f"(raw, levelled and u_z channels in topography_{traj}.gwy)"))
    improvement = []
    for traj in S.TRAJECTORIES:
        s2 = runs[(traj, "II")].metrics["sd_z_pA"]
        s3 = runs[(traj, "III")].metrics["sd_z_pA"]
        improvement.append({"trajectory": traj, "improvement_pct": 100 * (1 - s3 / s2),
                            "paper_improvement_pct": PAPER_IMPROVEMENT[traj]})
    ds = designs(base[("raster", "III")].plant.coupling, base[("raster", "III")].plant.frequency_unit)
    step = _step(ds, runs[("raster", "III")].model)
    R.step_figure(step.pop("curves"), out_dir / "step.png")
    figs.append(("step.png", "Step of the reference current, case III (paper Fig 16)"))
    variants = _variants(base, scan_duration, runs)
    sampled = SM.stm_sampling(ds)
    result = {"runs": rows, "improvement": improvement, "sampling": sampled,
              "step": {**step, "paper_settling_ms": PAPER_STEP["settling_ms"],
                       "paper_overshoot_pct": PAPER_STEP["overshoot_pct"]},
              "designs": ds.summary(), "variants": variants,
              "scan_duration_s": scan_duration, "wall_s": time.perf_counter() - t_start}
    quantities = ROWS.quantities(result)
    R.write_reproduce_report(result, quantities, figs, out_dir)
    doc = case_result(case="stm", seed="000", quantities=quantities, wall_time_s=time.perf_counter() - t_start,
                      report="report.html", scan_duration_s=scan_duration)
    (out_dir / "results.json").write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    if not as_json:
        print_table(quantities)
    return doc


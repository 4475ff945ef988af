"""Figures and HTML pages of the STM case (the paper's figure set, Figs 7–16)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piezokit.cases.results import pyplot
from piezokit.cases.stm.metrics import BAND
from piezokit.report.html import Figure, Report, Table, metric_table

CASE_TEXT = {"I": "SISO H∞ + feedforward, WITHOUT cross-coupling",
             "II": "SISO H∞ + feedforward, WITH cross-coupling",
             "III": "MIMO H∞ + feedforward, WITH cross-coupling"}


def band_text(outside: int, samples: int) -> str:
    """The ±5 % figure, never rounded to 100 % when a sample is outside."""
    if outside == 0:
        return f"all {samples} samples inside ±5 %"
    return f"{outside} of {samples} samples outside ±5 % ({100 * outside / samples:.2g} %)"


def case_figure(run, path: Path, *, every: int = 5) -> Path:
    """Six panels as the paper's Figs 7–15: (a)–(b) x and its error, (c)–(d) y and its error,
    (e) reference and actual path, (f) tunneling current with the ±5 % band."""
    plt = pyplot()
    res, win = run.result, run.window
    t = res.time[win][::every]
    t = t - t[0]
    g = {k: res[k][win][::every] for k in ("x_ref", "x", "y_ref", "y", "i_t")}
    fig, ax = plt.subplots(3, 2, figsize=(11, 9.5))
    for r, a in enumerate("xy"):
        ax[r, 0].plot(t, g[f"{a}_ref"] * 1e9, "k--", lw=1.0, label=f"reference {a}")
        ax[r, 0].plot(t, g[a] * 1e9, lw=0.9, label=f"actual {a}")
        ax[r, 0].set_ylabel(f"{a.upper()} displacement (nm)")
        ax[r, 0].legend(fontsize=8, loc="upper right")
        ax[r, 1].plot(t, (g[f"{a}_ref"] - g[a]) * 1e9, lw=0.7)
        ax[r, 1].set_ylabel(f"{a.upper()} error (nm)")
    ax[2, 0].plot(g["x_ref"] * 1e9, g["y_ref"] * 1e9, "k--", lw=0.8, label="reference")
    ax[2, 0].plot(g["x"] * 1e9, g["y"] * 1e9, lw=0.7, label="actual")
    ax[2, 0].set_xlabel("X (nm)")
    ax[2, 0].set_ylabel("Y (nm)")
    ax[2, 0].legend(fontsize=8, loc="upper right")
    ip = run.model.i_p
    ax[2, 1].plot(t, g["i_t"] * 1e9, lw=0.5, label="tunneling current")
    for s in (-1, 1):
        ax[2, 1].axhline((1 + s * BAND) * ip * 1e9, color="r", ls="--", lw=1.0,
                         label="set-point ±5 %" if s > 0 else None)
    lo, hi = np.percentile(g["i_t"], [0.05, 99.95]) * 1e9
    span = max(hi - lo, 2.4 * BAND * ip * 1e9)
    mid = 0.5 * (lo + hi)
    ax[2, 1].set_ylim(mid - 0.6 * span, mid + 0.6 * span)
    ax[2, 1].set_ylabel("tunneling current (nA)")
    ax[2, 1].legend(fontsize=8, loc="upper right")
    for a in (ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1], ax[2, 1]):
        a.set_xlabel("time (s)")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    m = run.metrics
    fig.suptitle(f"{run.scenario.trajectory} scan, case {run.scenario.case}: {CASE_TEXT[run.scenario.case]}\n"
                 f"mean abs. error x {m['mae_x_nm']:.2f} nm, y {m['mae_y_nm']:.2f} nm; "
                 f"current SD {m['sd_z_pA']:.2f} pA; "
                 f"{band_text(m['samples_outside_band'], m['samples'])}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def step_figure(curves: dict, path: Path) -> Path:
    """Current step responses: ``{label: (t_s, i_A)}``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    for lab, (t, i) in curves.items():
        ax.plot(np.asarray(t) * 1e3, np.asarray(i) * 1e9, lw=1.2, label=lab)
    ax.set_xlabel("time after the step (ms)")
    ax.set_ylabel("tunneling current (nA)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Step of the reference current, case III (paper Fig 16: settles in ≈0.2 ms, ≈0 % overshoot)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def run_figures(run, out_dir: Path, images: dict) -> tuple[Figure, ...]:
    """Figures of a single scenario run."""
    from piezokit.scan import render_image_png

    out_dir = Path(out_dir)
    case_figure(run, out_dir / "scan.png")
    render_image_png(images["height"], out_dir / "topography.png",
                     title="Topography: z piezo displacement (mean removed)")
    render_image_png(images["height_levelled"], out_dir / "topography_levelled.png",
                     title="Topography, levelled (row lines / mean plane removed)")
    return (Figure("scan.png", "Displacements, errors, path and tunneling current (paper Figs 7–15 layout)"),
            Figure("topography.png", "Topographic image recorded by the z loop (also topography.gwy)"),
            Figure("topography_levelled.png", "The same image after SPM levelling: what a user looks at "
                   "first; the slow tilt the cross-coupling puts into z is removed"))


def run_report(run, figures) -> Report:
    """The HTML page of one scenario run."""
    from piezokit.cases.stm.scenario import METRICS

    sc = run.scenario
    intro = (f"Trajectory {sc.trajectory}, case {sc.case} ({CASE_TEXT[sc.case]}); plant step {sc.sim.dt:g} s, "
             f"{sc.sim.settle:g} s of settling at the start point excluded from the metrics. "
             f"Noise {sc.plant.noise_asd:g} V/√Hz (bandwidth {sc.plant.noise_bandwidth:g} Hz), couplings "
             f"{sc.plant.coupling}, compensator reading {sc.plant.compensator}.")
    return Report(title=sc.title, intro=intro, tables=(metric_table("Metrics", run.metrics, METRICS),),
                  figures=tuple(figures))


READINGS = (
    ("Table 1 frequencies", "Hz (ω = 2π·value), as printed with kHz/Hz units"),
    ("Cross-couplings eq 5-8", "as printed in eq 5-8 and expanded in eq 15 (what the paper simulated): the "
     "lead-lag G(s+2ω)/(s+ω); the text's high-pass G s/(s+ω) is a variant run on all nine cases"),
    ("Signs of eq 11 and the eq 15 x_18 row", "d = d0 + z_S + z_zx + z_zy − z_zp: the z piezo extends towards "
     "the sample; the x_18 row of eq 15 has the same signs (+k i_p x_16, −k i_p z_S), so both agree"),
    ("Tunneling law", "eq 12 exactly in simulation, i_0 = i_p e^{k d_p} with the operating gap d_p = 0.5 nm "
     "(not printed); eq 13 only in the designs"),
    ("Weights N, ε in dB", "amplitude dB (10^(x/20)); weights exactly as the printed state-space eq 18-23"),
    ("Design units", "lengths in nm, tunneling current in A (G_zc = 1e9 V/A); D12 = 0 regularized with "
     "ρ = 1e-3 on the controls"),
    ("Feedforward eq 16-17", "written at the amplifier output (the only placement that cancels the "
     "hysteresis with G_v = 15), its Bouc-Wen model driven through a copy of the amplifier model and the "
     "compensation term advanced by the lead (1+s/a)/(1+s/b), b = 10 a; the model on the unfiltered command "
     "and the literal placement before the amplifier are variants"),
    ("Current reference", "through a unit-gain copy of the 13 kHz current-sensor model (a reference "
     "pre-filter the paper does not print): without it the true current overshoots a step by > 400 %"),
    ("Sensor noise", "white (eq 14), level calibrated on raster case I = 7.18 pA by bisection: 1.65 µV/√Hz "
     "at dt = 1 µs. As printed, 10 mV/√Hz is 2 % of the 0.5 V set-point per √Hz: the current is lost (SD "
     "≈ 29 nA). The round-2 13 kHz band limit is not in the paper; it is a variant."),
    ("Trajectories", "raster 10 lines at 10 Hz (triangle x, raised-cosine staircase y, 1 µm × 2 µm, 1 s); "
     "spiral 10 turns, constant angular velocity, R = 0.25 µm, 1 s; Lissajous 10 Hz / 9 Hz, 1 µm × 1 µm, 1 s; "
     "20 ms of settling at the start point before each scan, excluded from the metrics"),
    ("Surface", "z_S = 0.5 Å sin(1000 t), temporal as in §V"),
    ("MAE", "reference minus the actual tip position z_ap + z_ab (eq 27), over the scan"),
    ("±5 % band (§IV-A)", "the true current of every logged sample of the scan (one per 10 µs, the 20 ms of "
     "settling excluded), counted exactly: time outside the band and the largest deviation"),
)


#: Keys of a run's notes → words for the report.
NOTE_LABELS = {"mae_x_nm": "MAE x", "mae_y_nm": "MAE y", "sd_z_pA": "current SD"}


def write_reproduce_report(result: dict, quantities, figs, out_dir: Path) -> Path:
    """The HTML report of ``piezokit reproduce stm``: the common row tables of ``quantities``
    (:func:`piezokit.cases.results.quantity_tables`), then the detailed tables of ``result``."""
    from piezokit.cases.results import quantity_tables
    from piezokit.report.html import write_html

    rows = []
    for r in result["runs"]:
        note = "; ".join(f"{NOTE_LABELS.get(k, k)}: {v}" for k, v in r["notes"].items())
        rows.append((r["trajectory"], r["case"], f"{r['mae_x_nm']:.2f} ({r['mae_x_pct']:.2f} %)",
                     r["paper_mae_x_nm"], f"{r['mae_y_nm']:.2f} ({r['mae_y_pct']:.2f} %)", r["paper_mae_y_nm"],
                     f"{r['sd_z_pA']:.2f}", r["paper_sd_z_pA"],
                     band_text(r["samples_outside_band"], r["samples"]), f"{r['max_dev_pct']:.2f} %", note))
    imp = tuple((r["trajectory"], f"{r['improvement_pct']:.1f}", r["paper_improvement_pct"])
                for r in result["improvement"])
    st = result["step"]
    step_rows = (("nonlinear engine, true i_t (0.25 → 0.5 nA)", f"{st['nonlinear']['settling_ms']:.3f}",
                  f"{st['nonlinear']['overshoot_pct']:.2f}"),
                 ("nonlinear engine, sensed i_t (current sensor output / G_zc)",
                  f"{st['nonlinear_sensed']['settling_ms']:.3f}", f"{st['nonlinear_sensed']['overshoot_pct']:.2f}"),
                 ("linear design loop (eq 13)", f"{st['linear']['settling_ms']:.3f}", f"{st['linear']['overshoot_pct']:.2f}"),
                 ("paper Fig 16", "≈0.2", "≈0"))
    var = tuple((v["reading"], v["case"], f"{v['scan_s']:g}", f"{v['mae_x_nm']:.2f}", f"{v['mae_y_nm']:.2f}",
                 f"{v['sd_z_pA']:.2f}", band_text(v["samples_outside_band"], v["samples"]))
                for v in result["variants"])
    dsg = tuple((d["design"], d["order"], f"{d['gamma']:.3f}", d["paper_order"], d["paper_gamma"])
                for d in result["designs"])
    rep = Report(
        title="Seed 000 reproduction: 3-axis STM, SISO vs MIMO H∞ with feedforward",
        intro=(f"9 nonlinear simulations (eq 1-15, Bouc-Wen x/y, exact tunneling law) and the current step, "
               f"{result['wall_s']:.0f} s wall. Notes beside a number explain differences of more than a factor 2."),
        tables=quantity_tables(quantities) + (Table("Ours vs paper Tables 2-4", ("trajectory", "case", "MAE x (nm, % of range)", "paper (nm)",
                                                   "MAE y (nm, % of range)", "paper (nm)", "current SD (pA)",
                                                   "paper (pA)", "±5 % band", "largest deviation", "note"), tuple(rows),
                      note="MAE: mean absolute tracking error over the scan (eq 27). Current SD: standard "
                           "deviation of the tunneling current (eq 28). ±5 % band: logged samples of the scan with "
                           "the current within ±5 % of its 0.5 nA set-point."),
                Table("Improvement of the current SD, III over II (%)", ("trajectory", "ours", "paper"), imp),
                Table("Current step, case III", ("", "settling (2 %) ms", "overshoot %"), step_rows),
                Table("Readings that change the result (raster)", ("reading", "case", "scan (s)", "MAE x (nm)",
                                                                    "MAE y (nm)", "current SD (pA)", "±5 % band"),
                      var),
                Table("H∞ designs", ("design", "order", "verified γ", "paper order", "paper γ"), dsg),
                Table("Readings of the ambiguous text", ("item", "reading"), READINGS)),
        figures=tuple(Figure(f, c) for f, c in figs),
    )
    return write_html(rep, Path(out_dir) / "report.html")

"""``piezokit reproduce afm``: seed 004 end to end on the virtual tube scanner.

Builds the bench (:func:`piezokit.cases.afm.plant.make_bench`) — the only place the virtual
plant is touched — and hands it to the procedure (:mod:`piezokit.cases.afm.procedure`), which
sees nothing but the bench's records. Prints every reported quantity beside the paper's,
writes ``report.html`` (figures), ``images.gwy`` and ``results.json`` into ``out_dir``.
"""

from __future__ import annotations

import time
from pathlib import Path

from piezokit.cases.afm import procedure as P
from piezokit.cases.afm.plant import make_bench
from piezokit.cases.results import Quantity, write_results
from piezokit.hysteresis.rate_dependent_pi import _SEED004_B, _SEED004_C, _SEED004_G, _SEED004_K

READINGS = (
    ("Readings of the paper", (
        "Units: Table 1 maps the capacitive sensor's displacement (µm) to volts (with it ±75 V spans "
        "±1.26 µm), and k_factor = 2.36/160 · 75/15 µm/V says the sensor moves 2.36 µm at 160 V while the "
        "sample on the calibration block moves 75/15 = 5 times as much. Identification is in sensor µm; "
        "trajectories (eq 10-11, the spiral) and errors are in µm at the sample. Eq 10-11's 3.3 are µm at "
        "the sample (9.9 µm peak ≈ 134 V). Thresholds r_i = (i-1)·max|y|/n (the printed (i-1)/max|y| is "
        "not homogeneous). Eq 5 uses the rate-dependent weights of eq 3/8. Open loop: u = r/k_factor. "
        "PID (P_G = 0.15, I_G = 0.2, D_G = 0): error in µm at the sample, output in V, discrete at 50 µs "
        "with I_G per sample (K_i = 4000 V/(µm s)); PIINV + PID add (Fig. 3). 'Mostly less than 2 µm' is "
        "read as the 95th percentile of |e| on samples 20 000-60 000. The median filter width (5) is not "
        "given. The paper's k and b are not comparable one by one: only g1·k, g1·b, g2/g1², g3/g1³ and "
        "c are identifiable (gauge of eq 5), and the thresholds depend on the data's max|y|."),),
    ("The virtual scanner", (
        "Per axis: ±160 V range, a modified-PI hysteresis (12 plays + dead zones) fitted offline to the "
        "loops Table 1 produces (so h/H ≈ 20 % and ±1.2 µm at ±75 V, 5 Hz), two outer dead zones setting "
        "±2.36 µm at ±160 V (k_factor), then a 1.2 kHz amplifier lag, 2 % creep, a bending mode "
        "(850 / 820 Hz, ζ = 0.04), 2 % X/Y coupling; 5 nm RMS sensor noise, 1 nm resolution, 50 µs "
        "sampling; topography = grating height at the true tip position (ideal z loop) + 0.5 nm noise. "
        "The grating: 4 µm period (about six stripes across the image, as the paper's six marked lines), "
        "100 nm deep. The procedure cannot read any of this (tests/cases/test_afm.py)."),),
    ("Known shortfalls and differences", (
        "Our feedforward tracks about 8x better than the paper's 2 µm: the virtual plant is a hysteresis "
        "(of a different structure than the model, but smooth and repeatable) followed by linear "
        "dynamics far above the tracking band, with little noise; the real tube's thermal drift, "
        "mounting and sensor imperfections are not in it. Our open loop's 95th percentile error is about "
        "the paper's feedforward figure. The identified slopes k are 10-300x Table 1's: our plant's loop "
        "widens from 20 % at 5 Hz to 24 % at 35 Hz through the amplifier lag (Table 1's model widens by "
        "0.2 %), and single k_i are poorly determined (they trade with each other). The spiral of §4.3 "
        "takes 2.0 s (200 turns at 3.69 mm/s over 11.8 µm); the paper's 23 s for the whole imaging "
        "process cannot be reconciled with its own parameters. On the spiral, PIINV + PID is barely better "
        "than PIINV: at the spiral's angular rate (50 Hz at the rim, hundreds of Hz near the centre) the "
        "PID of §4.3 has little gain, which is also why PID alone is the worst image (twist), as in the "
        "paper."),),
)

_PAPER_ERR_BOUND = 2.0   # "tracking error mostly less than 2 µm" (Figs. 6-7)


def _quantities(ident, tracking, imaging) -> list:
    q = []
    rec, fit = ident.records, ident.fit
    add = lambda *a, kind="predicted": q.append(Quantity(*a, kind=kind))  # noqa: E731
    add("5 Hz 150 V p-p record: sensor p-p (Table 1's model: 2.52)", rec["ptp_5hz"], 2.52, "µm",
        "paper value = Table 1's model inverted for ±75 V with r_i on max|y|; the plant's hysteresis was "
        "fitted to Table 1's loops", kind="calibrated")
    add("5 Hz 150 V p-p record: hysteresis h/H", 100 * rec["h_ratio_5hz"], None, "%",
        "Table 1's model gives 19 %")
    add("eq 9 record: sensor p-p", rec["ptp_eq9"], None, "µm", "")
    add("sensor noise (raw record)", 1e3 * rec["noise_rms"], None, "nm", "after a 31-sample median")
    s = fit.info["step_rms"]
    add("step I RMS residual (eq 6)", s["I"], None, "V", "on the 5 Hz record")
    add("step II RMS residual (eq 7)", s["II"], None, "V", "on the eq 9 record")
    add("step III RMS residual (eq 8)", s["III"], None, "V", "the paper's three steps")
    add("identified model RMS residual", fit.rms, None, "V",
        f"kept: {fit.info.get('chosen', 'III')} (refine restarts, not in the paper)")
    add("identification time (steps I-III + restarts)", fit.elapsed, None, "s", "")
    v = ident.verification
    add("model verification RMS error (Fig. 5)", v["rms_pct"], None, "% of u range", "paper: 'coincides very well'")
    m = fit.model
    for i, c in enumerate(m.saturation):
        add(f"c{i + 1}", c, float(_SEED004_C[i]), "µm^(1-j)", "saturation S (identifiable)")
    g = m.polynomial
    add("g2/g1²", g[1] / g[0] ** 2, float(_SEED004_G[1] / _SEED004_G[0] ** 2), "1/V", "gauge invariant")
    add("g3/g1³", g[2] / g[0] ** 3, float(_SEED004_G[2] / _SEED004_G[0] ** 3), "1/V²", "gauge invariant")
    for i, gi in enumerate(g):
        add(f"g{i + 1}", gi, float(_SEED004_G[i]), "", "gauge-dependent (see readings)")
    for i in range(m.n):
        add(f"g1·b{i + 1}", g[0] * m.offsets[i], float(_SEED004_G[0] * _SEED004_B[i]), "V/µm",
            f"threshold {m.thresholds[i]:.3f} µm (paper's not printed)")
    for i in range(m.n):
        add(f"g1·k{i + 1}", 1e4 * g[0] * m.slopes[i], float(1e4 * _SEED004_G[0] * _SEED004_K[i]), "1e-4 V s/µm²",
            "rate weights; poorly determined one by one")
    for label, _ in P.TRACKING:
        paper = _PAPER_ERR_BOUND if label != "beyond" else None
        for st in P.STRATEGIES:
            tr = tracking[(label, st)]
            note = {"eq10": "Fig. 6", "eq11": "Fig. 7", "beyond": "Fig. 8 ('acceptable')"}[label]
            add(f"tracking {label} {P.LABELS[st]}: 95th pct |e|", tr.p95, paper if st == "piinv" else None, "µm",
                note + (" (paper: feedforward 'mostly < 2 µm')" if st == "piinv" and paper else ""))
            add(f"tracking {label} {P.LABELS[st]}: RMS e", tr.rms, None, "µm", note)
        ol, ff = tracking[(label, "open_loop")], tracking[(label, "piinv")]
        add(f"tracking {label}: open-loop / PIINV RMS ratio", ol.rms / ff.rms, None, "x", "")
    add("spiral scan duration", imaging.spiral.duration, 23.0, "s",
        "paper: whole imaging run 23 s; its spiral parameters give 2.0 s whatever the plant", kind="design-fixed")
    add("raster of 400 lines at 10 Hz", 400 / 10.0, 40.0, "s", "paper: 'more than 40 s'; arithmetic of the "
        "printed scan settings, the same for any plant", kind="design-fixed")
    for st in P.STRATEGIES:
        c = imaging.comparisons[st]
        add(f"image {P.LABELS[st]}: correlation with grating", c.correlation, None, "", "Fig. 9 (qualitative)")
        add(f"image {P.LABELS[st]}: RMS error", c.rms_error_percent, None, "% of depth", "plane-levelled")
        add(f"spiral {P.LABELS[st]}: RMS position error", imaging.tracking_rms[st], None, "µm", "x-y, at the sample")
    return q


def run(*, seed: int = 1):
    """Run the procedure on a fresh bench; return (identification, tracking, imaging, quantities)."""
    bench = make_bench(seed)
    ident = P.identify(bench)
    tracking = P.track(bench, ident)
    imaging = P.image(bench, ident)
    return ident, tracking, imaging, _quantities(ident, tracking, imaging)


def reproduce(out_dir: Path, *, as_json: bool = False) -> dict:
    """Run the case, write the report into ``out_dir``, print the table unless ``as_json``."""
    from piezokit.cases.afm.report import write_report

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ident, tracking, imaging, quantities = run()
    wall = time.perf_counter() - t0
    intro = (f"Seed 004 procedure run on the virtual tube scanner (50 µs capacitive sensors, ±160 V) in "
             f"{wall:.1f} s. The identified model, the tracking errors and the images come from the bench's "
             f"records; the paper's values are shown for comparison only.")
    sections = [(h, t[0]) for h, t in READINGS]
    path = write_report(ident, tracking, imaging, quantities, out_dir, intro, sections)
    return write_results(out_dir, case="afm", seed="004", started=t0, report=path, quantities=quantities,
                         as_json=as_json, model=ident.fit.model.to_dict())


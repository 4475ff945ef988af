"""``piezokit reproduce afm``: seed 004 end to end on the virtual tube scanner.

Builds the bench (:func:`piezokit.cases.afm.plant.make_bench`) — the only place the virtual
plant is touched — and hands it to the procedure (:mod:`piezokit.cases.afm.procedure`), which
sees nothing but the bench's records. Prints every reported quantity beside the paper's,
writes ``report.html`` (figures), ``images.gwy`` and ``results.json`` into ``out_dir``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from piezokit.cases.afm import identifiability as I
from piezokit.cases.afm import procedure as P
from piezokit.cases.afm.plant import make_bench
from piezokit.cases.results import Quantity, write_results
from piezokit.hysteresis import hysteresis_ratio, simulate_rdpi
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
        "given. Preprocessing: median filter, the record centred on its kept window; the fit scores "
        "samples 20 000-60 000 but runs the model from the start of the record (play memory from the "
        "history). The paper's k and b are not comparable one by one: eq 5 has an exact gauge (only "
        "g1·k, g1·b, g2/g1², g3/g1³ and c can be determined), and the thresholds depend on the data's "
        "max|y| (Table 1 on the §4.1 records: 2.42 µm, a fixed point)."),),
    ("Identifiability (issue 11)", (
        "Records made exactly with Table 1 (its y solved sample by sample for the §4.1 voltages, "
        "piezokit.cases.afm.identifiability): without noise, the case's fit gives Table 1 back to 1e-4 "
        "relative. With the bench's 5 nm sensor noise, the gauge-free parameters that come back within "
        "5 % are listed as predicted, the others (the rate weights g1·k_i among them; g1, g2, g3 for the "
        "gauge) as not identifiable: along the weakest eigenvectors of JᵀJ at Table 1 (rate weights), a "
        "50 % move changes û by less than 1/10 of the noise floor, and Table 1's whole rate term is "
        "below that floor. Model outputs on held-out inputs come back to within 0.2 % of range, so the "
        "report compares outputs: the identified PIINV's voltage for each tracking reference beside "
        "Table 1's."),),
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
        "process cannot be reconciled with its own parameters. On the spiral, PIINV + PID with the "
        "paper's gains is worse than PIINV: its integrator removes PIINV's loop offset (-0.2 µm) and "
        "helps on the outer turns (< 73 Hz), but with I_G = 0.2 per sample the loop is within a factor 2 "
        "of instability on our scanner (850 Hz mode, ζ = 0.04; 2 × I_G diverges), so its sensitivity "
        "peak amplifies the feedforward's error on the inner turns (> 290 Hz), and the image square "
        "(r < 8.3 µm on the axes) is mostly inner. A bench search over I_G = 0.2/2^k (sensor-measured "
        "spiral RMS) picks a far lower I_G, with which PIINV + PID is the best image, as in the paper. "
        "PID alone is the worst image (twist), as in the paper."),),
)

_PAPER_ERR_BOUND = 2.0   # "tracking error mostly less than 2 µm" (Figs. 6-7)


def _quantities(ident, tracking, imaging, extra) -> list:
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
    study = extra["study"]
    err = dict(zip(I.INVARIANTS, study.relative_error))

    def param(name, ours, paper, unit, note):
        e = err[name]
        if e > I.TOLERANCE:
            add(name, ours, paper, unit, f"{note}; on Table 1's own data + 5 nm it comes back {100 * e:.0f} % off "
                "(identifiability study)", kind="not-identifiable")
        else:
            add(name, ours, paper, unit, f"{note}; identifiable (Table 1 data + 5 nm: {100 * e:.1f} % off), "
                "but the plant is not Table 1")

    for i, c in enumerate(m.saturation):
        param(f"c{i + 1}", c, float(_SEED004_C[i]), "µm^(1-j)", "saturation S")
    g = m.polynomial
    param("g2/g1²", g[1] / g[0] ** 2, float(_SEED004_G[1] / _SEED004_G[0] ** 2), "1/V", "gauge invariant")
    param("g3/g1³", g[2] / g[0] ** 3, float(_SEED004_G[2] / _SEED004_G[0] ** 3), "1/V²", "gauge invariant")
    for i, gi in enumerate(g):
        add(f"g{i + 1}", gi, float(_SEED004_G[i]), "", "exact gauge of eq 5: (k, b, g_l) -> (αk, αb, g_l/α^l) "
            "leaves û unchanged", kind="not-identifiable")
    for i in range(m.n):
        param(f"g1·b{i + 1}", g[0] * m.offsets[i], float(_SEED004_G[0] * _SEED004_B[i]), "V/µm",
              f"threshold {m.thresholds[i]:.3f} µm")
    for i in range(m.n):
        param(f"g1·k{i + 1}", 1e4 * g[0] * m.slopes[i], float(1e4 * _SEED004_G[0] * _SEED004_K[i]),
              "1e-4 V s/µm²", "rate weight")
    # the identified model's outputs beside Table 1's (the fixed-point thresholds), on held-out inputs
    truth = study.truth
    t = np.arange(P.N_RECORD) * I.DT
    keep = slice(P.N_DISCARD, P.N_RECORD)
    for f_hz in (5.0, 35.0):
        y = np.sin(2 * np.pi * f_hz * t)
        uo, ut = (simulate_rdpi(x, y, I.DT).output[keep] for x in (m, truth))
        add(f"PIINV loop h/H, ±1 µm {f_hz:g} Hz sine", 100 * hysteresis_ratio(y[keep], uo),
            100 * hysteresis_ratio(y[keep], ut), "%", "the identified model's (y → û) loop vs Table 1's with "
            "thresholds on max|y| = 2.42 µm (the fixed point on the §4.1 records); "
            + ("the plant was fitted to Table 1's 5 Hz loops with thresholds on 1.3 µm, whose loop is wider"
               if f_hz == 5.0 else "rate dependence: the plant's amplifier lag widens its loop"))
    for label, freqs in P.TRACKING:
        y = P.TRACK_AMPLITUDE / I.LEVER * sum(np.sin(2 * np.pi * f * t) for f in freqs)
        uo, ut = (simulate_rdpi(x, y, I.DT).output[keep] for x in (m, truth))
        add(f"PIINV û on the {label} reference: RMS", float(np.sqrt(np.mean(uo**2))),
            float(np.sqrt(np.mean(ut**2))), "V", "the feedforward's voltage for the reference at the sensor; "
            "paper = Table 1's (compares outputs, not parameters)")
        add(f"PIINV û − Table 1's û on the {label} reference: RMS", 100 * float(np.sqrt(np.mean((uo - ut) ** 2)))
            / float(np.ptp(ut)), None, "% of range", "")
    # the identifiability study: Table 1's own data, 5 nm sensor noise, the case's preprocessing and fit
    note = f"Table 1 data + {1e3 * study.noise_rms:g} nm noise, the case's preprocessing and fit"
    add("identifiability: gauge-free parameters back within 5 %", float(study.recovered.sum()), None,
        f"of {len(I.INVARIANTS)}", note)
    add("identifiability: g1·k_i back within 5 %", float(study.recovered[:10].sum()), None, "of 10", note)
    add("identifiability: directions a 5 % move hides below the noise", float(study.unidentifiable), None,
        "of 28", "eigenvectors of JᵀJ at Table 1; output change < residual floor")
    add("identifiability: directions with σ > 5 %", float(study.undetermined), None, "of 28",
        "floor / (√N · output sensitivity); includes the exact gauge")
    add("identifiability: residual floor (Table 1 on its noisy data)", study.residual_floor, None, "V", note)
    add("identifiability: fitted model residual", study.fit_rms, None, "V", note)
    add("identifiability: Table 1's whole rate term", study.rate_term_rms, None, "V RMS", "g1·Σ k_i ẏ F_i on eq 9")
    for name, v in study.held_out.items():
        add(f"identifiability: held-out û error, {name}", 100 * v / study.held_out_range[name], None,
            "% of range", f"RMS û_fit − û_Table1 = {v:.3f} V; {note}")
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
    for st, im, tag in (("piinv", imaging, ""), ("piinv_pid", imaging, ""),
                        ("piinv_pid", extra["tuned"], " (tuned I_G)")):
        lbl = P.LABELS[st] + tag
        add(f"spiral {lbl}: RMS error, inner turns r < 2 µm", im.band_rms[st]["inner"], None, "µm",
            "angular rate above ~290 Hz")
        add(f"spiral {lbl}: RMS error, outer turns r > 8 µm", im.band_rms[st]["outer"], None, "µm",
            "angular rate below ~73 Hz")
        add(f"spiral {lbl}: mean x error", im.mean_error[st][0], None, "µm", "offset of the loop")
    search, tuned = extra["search"], extra["tuned"]
    add("PID I_G for the spiral, tuned on the bench", search.best, None, "V/µm per sample",
        f"not in the paper: {len(search.candidates)} candidates 0.2/2^k, P_G, D_G as printed, scored by the "
        "sensors' spiral RMS")
    ratio = extra["double_rms"] / imaging.tracking_rms["piinv_pid"]
    add("spiral PIINV + PID at 2 × the paper's I_G: RMS position error", extra["double_rms"], None, "µm",
        (f"{ratio:.0f}x the error at the paper's I_G: the loop diverges, the paper's I_G is within a factor 2 of "
         "instability on our scanner (its 850 Hz mode, ζ = 0.04)") if ratio > 10 else
        f"{ratio:.1f}x the error at the paper's I_G: bounded")
    c = tuned.comparisons["piinv_pid"]
    add("image PIINV + PID (tuned I_G): correlation with grating", c.correlation, None, "",
        f"I_G = {search.best:.4g}")
    add("spiral PIINV + PID (tuned I_G): RMS position error", tuned.tracking_rms["piinv_pid"], None, "µm",
        "x-y, at the sample")
    return q


def run(*, seed: int = 1):
    """Run the procedure on a fresh bench; return (identification, tracking, imaging, quantities).

    Besides the paper's steps: the PID integral gain tuned on the bench for the spiral
    (:func:`~piezokit.cases.afm.procedure.tune_integral_gain`) and its image, one spiral at twice
    the paper's I_G, and the identifiability study on Table 1's own data
    (:func:`piezokit.cases.afm.identifiability.study`, which involves no bench).
    """
    bench = make_bench(seed)
    ident = P.identify(bench)
    tracking = P.track(bench, ident)
    imaging = P.image(bench, ident)
    search = P.tune_integral_gain(bench, ident)
    tuned = P.image(bench, ident, strategies=("piinv_pid",), gains=(P.P_G, search.best, P.D_G))
    double = P.spiral_rms(bench, "piinv_pid", P.feedforward_model(ident), P.spiral_reference(bench.dt),
                          (P.P_G, 2 * P.I_G, P.D_G))
    extra = {"search": search, "tuned": tuned, "double_rms": double, "study": I.study(seed=seed)}
    return ident, tracking, imaging, _quantities(ident, tracking, imaging, extra)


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


"""``piezokit reproduce cantilever``: seed 001 end to end on the virtual piezocantilever.

Builds the bench (:func:`piezokit.cases.cantilever.plant.make_bench`) — the only place the
virtual plant is touched — and hands it to the procedure (steps 1–6), which sees nothing but
the bench's measurements. Prints every reported quantity beside the paper's, writes
``report.html`` with its figures and ``results.json`` into ``out_dir``.
"""

from __future__ import annotations

import time
from pathlib import Path

from piezokit.cases.cantilever import closed_loop, procedure, synthesis
from piezokit.cases.cantilever.plant import make_bench
from piezokit.cases.cantilever.report import write_report
from piezokit.cases.results import write_results

READINGS = (
    ("Readings of the paper", (
        "Eq 1: the inner min of the play operator is read as min{V + r_j, z_j(t⁻)} (the play of ref. "
        "[38]); the garbled text has V − r_j and the model output δ(t⁻). "
        "Eq 5: a_i = C(m−1, i−1)·β^(i−1) (the monomials of (1+β)^(m−1)), t_i = (i−1)·T_d, "
        "T_d = π/(ω_n√(1−ξ²)). On the 5 kHz board each delayed impulse is split between the two "
        "neighbouring samples (T_d is about 2.7 samples). "
        "Quadrilateral (Fig. 19, not in the text): vertices at the loop tips, sides of slopes α_max and "
        "α_min through each tip enclosing all three loops of Fig. 17; α = tip-to-tip slope of the Z_RV = 0 "
        "loop; W_e = (α_max − α_min)/(2α) because the uncertainty is multiplicative, α(1 + ΔW_e). The same "
        "reading is used for W_Ze (the paper's 'slightly angled' Z curves). "
        "Eq 16: D is identified by ARMAX on the 5 kHz step records and converted with the exact ZOH "
        "inverse (matrix logarithm); G = α·D is made to reproduce the measured step, i.e. D is the step "
        "model divided by α. Eq 20: o2 = W_e·y (measured output), which gives the printed W_e K S G entry; "
        "the sign of the last printed entry does not affect any norm. W2 of eq 23–24 is used as printed; W1 keeps "
        "its numerator but its pole moves from −0.75 to −0.001 rad/s (an ε-shifted integrator): the printed "
        "W1 bounds the static error by γ/100 ≈ 1.5 % (the paper's own K_Y, K_Z on its own eq 16 models leave "
        "2.3 % and 1.8 % 0.3 s after a step), while Fig. 26 shows it tending to zero. γ is the same with "
        "either pole. G and W_e are the identified ones. "
        "Creep is read as the drift from 0.2 s after the step to the last second of the 600 s record. "
        "Overshoots and settling times are read on the 5 kHz sensor samples. Settling uses a 5 % band: the "
        "paper does not define its settling time, but its weights encode the 5 % rule t_s = 3τ (W1's corner "
        "75 rad/s = 3/40 ms for the 40 ms specification, W_Y1·W_Y2's 150 rad/s = 3/20 ms for the 20 ms "
        "rejection), and the paper's own K_Z on its own D_ZZ settles in 68.5 ms within 5 % (89 ms within "
        "2 %), the 70 ms it reports. The 2 % readings are kept in unscored rows."),),
    ("The virtual plant", (
        "Asymmetric modified-PI hysteresis on Y, 40-play PI on Z, log-spaced creep lags, an amplifier "
        "lag, one bending mode per axis, asymmetric Z→Y coupling through the Y mode, creeping Y→Z "
        "coupling, tip compliances, 5 nm sensor noise and 10 nm quantization, all at the 5 kHz step. "
        "Its parameters were set so that the characterizations of Fig. 5, 9, 16, 17 and 18 measure as in "
        "the paper; the procedure cannot read them."),),
    ("Known shortfalls", (
        "Residual Y hysteresis with the PI inverse is about 4 % against 8.75 %: the paper's loop is so "
        "asymmetric that half its width survives a symmetric PI model; in a modified-PI (dead-zone) plant "
        "the loop-width asymmetry comes with the same asymmetry of gain, which makes a positive step from "
        "rest see much less gain than the loop (K = 0.93 in eq 4). We kept a milder asymmetry, which "
        "already puts K at about 0.8. "
        "W_Ye comes out above 0.2 and W_Ze far above 0.002: the quadrilateral that encloses every chord of "
        "a loop is wider than the paper's (unpublished) construction, and our compensated Z keeps a small "
        "creep-induced loop width at 0.05 Hz. The H∞ designs use these larger weights. "
        "The paper's own numbers disagree in places (77 % vs 72.22 % overshoot, 5400 vs 6101 rad/s, "
        "4 µm vs 6 µm creep, 15 vs 13 µm, a_ZY = 0.2 vs a 4 µm step coupling); the plant matches the "
        "first of each pair, and a strongly asymmetric Z→Y coupling reconciles the last one. "
        "K_Y comes out one order above the paper's 6 because the ARMAX model of the shaped Y step needs four "
        "poles for a stable continuous model. The closed-loop Z settles (5 %) in about 68 ms against "
        "70 ms (about 90 ms within 2 %), slower than the 40 ms specified, consistent with γ_Z > 1 (the "
        "paper: 'the specifications were too severe'). With the "
        "integrator Z's static error is below 0.1 %, but Y keeps about 1.2 % at 0.25–0.3 s after a step: "
        "W_Y1·W_Y2 = (s + 150)/(s + 6) with the printed W1 allows |S| ≈ 4 % below 6 rad/s, and the "
        "controller's zero near −3 rad/s (paper: −2.84) leaves a slow tail of about 0.3 s that the "
        "integrator only removes later (model: 0.17 % after 1 s); that tail lies inside the 5 % band, so "
        "it lengthens only the 2 % settling (about 130 ms)."),),
)


def run(*, seed: int = 1, creep_duration: float = 600.0, sweep_points: int = 28,
        harmonic_points: int = 10) -> tuple[dict, list]:
    """Run steps 1–6 on a fresh bench; return (step results by number, all quantities)."""
    bench = make_bench(seed)
    fs = bench.sample_rate
    s1 = procedure.characterize_hysteresis(bench)
    s2 = procedure.compensate_hysteresis(bench, s1)
    s3 = procedure.compensate_vibration(bench, s2, sweep_points=sweep_points)
    s4 = procedure.decoupled_model(bench, s2, s3, creep_duration=creep_duration)
    s5 = synthesis.design_controllers(s4, fs)
    s6 = closed_loop.run_closed_loop(bench, s3, s5, harmonic_points=harmonic_points)
    steps = {"1": s1, "2": s2, "3": s3, "4": s4, "5": s5, "6": s6}
    return steps, [q for s in steps.values() for q in s.quantities]


def reproduce(out_dir: Path, *, as_json: bool = False) -> dict:
    """Run the case, write the report into ``out_dir``, print the table unless ``as_json``."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    steps, quantities = run()
    wall = time.perf_counter() - t0
    intro = (f"Seed 001 procedure run on the virtual piezocantilever (bench of 5 kHz, 10 nm sensors) in "
             f"{wall:.1f} s. Every identified model and controller below comes from the measurements; the "
             f"paper's values are shown for comparison only.")
    sections = [(h, t[0]) for h, t in READINGS]
    path = write_report(steps, quantities, out_dir, intro, sections)
    return write_results(out_dir, case="cantilever", seed="001", started=t0, report=path, quantities=quantities,
                         as_json=as_json)

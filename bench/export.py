"""Benchmarks of piezokit.export: time per step of the generated C, and closed-loop degradation.

    .venv/bin/python bench/export.py speed        # C step time, STM 22-state MIMO and cantilever K_Y
    .venv/bin/python bench/export.py closed-loop  # tracking error of each format against the ideal loop
    .venv/bin/python bench/export.py              # both

Speed: each format's C (compiled -O2 by the export itself) times 200 000 steps in C
(clock_gettime), 5 runs interleaved across formats, median; baseline in the same run: the
float64 step written as numpy matrix products in Python (``DiscreteController.simulate``).
Accuracy beside time: the export's own check (float64 relative error, float32 error against
its analysed bound, fixed point bit-exact against the reference model).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from piezokit.export import realization as R
from piezokit.export import verify as V
from piezokit.export.controller import from_system, load_design
from piezokit.export.targets import export

ROOT = Path(__file__).parents[1]
KY = ROOT / "examples" / "export" / "ky.json"
RUNS = 5


def _stm(rate):
    from piezokit.cases.stm.designs import designs

    return from_system(designs().mimo.K, rate=rate, name="stm")


def _accuracy(rep) -> str:
    c = rep["check"]
    if "bit_exact" in c:
        return f"bit-exact: {c['bit_exact']}, saturations {c['saturations']}"
    if "relative_error" in c:
        return (f"rel. error {c['relative_error']:.1e} vs its reference, "
                f"{c['relative_error_vs_controller']:.1e} vs the controller's matrices")
    if c.get("analysed_bound") is None:
        return f"max error {c['max_abs_error']:.1e} (bound not analysed)"
    return f"max error {c['max_abs_error']:.1e} ≤ bound {max(c['analysed_bound']):.2g}: {c['passed']}"


def speed() -> None:
    """Table: C time per step by controller, realization and format."""
    cases = [("STM MIMO 22 states, 3×3, 25 kHz", _stm(25_000), 1.0),
             ("cantilever K_Y, 2 states, 5 kHz", load_design(KY, name="ky"), 25.0)]
    for title, ctrl, urange in cases:
        tmp = Path(tempfile.mkdtemp(prefix="bench-export-"))
        built = {}
        for kind in ("ss", "modal"):
            for fmt in ("float64", "float32", "q15", "q31"):
                try:
                    built[(kind, fmt)] = export(ctrl, tmp / f"{kind}_{fmt}", fmt=fmt, realization=kind,
                                                input_range=urange, timing_steps=0)
                except Exception as exc:  # an unrealizable word length is a result here
                    built[(kind, fmt)] = str(exc)
        u = np.random.default_rng(1).uniform(-1, 1, size=(1024, ctrl.ninputs)) * urange
        times = {key: [] for key, v in built.items() if not isinstance(v, str)}
        base = []
        for _ in range(RUNS):
            t0 = time.perf_counter()
            ctrl.simulate(u[:512])
            base.append((time.perf_counter() - t0) / 512)
            for key in times:
                res = built[key]
                uu = res.plan.quantize_input(u) if res.plan is not None else u
                times[key].append(res.compiled.time_per_step(uu, 200_000))
        b = float(np.median(base))
        print(f"\n{title}: Python numpy step (baseline) {1e9 * b:.0f} ns")
        print("| realization | format | C time per step | vs numpy | multiplies | accuracy |")
        print("|---|---|---|---|---|---|")
        for (kind, fmt), res in built.items():
            if isinstance(res, str):
                print(f"| {kind} | {fmt} | — | — | — | {res} |")
                continue
            t = float(np.median(times[(kind, fmt)]))
            print(f"| {kind} | {fmt} | {1e9 * t:.0f} ns | {b / t:.0f}× | "
                  f"{res.report['operations_per_step']['multiplies']} | {_accuracy(res.report)} |")


def closed_loop() -> None:
    """Table: tracking error with each format's C in the loop against the ideal controller."""
    from piezokit.cases.stm.designs import loop_plant
    from piezokit.design.plants import cantilever_plant

    scen = []
    k = load_design(KY, name="ky")
    r = np.zeros((3000, 1))
    r[50:1500], r[1500:] = 20.0, -10.0
    scen.append(("cantilever K_Y, 5 kHz, steps +20/−10 µm", k, cantilever_plant("y"), r, 35.0,
                 ("float64", "float32", "q31", "q15")))
    ks = _stm(1e6)
    rs = np.zeros((4000, 3))
    rs[100:, 0], rs[1500:, 1], rs[2500:, 2] = 0.1, 0.05, 0.02
    scen.append(("STM MIMO 22 states, 1 MHz, steps on x, y, z", ks, loop_plant(), rs, None,
                 ("float64", "float32")))
    print("\n| scenario | format | realization | RMS error ideal | RMS error exported | relative change "
          "| max |Δy| / ref |")
    print("|---|---|---|---|---|---|---|")
    for title, ctrl, G, ref, urange, fmts in scen:
        ideal = V.sampled_loop(G, V.FloatStepper(R.direct(ctrl)).step, ref, ctrl.sample_rate)
        for fmt in fmts:
            tmp = Path(tempfile.mkdtemp(prefix="bench-export-cl-"))
            try:
                res = export(ctrl, tmp, fmt=fmt, input_range=urange, timing_steps=0)
            except Exception as exc:
                print(f"| {title} | {fmt} | — | — | — | — | {exc} |")
                continue
            st = res.compiled.stepper()
            step = st.step if res.plan is None else V.FixedStepper(st.step, res.plan).step
            ex = V.sampled_loop(G, step, ref, ctrl.sample_rate)
            c = V.closed_loop_cost(ideal, ex)
            fmt_list = lambda v: ", ".join(f"{x:.4g}" for x in v)  # noqa: E731
            print(f"| {title} | {fmt} | {res.realization.kind} | {fmt_list(c['ideal'])} | "
                  f"{fmt_list(c['exported'])} | {fmt_list(c['relative_degradation'])} | "
                  f"{c['max_output_difference_rel']:.1e} |")


if __name__ == "__main__":
    part = sys.argv[1] if len(sys.argv) > 1 else "all"
    if part in ("speed", "all"):
        speed()
    if part in ("closed-loop", "all"):
        closed_loop()

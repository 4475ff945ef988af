"""Instructions per step of the engine loops (load-independent), by callgrind.

Each case runs in its own ``valgrind --tool=callgrind --instr-atstart=no`` process: a warm-up
run loads the compiled kernel, then instrumentation is switched on (``callgrind_control -i on``)
for one run of ``--duration`` seconds at 1 us only; instructions per step = total / steps
(the per-call set-up of ``simulate`` included). Cases: the default loop, the hand loop of
``bench/engine.py`` doing the same work, and the 40-state loop (analog, 25 kHz digital); each with the generic kernel, and (``-spec``)
with the kernel specialised to the diagram (vector product of the linear group, the default)
or (``-scalar``) with its scalar variant (one multiply-add per nonzero entry).

Run: ``PYTHONPATH=src .venv/bin/python bench/engine_instructions.py`` (needs valgrind; about a
minute per case on a loaded machine). Figures are recorded in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile

CASES = ("default", "hand", "forty", "forty-digital", "default-spec", "forty-spec", "forty-digital-spec",
         "default-scalar", "forty-scalar", "forty-digital-scalar")


def _child(case: str, duration: float) -> None:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import engine as E
    from piezokit.cases import single_axis

    def toggle(state):
        subprocess.run(["callgrind_control", "-i", state, str(os.getpid())], capture_output=True, check=False)

    if case == "hand":
        sc = single_axis.Scenario()
        p = E._loop_params(sc)
        fp = sc.hysteresis.params().pack()
        mats = E.hand_matrices(sc, E.DT, "foh")
        E.run_hand(mats, fp, p, 1e-3)
        toggle("on")
        E.run_hand(mats, fp, p, duration)
        toggle("off")
        return
    base, _, variant = case.partition("-spec") if "-spec" in case else case.partition("-scalar")
    kernel = "generic" if case == base else "specialized"
    if case.endswith("-scalar"):
        from piezokit.sim.kinds import _specialize

        _specialize.PRODUCT = "scalar"
    if base == "default":
        m, kw = single_axis.build(single_axis.Scenario()).build(kernel=kernel), {}
    else:
        m, kw = E.forty_state_loop(25e3 if base == "forty-digital" else 0.0, kernel=kernel), dict(log_every=100)
    m.simulate(1e-3, **kw)
    toggle("on")
    m.simulate(duration, **kw)
    toggle("off")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=0.02)
    ap.add_argument("--child")
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    args = ap.parse_args()
    if args.child:
        _child(args.child, args.duration)
        return
    steps = int(round(args.duration / 1e-6))
    print(f"instructions per step, one run of {args.duration * 1e3:.0f} ms at 1 us (callgrind)")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            out = os.path.join(tmp, f"{case}.out")
            subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
                            sys.executable, __file__, "--child", case, "--duration", str(args.duration)],
                           capture_output=True, check=True)
            total = int(re.search(r"^totals:\s+(\d+)", open(out).read(), re.M).group(1))
            print(f"{case:14s} {total / steps:8.0f}")


if __name__ == "__main__":
    main()

"""How the delayed STM loop converges with the plant step dt (docs/architecture.md, "Delays fed
by a linear group"; docs/sweep.md).

Raster case III (MIMO H-infinity, cross-couplings), noise off, ``--settle`` s at the start
point then ``--duration`` s of the raster, a loop delay of ``--delay`` s (0: none). For each dt
it prints the largest deviation of the tunnelling current from its set-point
(``max_dev_pct``, the scenario metric) and the largest difference of the current from the
same run at dt = 1/64 µs, on the common 1 µs log grid (% of i_p), with the ratio of successive
differences (4 when dt halves: second order).

``--linear-references`` reads the position reference and the surface as ramps between steps
(``hold="linear"``, a diagnostic: the case holds them, ZOH, which is first order in dt with
or without a delay).

Run: ``PYTHONPATH=src nice -n 5 .venv/bin/python bench/stm_delay_dt.py [--delay 2e-6]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from piezokit.cases.stm import model as stm_model
from piezokit.cases.stm import scenario as S

DTS_US = (1.0, 0.5, 0.25, 0.125, 0.0625)
REF_US = 1 / 64


def _linear_references() -> None:
    """Make build_diagram's pos_ref and z_S sources hold="linear" (this process only)."""
    sim = stm_model.sim

    class _Sim:
        def __getattr__(self, name):
            if name != "Source":
                return getattr(sim, name)

            def source(values, name, **kw):
                if name in ("pos_ref", "z_S"):
                    kw["hold"] = "linear"
                return sim.Source(values, name, **kw)
            return source

    stm_model.sim = _Sim()


def _run(dt_us: float, delay: float, settle: float, duration: float, case: str):
    dt = dt_us * 1e-6
    sc = S.Scenario(case=case, sim=S.SimSettings(dt=dt, settle=settle, log_every=max(1, round(1e-6 / dt))),
                    plant=S.PlantSettings(noise_asd=0.0))
    t0 = time.process_time()
    r = S.simulate(sc, duration=duration, delay=delay)
    return r.metrics["max_dev_pct"], np.asarray(r.result["i_t"])[r.window], time.process_time() - t0, r.model.i_p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--delay", type=float, default=2e-6, help="loop delay (s), 0 = none")
    ap.add_argument("--settle", type=float, default=5e-3)
    ap.add_argument("--duration", type=float, default=5e-3)
    ap.add_argument("--case", default="III")
    ap.add_argument("--linear-references", action="store_true")
    a = ap.parse_args()
    if a.linear_references:
        _linear_references()
    runs = {h: _run(h, a.delay, a.settle, a.duration, a.case) for h in DTS_US + (REF_US,)}
    ref, i_p = runs[REF_US][1], runs[REF_US][3]
    print(f"case {a.case}, delay {a.delay * 1e6:g} us, noise off, {a.settle * 1e3:g} ms settle + "
          f"{a.duration * 1e3:g} ms raster{', linear references' if a.linear_references else ''}")
    print("| dt (us) | max_dev_pct | max abs(i - i(1/64 us)) (% of i_p) | ratio | CPU (s) |")
    print("|---|---|---|---|---|")
    prev = None
    for h in DTS_US:
        md, i, cpu, _ = runs[h]
        e = float(np.abs(i - ref).max() / i_p * 100)
        ratio = "" if prev is None else f"{prev / e:.2f}"
        print(f"| {h:g} | {md:.5f} | {e:.2e} | {ratio} | {cpu:.1f} |")
        prev = e
    print(f"| {REF_US:g} | {runs[REF_US][0]:.5f} | (reference) | | {runs[REF_US][2]:.1f} |")


if __name__ == "__main__":
    main()

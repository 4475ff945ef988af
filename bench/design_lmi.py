"""Seed 000 (STM) solved by the LMI route without the ρ penalty, beside the paper and Riccati.

    PYTHONPATH=src .venv/bin/python bench/design_lmi.py            # x, z, MIMO
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py x z        # a subset
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py --bounds 1e4,1e5,1e6

For each problem: the paper's γ, the verified γ of the Riccati design with ρ = 1e-3, and for
each LMI bound b (R, S ≤ bI on the rescaled plant) the verified γ of the LMI controller, the
stage-1 optimum of the bounded LMI, the fastest controller pole and the wall / CPU time of the
convex programs. Every γ printed is the recomputed closed-loop norm of the returned controller
(``HinfDesign.gamma``); a failed synthesis prints its reason. y is identical to x.
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from piezokit.design import hinf_synthesis, stm_mimo_problem, stm_siso_problem
from piezokit.design.hinf_lmi import LmiOptions

PAPER = {"x": 0.89, "z": 0.72, "mimo": 0.99}


def _problem(name):
    return stm_mimo_problem() if name == "mimo" else stm_siso_problem(name)


def main(argv):
    bounds = (1e4, 1e5, 1e6)
    names = []
    it = iter(argv)
    for a in it:
        if a == "--bounds":
            bounds = tuple(float(x) for x in next(it).split(","))
        else:
            names.append(a)
    names = names or ["x", "z", "mimo"]
    print("seed 000, no control penalty (D12 = 0); paper: x,y 0.89  z 0.72  MIMO 0.99")
    print(f"{'problem':>7} {'states':>6} {'paper':>6} {'Riccati rho=1e-3':>16} {'bound':>7} "
          f"{'LMI gamma':>10} {'stage-1':>9} {'max|pole K|':>11} {'wall s':>7} {'CPU s':>7}")
    for name in names:
        prob = _problem(name)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ric = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=(1e-3, 0.0))
        for b in bounds:
            t0, c0 = time.monotonic(), time.process_time()
            try:
                d = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi",
                                   lmi_options=LmiOptions(bound=b))
                cell = (f"{d.gamma:10.4f} {d.lmi.gamma_lmi:9.4f} "
                        f"{np.max(np.abs(d.K.poles())):11.3g} used b={d.lmi.bound:.0e}")
            except Exception as exc:  # noqa: BLE001 - a table cell: print the reason
                cell = f"{'failed':>10} {str(exc)[:60]}"
            wall, cpu = time.monotonic() - t0, time.process_time() - c0
            print(f"{name:>7} {prob.P.nstates:>6} {PAPER[name]:>6} {ric.gamma:>16.4f} {b:>7.0e} "
                  f"{cell} {wall:7.1f} {cpu:7.1f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

"""Seed 000 (STM) solved by the LMI route without the ρ penalty, beside the paper and Riccati.

    PYTHONPATH=src .venv/bin/python bench/design_lmi.py            # x, z, MIMO
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py x z        # a subset
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py --direct   # also the LMI without continuation

First table, one row per problem: the paper's γ; the verified γ of the Riccati design with
ρ = 1e-3; for the LMI route with γ continuation (``LmiOptions(continuation=True)``) the lowest
certified level (an (R, S) certificate checked on the numbers: an upper bound of the singular
infimum γ*, not a verified norm), the verified γ of the returned controller (its closed loop on
the plant as given, norm recomputed), the controller's fastest pole and the process CPU time of
the synthesis. Second table: the Riccati route in the limit ρ → 0 (1e-3, 1e-4, 1e-5) on the
SISO problems, verified γ and fastest controller pole. A failed synthesis prints its reason.
y is identical to x.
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
    # MIMO with the printed eq 5-8 couplings, the reading of cases.stm.designs
    return stm_mimo_problem(coupling="eq5") if name == "mimo" else stm_siso_problem(name)


def _fastest(K) -> float:
    p = K.poles()
    return float(np.max(np.abs(p))) if p.size else 0.0


def _riccati(prob, rho):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=(rho, 0.0))


def _lmi_row(name, prob, opts, label):
    c0 = time.process_time()
    try:
        d = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi", lmi_options=opts)
        cell = (f"{d.lmi.gamma_certified:>12.4f} {d.gamma:>12.4f} {_fastest(d.K):>13.3g}")
    except Exception as exc:  # noqa: BLE001 - a table cell: print the reason
        cell = f"{'failed':>12} {str(exc)[:70]}"
    return f"{label:>12} {cell} {time.process_time() - c0:>7.1f}"


def main(argv):
    direct = "--direct" in argv
    names = [a for a in argv if not a.startswith("--")] or ["x", "z", "mimo"]
    print("seed 000, no control penalty (D12 = 0); gamma = verified closed-loop norm on the plant")
    print(f"{'problem':>7} {'states':>6} {'paper':>6} {'Ric rho=1e-3':>12} {'LMI':>12} "
          f"{'certified':>12} {'verified':>12} {'fastest pole':>13} {'CPU s':>7}")
    for name in names:
        prob = _problem(name)
        ric = _riccati(prob, 1e-3)
        head = f"{name:>7} {prob.P.nstates:>6} {PAPER[name]:>6} {ric.gamma:>12.4f}"
        rows = [("continuation", LmiOptions(continuation=True))]
        if direct:
            rows.append(("direct b=1e6", LmiOptions()))
        for label, opts in rows:
            print(head, _lmi_row(name, prob, opts, label), flush=True)
    print("\nRiccati route as rho -> 0 (verified gamma, fastest controller pole rad/s)")
    for name in [n for n in names if n != "mimo"]:
        prob = _problem(name)
        cells = []
        for rho in (1e-3, 1e-4, 1e-5):
            try:
                d = _riccati(prob, rho)
                cells.append(f"rho={rho:.0e}: {d.gamma:.4f} ({_fastest(d.K):.2g})")
            except Exception as exc:  # noqa: BLE001
                cells.append(f"rho={rho:.0e}: failed ({str(exc)[:40]})")
        print(f"{name:>7}  " + "   ".join(cells), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

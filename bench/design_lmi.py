"""Seed 000 (STM) solved without the ρ penalty (D12 = 0): LMI route, refinement, Riccati limit.

    PYTHONPATH=src .venv/bin/python bench/design_lmi.py            # x, z, MIMO
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py x z        # a subset
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py --direct   # also the LMI without continuation
    PYTHONPATH=src .venv/bin/python bench/design_lmi.py --dkpy     # also dkpy's HinfSynLmi (if importable)

Table 1, one row per problem: the paper's γ; the verified γ of the Riccati design with
ρ = 1e-3; for the LMI route with γ continuation (``LmiOptions(continuation=True)``) the lowest
certified level (an (R, S) certificate checked on the numbers: an upper bound of the singular
infimum γ*, not a verified norm), the verified γ of the returned controller (its closed loop on
the plant as given, norm recomputed), its fastest pole and the process CPU time of the
synthesis; then that controller after :func:`refine_controller` (local descent on the exact
norm), verified γ and CPU. Table 2: the Riccati route as ρ → 0 (:func:`hinf_rho_sweep`), verified
γ on the plant as given, on the realization of ``hinf_synthesis`` (ρ on u) and on the
frequency-scaled one (plant rescaled as for the LMI, s/ω₀, ρ on the rescaled control ũ), and
the lowest of them. Every γ but
"certified" is ``hinf_norm_checked`` of the real closed loop. A failure prints its reason.
y is identical to x.
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np

from piezokit.design import _ss, hinf_synthesis, stm_mimo_problem, stm_siso_problem
from piezokit.design import hinf_lmi as L
from piezokit.design.hinf import _prescale
from piezokit.design.hinf_limit import hinf_rho_sweep
from piezokit.design.hinf_lmi import LmiOptions
from piezokit.design.hinf_refine import refine_controller

PAPER = {"x": 0.89, "z": 0.72, "mimo": 0.99}


def _problem(name):
    # MIMO with the printed eq 5-8 couplings, the reading of cases.stm.designs
    return stm_mimo_problem(coupling="eq5") if name == "mimo" else stm_siso_problem(name)


def _fastest(K) -> float:
    p = K.poles()
    return float(np.max(np.abs(p))) if p.size else 0.0


def _verified(prob, kk) -> float:
    cl = _ss.lft_lower(_ss.abcd(prob.P), kk, prob.nmeas, prob.ncon)
    return _ss.hinf_norm_checked(*cl)[0]


def _riccati(prob, rho):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=(rho, 0.0))


def _lmi_row(prob, opts, refine):
    c0 = time.process_time()
    try:
        d = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi", lmi_options=opts)
    except Exception as exc:  # noqa: BLE001 - a table cell: print the reason
        return f"{'failed':>12} {str(exc)[:70]}"
    cpu = time.process_time() - c0
    cell = (f"{d.lmi.gamma_certified:>12.4f} {d.gamma:>12.4f} {_fastest(d.K):>13.3g} {cpu:>7.1f}")
    if refine:
        try:
            r = refine_controller(prob.P, prob.nmeas, prob.ncon, d.K)
            cell += f" {r.gamma:>12.4f} {r.fastest_pole:>9.3g} {r.cpu_seconds:>7.1f}"
        except Exception as exc:  # noqa: BLE001
            cell += f" refine failed: {str(exc)[:50]}"
    return cell


def _dkpy_rows(name, prob):
    try:
        import dkpy  # not a dependency: pip install dkpy (0.1.9 measured), or on PYTHONPATH
    except ImportError:
        print(f"{name:>7}  dkpy not importable")
        return
    a0, b0, c0, d0 = _ss.abcd(prob.P)
    clar = dict(solver="CLARABEL", tol_gap_abs=1e-9, tol_gap_rel=1e-9, tol_feas=1e-9,
                tol_infeas_abs=1e-9, tol_infeas_rel=1e-9)
    for solver, params, strict in (("CLARABEL", clar, 1e-8),
                                   ("SCS", dict(solver="SCS", eps=1e-6, max_iters=100000), 1e-5)):
        for mode in ("as given", "rescaled"):
            w0, su, sy = 1.0, np.ones(prob.ncon), np.ones(prob.nmeas)
            P = prob.P
            if mode == "rescaled":
                a, b, c, d, _, su, sy = _prescale(a0, b0, c0, d0, prob.nmeas, prob.ncon)
                w0 = L.frequency_scale(a)
                P = _ss.make_ss(a / w0, b / w0, c, d)
            c1 = time.process_time()
            try:
                K, _, gam, info = dkpy.HinfSynLmi(lmi_strictness=strict, solver_params=params
                                                  ).synthesize(P, prob.nmeas, prob.ncon)
            except Exception as exc:  # noqa: BLE001
                print(f"{name:>7}  dkpy {solver} {mode}: failed ({str(exc)[:60]}) "
                      f"{time.process_time() - c1:.1f} s")
                continue
            cpu = time.process_time() - c1
            if K is None:
                print(f"{name:>7}  dkpy {solver} {mode}: no controller (status not optimal, "
                      f"objective {info.get('result', math.nan):.4g}) {cpu:.1f} s")
                continue
            ak, bk, ck, dk = _ss.abcd(K)
            kk = (ak * w0, bk * w0 * sy[None, :], ck * su[:, None], (su[:, None] * dk) * sy[None, :])
            print(f"{name:>7}  dkpy {solver} {mode}: reported {gam:.4f}, verified "
                  f"{_verified(prob, kk):.4f}, {cpu:.1f} s")


def main(argv):
    direct = "--direct" in argv
    names = [a for a in argv if not a.startswith("--")] or ["x", "z", "mimo"]
    print("seed 000, no control penalty (D12 = 0); gamma = verified closed-loop norm on the plant")
    print(f"{'problem':>7} {'states':>6} {'paper':>6} {'Ric rho=1e-3':>12} {'LMI':>12} "
          f"{'certified':>12} {'verified':>12} {'fastest pole':>13} {'CPU s':>7} "
          f"{'+refine':>12} {'pole':>9} {'CPU s':>7}")
    for name in names:
        prob = _problem(name)
        ric = _riccati(prob, 1e-3)
        head = f"{name:>7} {prob.P.nstates:>6} {PAPER[name]:>6} {ric.gamma:>12.4f}"
        rows = [("continuation", LmiOptions(continuation=True), True)]
        if direct:
            rows.append(("direct b=1e6", LmiOptions(), False))
        for label, opts, refine in rows:
            print(f"{head} {label:>12} {_lmi_row(prob, opts, refine)}", flush=True)
    print("\nRiccati route as rho -> 0 (hinf_rho_sweep), verified gamma on the plant as given")
    for name in names:
        prob = _problem(name)
        sweep = hinf_rho_sweep(prob.P, prob.nmeas, prob.ncon)
        for label in ("given", "rescaled"):
            cells = [f"{p.rho:.0e}: " + (f"{p.gamma:.4f}" if math.isfinite(p.gamma) else
                                         f"failed ({p.message[:30]})")
                     for p in sweep.points if p.realization == label]
            print(f"{name:>7} {label:>9}  " + "  ".join(cells), flush=True)
        print(f"{name:>7} lowest verified {sweep.design.gamma:.4f} ({sweep.design.note}); "
              f"sweep CPU {sweep.cpu_seconds:.1f} s", flush=True)
    if "--dkpy" in argv:
        print("\ndkpy 0.1.9 HinfSynLmi (one SDP, no bound), controller verified on the plant")
        for name in names:
            _dkpy_rows(name, _problem(name))


if __name__ == "__main__":
    main(sys.argv[1:])

"""Benchmarks and tables of piezokit.design.

    .venv/bin/python bench/design.py speed        # hinf_synthesis vs control.hinfsyn, 20-state MIMO
    .venv/bin/python bench/design.py gamma-table  # seed 000 / 001 γ beside the papers, all readings
    .venv/bin/python bench/design.py              # both

control.hinfsyn (a bare SB10AD call) runs in a child process with a timeout, since SB10AD can
spin forever in its own γ search.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
import warnings

import control
import numpy as np

from piezokit.design import (cantilever_problem, hinf_synthesis, makeweight, mixed_sensitivity,
                             reduce_design, stm_mimo_problem, stm_siso_problem)
from piezokit.design._ss import abcd, hinf_norm_abcd, lft_lower


def mimo_20_state():
    """2×2 plant with two lightly damped modes per channel (16 states) + W1, W3 (4 states)."""
    chans = []
    for k, (f1, f2) in enumerate(((630.0, 2061.0), (700.0, 3652.0))):
        g = control.tf([1.0], [1.0])
        for f, z in ((f1, 0.05), (f2, 0.02)):
            w = 2 * np.pi * f
            g = g * control.tf([w * w], [1, 2 * z * w, w * w])
        chans.append(control.ss(g))
    G = control.append(*chans)
    G = control.ss(G.A, G.B, np.array([[1.0, 0.3], [0.2, 1.0]]) @ np.asarray(G.C), G.D)
    # two 2nd-order modes per channel (8 states) + per channel two lags and two leads (8 more)
    lag = control.append(control.ss(control.tf([2e4], [1, 2e4])), control.ss(control.tf([3e4], [1, 3e4])))
    lead = control.append(control.ss(control.tf([1, 500], [1, 5000])), control.ss(control.tf([1, 800], [1, 8000])))
    G = G * lag * lag * lead * lead
    w1 = makeweight(1000.0, 2 * np.pi * 100, 0.5)
    w3 = makeweight(0.5, 2 * np.pi * 3000, 100.0)
    prob = mixed_sensitivity(G, w1=w1, w2=0.01, w3=w3)
    return prob


def _hinfsyn_child(args, q):
    a, b, c, d, nm, nc = args
    t0 = time.perf_counter()
    K, CL, gam, rc = control.hinfsyn(control.ss(a, b, c, d), nm, nc)
    q.put((time.perf_counter() - t0, float(gam), [np.asarray(K.A), np.asarray(K.B),
                                                    np.asarray(K.C), np.asarray(K.D)]))


def guarded_hinfsyn(P, nmeas, ncon, timeout=120.0):
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    args = tuple(np.asarray(m) for m in (P.A, P.B, P.C, P.D)) + (nmeas, ncon)
    p = ctx.Process(target=_hinfsyn_child, args=(args, q))
    t0 = time.perf_counter()
    p.start()
    p.join(timeout)
    if p.is_alive():
        p.terminate()
        p.join()
        return None
    if q.empty():
        return None
    dt, gam, kk = q.get()
    return dt, gam, kk, time.perf_counter() - t0


def speed(repeats: int = 5):
    prob = mimo_20_state()
    P = prob.P
    print(f"20-state MIMO mixed sensitivity: P has {P.nstates} states, "
          f"{P.ninputs} inputs, {P.noutputs} outputs")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        d = hinf_synthesis(P, prob.nmeas, prob.ncon)
        times.append(time.perf_counter() - t0)
    ours = float(np.median(times))
    print(f"  piezokit hinf_synthesis: {ours:.4f} s (median of {repeats}), gamma = {d.gamma:.6f} "
          f"(verified), {d.iterations} fixed-gamma calls, stable={d.stable}")
    r = guarded_hinfsyn(P, prob.nmeas, prob.ncon)
    if r is None:
        print("  control.hinfsyn: did not return within 120 s (killed)")
        return
    t_syn, gam, kk, t_wall = r
    cl = lft_lower(abcd(P), tuple(np.ascontiguousarray(x) for x in kk), prob.nmeas, prob.ncon)
    true = hinf_norm_abcd(*cl)[0]
    print(f"  control.hinfsyn:         {t_syn:.4f} s (in child; {t_wall:.2f} s with process start), "
          f"reported gamma = {gam:.6f}, verified norm of its K = {true:.6f}")
    print(f"  speed ratio hinfsyn/hinf_synthesis = {t_syn / ours:.1f}x; "
          f"gamma ours/theirs(verified) = {d.gamma / true:.4f}")


def _syn(prob, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, **kw)


def gamma_table():
    print("seed 000 (STM), regularize rho = 1e-3 unless noted; paper: x,y 0.89  z 0.72  MIMO 0.99")
    print(f"{'frequency unit':>14} {'dB reading':>10} {'rho':>7} {'x':>8} {'y':>8} {'z':>8} {'MIMO':>8}  max time")
    for fu in ("Hz", "rad/s"):
        for db in ("amplitude", "power"):
            for rho in (1e-2, 1e-3, 1e-4):
                row, tmax = [], 0.0
                for ax in "xyz":
                    t0 = time.perf_counter()
                    try:
                        d = _syn(stm_siso_problem(ax, frequency_unit=fu, db=db), regularize=(rho, 0))
                        row.append(f"{d.gamma:8.4f}" if d.stable else "unstable")
                    except Exception as exc:  # noqa: BLE001 - table cell
                        row.append(f"{'fail':>8}")
                        del exc
                    tmax = max(tmax, time.perf_counter() - t0)
                t0 = time.perf_counter()
                try:
                    d = _syn(stm_mimo_problem(frequency_unit=fu, db=db), regularize=(rho, 0))
                    row.append(f"{d.gamma:8.4f}")
                except Exception:  # noqa: BLE001
                    row.append(f"{'fail':>8}")
                tmax = max(tmax, time.perf_counter() - t0)
                print(f"{fu:>14} {db:>10} {rho:7.0e} {' '.join(row)}  {tmax:.2f} s")
    print("\nz axis with i_t in nA (current_unit='nA'): feedthrough bound 177.8*8.25 = 1467")
    d = _syn(stm_siso_problem("z", current_unit="nA"), regularize=True)
    print(f"  gamma_z = {d.gamma:.1f}")
    print("\nseed 001 (piezocantilever), paper: gamma_Y 1.43, gamma_Z 1.61; reduced 6->2, 7->4")
    for ax, r in (("y", 2), ("z", 4)):
        for uo in ("measured", "plant"):
            d = _syn(cantilever_problem(ax, uncertainty_output=uo), regularize=True)
            rd = reduce_design(d, r)
            reg = "rho=1e-3" if d.regularization else "none"
            print(f"  {ax} ({uo:8s}): gamma = {d.gamma:.4f}, order {d.order}, stable {d.stable}, "
                  f"regularization {reg}; reduced to {rd.order}: stable {rd.stable}, "
                  f"gamma {rd.gamma:.4f}")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what in ("speed", "all"):
        speed()
    if what in ("gamma-table", "all"):
        gamma_table()

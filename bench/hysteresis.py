"""Benchmark of the hysteresis kernels and fits (issues 3 and 10).

Run:  .venv/bin/python bench/hysteresis.py [--repeat 5] [--skip-5m]

Every figure is the median of ``--repeat`` runs, the variants interleaved (one run of each per
round), in process CPU time by default (``--clock wall`` for wall time), with its baseline in
the same run and the accuracy beside the time:

* PI kernel, 15 plays, 1e6 samples: ``simulate_pi`` against a minimal numba loop (below)
  and, on 50 000 samples, a per-sample numpy loop; max |difference| of the outputs.
* PI fit, n = 15, 25 000 samples: ``fit_pi`` against a reference "16 × 16 Gram + bounded
  least squares" (:func:`pi_fit_gram_reference`: the dense play matrix, AᵀA with the offset
  column, its Cholesky factor, ``lsq_linear`` BVLS) and the dense ``lsq_linear`` on the
  25 000 × 16 matrix; cost ½Σe² and max |Δw| against the dense solution.
* MPI (n = m = 16), Bouc-Wen and ``rdpi_inverse`` fits on 25 000-sample records: time, cost
  and RMS error (% of range).
* PI fit on 5 million samples (n = 15): time and peak traced memory (``tracemalloc``, which
  numpy reports its buffers to) beyond the record itself.

Only public functions of piezokit are called, so the same script measures an older checkout
(``PYTHONPATH=<old>/src``): that is how the "before" column of docs/benchmarks.md was made.
Kernels are compiled (or loaded from numba's cache) before timing.
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from numba import njit
from scipy.linalg import cholesky, solve_triangular
from scipy.optimize import lsq_linear

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import _ref_hysteresis as ref  # noqa: E402

from piezokit.hysteresis import (BoucWenParams, MPIParams, PIParams, RDPIInverseParams,  # noqa: E402
                                 simulate_bouc_wen, simulate_mpi, simulate_pi, simulate_rdpi)
from piezokit.hysteresis.prandtl_ishlinskii import play_outputs  # noqa: E402
from piezokit.ident.hyst_rdpi import fit_rdpi_inverse  # noqa: E402
from piezokit.ident.hysteresis import fit_bouc_wen, fit_mpi, fit_pi, spread_thresholds  # noqa: E402

N_FIT = 25_000


# --------------------------------------------------------------------------- baselines
@njit(cache=True)
def minimal_pi_loop(r, w, z, u, out):
    """The smallest numba PI loop: thresholds, weights and memory as separate arrays."""
    n = r.shape[0]
    for i in range(u.shape[0]):
        ui = u[i]
        y = 0.0
        for j in range(n):
            zj = min(max(z[j], ui - r[j]), ui + r[j])
            z[j] = zj
            y += w[j] * zj
        out[i] = y


def pi_fit_gram_reference(u, y, n=15):
    """Reference PI fit: dense play matrix, 16 × 16 Gram with the offset column, Cholesky, BVLS."""
    r = spread_thresholds(u, n)
    a = np.hstack([play_outputs(r, u), np.ones((u.shape[0], 1))])
    g = a.T @ a
    c = a.T @ y
    rf = cholesky(g, lower=False)
    lb = np.r_[1e-9, np.zeros(n - 1), -np.inf]
    sol = lsq_linear(rf, solve_triangular(rf, c, trans="T"), bounds=(lb, np.inf), method="bvls")
    return sol.x


def pi_fit_dense(u, y, n=15):
    """Round-1 PI fit: ``lsq_linear`` BVLS on the dense N × (n + 1) matrix."""
    r = spread_thresholds(u, n)
    a = np.hstack([play_outputs(r, u), np.ones((u.shape[0], 1))])
    lb = np.r_[1e-9, np.zeros(n - 1), -np.inf]
    return lsq_linear(a, y, bounds=(lb, np.inf), method="bvls")


# --------------------------------------------------------------------------- records
def pi_record(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 10, n)
    u = 40 * np.sin(2 * np.pi * t) * np.minimum(1.0, t / 2) + 5 * np.sin(2 * np.pi * 3.3 * t)
    p = PIParams(spread_thresholds(u, 15), np.r_[0.5, rng.uniform(0, 0.1, 14)])
    return u, simulate_pi(p, u).output + 3.0 + 0.05 * rng.standard_normal(n)


def mpi_record(n=N_FIT, seed=1):
    """One-sided sine 0-100 V with growing amplitude through a 8-play, 4-dead-zone MPI."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 10, n)
    u = 50 * (1 - np.cos(2 * np.pi * t)) * np.minimum(1.0, 0.2 + t / 4)
    true = MPIParams(np.linspace(0, 90, 8), np.array([0.5, 0.1, 0.08, 0.05, 0.03, 0.02, 0.01, 0.01]),
                     np.array([-10.0, 0.0, 10.0, 30.0]), np.array([0.9, 1.0, 0.2, -0.3]))
    return u, simulate_mpi(true, u).output + 0.02 * rng.standard_normal(n)


def bouc_wen_record(n=N_FIT, seed=2):
    """Seed 000 Bouc-Wen, 10 Hz 40 V sine plus 37 Hz 8 V, sampled at 10 kHz, σ = 0.01."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-4
    v = 40 * np.sin(2 * np.pi * 10 * t) * np.minimum(1.0, 0.3 + t) + 8 * np.sin(2 * np.pi * 37 * t)
    return v, simulate_bouc_wen(BoucWenParams.seed000(), v).output + 0.01 * rng.standard_normal(n)


def rdpi_records(n=N_FIT, seed=4, sigma=0.1, dt=5e-5):
    """Seed 004 Table 1 model: 5 Hz sine (step I) and the eq 9 sum (steps II-III), σ = 0.1 V."""
    rng = np.random.default_rng(seed)
    true = RDPIInverseParams.seed004(y_max=1.2)
    t = np.arange(n) * dt
    y1 = np.sin(2 * np.pi * 5 * t)
    y2 = (np.sin(8 * np.pi * t) + np.sin(46 * np.pi * t) + np.sin(70 * np.pi * t)) / 3 * 1.1
    u1 = simulate_rdpi(true, y1, dt).output + sigma * rng.standard_normal(n)
    u2 = simulate_rdpi(true, y2, dt).output + sigma * rng.standard_normal(n)
    return (u1, y1, dt, u2, y2, dt), true.thresholds


# --------------------------------------------------------------------------- runner
def timed(f):
    """(wall time, process CPU time, result) of ``f()``."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = f()
    return time.perf_counter() - t0, time.process_time() - c0, out


def interleaved(cases: dict, repeat: int, clock: str = "cpu") -> dict:
    """Median time of each case over ``repeat`` rounds, one run of every case per round.

    ``clock="cpu"``: process CPU time (what the machine's other jobs do not inflate, on a
    shared 2-core machine the wall time can be 3× it); ``"wall"``: wall time. Returns
    ``{case: (median, min, max, last result)}``.
    """
    times = {k: [] for k in cases}
    last = {}
    for _ in range(repeat):
        for k, f in cases.items():
            wall, cpu, last[k] = timed(f)
            times[k].append(cpu if clock == "cpu" else wall)
    return {k: (float(np.median(v)), float(min(v)), float(max(v)), last[k]) for k, v in times.items()}


def peak_memory_pi_5m(n=5_000_000) -> tuple[float, float, float]:
    u, y = pi_record(n, seed=5)
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    dt, _, fit = timed(lambda: fit_pi(u, y, n=15))
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return dt, peak / 2 ** 20, fit.rms_pct


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-5m", action="store_true", help="leave out the 5-million-sample PI fit")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu", help="time measured (default: process CPU)")
    args = ap.parse_args()
    rng = np.random.default_rng(0)

    # PI kernel
    n_ops, n_samples = 15, 1_000_000
    u = 40 * np.sin(np.linspace(0, 200 * np.pi, n_samples)) + rng.standard_normal(n_samples)
    p = PIParams(spread_thresholds(u, n_ops), np.r_[0.5, rng.uniform(0, 0.1, n_ops - 1)])
    out_min = np.empty_like(u)
    simulate_pi(p, u[:100])
    minimal_pi_loop(p.thresholds, p.weights, np.zeros(n_ops), u[:100], out_min[:100])
    n_np = 50_000
    k = interleaved({
        "piezokit": lambda: simulate_pi(p, u).output,
        "minimal": lambda: minimal_pi_loop(p.thresholds, p.weights, np.zeros(n_ops), u, out_min),
        "numpy": lambda: ref.pi_numpy_loop(p.thresholds, p.weights, u[:n_np]),
    }, args.repeat, args.clock)
    err = float(np.max(np.abs(k["piezokit"][3] - out_min)))
    err_np = float(np.max(np.abs(k["numpy"][3] - k["piezokit"][3][:n_np])))
    rate = {name: (n_np if name == "numpy" else n_samples) * n_ops / k[name][0] for name in k}
    print(f"PI kernel, {n_ops} plays, {n_samples:.0e} samples ({args.clock} time, median of {args.repeat}, "
          "interleaved)")
    print(f"  piezokit simulate_pi     {rate['piezokit'] / 1e9:6.3f} G updates/s")
    print(f"  minimal numba loop       {rate['minimal'] / 1e9:6.3f} G updates/s   "
          f"ratio {rate['piezokit'] / rate['minimal']:.2f}   max|diff| {err:.1e}")
    print(f"  per-sample numpy loop    {rate['numpy'] / 1e6:6.2f} M updates/s    "
          f"ratio {rate['piezokit'] / rate['numpy']:.0f}x  max|diff| {err_np:.1e}")

    # fits on 25 k samples
    up, yp = pi_record(N_FIT)
    um, ym = mpi_record()
    vb, yb = bouc_wen_record()
    rd, r_rd = rdpi_records()
    fit_pi(up[:500], yp[:500])
    pi_fit_gram_reference(up[:500], yp[:500])
    fit_mpi(um[:2000], ym[:2000])
    fit_bouc_wen(vb[:2000], yb[:2000])
    fit_rdpi_inverse(*(a[:2000] if isinstance(a, np.ndarray) else a for a in rd), thresholds=r_rd)
    f = interleaved({
        "pi": lambda: fit_pi(up, yp, n=15),
        "pi_gram_ref": lambda: pi_fit_gram_reference(up, yp),
        "pi_dense": lambda: pi_fit_dense(up, yp),
        "mpi": lambda: fit_mpi(um, ym, n=16, m=16),
        "bouc_wen": lambda: fit_bouc_wen(vb, yb),
        "rdpi": lambda: fit_rdpi_inverse(*rd, thresholds=r_rd),
    }, args.repeat, args.clock)
    fp, dense = f["pi"][3], f["pi_dense"][3]
    dw = float(np.max(np.abs(fp.model.weights - dense.x[:-1])))
    dw_ref = float(np.max(np.abs(f["pi_gram_ref"][3][:-1] - dense.x[:-1])))
    print(f"\nFits, {N_FIT} samples ({args.clock} time, median [min-max] of {args.repeat}, interleaved)")

    def line(name, key, extra):
        med, lo, hi, _ = f[key]
        print(f"  {name:34s} {med:8.3f} s [{lo:.3f}-{hi:.3f}]  {extra}")

    line("PI fit (n = 15)", "pi", f"cost {fp.info['cost']:.6f}  rms {fp.rms_pct:.4f} %  max|dw| vs dense {dw:.1e}")
    line("  reference 16x16 Gram + BVLS", "pi_gram_ref", f"max|dw| vs dense {dw_ref:.1e}   "
         f"ratio fit/reference {f['pi'][0] / f['pi_gram_ref'][0]:.2f}")
    line("  dense lsq_linear 25000 x 16", "pi_dense", f"cost {dense.cost:.6f}")
    for name, key in (("MPI fit (n = m = 16)", "mpi"), ("Bouc-Wen fit (3 starts)", "bouc_wen"),
                      ("rdpi_inverse (steps I-III + refine)", "rdpi")):
        res = f[key][3]
        cost = res.info["steps"][-1] if key == "rdpi" else res.info["cost"]
        line(name, key, f"cost {cost:.9g}  rms {res.rms_pct:.5f} %")

    if not args.skip_5m:
        dt, peak, rms = peak_memory_pi_5m()
        print(f"\nPI fit, 5e6 samples, n = 15: {dt:.2f} s wall, peak traced memory {peak:.0f} MiB beyond the "
              f"record (a 5e6 x 15 float64 matrix is 572 MiB), rms {rms:.4f} %")


if __name__ == "__main__":
    main()

"""Benchmark of the hysteresis kernels and fits (issue 3).

Run:  .venv/bin/python bench/hysteresis.py

Prints PI operator-updates/s (15 plays, 1e6 samples) for the numba kernel and for a
per-sample numpy loop measured in the same run, their ratio, the time of a PI fit with n = 15
on 50 000 samples and of the Bouc-Wen fit on the seed 000 record (40 V, 10 Hz). Kernels are
compiled (or loaded from numba's cache) before timing; each figure is the best of a few runs.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import _ref_hysteresis as ref  # noqa: E402

from piezokit.hysteresis import BoucWenParams, PIParams, simulate_bouc_wen, simulate_pi  # noqa: E402
from piezokit.ident.hysteresis import fit_bouc_wen, fit_pi, spread_thresholds  # noqa: E402


def best(f, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(0)
    n_ops, n_samples = 15, 1_000_000
    u = 40 * np.sin(np.linspace(0, 200 * np.pi, n_samples)) + rng.standard_normal(n_samples)
    p = PIParams(spread_thresholds(u, n_ops), np.r_[0.5, rng.uniform(0, 0.1, n_ops - 1)])
    simulate_pi(p, u[:100])                                   # compile / load cache
    t_nb = best(lambda: simulate_pi(p, u))
    n_np = 50_000
    t_np = best(lambda: ref.pi_numpy_loop(p.thresholds, p.weights, u[:n_np]), repeat=2)
    assert np.allclose(ref.pi_numpy_loop(p.thresholds, p.weights, u[:2000]), simulate_pi(p, u[:2000]).output)
    rate_nb = n_ops * n_samples / t_nb
    rate_np = n_ops * n_np / t_np
    print(f"PI, {n_ops} plays, {n_samples:.0e} samples: {rate_nb / 1e6:.0f} M operator-updates/s (numba)")
    print(f"per-sample numpy loop ({n_np} samples):   {rate_np / 1e6:.2f} M operator-updates/s")
    print(f"ratio numba / numpy loop:               {rate_nb / rate_np:.0f}x")

    t = np.linspace(0, 5, 50_000)
    v = 40 * np.sin(2 * np.pi * t)
    y = simulate_pi(p, v).output + 0.05 * rng.standard_normal(v.size)
    fit_pi(v[:1000], y[:1000], n=15)
    t_fit = best(lambda: fit_pi(v, y, n=15))
    print(f"PI fit, n = 15, 50000 samples:          {t_fit:.3f} s")

    bw = BoucWenParams.seed000()
    tb = np.linspace(0, 0.3, 3001)
    vb = 40 * np.sin(2 * np.pi * 10 * tb)
    yb = simulate_bouc_wen(bw, vb).output + 0.01 * rng.standard_normal(vb.size)
    res = fit_bouc_wen(vb, yb)
    t_bw = best(lambda: fit_bouc_wen(vb, yb), repeat=2)
    m = res.model
    print(f"Bouc-Wen fit, 3001 samples, 3 starts:   {t_bw:.3f} s  "
          f"(Γ {m.gamma:.4f}, Φ {m.phi:.4f}, Ψ {m.psi:.4f}, G_h {m.gain:.4f})")


if __name__ == "__main__":
    main()

"""Seed 004 three-step Levenberg-Marquardt identification of the direct-inverse RDPI model.

Seed 004 §3.2, eq 6-8. The model (eq 1-5) maps the measured output y to the input u:
û = G(sum_i (k_i ẏ + b_i) F_{r_i}[S(y)]). The residual of every step is û(t) - u(t).

Step I (eq 6), on a low-frequency record (seed: 5 Hz, 150 V p-p): rate-independent model
(k = 0, G = identity); c starts at [1, 0, ..., 0], w_h = b from linear least squares with
S = identity, then LM refines (w_h, c).

Step II (eq 7), on a wide-band record (seed eq 9: 4 + 23 + 35 Hz): LM on (k, b, c) starting
from k = 0 and the step I values.

Step III (eq 8): LM on (k, b, c, g) starting from step II and g = [1, 0, 0].

LM is ``scipy.optimize.least_squares(method="lm")`` (MINPACK) with a finite-difference
Jacobian; every residual evaluation is one pass of the numba kernel.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from piezokit import _validate as V
from piezokit.hysteresis import _play_kernel as _k
from piezokit.hysteresis.prandtl_ishlinskii import play_outputs
from piezokit.hysteresis.rate_dependent_pi import RDPIInverseParams, seed004_thresholds
from piezokit.ident.hyst_common import FitResult, check_pair, check_skip, make_result


def _simulate(r, k, b, c, g, y, dt, out):
    n = r.shape[0]
    fp = np.concatenate([r, k, b, c, g])
    ip = np.array([n, c.shape[0], g.shape[0]], dtype=np.int64)
    state = np.zeros(n + 1)
    state[n] = y[0]
    _k.rdpi_inverse_simulate(fp, ip, state, y, dt, out)
    return out


def fit_rdpi_inverse(u1, y1, dt1: float, u2, y2, dt2: float, n: int = 10, m: int = 5,
                     q: int = 3, skip: int = 0, thresholds=None) -> FitResult:
    """Identify the improved direct-inverse rate-dependent PI of seed 004 in three LM steps.

    Parameters
    ----------
    u1, y1 : array_like
        Low-frequency record for step I: input voltage (V) and measured output (µm).
    dt1 : float
        Its sample period (s).
    u2, y2 : array_like
        Wide-band record for steps II and III.
    dt2 : float
        Its sample period (s).
    n, m, q : int
        Plays, saturation polynomial degree, G polynomial degree (seed: 10, 5, 3).
    skip : int
        Leading samples of each record left out of the cost.
    thresholds : array_like, optional
        Play thresholds on S(y); by default r_i = (i-1)·max|y|/n (see
        :func:`~piezokit.hysteresis.rate_dependent_pi.seed004_thresholds`).

    Returns
    -------
    FitResult
        ``kind = "rdpi_inverse"``; ``model`` a
        :class:`~piezokit.hysteresis.RDPIInverseParams`; ``input`` is y2, ``measured`` u2 and
        ``predicted`` û (metrics in % of ptp(u2)); ``info["steps"]`` the cost after each step.
    """
    t0 = time.perf_counter()
    n = V.integer("n", n, minimum=1)
    m = V.integer("m", m, minimum=1)
    q = V.integer("q", q, minimum=1)
    y1, u1 = check_pair(y1, u1, n + m, u_name="y1", y_name="u1")
    y2, u2 = check_pair(y2, u2, 2 * n + m + q, u_name="y2", y_name="u2")
    dt1, dt2 = V.positive("dt1", dt1), V.positive("dt2", dt2)
    s1 = check_skip(skip, y1.shape[0], n + m)
    s2 = check_skip(skip, y2.shape[0], 2 * n + m + q)
    y_max = max(np.abs(y1).max(), np.abs(y2).max())
    r = seed004_thresholds(n, y_max) if thresholds is None else np.asarray(thresholds, dtype=np.float64)
    out1, out2 = np.empty_like(y1), np.empty_like(y2)
    zero_k, one_g = np.zeros(n), np.array([1.0])
    steps = []

    # Step I: w_h from linear LS with S = identity, then LM on (w_h, c) - eq 6.
    w0, *_ = np.linalg.lstsq(play_outputs(r, y1)[s1:], u1[s1:], rcond=None)
    c0 = np.zeros(m)
    c0[0] = 1.0

    def res1(x):
        return _simulate(r, zero_k, x[:n], x[n:], one_g, y1, dt1, out1)[s1:] - u1[s1:]

    sol = least_squares(res1, np.concatenate([w0, c0]), method="lm", x_scale="jac")
    steps.append(float(sol.cost))
    b, c = sol.x[:n], sol.x[n:]

    # Step II: LM on (k, b, c) on the wide-band record - eq 7.
    def res2(x):
        return _simulate(r, x[:n], x[n:2 * n], x[2 * n:], one_g, y2, dt2, out2)[s2:] - u2[s2:]

    sol = least_squares(res2, np.concatenate([zero_k, b, c]), method="lm", x_scale="jac")
    steps.append(float(sol.cost))
    k, b, c = sol.x[:n], sol.x[n:2 * n], sol.x[2 * n:]

    # Step III: LM on (k, b, c, g) with g starting at [1, 0, 0] - eq 8.
    g0 = np.zeros(q)
    g0[0] = 1.0

    def res3(x):
        return _simulate(r, x[:n], x[n:2 * n], x[2 * n:2 * n + m], x[2 * n + m:], y2, dt2, out2)[s2:] - u2[s2:]

    sol = least_squares(res3, np.concatenate([k, b, c, g0]), method="lm", x_scale="jac")
    steps.append(float(sol.cost))
    x = sol.x
    model = RDPIInverseParams(r, x[:n], x[n:2 * n], x[2 * n:2 * n + m], x[2 * n + m:])
    up = res3(x) + u2[s2:]
    return make_result("rdpi_inverse", model, 0.0, y2[s2:], u2[s2:], up, time.perf_counter() - t0,
                       {"steps": steps, "nfev": int(sol.nfev), "status": int(sol.status)})

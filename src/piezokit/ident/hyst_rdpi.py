"""Seed 004 three-step Levenberg-Marquardt identification of the direct-inverse RDPI model.

Seed 004 §3.2, eq 6-8. The model (eq 1-5) maps the measured output y to the input u:
û = G(sum_i (k_i ẏ + b_i) F_{r_i}[S(y)]). The residual of every step is û(t) - u(t).

Step I (eq 6), on a low-frequency record (seed: 5 Hz, 150 V p-p): rate-independent model
(k = 0, G = identity); c starts at [1, 0, ..., 0], w_h = b from linear least squares with
S = identity, then LM refines (w_h, c).

Step II (eq 7), on a wide-band record (seed eq 9: 4 + 23 + 35 Hz): LM on (k, b, c) starting
from k = 0 and the step I values.

Step III (eq 8): LM on (k, b, c, g) starting from step II and g = [1, 0, 0].

Refinement (``refine=True``, not in the paper): step III restarted from a few points along the
"asymmetry split" between S and G, keeping the best eq 8 cost (see :func:`fit_rdpi_inverse`).

LM is :func:`piezokit.ident.hyst_common.levenberg_marquardt` (Marquardt-scaled, MINPACK's
stopping rules) on Gram matrices: every evaluation is one pass of a compiled kernel that runs
the model and propagates the exact derivatives of û with respect to (k, b, c, g) through the
play memory, folding each sample into JᵀJ and Jᵀr (``piezokit.ident._fit_kernel``). Until
round 2 it was MINPACK's LM with a finite-difference Jacobian: the same minima, 10-20× the
time.
"""

from __future__ import annotations

import time

import numpy as np

from piezokit import _validate as V
from piezokit.hysteresis import _play_kernel as _k
from piezokit.hysteresis.prandtl_ishlinskii import play_outputs
from piezokit.hysteresis.rate_dependent_pi import RDPIInverseParams, seed004_thresholds
from piezokit.ident import _fit_kernel as _fk
from piezokit.ident.hyst_common import FitResult, check_pair, check_skip, levenberg_marquardt, make_result

# Restart points of the refinement, as fractions f of the monotonicity bound c_1 / (2 max|y|)
# of S's quadratic coefficient (both signs: the split can lie on either side of step II).
SPLIT_FRACTIONS = (-0.5, -0.25, 0.25, 0.5)


def _simulate(r, k, b, c, g, y, dt, out):
    n = r.shape[0]
    fp = np.concatenate([r, k, b, c, g])
    ip = np.array([n, c.shape[0], g.shape[0]], dtype=np.int64)
    state = np.zeros(n + 1)
    state[n] = y[0]
    _k.rdpi_inverse_simulate(fp, ip, state, y, dt, out)
    return out


class _Step:
    """One LM step of the identification: which of (k, b, c, g) are free, on which record."""

    def __init__(self, r, y, u, dt, skip, n, m, q, free_k: bool, free_g: bool):
        self.r, self.y, self.u, self.dt, self.skip = r, y, u, dt, skip
        self.n, self.m, self.q = n, m, q
        self.free_k, self.free_g = free_k, free_g
        qq = q if free_g else 1
        cols = list(range(n, 2 * n + m))
        if free_k:
            cols = list(range(n)) + cols
        if free_g:
            cols += list(range(2 * n + m, 2 * n + m + qq))
        self.cols = np.array(cols, dtype=np.int64)
        self.res = np.empty_like(y)

    def split(self, x):
        n, m = self.n, self.m
        k = x[:n] if self.free_k else np.zeros(n)
        i = n if self.free_k else 0
        b, c = x[i:i + n], x[i + n:i + n + m]
        g = x[i + n + m:] if self.free_g else np.ones(1)
        return k, b, c, g

    def evaluate(self, x):
        p = self.cols.shape[0]
        h, g = np.zeros((p, p)), np.zeros(p)
        k, b, c, gg = self.split(x)
        with np.errstate(over="ignore", invalid="ignore"):   # trial points far off may overflow
            cost = _fk.rdpi_inverse_gram(self.r, k, b, c, gg, self.y, self.dt, self.u, self.skip,
                                         self.cols, h, g, self.res)
        return cost, h, g

    def solve(self, x0):
        return levenberg_marquardt(self.evaluate, x0)


def _rms(cost: float, n_samples: int) -> float:
    """RMS residual from the LM cost = ½ Σ e²."""
    return float(np.sqrt(2.0 * cost / n_samples))


def fit_rdpi_inverse(u1, y1, dt1: float, u2, y2, dt2: float, n: int = 10, m: int = 5,
                     q: int = 3, skip: int = 0, thresholds=None, refine: bool = True) -> FitResult:
    """Identify the improved direct-inverse rate-dependent PI of seed 004 in three LM steps.

    Steps I-III are seed 004 §3.2 (eq 6-8, module docstring). Steps I and II have no G, so
    on data with a curved G they bend S (mainly its even coefficient c_2) to absorb G's
    asymmetry; near the origin the quadratic coefficient of the map y -> u is

    .. math::  a_2 = g_1 B c_2 + g_2 B^2 c_1^2, \\qquad B \\approx \\partial x / \\partial S,

    so c_2 and g_2 can trade against each other, and step III, started at g = [1, 0, 0] with
    step II's c, ends in a local minimum of eq 8 where the split between S and G is wrong
    (on Table 1's model: RMS about 3 σ; LM with tight tolerances, TRF, or a joint fit of both
    records started there do not leave it).

    ``refine=True`` goes beyond the paper: step III is restarted from step II's (k, b) with

    .. math::  c_2 \\leftarrow c_2 + \\delta, \\quad g = [1,\\ -\\delta / (B c_1^2),\\ 0], \\quad
               \\delta = f\\, c_1 / (2 \\max|y_2|), \\ f \\in \\{-\\tfrac12, -\\tfrac14, \\tfrac14, \\tfrac12\\},

    i.e. moving asymmetry between S and G at constant a_2, as fractions f of the bound
    |c_2| < c_1 / (2 max|y|) that keeps S monotone; B is the least-squares slope of step II's
    output against S(y2). The result with the lowest eq 8 cost among step III and the restarts
    is returned, so refining never does worse than the paper's three steps on that cost. With
    m < 2 or q < 2 there is no split to move and the refinement is skipped.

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
    refine : bool
        Restart step III along the S/G asymmetry split (above; not in seed 004). ``False``
        returns the paper's plain three-step result.

    Returns
    -------
    FitResult
        ``kind = "rdpi_inverse"``; ``model`` a
        :class:`~piezokit.hysteresis.RDPIInverseParams`; ``input`` is y2, ``measured`` u2 and
        ``predicted`` û (metrics in % of ptp(u2)). ``info["steps"]``: the cost ½Σe² after
        steps I, II, III (and, with ``refine``, the best cost of the refinement);
        ``info["step_rms"]``: RMS error (V) after each step, keys ``"I"`` (on record 1),
        ``"II"``, ``"III"`` and ``"refine"`` (on record 2); ``info["restarts"]``: the RMS of
        each restart, by fraction f; ``info["chosen"]``: ``"III"`` or ``"refine"``.

    Notes
    -----
    The model has an exact gauge: scaling (k, b) by α and g_l by α^-l leaves û unchanged, so
    only g_1 k, g_1 b, g_2/g_1², g_3/g_1³ and c are determined by data; and a play whose
    threshold exceeds max|S(y)| never moves, so its k_i, b_i are not determined at all.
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
    n1, n2 = y1.shape[0] - s1, y2.shape[0] - s2
    y_max = max(np.abs(y1).max(), np.abs(y2).max())
    r = seed004_thresholds(n, y_max) if thresholds is None else np.asarray(thresholds, dtype=np.float64)
    zero_k = np.zeros(n)
    steps, step_rms = [], {}

    # Step I: w_h from linear LS with S = identity, then LM on (w_h, c) - eq 6.
    w0, *_ = np.linalg.lstsq(play_outputs(r, y1)[s1:], u1[s1:], rcond=None)
    c0 = np.zeros(m)
    c0[0] = 1.0

    sol = _Step(r, y1, u1, dt1, s1, n, m, q, free_k=False, free_g=False).solve(np.concatenate([w0, c0]))
    steps.append(float(sol.cost))
    step_rms["I"] = _rms(sol.cost, n1)
    b, c = sol.x[:n], sol.x[n:]

    # Step II: LM on (k, b, c) on the wide-band record - eq 7.
    step2 = _Step(r, y2, u2, dt2, s2, n, m, q, free_k=True, free_g=False)
    sol = step2.solve(np.concatenate([zero_k, b, c]))
    steps.append(float(sol.cost))
    step_rms["II"] = _rms(sol.cost, n2)
    k, b, c = sol.x[:n], sol.x[n:2 * n], sol.x[2 * n:]
    step2.evaluate(sol.x)
    x_ii = step2.res[s2:] + u2[s2:]       # step II model output (G = identity)

    # Step III: LM on (k, b, c, g) with g starting at [1, 0, 0] - eq 8.
    g0 = np.zeros(q)
    g0[0] = 1.0

    step3 = _Step(r, y2, u2, dt2, s2, n, m, q, free_k=True, free_g=True)
    sol = step3.solve(np.concatenate([k, b, c, g0]))
    steps.append(float(sol.cost))
    step_rms["III"] = _rms(sol.cost, n2)
    best, chosen, restarts = sol, "III", {}

    # Refinement (beyond seed 004): restart step III along the S/G asymmetry split.
    if refine and m >= 2 and q >= 2:
        s_y = sum(cj * y2[s2:] ** (j + 1) for j, cj in enumerate(c))
        slope = float(x_ii @ s_y / (s_y @ s_y))
        y2_max = float(np.abs(y2[s2:]).max())
        for f in SPLIT_FRACTIONS:
            delta = f * c[0] / (2.0 * y2_max)
            cs = c.copy()
            cs[1] += delta
            gs = g0.copy()
            gs[1] = -delta / (slope * c[0] ** 2)
            if not np.isfinite(gs[1]):       # c_1 = 0 or a flat step II: no split to move
                break
            trial = step3.solve(np.concatenate([k, b, cs, gs]))
            restarts[f] = _rms(trial.cost, n2)
            if trial.cost < best.cost:
                best, chosen = trial, "refine"
        steps.append(float(best.cost))
        step_rms["refine"] = _rms(best.cost, n2)

    x = best.x
    model = RDPIInverseParams(r, x[:n], x[n:2 * n], x[2 * n:2 * n + m], x[2 * n + m:])
    up = _simulate(r, x[:n], x[n:2 * n], x[2 * n:2 * n + m], x[2 * n + m:], y2, dt2, np.empty_like(y2))[s2:]
    return make_result("rdpi_inverse", model, 0.0, y2[s2:], u2[s2:], up, time.perf_counter() - t0,
                       {"steps": steps, "step_rms": step_rms, "restarts": restarts, "chosen": chosen,
                        "nfev": int(best.nfev), "status": int(best.status)})

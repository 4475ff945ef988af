"""Identification of PI, MPI, Bouc-Wen and creep models from measured input/output records.

Every routine validates the data (one-line :class:`~piezokit.errors.DataError` for NaN/inf,
mismatched lengths, constant input, fewer samples than parameters), fits, and returns a
:class:`~piezokit.ident.hyst_common.FitResult` with RMS / max error in % of the output's
peak-to-peak and the measured hysteresis ratio h/H.

``skip`` excludes the first samples from the cost while still simulating them, so the
operator memory at the first retained sample is the one the record built (seed 004 §3.1
discards the first loop for that reason).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import lsq_linear

from piezokit import _validate as V
from piezokit.errors import DataError, IdentificationError
from piezokit.hysteresis import _checks
from piezokit.hysteresis import _play_kernel as _pk
from piezokit.hysteresis.bouc_wen import BoucWenParams
from piezokit.hysteresis.creep import CreepParams, LogCreepParams, lag_outputs
from piezokit.hysteresis.modified_pi import MPIParams
from piezokit.hysteresis.prandtl_ishlinskii import PIParams
from piezokit.ident import _fit_kernel as _fk
from piezokit.ident.hyst_common import (GRAM_CHUNK, FitResult, bounded_quadratic, check_pair, check_skip,
                                        levenberg_marquardt, make_result, play_gram)

#: Relative deviation of a sample period from the mean accepted as uniform sampling (timestamps
#: of real acquisitions jitter by much less than this; the fit uses the mean period).
UNIFORM_RTOL = 1e-3

_EPS_W = 1e-9  # lower bound on the first play weight and the dead-zone slopes (invertibility)


def spread_thresholds(u, n: int) -> np.ndarray:
    """Play thresholds r_j = (j - 1)/n · ptp(u)/2, j = 1..n, spread over the input range.

    A play of threshold r moves only once the input has reversed by 2r, so thresholds up to
    half the peak-to-peak cover every reversal the record contains.
    """
    n = V.integer("n", n, minimum=1)
    return np.arange(n) * (np.ptp(u) / 2.0) / n


def fit_pi(u, y, n: int = 15, thresholds=None, skip: int = 0, invertible: bool = True) -> FitResult:
    """Fit a classical PI model (seed 001 eq 1) by constrained linear least squares.

    Minimises || P w + y_0 - y ||² over the weights w and an output offset y_0, where
    P[i, j] = F_{r_j}[u](t_i) are the play outputs from zero memory. With
    ``invertible=True`` the weights are bounded w_1 >= 1e-9 and w_j >= 0 (j >= 2), which makes
    every cumulative weight positive, so the inverse of seed 001 eq 2-3 exists; otherwise
    they are free.

    The play outputs come from the compiled kernel in one pass, chunk by chunk, straight into
    the centred Gram matrix (:func:`~piezokit.ident.hyst_common.play_gram`); the offset is
    eliminated exactly (y_0 = ȳ − z̄ᵀw) and the n bounded weights are solved from the n × n
    system (:func:`~piezokit.ident.hyst_common.bounded_quadratic`). P is never stored: memory
    is O(N) for the record and its prediction, whatever N.

    Parameters
    ----------
    u, y : array_like, shape (N,)
        Input (e.g. V) and measured output (e.g. µm).
    n : int
        Number of play operators (seed 001 uses 15).
    thresholds : array_like, optional
        Thresholds; by default :func:`spread_thresholds`.
    skip : int
        Leading samples simulated but left out of the cost.
    invertible : bool
        Enforce the invertibility constraints.

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.PIParams`; ``info["cost"]`` is ½Σe².
    """
    t0 = time.perf_counter()
    if thresholds is not None:
        thresholds = _checks.thresholds("thresholds", thresholds, first_zero=False)
    u, y = check_pair(u, y, (n if thresholds is None else len(thresholds)) + 1)
    r = spread_thresholds(u, n) if thresholds is None else thresholds
    if r[0] != 0.0 and invertible:
        raise DataError("thresholds: the first threshold must be 0 for an invertible PI fit")
    skip = check_skip(skip, u.shape[0], r.shape[0] + 1)
    w, off, status = _pi_weights(r, u, y, skip, invertible)
    model = PIParams(r, w)
    yp = _pi_predict(model, u)[skip:] + off
    return make_result("pi", model, off, u[skip:], y[skip:], yp, time.perf_counter() - t0,
                       {"status": status, "cost": _half_ss(yp - y[skip:])})


def _pi_weights(r, u, y, skip: int, invertible: bool, chunk: int = GRAM_CHUNK):
    """Bounded PI weights and offset from the chunked centred Gram matrix: (w, y_0, status)."""
    acc = play_gram(r, u, y, skip, chunk)
    lb = np.full(r.shape[0], -np.inf)
    if invertible:
        lb[:] = 0.0
        lb[0] = _EPS_W
    w, status = bounded_quadratic(acc.gram, acc.cross, lb, np.full(r.shape[0], np.inf))
    return w, acc.mean_y - float(acc.mean_a @ w), status


def _half_ss(e: np.ndarray) -> float:
    """½Σe² (``np.sum``: a BLAS dot on a long vector may start threads, slow on a busy machine)."""
    return 0.5 * float(np.sum(e * e))


def _pi_predict(model: PIParams, u: np.ndarray) -> np.ndarray:
    """PI output from zero memory (one kernel pass)."""
    fp, ip = model.pack()
    out = np.empty_like(u)
    _pk.pi_simulate(fp, ip, np.zeros(model.n), u, 1.0, out)
    return out


def _mpi_dead_zone_thresholds(z: np.ndarray, m: int) -> np.ndarray:
    """m signed thresholds in z, one at 0, the others spread over each side of the range."""
    zmin, zmax = min(z.min(), 0.0), max(z.max(), 0.0)
    n_side = m - 1
    npos = int(round(n_side * zmax / (zmax - zmin))) if zmax > zmin else n_side
    nneg = n_side - npos
    pos = zmax * np.arange(1, npos + 1) / (npos + 1)
    neg = zmin * np.arange(nneg, 0, -1) / (nneg + 1)
    return np.concatenate([neg, [0.0], pos])


def _slopes_to_dz_weights(s: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Dead-zone weights from the centre slope 1 and the outward cumulative slopes W."""
    i0 = int(np.flatnonzero(s == 0.0)[0])
    npos = s.shape[0] - 1 - i0
    up = np.concatenate([[1.0], W[:npos]])
    down = np.concatenate([[1.0], W[npos:]])
    w = np.empty(s.shape[0])
    w[i0] = 1.0
    w[i0 + 1:] = np.diff(up)
    w[:i0] = np.diff(down)[::-1]
    return w


def fit_mpi(u, y, n: int = 16, m: int = 16, skip: int = 0, thresholds=None, dz_thresholds=None,
            smoothing: float = 1e-6) -> FitResult:
    """Fit a modified PI model y = S[H[u]] (seed 002 §3.1.2) under invertibility constraints.

    Seed 002 identifies n = 16 plays and m = 16 dead zones by quadratic programming. Here:

    1. a PI fit (:func:`fit_pi`) gives the play weights w_h with S = identity;
    2. m dead-zone thresholds are spread over the range of z = H[u], one at 0;
    3. bounded nonlinear least squares minimises || S(P w_h) + y_0 - y ||² over w_h
       (w_1 >= 1e-9, w_j >= 0), the outward cumulative dead-zone slopes W_i >= 1e-9 (centre
       slope fixed to 1, which removes the scale ambiguity between H and S) and y_0. The
       bounds are exactly the invertibility conditions, so ``result.model.inverse()`` always
       exists. The solver is a bounded Levenberg-Marquardt on Gram matrices
       (:func:`~piezokit.ident.hyst_common.levenberg_marquardt`): a compiled kernel computes
       the plays, residuals and analytic Jacobian rows in one pass per iteration, folded
       chunk by chunk into JᵀJ and Jᵀr, so an iteration costs O(N p²) and the N × p
       Jacobian is neither stored nor factorised.

    A light smoothness penalty ties each dead-zone slope to its inner neighbour,
    ``smoothing · N · Δs² · Σ (W_i − W_{i−1})²`` (Δs the mean threshold spacing, N the samples).
    A segment of z the record visits has a data curvature of order N_i Δs², so the penalty
    only decides slopes the data leave free (with the default 1e-6, segments visited by fewer
    than ~1e-4 of the samples): without it, a record of closed loops only (no initial
    loading) let two neighbouring slopes run to ±3000 in opposite directions, a model that
    fits the loops and extrapolates wildly. ``info["max_dz_weight"]`` reports the result.

    Parameters
    ----------
    u, y : array_like, shape (N,)
    n, m : int
        Numbers of plays and dead zones (m includes the zero threshold).
    skip : int
        Leading samples left out of the cost.
    thresholds : array_like, optional
        Play thresholds (first 0); by default :func:`spread_thresholds`.
    dz_thresholds : array_like, optional
        Signed dead-zone thresholds in units of z = H[u], one equal to 0; by default spread
        over the range of z from step 1.
    smoothing : float
        Relative weight of the slope-smoothness penalty (>= 0; 0 turns it off).

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.MPIParams`.
    """
    t0 = time.perf_counter()
    n = V.integer("n", n, minimum=1) if thresholds is None else len(thresholds)
    m = V.integer("m", m, minimum=1) if dz_thresholds is None else len(dz_thresholds)
    u, y = check_pair(u, y, n + m)
    skip = check_skip(skip, u.shape[0], n + m)
    pi = fit_pi(u, y, n=n, skip=skip, thresholds=thresholds)
    r = pi.model.thresholds
    if dz_thresholds is None:
        s = _mpi_dead_zone_thresholds(pi.predicted - pi.offset, m)
    else:
        s = MPIParams(r, pi.model.weights, dz_thresholds, np.ones(m)).dz_thresholds
    nw = m - 1
    smoothing = V.nonnegative("smoothing", smoothing)
    i0_dz = int(np.flatnonzero(s == 0.0)[0])
    npos = s.shape[0] - 1 - i0_dz
    # difference operator on [1, W_pos outward] and [1, W_neg outward]: rows W_i - W_{i-1}
    Dm = np.zeros((nw, nw))
    c = np.zeros(nw)
    for side_start, side_len in ((0, npos), (npos, nw - npos)):
        for k in range(side_len):
            Dm[side_start + k, side_start + k] = 1.0
            if k == 0:
                c[side_start] = -1.0        # inner neighbour is the centre slope 1
            else:
                Dm[side_start + k, side_start + k - 1] = -1.0
    spacing = float(np.mean(np.diff(s))) if s.shape[0] > 1 else 1.0
    lam = np.sqrt(smoothing * (u.shape[0] - skip)) * spacing
    p = n + nw + 1
    sw = slice(n, n + nw)
    h_pen = np.zeros((p, p))
    h_pen[sw, sw] = lam * lam * (Dm.T @ Dm)

    res = np.empty(u.shape[0])

    def evaluate(x):
        W = x[n:n + nw]
        h, g = np.zeros((p, p)), np.zeros(p)
        cost = _fk.mpi_gram(r, x[:n], s, i0_dz, W, x[-1], u, y, skip, h, g, res)
        pen = lam * (Dm @ W + c)
        g[sw] += lam * (Dm.T @ pen)
        return cost + 0.5 * float(pen @ pen), h + h_pen, g

    x0 = np.concatenate([pi.model.weights, np.ones(nw), [pi.offset]])
    lb = np.concatenate([[_EPS_W], np.zeros(n - 1), np.full(nw, _EPS_W), [-np.inf]])
    sol = levenberg_marquardt(evaluate, np.maximum(x0, lb), lb, None)
    w, W, off = sol.x[:n], sol.x[n:n + nw], sol.x[-1]
    model = MPIParams(r, w, s, _slopes_to_dz_weights(s, W))
    evaluate(sol.x)
    yy = y[skip:]
    yp = res[skip:] + yy
    return make_result("mpi", model, off, u[skip:], yy, yp, time.perf_counter() - t0,
                       {"status": sol.status, "nfev": sol.nfev, "cost": sol.cost,
                        "max_dz_weight": float(np.abs(model.dz_weights).max())})


def fit_bouc_wen(v, y, skip: int = 0, starts: int = 3) -> FitResult:
    """Fit the Bouc-Wen model of seed 000 eq 2 by nonlinear least squares.

    Minimises || G_h v - x_h[v] + y_0 - y ||² over (Γ, Φ, Ψ, G_h, y_0), as seed 000 §IV-B
    does with MATLAB's nonlinear curve fitting on a 40 V, 10 Hz sine. The search runs in
    (Γ, Φ + Ψ, Φ - Ψ, G_h, y_0) with 1e-6/ptp(v) <= Φ + Ψ <= 1e4/ptp(v) (the lower bound is
    the condition for a bounded state; above the upper one the state saturates within 1e-4 of
    the input range, a switch rather than a loop). The solver is the bounded
    Levenberg-Marquardt of :func:`~piezokit.ident.hyst_common.levenberg_marquardt` with the
    exact Jacobian: a compiled kernel runs the model's closed-form step and propagates its
    derivatives through the state (zero crossings included), folding each sample into JᵀJ.
    Initial values: G_h from a straight-line fit, the bound Γ/(Φ+Ψ) from the loop's
    half-width, and ``starts`` saturation rates (Φ+Ψ)·ptp(v) in {5, 50, 500, ...}; the best
    cost wins.

    Parameters
    ----------
    v, y : array_like, shape (N,)
        Input voltage (V) and output in the units of G_h v (the seed fits the
        voltage-equivalent output; scale a displacement by the static gain first).
    skip : int
        Leading samples left out of the cost.
    starts : int
        Number of initial saturation rates tried (>= 1).

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.BoucWenParams`.
    """
    t0 = time.perf_counter()
    v, y = check_pair(v, y, 5, u_name="v")
    skip = check_skip(skip, v.shape[0], 5)
    starts = V.integer("starts", starts, minimum=1)
    span = np.ptp(v)
    A = np.stack([v, np.ones_like(v)], axis=1)[skip:]
    (g0, off0), *_ = np.linalg.lstsq(A, y[skip:], rcond=None)
    half_width = max(0.5 * np.ptp(g0 * v[skip:] + off0 - y[skip:]), 1e-12 * (1 + abs(g0) * span))
    res = np.empty_like(v)

    def evaluate(theta):
        h, g = np.zeros((5, 5)), np.zeros(5)
        with np.errstate(over="ignore", invalid="ignore"):  # trial steps far off may overflow
            cost = _fk.bouc_wen_gram(theta, v, y, skip, h, g, res)
        return cost, h, g

    # Φ + Ψ is kept below 1e4/ptp(v): a state saturating within 1e-4 of the input range is a
    # switch, not a hysteresis loop.
    lb = np.array([-np.inf, 1e-6 / span, -np.inf, 1e-12, -np.inf])
    ub = np.array([np.inf, 1e4 / span, np.inf, np.inf, np.inf])
    best, nfev = None, 0
    for k in range(starts):
        srate = 5.0 * 10.0 ** k / span
        th0 = np.array([half_width * srate, srate, 0.8 * srate, g0, off0])
        try:
            sol = levenberg_marquardt(evaluate, th0, lb, ub)
        except IdentificationError:          # this start's state overflows: try the others
            continue
        nfev += sol.nfev
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise IdentificationError(f"Bouc-Wen fit: the model overflows at all {starts} initial points")
    th = best.x
    model = BoucWenParams(gamma=float(th[0]), phi=float(0.5 * (th[1] + th[2])),
                          psi=float(0.5 * (th[1] - th[2])), gain=float(th[3]))
    evaluate(th)
    yy = y[skip:]
    yp = res[skip:] + yy
    return make_result("bouc_wen", model, th[4], v[skip:], yy, yp, time.perf_counter() - t0,
                       {"status": best.status, "nfev": best.nfev, "nfev_total": nfev, "cost": best.cost})


def fit_creep(t, u, y, time_constants=None, n_tau: int = 6) -> FitResult:
    """Fit the multi-time-constant LTI creep operator to a record (e.g. step-and-hold).

    y ≈ g0 u + sum_k c_k x_k[u] + y_0 with fixed log-spaced time constants; (g0, c, y_0) by
    bounded linear least squares with g0 >= 0 and c_k >= 0 (a creep that only grows, as in
    seed 001 Fig. 18). By default tau spans 3·dt to the record duration, ``n_tau`` values.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time (s), strictly increasing and uniformly sampled: every period within
        ``UNIFORM_RTOL`` (1e-3) of the mean, which the fit uses (timestamp jitter is accepted).
    u, y : array_like, shape (N,)
        Input and output.
    time_constants : array_like, optional
        tau_k (s).
    n_tau : int
        Number of log-spaced time constants when ``time_constants`` is not given.

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.CreepParams`; ``hysteresis_pct`` is NaN.
    """
    t0 = time.perf_counter()
    t = V.time_vector("t", t)
    n_tau = V.integer("n_tau", n_tau, minimum=1)
    k = n_tau if time_constants is None else len(time_constants)
    u, y = check_pair(u, y, k + 2)
    V.same_length(t=t, u=u)
    dt = float(np.mean(np.diff(t)))
    jitter = float(np.max(np.abs(np.diff(t) - dt)))
    if jitter > UNIFORM_RTOL * dt:
        raise DataError(f"t: creep fitting needs uniformly sampled time; the sample period varies by "
                        f"{jitter:.3g} s, more than {UNIFORM_RTOL:g} of its mean {dt:.3g} s (resample the record)")
    tau = (np.geomspace(3 * dt, t[-1] - t[0], n_tau) if time_constants is None
           else np.asarray(time_constants, dtype=np.float64))
    X = lag_outputs(tau, u, dt, state0=np.concatenate([np.full(tau.shape[0], u[0]), [u[0]]]))
    A = np.hstack([u[:, None], X, np.ones((u.shape[0], 1))])
    lb = np.concatenate([np.zeros(1 + tau.shape[0]), [-np.inf]])
    sol = lsq_linear(A, y, bounds=(lb, np.inf), method="bvls")
    model = CreepParams(float(sol.x[0]), tau, sol.x[1:-1])
    yp = A @ sol.x
    return make_result("creep", model, sol.x[-1], u, y, yp, time.perf_counter() - t0,
                       {"status": int(sol.status)}, loop=False)


def fit_log_creep(t, y, t_step: float = 0.0, t0: float | None = None) -> FitResult:
    """Fit the logarithmic creep law y = y0 (1 + γ log10((t - t_step)/t0)) to a step-and-hold.

    Linear least squares on [1, log10(τ/t0)], τ = t - t_step >= t0, gives y0 and y0·γ.

    Parameters
    ----------
    t, y : array_like, shape (N,)
        Time (s) and output after (and possibly before) the step.
    t_step : float
        Time of the step (s).
    t0 : float, optional
        Reference time after the step (s); by default 1 % of the hold duration.

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.LogCreepParams`, ``input`` the time after
        the step; ``hysteresis_pct`` is NaN.
    """
    start = time.perf_counter()
    t = V.time_vector("t", t)
    y = V.finite_array("y", y)
    V.same_length(t=t, y=y)
    t_step = V.real("t_step", t_step)
    hold = t[-1] - t_step
    if hold <= 0:
        raise DataError(f"t_step: the record ends at {t[-1]} s, before the step at {t_step} s")
    t0 = 0.01 * hold if t0 is None else V.positive("t0", t0)
    sel = (t - t_step) >= t0
    if np.count_nonzero(sel) <= 2:
        raise DataError(f"only {np.count_nonzero(sel)} samples after t0, too few to fit 2 parameters")
    tau = t[sel] - t_step
    A = np.stack([np.ones_like(tau), np.log10(tau / t0)], axis=1)
    (y0, y0g), *_ = np.linalg.lstsq(A, y[sel], rcond=None)
    if y0 == 0.0:
        raise IdentificationError("log creep: fitted y0 is 0, the record holds no step response")
    model = LogCreepParams(float(y0), float(y0g / y0), float(t0))
    yp = A @ np.array([y0, y0g])
    return make_result("log_creep", model, 0.0, tau, y[sel], yp, time.perf_counter() - start, loop=False)

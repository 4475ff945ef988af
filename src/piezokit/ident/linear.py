"""Identification of linear dynamics: step response, PRBS, ARX/ARMAX, fit and residual checks.

* :func:`fit_step_second_order` — K, ω_n, ξ of :math:`K\\omega_n^2/(s^2 + 2\\xi\\omega_n s +
  \\omega_n^2)` from a step response (seed 001 §III-B finds K = 0.93, ω_n = 6101 rad/s,
  ξ = 0.02 for Y_RH → Y): start from the log decrement and the damped period, refine by
  least squares on the analytic step response.
* :func:`prbs` — maximum-length pseudo-random binary sequence (seed 002 §3.1.1 identifies with
  PRBS).
* :func:`fit_arx` (linear least squares) and :func:`fit_armax` (prediction-error
  minimization with :func:`scipy.optimize.least_squares`, started from ARX).
* :func:`select_armax` — ARMAX orders and delay chosen by simulation fit on a held-out segment.
* :func:`fit_percent`, :func:`residual_whiteness`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize as so
import scipy.signal as sig

from piezokit import _validate as V
from piezokit.errors import IdentificationError, ParameterError


def fit_percent(y, yhat) -> float:
    """Normalized fit 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖), % (100 is perfect)."""
    y = np.asarray(y, dtype=float)
    yhat = np.asarray(yhat, dtype=float)
    den = np.linalg.norm(y - y.mean())
    if den == 0:
        raise IdentificationError("fit_percent: the measured signal is constant")
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den))


@dataclass(frozen=True)
class WhitenessTest:
    """Autocorrelation test of residuals.

    Attributes
    ----------
    autocorrelation : ndarray
        Normalized autocorrelation at lags 1 … max_lag.
    bound : float
        99 % confidence bound 2.58/√N.
    fraction_inside : float
        Fraction of lags inside ±bound.
    p_value : float
        Ljung-Box portmanteau p-value, :math:`Q = N(N+2)\\sum_k r_k^2/(N-k) \\sim \\chi^2_{L}`.
    white : bool
        p_value > 0.01 (whiteness not rejected at the 1 % level).
    """

    autocorrelation: np.ndarray
    bound: float
    fraction_inside: float
    p_value: float
    white: bool


def residual_whiteness(e, max_lag: int = 25) -> WhitenessTest:
    """Whiteness test on residuals (lags 1 … ``max_lag``)."""
    e = V.finite_array("e", e, min_len=max_lag + 2)
    e = e - e.mean()
    n = e.size
    r0 = float(e @ e)
    if r0 == 0:
        raise IdentificationError("residual_whiteness: residuals are identically zero")
    ac = np.array([float(e[k:] @ e[:-k]) / r0 for k in range(1, max_lag + 1)])
    bound = 2.58 / math.sqrt(n)
    frac = float(np.mean(np.abs(ac) <= bound))
    from scipy.stats import chi2

    lags = np.arange(1, max_lag + 1)
    q = n * (n + 2) * float(np.sum(ac**2 / (n - lags)))
    pval = float(chi2.sf(q, max_lag))
    return WhitenessTest(ac, bound, frac, pval, pval > 0.01)


@dataclass(frozen=True)
class SecondOrderFit:
    """Second-order model fitted to a step response.

    Attributes
    ----------
    gain : float
        Static gain K (output unit per input unit).
    omega_n : float
        Natural frequency ω_n, rad/s.
    zeta : float
        Damping ratio ξ.
    fit_percent : float
        Normalized fit of the model step response, %.
    residuals : ndarray
        y − ŷ.
    """

    gain: float
    omega_n: float
    zeta: float
    fit_percent: float
    residuals: np.ndarray

    def to_tf(self) -> control.TransferFunction:
        """K ω_n² / (s² + 2ξω_n s + ω_n²)."""
        w = self.omega_n
        return control.tf([self.gain * w * w], [1.0, 2 * self.zeta * w, w * w])


def _step2(t, k, w, z):
    if z < 1:
        wd = w * math.sqrt(1 - z * z)
        phi = math.acos(z)
        return k * (1 - np.exp(-z * w * t) * np.sin(wd * t + phi) / math.sqrt(1 - z * z))
    # overdamped / critical: use the generic response
    sys = control.tf([k * w * w], [1.0, 2 * z * w, w * w])
    return np.asarray(control.step_response(sys, t).outputs).reshape(-1)


def fit_step_second_order(t, y, step: float = 1.0, t0: float = 0.0) -> SecondOrderFit:
    """Fit K, ω_n, ξ to the response y(t) to a step of height ``step`` applied at ``t0``.

    Initial guess: K from the mean of the last 10 % of samples, ω_d from the spectral peak of
    the oscillation; then :func:`scipy.optimize.least_squares` on the analytic response from
    several initial damping ratios (0.005 … 0.8), keeping the lowest cost.

    Parameters
    ----------
    t, y : array_like
        Time (s, increasing) and response samples.
    step : float
        Step height (input unit).
    t0 : float
        Step time, s.

    Raises
    ------
    IdentificationError
        If the response is flat or the fit fails.
    """
    t = V.time_vector("t", t, min_len=20)
    y = V.finite_array("y", y, min_len=20)
    V.same_length(t=t, y=y)
    u = V.real("step", step)
    if u == 0:
        raise ParameterError("step: expected a non-zero step height")
    m = t >= t0
    tt = t[m] - t0
    yy = y[m] / u
    k0 = float(np.mean(yy[-max(3, yy.size // 10):]))
    if abs(k0) < 1e-300 or np.ptp(yy) == 0:
        raise IdentificationError("fit_step_second_order: the response is flat")
    d = yy / k0 - 1.0
    # damped frequency from the spectrum of the oscillation (robust to noise)
    dtm = float(np.median(np.diff(tt)))
    nfft = 1 << int(math.ceil(math.log2(8 * d.size)))
    spec = np.abs(np.fft.rfft((d - d.mean()) * np.hanning(d.size), nfft))
    freqs = np.fft.rfftfreq(nfft, dtm) * 2 * math.pi
    wd = float(freqs[1 + int(np.argmax(spec[1:]))])
    starts = [0.005, 0.02, 0.05, 0.15, 0.4, 0.8]
    wd_start = max(wd, 1e-12)
    def res(p):
        return _step2(tt, p[0], p[1] * wd_start, p[2]) - yy

    sol = None
    for z0 in starts:
        w_ratio = 1.0 / math.sqrt(1 - z0 * z0)
        try:
            cand = so.least_squares(res, [k0, w_ratio, z0],
                                    bounds=([-np.inf, 0.2, 1e-5], [np.inf, 20.0, 0.999]),
                                    x_scale=[abs(k0), 0.1, max(z0, 0.01)])
        except (ValueError, np.linalg.LinAlgError):
            continue
        if sol is None or cand.cost < sol.cost:
            sol = cand
    if sol is None:
        raise IdentificationError("fit_step_second_order: least squares failed")
    w0 = wd_start
    k, wr, z = sol.x
    yhat = _step2(tt, k, wr * w0, z)
    return SecondOrderFit(float(k), float(wr * w0), float(z), fit_percent(yy, yhat),
                          (yy - yhat) * u)


def prbs(n_samples: int, *, order: int = 10, amplitude: float = 1.0, hold: int = 1,
         seed: int = 1) -> np.ndarray:
    """Maximum-length PRBS of ±amplitude from a Fibonacci LFSR.

    Parameters
    ----------
    n_samples : int
        Output length.
    order : int
        LFSR length n (period 2ⁿ − 1), 3 ≤ n ≤ 16.
    amplitude : float
        Level (the signal takes ±amplitude).
    hold : int
        Samples each bit is held (shifts the spectrum to lower frequencies).
    seed : int
        Non-zero initial register state.
    """
    taps = {3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5),
            10: (10, 7), 11: (11, 9), 12: (12, 11, 10, 4), 13: (13, 12, 11, 8), 14: (14, 13, 12, 2),
            15: (15, 14), 16: (16, 15, 13, 4)}
    n = V.integer("n_samples", n_samples, minimum=1)
    order = V.integer("order", order, minimum=3)
    if order not in taps:
        raise ParameterError(f"order: expected 3..16, got {order}")
    hold = V.integer("hold", hold, minimum=1)
    state = V.integer("seed", seed, minimum=1) % (1 << order) or 1
    nbits = -(-n // hold)
    bits = np.empty(nbits)
    for i in range(nbits):
        bit = 0
        for tp in taps[order]:
            bit ^= (state >> (tp - 1)) & 1
        bits[i] = state & 1
        state = ((state << 1) | bit) & ((1 << order) - 1)
    return V.positive("amplitude", amplitude) * (2 * np.repeat(bits, hold)[:n] - 1)


@dataclass(frozen=True)
class LinearModelFit:
    """ARX / ARMAX model A(q) y = q^{-nk} B(q) u + C(q) e.

    Attributes
    ----------
    a : ndarray
        [1, a_1, …, a_na].
    b : ndarray
        [b_0, …, b_{nb−1}] (applied after the delay nk).
    c : ndarray
        [1, c_1, …, c_nc] ([1] for ARX).
    nk : int
        Input delay, samples.
    dt : float
        Sample time, s.
    fit_percent : float
        Simulation fit (model driven by u only), %.
    residuals : ndarray
        One-step prediction errors.
    whiteness : WhitenessTest
        Residual autocorrelation test.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    nk: int
    dt: float
    fit_percent: float
    residuals: np.ndarray
    whiteness: WhitenessTest

    def to_tf(self) -> control.TransferFunction:
        """Discrete transfer function q^{-nk} B/A (dt = sample time)."""
        num = np.concatenate([np.zeros(self.nk), self.b])
        den = self.a
        L = max(num.size, den.size)
        return control.tf(np.pad(num, (0, L - num.size)), np.pad(den, (0, L - den.size)), self.dt)

    def resonances_hz(self, max_damping: float = 0.3) -> np.ndarray:
        """Natural frequencies (Hz, ascending) of the lightly damped pole pairs of A.

        Each discrete pole z maps to s = ln(z)/dt; a pair counts when its damping ratio
        −Re s/|s| is below ``max_damping``.
        """
        s = np.log(np.roots(self.a).astype(complex)) / self.dt
        osc = s[(s.imag > 0) & (-s.real / np.abs(s) < max_damping)]
        return np.sort(np.abs(osc) / (2 * np.pi))

    def effective_delay(self, rel: float = 0.05) -> int:
        """Input delay in samples counting the leading B coefficients below ``rel`` · max |b|
        (a fit with nk one short of the true delay returns b_0 ≈ 0)."""
        small = np.abs(self.b) < rel * np.abs(self.b).max()
        lead = int(np.argmin(small)) if not small.all() else self.b.size
        return self.nk + lead

    def simulate(self, u) -> np.ndarray:
        """Output of the deterministic part q^{-nk}B/A for input u."""
        num = np.concatenate([np.zeros(self.nk), self.b])
        return sig.lfilter(num, self.a, np.asarray(u, dtype=float))


def _check_io(u, y, na, nb, nk):
    u = V.finite_array("u", u, min_len=10)
    y = V.finite_array("y", y, min_len=10)
    V.same_length(u=u, y=y)
    na = V.integer("na", na, minimum=0)
    nb = V.integer("nb", nb, minimum=1)
    nk = V.integer("nk", nk, minimum=0)
    if u.size <= 3 * (na + nb + nk):
        raise DataErrorShort(u.size, na + nb)
    return u, y, na, nb, nk


class DataErrorShort(IdentificationError):
    """Too few samples for the model order."""

    def __init__(self, n, npar):
        super().__init__(f"u, y: {n} samples are too few for {npar} parameters")


def _regressors(u, y, na, nb, nk):
    n = u.size
    start = max(na, nb + nk - 1)
    rows = n - start
    phi = np.empty((rows, na + nb))
    for i in range(na):
        phi[:, i] = -y[start - 1 - i: n - 1 - i]
    for j in range(nb):
        phi[:, na + j] = u[start - nk - j: n - nk - j]
    return phi, y[start:], start


def _finish(a, b, c, nk, dt, u, y, e):
    num = np.concatenate([np.zeros(nk), b])
    ysim = sig.lfilter(num, a, u)
    return LinearModelFit(a, b, c, nk, dt, fit_percent(y, ysim), e,
                          residual_whiteness(e, min(25, e.size // 4)))


def fit_arx(u, y, na: int, nb: int, nk: int = 1, dt: float = 1.0) -> LinearModelFit:
    """ARX model A(q) y = q^{-nk} B(q) u + e by linear least squares.

    Parameters
    ----------
    u, y : array_like
        Input and output samples.
    na, nb, nk : int
        Orders of A and B and the input delay.
    dt : float
        Sample time, s.
    """
    u, y, na, nb, nk = _check_io(u, y, na, nb, nk)
    phi, target, start = _regressors(u, y, na, nb, nk)
    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    a = np.concatenate([[1.0], theta[:na]])
    b = theta[na:]
    e = target - phi @ theta
    return _finish(a, b, np.ones(1), nk, V.positive("dt", dt), u, y, e)


def _shift(x, k):
    """x delayed by k samples (zeros before the record)."""
    out = np.zeros_like(x)
    out[k:] = x[:x.size - k] if k else x
    return out


def fit_armax(u, y, na: int, nb: int, nc: int, nk: int = 1, dt: float = 1.0) -> LinearModelFit:
    """ARMAX model A y = q^{-nk} B u + C e by prediction-error minimization.

    The one-step predictor error is :math:`\\varepsilon = (A y - q^{-nk} B u) / C`; its sum of
    squares is minimized with :func:`scipy.optimize.least_squares` (analytic Jacobian) from the
    ARX estimate (c = 0). C is kept minimum phase by reflecting roots outside the unit circle.

    Parameters
    ----------
    u, y : array_like
        Input and output samples.
    na, nb, nc : int
        Orders of A, B and C.
    nk : int
        Input delay, samples.
    dt : float
        Sample time, s.
    """
    u, y, na, nb, nk = _check_io(u, y, na, nb, nk)
    nc = V.integer("nc", nc, minimum=0)
    arx = fit_arx(u, y, na, nb, nk, dt)

    def split(p):
        return (np.concatenate([[1.0], p[:na]]), p[na:na + nb],
                np.concatenate([[1.0], p[na + nb:]]))

    def resid(p):
        a, b, c = split(p)
        num = np.concatenate([np.zeros(nk), b])
        v = sig.lfilter(a, [1.0], y) - sig.lfilter(num, [1.0], u)
        return sig.lfilter([1.0], c, v)

    def jac(p):
        # dε/da_i = y(t−i)/C, dε/db_j = −u(t−nk−j)/C, dε/dc_k = −ε(t−k)/C
        c = split(p)[2]
        yc, uc = sig.lfilter([1.0], c, y), sig.lfilter([1.0], c, u)
        ec = sig.lfilter([1.0], c, resid(p))
        cols = [_shift(yc, i) for i in range(1, na + 1)] + [-_shift(uc, nk + j) for j in range(nb)]
        cols += [-_shift(ec, k) for k in range(1, nc + 1)]
        return np.column_stack(cols)

    p0 = np.concatenate([arx.a[1:], arx.b, np.zeros(nc)])
    try:
        sol = so.least_squares(resid, p0, jac=jac, method="lm" if p0.size <= u.size else "trf")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise IdentificationError(f"fit_armax: prediction-error minimization failed ({exc})") from None
    a, b, c = split(sol.x)
    if nc:
        r = np.roots(c)
        r = np.where(np.abs(r) > 1, 1 / np.conj(r), r)
        c = np.real(np.poly(r))
    p = np.concatenate([a[1:], b, c[1:]])
    e = resid(p)
    return _finish(a, b, c, nk, V.positive("dt", dt), u, y, e)


@dataclass(frozen=True)
class OrderCandidate:
    """One model structure tried by :func:`select_armax`.

    Attributes
    ----------
    na, nb, nc, nk : int
        Orders of A, B, C and the input delay (samples).
    validation_fit : float
        Simulation fit on the held-out segment of the model fitted on the rest, %.
    aic : float
        Akaike criterion N ln(σ²) + 2 p of the one-step residuals on the estimation segment.
    """

    na: int
    nb: int
    nc: int
    nk: int
    validation_fit: float
    aic: float

    @property
    def parameters(self) -> int:
        """Number of estimated coefficients na + nb + nc."""
        return self.na + self.nb + self.nc


@dataclass(frozen=True)
class OrderSelection:
    """Result of :func:`select_armax`.

    Attributes
    ----------
    model : LinearModelFit
        The chosen structure refitted on the whole record.
    chosen : OrderCandidate
        Its entry in ``candidates``.
    candidates : tuple of OrderCandidate
        Every structure tried.
    holdout : float
        Share of the record held out for validation (its end).
    """

    model: LinearModelFit
    chosen: OrderCandidate
    candidates: tuple
    holdout: float


def select_armax(u, y, orders, *, nk=(1,), dt: float = 1.0, holdout: float = 0.3,
                 tolerance: float = 1.0) -> OrderSelection:
    """ARMAX structure chosen by simulation fit on a held-out segment, then refitted on all data.

    Each (na, nb, nc) of ``orders`` and each delay of ``nk`` is fitted with :func:`fit_armax` on
    the first 1 − ``holdout`` of the record; the fitted model is simulated from rest over the
    whole input and scored on the held-out end (:func:`fit_percent`). The chosen structure is the
    one with the fewest parameters whose validation fit is within ``tolerance`` percentage points
    of the best (parsimony), and it is refitted on the whole record.

    Parameters
    ----------
    u, y : array_like
        Input and output samples.
    orders : iterable of (int, int, int)
        Candidate (na, nb, nc).
    nk : iterable of int
        Candidate input delays, samples.
    dt : float
        Sample time, s.
    holdout : float
        Share of the record (its end) used only for validation, in (0, 0.9).
    tolerance : float
        Percentage points of validation fit traded for fewer parameters, >= 0.

    Raises
    ------
    ParameterError
        If ``orders`` or ``nk`` is empty or ``holdout`` / ``tolerance`` is out of range.
    """
    u = V.finite_array("u", u, min_len=10)
    y = V.finite_array("y", y, min_len=10)
    V.same_length(u=u, y=y)
    orders = [tuple(int(v) for v in o) for o in orders]
    if not orders or any(len(o) != 3 for o in orders):
        raise ParameterError("orders: expected a non-empty list of (na, nb, nc)")
    delays = [int(k) for k in nk]
    if not delays:
        raise ParameterError("nk: expected at least one input delay")
    holdout = V.real("holdout", holdout)
    if not 0.0 < holdout < 0.9:
        raise ParameterError(f"holdout: expected a share in (0, 0.9), got {holdout}")
    tolerance = V.real("tolerance", tolerance)
    if tolerance < 0:
        raise ParameterError(f"tolerance: expected >= 0 percentage points, got {tolerance}")
    n_est = int(round(u.size * (1.0 - holdout)))
    val = slice(n_est, None)
    cands = []
    for na, nb, nc in orders:
        for k in delays:
            m = fit_armax(u[:n_est], y[:n_est], na, nb, nc, nk=k, dt=dt)
            vfit = fit_percent(y[val], m.simulate(u)[val])
            e = m.residuals
            aic = float(e.size * math.log(float(e @ e) / e.size) + 2 * (na + nb + nc))
            cands.append(OrderCandidate(na, nb, nc, k, vfit, aic))
    best = max(q.validation_fit for q in cands)
    chosen = min((q for q in cands if q.validation_fit >= best - tolerance),
                 key=lambda q: (q.parameters, -q.validation_fit))
    model = fit_armax(u, y, chosen.na, chosen.nb, chosen.nc, nk=chosen.nk, dt=dt)
    return OrderSelection(model, chosen, tuple(cands), holdout)

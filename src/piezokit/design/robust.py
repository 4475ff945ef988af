"""Uncertainty weights, robust stability, margins on refined grids, sensitivity peaks, step metrics.

python-control's ``stability_margins`` interpolates on a fixed grid and misses crossings of
lightly damped (especially discrete) loops; :func:`loop_margins` evaluates L exactly on a dense
grid refined around every lightly damped pole and zero, then locates each crossing by bisection
on the exact frequency response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.errors import ParameterError


def multiplicative_uncertainty_weight(gain_min: float, gain_max: float, delay_max: float = 0.0,
                                      *, corrected: bool = True) -> tuple[control.TransferFunction, float]:
    """Input multiplicative uncertainty weight for a gain interval and a delay (seed 002 §3.2.3).

    The uncertain plant :math:`G_p = k e^{-\\theta s} G_0`, :math:`k \\in [a_m, a_M]`,
    :math:`\\theta \\in [0, T_r]` is covered by :math:`G_p = \\bar k G_0 (1 + w_I \\Delta)`,
    :math:`|\\Delta| \\le 1`, with :math:`\\bar k = (a_m + a_M)/2`,
    :math:`r_k = (a_M - a_m)/(a_M + a_m)` and (Skogestad & Postlethwaite, eq 7.27–7.28)

    .. math:: w_I(s) = \\frac{(1 + r_k/2) T_r s + r_k}{(T_r/2) s + 1}

    which slightly under-covers near ω ≈ 1/T_r; ``corrected=True`` multiplies by
    :math:`(s^2 (T_r/2.363)^2 + 2 \\cdot 0.838 (T_r/2.363) s + 1) /
    (s^2 (T_r/2.363)^2 + 2 \\cdot 0.685 (T_r/2.363) s + 1)`, which covers the whole set
    (checked by :func:`uncertainty_coverage`). The seed paper gives neither a_m, a_M nor T_r
    numerically; they are arguments here.

    Parameters
    ----------
    gain_min, gain_max : float
        a_m < a_M, same unit as the plant gain (e.g. µm/V), > 0.
    delay_max : float
        T_r ≥ 0, s.
    corrected : bool
        Use the second-order correction (default).

    Returns
    -------
    (control.TransferFunction, float)
        w_I(s) and the nominal gain k̄.
    """
    a_m = V.positive("gain_min", gain_min)
    a_M = V.positive("gain_max", gain_max)
    if a_M <= a_m:
        raise ParameterError(f"gain_max: expected gain_max > gain_min, got [{a_m}, {a_M}]")
    tr = V.nonnegative("delay_max", delay_max)
    rk = (a_M - a_m) / (a_M + a_m)
    kbar = 0.5 * (a_m + a_M)
    if tr == 0:
        return control.tf([rk], [1.0]), kbar
    w = control.tf([(1 + rk / 2) * tr, rk], [tr / 2, 1.0])
    if corrected:
        tau = tr / 2.363
        w = w * control.tf([tau**2, 2 * 0.838 * tau, 1.0], [tau**2, 2 * 0.685 * tau, 1.0])
    return w, kbar


def uncertainty_coverage(w_i, gain_min: float, gain_max: float, delay_max: float,
                         omega: np.ndarray | None = None, n_gain: int = 21,
                         n_delay: int = 41) -> float:
    """min over ω of |w_I(jω)| / max_{k,θ} |k e^{−jωθ}/k̄ − 1| (≥ 1 means the weight covers).

    Parameters
    ----------
    w_i : LTI
        Candidate weight.
    gain_min, gain_max, delay_max : float
        The uncertainty set (see :func:`multiplicative_uncertainty_weight`).
    omega : array, optional
        Frequencies (rad/s); default 400 points over 1e−3/T_r … 1e3/T_r.
    n_gain, n_delay : int
        Samples of the set.
    """
    kbar = 0.5 * (gain_min + gain_max)
    if omega is None:
        tr = delay_max if delay_max > 0 else 1.0
        omega = np.logspace(-3, 3, 400) / tr
    ks = np.linspace(gain_min, gain_max, n_gain)
    ths = np.linspace(0.0, delay_max, n_delay)
    rel = np.abs(ks[None, :, None] * np.exp(-1j * omega[:, None, None] * ths[None, None, :]) / kbar - 1.0)
    worst = rel.reshape(omega.size, -1).max(axis=1)
    mag = np.abs(np.asarray(control.frequency_response(w_i, omega).frdata)).reshape(-1)
    return float(np.min(mag / np.maximum(worst, 1e-300)))


@dataclass(frozen=True)
class RobustStability:
    """Robust stability test ‖W_I T‖∞ < 1 (small-gain theorem).

    Attributes
    ----------
    peak : float
        ‖W_I T‖∞.
    peak_frequency : float
        Frequency of the peak, rad/s.
    robust : bool
        peak < 1 and the nominal loop is stable.
    """

    peak: float
    peak_frequency: float
    robust: bool


def robust_stability(G, K, w_i) -> RobustStability:
    """Check robust stability against input multiplicative uncertainty w_I (SISO or diagonal).

    With T_I = K G (I + K G)^{-1} (input complementary sensitivity, equal to T for SISO), the
    loop is robustly stable for all |Δ| ≤ 1 iff ‖w_I T_I‖∞ < 1.

    Parameters
    ----------
    G, K : LTI
        Plant and controller, negative feedback: u = K e, e = r − G u.
    w_i : LTI or float
        Uncertainty weight.
    """
    g = control.ss(G) if not isinstance(G, control.StateSpace) else G
    k = control.ss(K) if not isinstance(K, control.StateSpace) else K
    ti = control.feedback(k * g, np.eye(g.ninputs) if g.ninputs > 1 else 1)
    wi = w_i if not isinstance(w_i, (int, float)) else control.ss([], [], [], [[float(w_i)]])
    sysw = control.ss(wi) * ti if g.ninputs == 1 else control.append(*([control.ss(wi)] * g.ninputs)) * ti
    a, b, c, d = _ss.abcd(sysw)
    dt = _ss.timebase(sysw)
    peak, wpk = _ss.hinf_norm_abcd(a, b, c, d, dt)
    stable = _ss.is_stable(np.asarray(ti.A, dtype=float), dt)
    return RobustStability(float(peak), float(wpk), bool(stable and peak < 1.0))


@dataclass(frozen=True)
class Margins:
    """Loop margins located on a refined grid.

    Attributes
    ----------
    gain_margin : float
        Smallest gain factor (≥ 1 is margin, linear) over all phase crossovers; inf if none.
    gain_margin_db : float
        20·log10(gain_margin).
    phase_margin : float
        Smallest phase margin over all gain crossovers, degrees; inf if none.
    phase_crossover : float
        Frequency of the critical phase crossover, rad/s (NaN if none).
    gain_crossover : float
        Frequency of the critical gain crossover, rad/s (NaN if none).
    delay_margin : float
        Smallest extra delay destabilizing the loop, s.
    sensitivity_peak : float
        M_S = max |S(jω)| = 1 / (distance of L to −1).
    complementary_peak : float
        M_T = max |T(jω)|.
    stable : bool
        Closed loop (1 + L)^{-1} internally stable.
    """

    gain_margin: float
    gain_margin_db: float
    phase_margin: float
    phase_crossover: float
    gain_crossover: float
    delay_margin: float
    sensitivity_peak: float
    complementary_peak: float
    stable: bool


def refined_grid(sys, omega_min: float | None = None, omega_max: float | None = None,
                 n: int = 2000) -> np.ndarray:
    """Log grid plus dense clusters (±5 damping widths) around each lightly damped pole/zero.

    For a discrete system the grid stops at the Nyquist frequency π/dt.
    """
    a, b, c, d = _ss.abcd(sys)
    dt = _ss.timebase(sys)
    roots = []
    if a.shape[0]:
        roots.extend(np.linalg.eigvals(a))
        try:
            roots.extend(np.asarray(control.ss(a, b, c, d, dt if dt else 0).zeros()))
        except Exception:  # noqa: BLE001 - zeros are only a refinement hint
            pass
    roots = np.asarray(roots, dtype=complex)
    roots = roots[np.isfinite(roots)]
    if dt:
        roots = roots[np.abs(roots) > 0]
        roots = np.log(roots) / dt  # equivalent s-plane roots
    wn = np.abs(roots)
    wn = wn[wn > 0]
    lo = omega_min or (0.01 * wn.min() if wn.size else 1e-2)
    hi = omega_max or (100.0 * wn.max() if wn.size else 1e4)
    if dt:
        hi = min(hi, math.pi / dt)
    grid = [np.logspace(math.log10(lo), math.log10(hi), n)]
    for r in roots:
        w0 = abs(r)
        if w0 <= 0:
            continue
        zeta = max(abs(r.real) / w0, 1e-6)
        if zeta < 0.3:
            span = max(5 * zeta, 1e-4)
            grid.append(w0 * np.linspace(1 - span, 1 + span, 201))
    g = np.unique(np.concatenate(grid))
    g = g[(g > 0) & (g <= hi)]
    return g


def _siso_response(a, b, c, d, dt):
    def f(w):
        return _ss.freqresp_abcd(a, b, c, d, np.atleast_1d(w), dt)[:, 0, 0]
    return f


def _refine(fun, w1, w2, iters=60):
    f1 = fun(w1)
    for _ in range(iters):
        wm = math.sqrt(w1 * w2)
        fm = fun(wm)
        if np.sign(fm) == np.sign(f1):
            w1, f1 = wm, fm
        else:
            w2 = wm
    return math.sqrt(w1 * w2)


def _refine_peak(fun, w, vals, k: int = 5) -> float:
    """Max of ``fun`` refined by bounded scalar search around the k largest grid maxima."""
    import scipy.optimize as so

    best = float(np.max(vals))
    inner = np.nonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:]))[0] + 1
    cand = list(inner[np.argsort(vals[inner])[::-1][:k]]) + [int(np.argmax(vals))]
    for i in set(cand):
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        if hi <= lo:
            continue
        r = so.minimize_scalar(lambda x: -fun(x), bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-10 * hi})
        best = max(best, float(-r.fun))
    return best


def loop_margins(L, omega: np.ndarray | None = None) -> Margins:
    """Gain, phase and delay margins and sensitivity peaks of a SISO loop L = G K.

    Crossings are bracketed on ``omega`` (default :func:`refined_grid`) and refined by
    bisection on the exact response, so lightly damped resonances and discrete loops near
    Nyquist are not missed.

    Parameters
    ----------
    L : LTI
        SISO loop transfer (negative feedback assumed), continuous or discrete.
    omega : array, optional
        Evaluation grid, rad/s.

    Returns
    -------
    Margins
    """
    a, b, c, d = _ss.abcd(L, "L")
    if b.shape[1] != 1 or c.shape[0] != 1:
        raise ParameterError(f"L: expected a SISO loop, got {c.shape[0]}x{b.shape[1]}")
    dt = _ss.timebase(L)
    w = refined_grid(L) if omega is None else np.asarray(omega, dtype=float)
    fr = _siso_response(a, b, c, d, dt)
    h = fr(w)
    # closed loop stability: A - B C/(1+D)
    if abs(1 + d[0, 0]) < 1e-14:
        stable = False
    else:
        acl = a - b @ c / (1.0 + d[0, 0])
        stable = _ss.is_stable(acl, dt)
    s = 1.0 / (1.0 + h)
    ms = _refine_peak(lambda x: abs(1.0 / (1.0 + fr(x)[0])), w, np.abs(s))
    mt = _refine_peak(lambda x: abs(fr(x)[0] / (1.0 + fr(x)[0])), w, np.abs(h * s))
    # phase crossovers: Im L = 0 with Re L < 0
    gms, wpcs = [], []
    im = h.imag
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        wc = _refine(lambda x: fr(x)[0].imag, w[i], w[i + 1])
        val = fr(wc)[0]
        if val.real < 0:
            gms.append(1.0 / abs(val.real))
            wpcs.append(wc)
    pms, wgcs, dms = [], [], []
    mag = np.abs(h) - 1.0
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = _refine(lambda x: abs(fr(x)[0]) - 1.0, w[i], w[i + 1])
        val = fr(wc)[0]
        pm = (math.degrees(np.angle(val)) + 180.0) % 360.0
        pm = pm - 360.0 if pm > 180 else pm
        pms.append(pm)
        wgcs.append(wc)
        dms.append(math.radians(pm) / wc if pm > 0 else 0.0)
    if gms:
        k = int(np.argmin([abs(math.log(g)) for g in gms]))
        gm, wpc = gms[k], wpcs[k]
    else:
        gm, wpc = math.inf, math.nan
    if pms:
        k = int(np.argmin(np.abs(pms)))
        pm, wgc = pms[k], wgcs[k]
        dm = min(dms)
    else:
        pm, wgc, dm = math.inf, math.nan, math.inf
    return Margins(gain_margin=float(gm), gain_margin_db=float(20 * math.log10(gm)) if math.isfinite(gm) else math.inf,
                   phase_margin=float(pm), phase_crossover=float(wpc), gain_crossover=float(wgc),
                   delay_margin=float(dm), sensitivity_peak=ms, complementary_peak=mt,
                   stable=bool(stable))


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures.

    Attributes
    ----------
    overshoot : float
        Peak overshoot above the final value, % of the final value.
    settling_time : float
        Last time the response leaves the ±``band`` band around the final value, s.
    rise_time : float
        10 % → 90 % rise time, s.
    static_error : float
        |1 − final value / reference|, fraction (0.02 = 2 %).
    final_value : float
        Final (DC) value of the response for a unit step.
    """

    overshoot: float
    settling_time: float
    rise_time: float
    static_error: float
    final_value: float


def step_metrics(sys, t_final: float | None = None, band: float = 0.02,
                 n: int = 4000) -> StepMetrics:
    """Overshoot, settling time, rise time and static error of a SISO system's unit step.

    Parameters
    ----------
    sys : LTI
        Stable SISO system (e.g. a closed loop T = GK/(1 + GK)).
    t_final : float, optional
        Simulation horizon, s (default: 10 × the slowest time constant).
    band : float
        Settling band, fraction of the final value.
    n : int
        Number of time samples (continuous systems).
    """
    a, b, c, d = _ss.abcd(sys)
    dt = _ss.timebase(sys)
    if not _ss.is_stable(a, dt):
        raise ParameterError("sys: step metrics need a stable system")
    if t_final is None:
        ev = np.linalg.eigvals(a) if a.shape[0] else np.array([-1.0])
        if dt:
            ev = np.log(ev[np.abs(ev) > 0]) / dt if np.any(np.abs(ev) > 0) else np.array([-1.0 / dt])
        slow = float(np.min(np.abs(ev.real))) if ev.size else 1.0
        t_final = 10.0 / max(slow, 1e-12)
    if dt:
        t = np.arange(0.0, t_final + dt / 2, dt)
    else:
        t = np.linspace(0.0, t_final, n)
    resp = control.step_response(sys, t)
    y = np.asarray(resp.outputs).reshape(-1)
    t = np.asarray(resp.time)
    yf = float(_dc_gain(a, b, c, d, dt))
    if abs(yf) < 1e-300:
        raise ParameterError("sys: zero DC gain, step metrics undefined")
    yn = y / yf
    over = max(0.0, float(np.max(yn) - 1.0) * 100.0)
    outside = np.nonzero(np.abs(yn - 1.0) > band)[0]
    ts = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else (
        float(t[-1]) if outside.size else 0.0)
    i10 = np.argmax(yn >= 0.1)
    i90 = np.argmax(yn >= 0.9)
    tr = float(t[i90] - t[i10]) if np.any(yn >= 0.9) else math.nan
    return StepMetrics(over, ts, tr, abs(1.0 - yf), yf)


def _dc_gain(a, b, c, d, dt):
    if a.shape[0] == 0:
        return d[0, 0]
    m = (np.eye(a.shape[0]) - a) if dt else -a
    return (c @ np.linalg.solve(m, b) + d)[0, 0]


def sensitivity_functions(G, K, omega: np.ndarray) -> dict:
    """|S|, |T|, |KS| (largest singular value) of the loop u = K e, e = r − G u on ``omega``."""
    g = control.ss(G) if not isinstance(G, control.StateSpace) else G
    k = control.ss(K) if not isinstance(K, control.StateSpace) else K
    p = g.noutputs
    eye = np.eye(p) if p > 1 else 1
    S = control.feedback(control.ss([], [], [], np.eye(p)), g * k)
    T = control.feedback(g * k, eye)
    KS = control.feedback(k, g)
    out = {}
    for name, sys in (("S", S), ("T", T), ("KS", KS)):
        a, b, c, d = _ss.abcd(sys)
        h = _ss.freqresp_abcd(a, b, c, d, omega, _ss.timebase(sys))
        out[name] = np.linalg.svd(h, compute_uv=False)[:, 0]
    return out

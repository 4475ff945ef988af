"""Readings of measured records (seed 001 §III–IV): loops, steps, creep, planes, sines.

Everything here works on sampled sensor records only (arrays at the bench's 5 kHz), never on a
plant model. Readings chosen where the paper is not explicit are stated per function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from piezokit.errors import IdentificationError
from piezokit.hysteresis import hysteresis_ratio

#: Settling band (share of the step) of every settling time the case reads. The paper does not
#: define its "settling time"; its weights do. W1 = (s + 75)/(s + 0.75) (eq 23–24) is the
#: template of a first-order loop of corner 75 rad/s = 3 / 40 ms, the 40 ms specification with
#: the 5 % rule t_s = 3τ; W_Y1·W_Y2 = (s + 150)/(s + 6) likewise puts the 20 ms rejection
#: specification at 150 rad/s = 3 / 20 ms (a 2 % band would need 4/t_s: 100 and 200 rad/s). The
#: paper's own K_Z (eq 26) on its own D_ZZ (eq 16) then settles in 68.5 ms within 5 % of its
#: final value, the 70 ms of Fig. 26 (89 ms within 2 %); its K_Y on D_YY in 31 ms (Fig. 26:
#: "unchanged", 40 ms). A test checks the corner arithmetic.
SETTLING_BAND = 0.05


def sine(amplitude: float, frequency: float, duration: float, fs: float, *, offset: float = 0.0,
         phase: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Time vector and ``offset + amplitude·sin(2π f t + phase)`` sampled at ``fs``."""
    t = np.arange(int(round(duration * fs)) + 1) / fs
    return t, offset + amplitude * np.sin(2 * np.pi * frequency * t + phase)


def last_periods(t: np.ndarray, frequency: float, periods: int = 1) -> slice:
    """Samples of the last ``periods`` whole periods of a record (the steady-state loop)."""
    n = int(round(periods / frequency / (t[1] - t[0])))
    return slice(max(t.size - n - 1, 0), t.size)


def loop_ratio(u: np.ndarray, y: np.ndarray) -> float:
    """Hysteresis h/H (fraction) of a loop, by :func:`piezokit.hysteresis.hysteresis_ratio`."""
    return hysteresis_ratio(u, y, bins=40)


@dataclass(frozen=True)
class StepReading:
    """What one reads on a sampled step response (Fig. 9, 13, 16, 26).

    Attributes
    ----------
    final : float
        Final change: mean of the last 20 % of the window minus the baseline (µm).
    overshoot : float
        (max − final)/final in % of the final value, on the samples (0 if none).
    settling_time : float
        Time after the step of the last sample outside ±``band``·|step| around the final
        value, s (``band`` defaults to :data:`SETTLING_BAND`, 5 %).
    oscillation : float
        Frequency of the ringing (rad/s) from the spacing of the first maxima (NaN if fewer
        than two).
    """

    final: float
    overshoot: float
    settling_time: float
    oscillation: float


def read_step(t: np.ndarray, y: np.ndarray, t0: float, step: float, *, t1: float | None = None,
              band: float = SETTLING_BAND, baseline: float | None = None) -> StepReading:
    """Read a step applied at ``t0`` of height ``step`` (window up to ``t1``).

    ``baseline`` is the output before the step (default: mean over the 10 ms before ``t0``);
    the overshoot and band are relative to the change final − baseline.
    """
    pre = (t < t0) & (t >= t0 - 0.01)
    y0 = float(np.mean(y[pre])) if baseline is None and pre.any() else float(baseline or 0.0)
    win = (t >= t0) & (t <= (t[-1] if t1 is None else t1))
    tt, yy = t[win] - t0, y[win] - y0
    nf = max(3, yy.size // 5)
    final = float(np.mean(yy[-nf:]))
    sgn = 1.0 if final >= 0 else -1.0
    over = max(0.0, (float(np.max(sgn * yy)) - abs(final)) / max(abs(final), 1e-12) * 100.0)
    out = np.flatnonzero(np.abs(yy - final) > band * abs(step))
    ts = float(tt[out[-1] + 1]) if out.size and out[-1] + 1 < tt.size else (float(tt[-1]) if out.size else 0.0)
    d = sgn * (yy - final)
    pk = np.flatnonzero((d[1:-1] > d[:-2]) & (d[1:-1] >= d[2:]) & (d[1:-1] > 0.05 * abs(final))) + 1
    osc = 2 * math.pi / float(np.mean(np.diff(tt[pk[:6]]))) if pk.size >= 2 else math.nan
    return StepReading(final, over, ts, osc)


def creep_drift(t: np.ndarray, y: np.ndarray, t0: float, *, t_transient: float = 0.2,
                t_end: float | None = None) -> float:
    """Creep after a step at ``t0``: mean over the last 1 s minus the mean over
    [t0 + t_transient, t0 + t_transient + 0.1 s] (seed 001: "the drift appearing after the end
    of the transient part", whose transients last some tens of ms, Fig. 16)."""
    a = (t >= t0 + t_transient) & (t < t0 + t_transient + 0.1)
    te = t[-1] if t_end is None else t_end
    b = (t > te - 1.0) & (t <= te)
    return float(np.mean(y[b]) - np.mean(y[a]))


def linear_slope(u: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope dy/du (a line with offset)."""
    A = np.column_stack([u, np.ones_like(u)])
    return float(np.linalg.lstsq(A, y, rcond=None)[0][0])


@dataclass(frozen=True)
class Quadrilateral:
    """Quadrilateral approximation of static loops (seed 001 Fig. 19, after [31]).

    Attributes
    ----------
    alpha : float
        Nominal gain: slope of the axis (tip-to-tip line) of the nominal loop.
    alpha_min, alpha_max : float
        Smallest and largest slopes of the quadrilateral sides that enclose every loop.
    w_e : float
        Multiplicative uncertainty weight (α_max − α_min)/(2 α).
    """

    alpha: float
    alpha_min: float
    alpha_max: float
    w_e: float


def quadrilateral(loops, nominal: int = 0, exclude: float = 0.1) -> Quadrilateral:
    """Enclose loops ``[(u, y), ...]`` in the quadrilateral of Fig. 19.

    Reading (the figure is not in the text): the quadrilateral has its two opposite vertices
    at the loop tips A = (u_min, y(u_min)) and B = (u_max, y(u_max)), and sides of slopes
    α_max and α_min through each tip; it encloses the loop when every chord from a tip to a
    loop point has a slope in [α_min, α_max]. Chords to points within ``exclude``·range of
    the tip are left out (there the 10 nm sensor noise dominates the slope). The nominal gain
    is the axis slope AB of loop ``nominal`` (the paper uses the Z_RV = 0 loop); the weight of
    the multiplicative uncertainty α(1 + Δ W_e), |Δ| ≤ 1, covers the radius:
    W_e = (α_max − α_min) / (2α).
    """
    lo, hi = math.inf, -math.inf
    alpha = math.nan
    for i, (u, y) in enumerate(loops):
        u = np.asarray(u, float)
        y = np.asarray(y, float)
        rng = np.ptp(u)
        tips = []
        for sel in (u <= u.min() + 0.002 * rng, u >= u.max() - 0.002 * rng):
            tips.append((float(np.mean(u[sel])), float(np.mean(y[sel]))))
        if i == nominal:
            alpha = (tips[1][1] - tips[0][1]) / (tips[1][0] - tips[0][0])
        for ua, ya in tips:
            far = np.abs(u - ua) > exclude * rng
            s = (y[far] - ya) / (u[far] - ua)
            lo, hi = min(lo, float(s.min())), max(hi, float(s.max()))
    return Quadrilateral(float(alpha), lo, hi, float((hi - lo) / (2 * alpha)))


def lockin(t: np.ndarray, y: np.ndarray, frequency: float, periods: int) -> complex:
    """Complex amplitude of ``y`` at ``frequency`` over the last ``periods`` whole periods
    (y ≈ Re(c·e^{jωt}) + offset): the measured harmonic response of Fig. 14 and 27."""
    sl = last_periods(t, frequency, periods)
    tt, yy = t[sl], y[sl] - np.mean(y[sl])
    w = 2 * np.pi * frequency
    A = np.column_stack([np.cos(w * tt), -np.sin(w * tt)])
    a, b = np.linalg.lstsq(A, yy, rcond=None)[0]
    return complex(a, b)


def d2c_zoh(sysd) -> control.StateSpace:
    """Continuous system whose ZOH discretization is ``sysd`` (matrix logarithm).

    The ARMAX models of §IV-D are discrete (5 kHz); the paper prints continuous D_YY, D_ZZ
    (Matlab's d2c, ZOH). Raises IdentificationError when a pole lies on the negative real
    axis (no real logarithm).
    """
    s = control.ss(sysd)
    a, b = np.asarray(s.A, float), np.asarray(s.B, float)
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:], big[n:, n:] = a, b, np.eye(m)
    lg = sla.logm(big)
    if np.max(np.abs(np.imag(lg))) > 1e-6 * max(1.0, np.max(np.abs(lg))):
        raise IdentificationError("d2c_zoh: a discrete pole has no real logarithm (negative real axis)")
    lg = np.real(lg) / float(s.dt)
    return control.ss(lg[:n, :n], lg[:n, n:], np.asarray(s.C, float), np.asarray(s.D, float))

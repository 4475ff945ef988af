"""Discretization of controllers for a real-time target, with the sampled loop re-checked.

Tustin (bilinear) with optional prewarping at ω_p maps
:math:`s = \\frac{\\omega_p}{\\tan(\\omega_p T/2)} \\frac{z - 1}{z + 1}` (plain Tustin when
ω_p is None: :math:`s = \\frac{2}{T}\\frac{z-1}{z+1}`), so the discrete response equals the
continuous one exactly at ω_p. ZOH is step-invariant. The loop check discretizes the plant
by ZOH (exact for a D/A converter holding the command), closes the loop with the discrete
controller and checks stability and margins on the refined grid of
:func:`piezokit.design.robust.loop_margins`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.signal as ss

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.robust import Margins, loop_margins
from piezokit.errors import ParameterError


def discretize(sys, sample_rate: float, method: str = "tustin",
               prewarp: float | None = None) -> control.StateSpace:
    """Discrete-time equivalent of a continuous system.

    Parameters
    ----------
    sys : LTI
        Continuous-time system.
    sample_rate : float
        f_s, Hz (T = 1/f_s).
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Prewarp frequency ω_p, rad/s (Tustin only), below the Nyquist frequency π f_s.

    Returns
    -------
    control.StateSpace
        With ``dt = 1/sample_rate``.
    """
    a, b, c, d = _ss.abcd(sys)
    if _ss.timebase(sys):
        raise ParameterError("sys: already discrete-time")
    fs = V.positive("sample_rate", sample_rate)
    T = 1.0 / fs
    if method == "zoh":
        if prewarp is not None:
            raise ParameterError("prewarp: only meaningful with method='tustin'")
        ad, bd, cd, dd, _ = ss.cont2discrete((a, b, c, d), T, method="zoh")
    elif method == "tustin":
        teq = T
        if prewarp is not None:
            wp = V.positive("prewarp", prewarp)
            if wp * T / 2 >= math.pi / 2:
                raise ParameterError(f"prewarp: {wp:g} rad/s is not below the Nyquist frequency "
                                     f"{math.pi * fs:g} rad/s")
            teq = 2.0 * math.tan(wp * T / 2.0) / wp
        ad, bd, cd, dd, _ = ss.cont2discrete((a, b, c, d), teq, method="bilinear")
    else:
        raise ParameterError(f"method: expected 'tustin' or 'zoh', got {method!r}")
    return _ss.make_ss(ad, bd, cd, dd, T)


@dataclass(frozen=True)
class DiscreteLoopCheck:
    """Sampled-loop verification.

    Attributes
    ----------
    controller : control.StateSpace
        Discrete controller.
    stable : bool
        Sampled closed loop (ZOH plant, discrete controller) stable.
    spectral_radius : float
        max |λ| of the sampled closed loop.
    margins : Margins or None
        Margins of the discrete SISO loop (None for MIMO loops).
    """

    controller: control.StateSpace
    stable: bool
    spectral_radius: float
    margins: Margins | None


def check_discrete_loop(G, K, sample_rate: float, method: str = "tustin",
                        prewarp: float | None = None) -> DiscreteLoopCheck:
    """Discretize K, sample G by ZOH, close u = K_d e, e = r − G_d u, and check it.

    Parameters
    ----------
    G : LTI
        Continuous plant.
    K : LTI
        Continuous controller (or already discrete with dt = 1/sample_rate).
    sample_rate : float
        Hz.
    method, prewarp
        See :func:`discretize`.
    """
    fs = V.positive("sample_rate", sample_rate)
    kd = K if _ss.timebase(K) else discretize(K, fs, method, prewarp)
    if abs(_ss.timebase(kd) - 1.0 / fs) > 1e-12 / fs:
        raise ParameterError(f"K: sample time {kd.dt} does not match 1/sample_rate")
    gd = discretize(G, fs, "zoh")
    loop = gd * kd
    p = gd.noutputs
    cl = control.feedback(loop, np.eye(p) if p > 1 else 1)
    a = np.asarray(cl.A, dtype=float)
    rho = float(np.max(np.abs(np.linalg.eigvals(a)))) if a.size else 0.0
    margins = loop_margins(loop) if p == 1 and gd.ninputs == 1 else None
    return DiscreteLoopCheck(kd, bool(rho < 1.0), rho, margins)


def discretize_design(design, sample_rate: float, method: str = "tustin",
                      prewarp: float | None = None) -> tuple[control.StateSpace, float, bool]:
    """Discretize an H∞ controller and re-close it on the ZOH-sampled generalized plant.

    Returns
    -------
    (K_d, gamma_d, stable)
        Discrete controller, verified ‖F_l(P_d, K_d)‖∞ on the unit circle (inf if unstable)
        and the stability flag.
    """
    kd = discretize(design.K, sample_rate, method, prewarp)
    pd = discretize(design.plant, sample_rate, "zoh")
    cl = _ss.lft_lower(_ss.abcd(pd), _ss.abcd(kd), design.nmeas, design.ncon)
    dt = 1.0 / sample_rate
    stable = _ss.is_stable(cl[0], dt)
    gamma = _ss.hinf_norm_abcd(*cl, dt)[0] if stable else math.inf
    return kd, float(gamma), bool(stable)

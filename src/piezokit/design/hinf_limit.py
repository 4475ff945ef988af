"""Singular H∞ problems by the Riccati route in the limit ρ → 0, every design verified.

With D12 rank-deficient (seed 000: no control weight, D12 = 0) the Riccati route needs the
penalty z_ρ = ρu, and the regularized optimum γ_ρ falls monotonically to the singular infimum
γ* as ρ → 0 — in exact arithmetic. In double precision the fixed-γ Riccati test (SLICOT SB10FD)
loses accuracy below some ρ that depends on the realization: on seed 000 x the verified norm
rises again below ρ = 3e-5 on the plant as given, but only below ρ̃ = 1e-10 on the plant
rescaled as for the LMI route (controls, measurements, states, then s/ω₀), where it reaches
0.9465 (docs/design.md). :func:`hinf_rho_sweep` therefore runs the Riccati synthesis over a
list of penalties on both realizations, closes every controller on the plant **as given**,
recomputes its norm (AB13DD with the grid cross-check) and returns the lowest verified one. The
penalty is only a device to compute a controller: the returned γ is that of the singular
problem itself, and it is an upper bound of γ*, not γ*.

Same for a rank-deficient D21 (the noise penalty μ, set equal to ρ).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from piezokit.design import _ss
from piezokit.errors import ParameterError, SynthesisError

#: ρ on the plant as given (z_ρ = ρu) and on the rescaled plant (z = ρ̃ũ, ũ the rescaled control)
RHO_GIVEN = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5)
RHO_RESCALED = (1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11)


@dataclass(frozen=True)
class SweepPoint:
    """One Riccati design of the sweep.

    Attributes
    ----------
    realization : {"given", "rescaled"}
        The plant the penalty was added to.
    rho : float
        The penalty (on u for "given", on the rescaled control ũ for "rescaled").
    gamma : float
        Verified ‖F_l(P, K)‖∞ on the plant as given (NaN when the synthesis failed).
    message : str
        Empty, or why the synthesis failed.
    """

    realization: str
    rho: float
    gamma: float
    message: str


@dataclass(frozen=True)
class RhoSweep:
    """The lowest verified design of :func:`hinf_rho_sweep` and every point tried.

    Attributes
    ----------
    design : HinfDesign
        The best design, re-expressed on the plant as given: ``K``, ``closed_loop``, ``gamma``
        (verified, no penalty), ``peak_frequency``; ``regularization`` is the penalty of that
        design in the units of its realization, ``note`` names the realization, and the
        Riccati fields (``level``, ``history``, ``gamma_regularized``) are those of the
        regularized synthesis.
    points : tuple of SweepPoint
        Every (realization, ρ) tried, in order.
    cpu_seconds : float
        Process CPU time of the sweep, s.
    """

    design: object
    points: tuple
    cpu_seconds: float


def _rescaled(a0, b0, c0, d0, nmeas, ncon):
    from piezokit.design import hinf_lmi as L
    from piezokit.design.hinf import _prescale

    a, b, c, d, _, su, sy = _prescale(a0, b0, c0, d0, nmeas, ncon)
    w0 = L.frequency_scale(a)
    return (a / w0, b / w0, c, d), w0, su, sy


def hinf_rho_sweep(P, nmeas: int, ncon: int, *, rho_given=RHO_GIVEN,
                   rho_rescaled=RHO_RESCALED, time_limit: float = 20.0) -> RhoSweep:
    """Lowest verified Riccati design of a singular problem over penalties and realizations.

    Parameters
    ----------
    P : control.StateSpace
        Continuous-time generalized plant (controls last among inputs, measurements last among
        outputs) with D12 and/or D21 rank-deficient — a well-posed P needs no penalty.
    nmeas, ncon : int
        Number of measurements and controls.
    rho_given, rho_rescaled : sequence of float
        Penalties on the plant as given and on the rescaled plant (either may be empty, not
        both); positive.
    time_limit : float
        Wall-clock budget of each Riccati bisection, s (:func:`hinf_synthesis`).

    Returns
    -------
    RhoSweep

    Raises
    ------
    ParameterError
        A penalty is not positive, both lists are empty, or P is discrete-time.
    SynthesisError
        No penalty gave a controller that stabilizes the plant as given.
    """
    from piezokit.design.hinf import _unscale_controller, hinf_synthesis

    c_start = time.process_time()
    rg = tuple(float(r) for r in rho_given)
    rr = tuple(float(r) for r in rho_rescaled)
    if not rg and not rr:
        raise ParameterError("rho_given, rho_rescaled: expected at least one penalty")
    for name, rs in (("rho_given", rg), ("rho_rescaled", rr)):
        if not all(math.isfinite(r) and r > 0 for r in rs):
            raise ParameterError(f"{name}: expected positive penalties, got {rs}")
    a0, b0, c0, d0 = _ss.abcd(P, "P")
    if _ss.timebase(P) != 0:
        raise ParameterError("P: hinf_rho_sweep is for continuous-time plants (the rescaled "
                             "realization divides by a frequency)")
    scaled, w0, su, sy = _rescaled(a0, b0, c0, d0, nmeas, ncon)
    plants = (("given", P, rg), ("rescaled", _ss.make_ss(*scaled), rr))
    points, best = [], None
    for label, plant, rhos in plants:
        for rho in rhos:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # the RegularizationWarning of every call
                    des = hinf_synthesis(plant, nmeas, ncon, regularize=rho,
                                         time_limit=time_limit)
            except SynthesisError as exc:
                points.append(SweepPoint(label, rho, math.nan, str(exc)))
                continue
            kk = _ss.abcd(des.K)
            kk = (_unscale_controller(kk, su, sy, w0) if label == "rescaled"
                  else tuple(np.ascontiguousarray(m) for m in kk))
            try:
                cl = _ss.lft_lower((a0, b0, c0, d0), kk, nmeas, ncon)
            except ParameterError as exc:
                points.append(SweepPoint(label, rho, math.nan, str(exc)))
                continue
            gamma, wpk, _ = _ss.hinf_norm_checked(*cl)
            if not math.isfinite(gamma):
                points.append(SweepPoint(label, rho, math.nan, "closed loop on P unstable"))
                continue
            points.append(SweepPoint(label, rho, float(gamma), ""))
            if best is None or gamma < best[0]:
                best = (float(gamma), float(wpk), des, kk, cl, label, rho)
    if best is None:
        raise SynthesisError("hinf_rho_sweep: no penalty gave a controller that stabilizes P; "
                             f"last: {points[-1].message}")
    gamma, wpk, des, kk, cl, label, rho = best
    design = dataclasses.replace(
        des, K=_ss.make_ss(*kk), gamma=gamma, closed_loop=_ss.make_ss(*cl), plant=P,
        peak_frequency=wpk,
        note=f"rho sweep: lowest verified gamma at rho = {rho:g} on the {label} plant"
             + (f" (rescaled: controls, measurements, states, s/{w0:g})" if label == "rescaled" else ""))
    return RhoSweep(design=design, points=tuple(points),
                    cpu_seconds=time.process_time() - c_start)

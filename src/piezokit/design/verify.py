"""Verified verdicts on a controller: the closed loop it actually makes, continuous and sampled.

A verdict printed about a design ("stable", γ) must come from the loop that is closed with the
controller that is handed to the user — the reduced one if it was reduced, the discrete one if
it was discretized — never from the synthesis intent. The checks here close that loop and
look at it:

* :func:`check_loop`: :math:`F_l(P, K)` on the generalized plant, internal stability from the
  eigenvalues of its state matrix (states of P and K), and its H∞ norm (SLICOT AB13DD; inf
  when unstable). Works for continuous and discrete P, SISO and MIMO.
* :func:`check_sampled`: the same for a controller run at ``sample_rate``: P sampled by ZOH
  (exact for a D/A converter holding the command), K discretized as it will be deployed,
  :math:`F_l(P_d, K_d)` stable iff every eigenvalue lies strictly inside the unit circle;
  for a SISO physical plant also the sampled plant loop and its margins
  (:func:`~piezokit.design.discretize.check_discrete_loop`).
* :func:`plant_loop_stable`: u = K e, e = r − G y closed on the physical plant G.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.discretize import DiscreteLoopCheck, check_discrete_loop, discretize
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class LoopCheck:
    """Verified closed loop :math:`F_l(P, K)`.

    Attributes
    ----------
    stable : bool
        Every closed-loop eigenvalue strictly inside the stability region (open left
        half-plane, or open unit disc in discrete time).
    gamma : float
        ‖F_l(P, K)‖∞ (inf when the loop is unstable).
    dt : float
        Sample time of the loop, s (0 for continuous time).
    stability_measure : float
        max Re λ (rad/s) in continuous time, the spectral radius max |λ| in discrete time.
    """

    stable: bool
    gamma: float
    dt: float
    stability_measure: float


@dataclass(frozen=True)
class SampledCheck:
    """A controller discretized for a real-time target, closed on the ZOH-sampled plant.

    Attributes
    ----------
    controller : control.StateSpace
        Discrete controller K_d (dt = 1/sample_rate).
    loop : LoopCheck
        :math:`F_l(P_d, K_d)` with P_d the ZOH-sampled generalized plant.
    plant_loop : DiscreteLoopCheck or None
        The sampled loop on the physical SISO plant (margins), when the problem has one.
    """

    controller: control.StateSpace
    loop: LoopCheck
    plant_loop: DiscreteLoopCheck | None

    @property
    def stable(self) -> bool:
        """True when the sampled generalized loop and (if checked) the plant loop are stable."""
        return self.loop.stable and (self.plant_loop is None or self.plant_loop.stable)


def _measure(a: np.ndarray, dt: float) -> float:
    if a.shape[0] == 0:
        return 0.0 if dt else -math.inf
    ev = np.linalg.eigvals(a)
    if not np.all(np.isfinite(ev)):
        return math.inf
    return float(np.max(np.abs(ev))) if dt else float(np.max(ev.real))


def _closed(p_abcd, k_abcd, nmeas: int, ncon: int, dt: float) -> LoopCheck:
    cl = _ss.lft_lower(p_abcd, k_abcd, nmeas, ncon)
    stable = _ss.is_stable(cl[0], dt)
    gamma = _ss.hinf_norm_abcd(*cl, dt)[0] if stable else math.inf
    return LoopCheck(bool(stable), float(gamma), float(dt), _measure(cl[0], dt))


def check_loop(P, K, nmeas: int, ncon: int) -> LoopCheck:
    """Close ``K`` on the generalized plant ``P`` and verify the loop.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, controls last among the inputs, measurements last among the outputs.
    K : control.StateSpace
        Controller y → u (u = K y), with the same time base as P.
    nmeas, ncon : int
        Number of measurements and controls.

    Returns
    -------
    LoopCheck
    """
    dt = _ss.timebase(P)
    if abs(_ss.timebase(K) - dt) > 1e-12 * max(dt, 1e-300):
        raise ParameterError(f"K: sample time {_ss.timebase(K):g} s differs from P's {dt:g} s")
    return _closed(_ss.abcd(P, "P"), _ss.abcd(K, "K"), nmeas, ncon, dt)


def check_sampled(P, K, nmeas: int, ncon: int, sample_rate: float, method: str = "tustin",
                  prewarp: float | None = None, plant=None) -> SampledCheck:
    """Discretize ``K``, sample ``P`` by ZOH, close the loop and verify it.

    Parameters
    ----------
    P : control.StateSpace
        Continuous generalized plant.
    K : control.StateSpace
        Continuous controller y → u.
    nmeas, ncon : int
        Number of measurements and controls.
    sample_rate : float
        Controller rate f_s, Hz.
    method, prewarp
        Discretization of K, see :func:`~piezokit.design.discretize.discretize`.
    plant : LTI, optional
        Physical SISO plant G (negative feedback u = K(r − G u)); its sampled loop and margins
        are checked too.

    Returns
    -------
    SampledCheck
    """
    fs = V.positive("sample_rate", sample_rate)
    if _ss.timebase(P):
        raise ParameterError("P: already discrete-time; nothing to sample")
    kd = discretize(K, fs, method, prewarp)
    pd = discretize(P, fs, "zoh")
    loop = _closed(_ss.abcd(pd, "P"), _ss.abcd(kd, "K"), nmeas, ncon, 1.0 / fs)
    plant_loop = None
    if plant is not None and plant.ninputs == 1 and plant.noutputs == 1:
        plant_loop = check_discrete_loop(plant, kd, fs)
    return SampledCheck(kd, loop, plant_loop)


def plant_loop_stable(G, K) -> bool:
    """True when u = K e, e = r − G u (negative feedback of G with K) is internally stable.

    Parameters
    ----------
    G : LTI
        Physical plant (p outputs, m inputs).
    K : LTI
        Controller e → u (m outputs, p inputs), same time base as G.

    Returns
    -------
    bool
    """
    p = G.noutputs
    cl = control.feedback(control.ss(G) * control.ss(K), np.eye(p) if p > 1 else 1)
    a = np.asarray(cl.A, dtype=float)
    return bool(_ss.is_stable(a.reshape(a.shape[0], a.shape[0]) if a.size else np.zeros((0, 0)),
                              _ss.timebase(G)))

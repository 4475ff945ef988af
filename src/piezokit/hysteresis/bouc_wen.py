"""Bouc-Wen hysteresis model (seed 000, Ahmad et al., IEEE Access 2021, eq 2).

.. math::

    \\dot x_h = \\Gamma \\dot v - \\Phi |\\dot v| x_h - \\Psi \\dot v |x_h|, \\qquad
    v_p = G_h v - x_h

where ``v`` is the voltage applied to the piezo (V), ``x_h`` the hysteretic state (V) and
``v_p`` the equivalent "hysteresis-free" voltage that drives the linear piezo dynamics.
The model is rate-independent: dividing by :math:`\\dot v`,
:math:`dx_h/dv = \\Gamma - \\Phi\\,\\mathrm{sgn}(\\dot v)\\,x_h - \\Psi |x_h|`, so the output
depends on the path of ``v`` only, not on its timing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.hysteresis import _bouc_wen_kernel as _k
from piezokit.hysteresis import _checks as C


@dataclass(frozen=True)
class BoucWenParams:
    """Parameters of the Bouc-Wen model of seed 000 eq 2.

    Attributes
    ----------
    gamma : float
        Γ, dimensionless; scales the hysteretic state's growth with the input.
    phi : float
        Φ, 1/V; governs the loop shape (Φ + Ψ > 0 is required for a bounded state; see
        :meth:`bound`).
    psi : float
        Ψ, 1/V; governs the loop shape.
    gain : float
        G_h, dimensionless piezoelectric coefficient (> 0).
    """

    gamma: float = 0.7091
    phi: float = 2.0476
    psi: float = 0.1949
    gain: float = 1.143

    def __post_init__(self) -> None:
        V.real("gamma", self.gamma)
        V.real("psi", self.psi)
        phi = V.real("phi", self.phi)
        V.positive("gain", self.gain)
        if phi + self.psi <= 0:
            raise V.ParameterError(
                f"phi, psi: the Bouc-Wen state is bounded only for phi + psi > 0, "
                f"got phi={phi}, psi={self.psi}"
            )

    @classmethod
    def seed000(cls) -> "BoucWenParams":
        """The set identified in seed 000 §IV-B (40 V, 10 Hz sine on a P-752.21 stage)."""
        return cls(gamma=0.7091, phi=2.0476, psi=0.1949, gain=1.143)

    def bound(self) -> float:
        """Bound of |x_h| for any input, starting from |x_h(0)| <= bound: |Γ| / (Φ + Ψ).

        On the loading branch (v̇ > 0, x_h > 0) dx_h/dv = Γ − (Φ+Ψ) x_h, on the unloading branch
        (v̇ < 0, x_h < 0) dx_h/dv = Γ + (Φ+Ψ) x_h; in the two mixed quadrants x_h moves towards
        zero. So x_h saturates at ±Γ/(Φ+Ψ).
        """
        return abs(self.gamma) / (self.phi + self.psi)

    def pack(self) -> np.ndarray:
        """Flat float64 parameter vector ``[Γ, Φ, Ψ, G_h]`` used by the kernels."""
        return np.array([self.gamma, self.phi, self.psi, self.gain], dtype=np.float64)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "gamma": self.gamma, "phi": self.phi, "psi": self.psi, "gain": self.gain}


@dataclass(frozen=True)
class BoucWenResponse:
    """Open-loop response of a Bouc-Wen model.

    Attributes
    ----------
    input : ndarray
        Input voltage v (V).
    output : ndarray
        Output G_h·v − x_h (V).
    state : ndarray
        Hysteretic state x_h at the last sample (shape (1,)).
    """

    input: np.ndarray
    output: np.ndarray
    state: np.ndarray


def simulate(params: BoucWenParams, v, state0=None) -> BoucWenResponse:
    """Response of the Bouc-Wen model to the input samples ``v``.

    Parameters
    ----------
    params : BoucWenParams
        Model parameters.
    v : array_like, shape (n,)
        Input voltage samples (V). Only their sequence matters (rate independence).
    state0 : array_like, shape (1,), optional
        Initial hysteretic state x_h (V); zero by default.

    Between samples the input is interpolated linearly and eq 2 is integrated exactly
    (closed form, see :mod:`._bouc_wen_kernel`).

    Returns
    -------
    BoucWenResponse
    """
    if not isinstance(params, BoucWenParams):
        raise V.ParameterError(f"params: expected BoucWenParams, got {type(params).__name__}")
    v = V.finite_array("v", v)
    x0 = np.zeros(1) if state0 is None else V.finite_array("state0", state0)
    if x0.shape != (1,):
        raise V.ParameterError(f"state0: expected shape (1,), got {x0.shape}")
    out = np.empty_like(v)
    xf = _k.simulate_kernel(params.pack(), v, float(x0[0]), out)
    return BoucWenResponse(input=v, output=out, state=np.array([xf]))


@dataclass(frozen=True)
class BoucWenCompensator:
    """Feedforward compensator of seed 000 eq 16, which needs no inverse model.

    .. math::  v(t) = \\frac{1}{G_h}\\big(x_h(t) + u_b(t)\\big)

    where u_b is the compensator's input (the desired hysteresis-free voltage, V), v its output
    (the voltage applied to the piezo, V) and x_h the Bouc-Wen state of eq 2 driven by v. Put
    in series with a Bouc-Wen plant of the same parameters, the plant output G_h v - x_h equals
    u_b. The loop v -> x_h -> v is algebraic in discrete time; each sample solves it as a
    scalar root (see :func:`._bouc_wen_kernel.compensator_step`). Only the inverse of G_h,
    which is strictly positive, is required, as the seed stresses.

    Attributes
    ----------
    params : BoucWenParams
        The identified plant model (seed 000 §IV-B set by default).
    """

    params: BoucWenParams = BoucWenParams()

    def __post_init__(self) -> None:
        if not isinstance(self.params, BoucWenParams):
            raise V.ParameterError(f"params: expected BoucWenParams, got {type(self.params).__name__}")

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._bouc_wen_kernel.compensator_step`.

        State ``[x_h, v_prev]``: zero hysteretic state and v_prev = u0 / G_h (the output that
        reproduces ``u0`` from a zero state).
        """
        u0 = V.real("u0", u0)
        return self.params.pack(), np.zeros(0, dtype=np.int64), np.array([0.0, u0 / self.params.gain])

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        d = self.params.to_dict()
        d.update(kind=C.kind_of(self))
        return d


def compensate(compensator: BoucWenCompensator, ub, state0=None):
    """Run the seed 000 eq 16 compensator over the desired voltages ``ub``.

    Parameters
    ----------
    compensator : BoucWenCompensator
    ub : array_like, shape (n,)
        Desired hysteresis-free voltage u_b (V).
    state0 : array_like, shape (2,), optional
        ``[x_h, v_prev]``; by default ``compensator.engine_spec(ub[0])[2]``.

    Returns
    -------
    OperatorResponse
        ``output`` is the voltage v to apply to the piezo (V).
    """
    from piezokit.hysteresis.response import OperatorResponse

    if not isinstance(compensator, BoucWenCompensator):
        raise V.ParameterError(f"compensator: expected BoucWenCompensator, got {type(compensator).__name__}")
    ub = V.finite_array("ub", ub)
    fp, ip, s0 = compensator.engine_spec(float(ub[0]))
    state = s0 if state0 is None else V.finite_array("state0", state0).copy()
    if state.shape != (2,):
        raise V.ParameterError(f"state0: expected shape (2,), got {state.shape}")
    out = np.empty_like(ub)
    _k.compensator_simulate(fp, ip, state, ub, out)
    return OperatorResponse(input=ub, output=out, state=state)

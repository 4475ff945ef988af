"""Creep: the logarithmic law and a multi-time-constant LTI creep operator.

Seed 001 §IV (Fig. 18) characterises creep as the slow drift after a step, 4 µm and 15 µm over
600 s on the compensated cantilever, and treats it as a disturbance; seed 000 §I notes it
matters only for slow, long scans. Two models are provided.

Logarithmic law (Jung and Gweon, ref [21] of seed 001), for a step applied at t = 0 and
t >= t0 > 0:

.. math::  y(t) = y_0 \\left[1 + \\gamma \\log_{10}(t / t_0)\\right].

Multi-time-constant LTI creep operator (Kuhnen and Janocha, ref [20] of seed 001):

.. math::

    y = g_0 u + \\sum_{k=1}^{K} c_k x_k, \\qquad \\tau_k \\dot x_k = u - x_k,

discretized exactly for a zero-order-held input: x_k <- a_k x_k + (1 - a_k) u_prev with
a_k = exp(-dt/tau_k). Its step response g0 + sum c_k (1 - exp(-t/tau_k)) approximates the
log law when the tau_k are log-spaced over the time span of interest and c_k >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _checks as C
from piezokit.hysteresis import _preisach_kernel as _k
from piezokit.hysteresis.response import OperatorResponse


@dataclass(frozen=True)
class LogCreepParams:
    """Logarithmic creep law y(t) = y0 (1 + gamma log10(t / t0)).

    Attributes
    ----------
    y0 : float
        Output at t = t0 after the step (output units).
    gamma : float
        Creep rate per decade of time (dimensionless fraction of y0).
    t0 : float
        Reference time after the step (s), > 0.
    """

    y0: float
    gamma: float
    t0: float = 1.0

    def __post_init__(self) -> None:
        V.real("y0", self.y0)
        V.real("gamma", self.gamma)
        V.positive("t0", self.t0)

    def response(self, t) -> np.ndarray:
        """y(t) for times t >= t0 after the step (s)."""
        t = C.signal("t", t)
        if (t < self.t0).any():
            raise ParameterError(f"t: the log law holds for t >= t0 = {self.t0} s only")
        return self.y0 * (1.0 + self.gamma * np.log10(t / self.t0))

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "y0": self.y0, "gamma": self.gamma, "t0": self.t0}


@dataclass(frozen=True, eq=False)
class CreepParams:
    """Multi-time-constant LTI creep operator y = g0 u + sum c_k x_k, tau_k x_k' = u - x_k.

    Attributes
    ----------
    gain : float
        g0, instantaneous gain (output units per input unit).
    time_constants : array_like, shape (K,)
        tau_k (s), > 0.
    weights : array_like, shape (K,)
        c_k (output units per input unit); the creep after a unit step tends to sum c_k.
    """

    gain: float
    time_constants: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        V.real("gain", self.gain)
        tau = C.vector("time_constants", self.time_constants)
        if (tau <= 0).any():
            raise ParameterError("time_constants: every tau must be > 0 s")
        c = C.vector("weights", self.weights)
        C.same_size(time_constants=tau, weights=c)
        object.__setattr__(self, "gain", float(self.gain))
        object.__setattr__(self, "time_constants", tau)
        object.__setattr__(self, "weights", c)

    @property
    def n(self) -> int:
        return int(self.time_constants.shape[0])

    def step_response(self, t) -> np.ndarray:
        """Response to a unit step at t = 0 (continuous time), t in s."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        return self.gain + np.sum(self.weights * (1.0 - np.exp(-t / self.time_constants)), axis=-1)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        fp = np.concatenate([[self.gain], self.time_constants, self.weights]).astype(np.float64)
        return fp, np.array([self.n], dtype=np.int64)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._preisach_kernel.creep_step`, at rest at ``u0``."""
        u0 = V.real("u0", u0)
        fp, ip = self.pack()
        return fp, ip, np.full(self.n + 1, u0)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "gain": self.gain, "time_constants": self.time_constants.tolist(),
                "weights": self.weights.tolist()}


def simulate(params: CreepParams, u, dt: float, state0=None) -> OperatorResponse:
    """Response of the LTI creep operator to samples ``u`` every ``dt`` seconds.

    Parameters
    ----------
    params : CreepParams
    u : array_like, shape (N,)
    dt : float
        Sample period (s).
    state0 : array_like, shape (K + 1,), optional
        Lag states then previous input; by default at rest at u[0].

    Returns
    -------
    OperatorResponse
    """
    if not isinstance(params, CreepParams):
        raise ParameterError(f"params: expected CreepParams, got {type(params).__name__}")
    u = C.signal("u", u)
    dt = V.positive("dt", dt)
    state = params.engine_spec(u[0])[2] if state0 is None else C.state_vector("state0", state0, params.n + 1)
    fp, ip = params.pack()
    out = np.empty_like(u)
    _k.creep_simulate(fp, ip, state, u, dt, out)
    return OperatorResponse(input=u, output=out, state=state)


def lag_outputs(time_constants, u, dt: float, state0=None) -> np.ndarray:
    """Unit-weight lag states ``X[i, k]`` (the creep regressor): y = g0 u + X @ c."""
    tau = C.vector("time_constants", time_constants)
    u = C.signal("u", u)
    dt = V.positive("dt", dt)
    if state0 is None:
        x0, up0 = np.full(tau.shape[0], u[0]), u[0]
    else:
        s = C.state_vector("state0", state0, tau.shape[0] + 1)
        x0, up0 = s[:-1].copy(), float(s[-1])
    out = np.empty((u.shape[0], tau.shape[0]))
    _k.lag_matrix(np.ascontiguousarray(tau), x0, up0, u, dt, out)
    return out

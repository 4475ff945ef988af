"""PID in parallel form with derivative filter and back-calculation anti-windup; feedforward +
feedback loop simulation.

.. math:: C(s) = k_p + \\frac{k_i}{s} + \\frac{k_d s}{T_f s + 1}

Discrete implementation (sample time h): backward-Euler integral and filtered derivative,

.. math::

    u_{pid} = k_p e_k + I_k + D_k, \\quad
    D_k = \\frac{T_f D_{k-1} + k_d (e_k - e_{k-1})}{T_f + h}, \\quad
    I_{k+1} = I_k + h\\,[k_i e_k + k_{aw}(\\mathrm{sat}(u_k) - u_k)]

with u_k = u_ff + u_pid (feedforward added before saturation).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class PID:
    """Parallel PID parameters.

    Attributes
    ----------
    kp : float
        Proportional gain (control unit per error unit).
    ki : float
        Integral gain, 1/s.
    kd : float
        Derivative gain, s.
    tf : float
        Derivative filter time constant T_f, s (> 0 when kd ≠ 0).
    u_min, u_max : float
        Actuator limits (e.g. ±100 V); ±inf for none.
    kaw : float
        Back-calculation anti-windup gain, 1/s (0 disables; 1/T_t with T_t ≈ √(T_i T_d) is
        typical).
    """

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    tf: float = 0.0
    u_min: float = -np.inf
    u_max: float = np.inf
    kaw: float = 0.0

    def __post_init__(self) -> None:
        V.real("kp", self.kp)
        V.real("ki", self.ki)
        V.real("kd", self.kd)
        V.nonnegative("tf", self.tf)
        V.nonnegative("kaw", self.kaw)
        if self.kd != 0 and self.tf <= 0:
            raise ParameterError("tf: a derivative term needs a filter time constant tf > 0")
        if not self.u_min < self.u_max:
            raise ParameterError(f"u_min, u_max: expected u_min < u_max, got {self.u_min}, {self.u_max}")

    def to_ss(self) -> control.StateSpace:
        """Linear (unsaturated) continuous controller C(s) as a StateSpace."""
        s = control.tf("s")
        c = control.tf([self.kp], [1.0])
        if self.ki:
            c = c + self.ki / s
        if self.kd:
            c = c + self.kd * s / (self.tf * s + 1)
        return control.ss(c)


@dataclass(frozen=True)
class LoopResult:
    """Closed-loop simulation.

    Attributes
    ----------
    time : ndarray
        s.
    reference, output, control, feedforward : ndarray
        r, y, saturated u and the feedforward part u_ff.
    saturated_fraction : float
        Fraction of samples at a limit.
    """

    time: np.ndarray
    reference: np.ndarray
    output: np.ndarray
    control: np.ndarray
    feedforward: np.ndarray
    saturated_fraction: float


def simulate_loop(plant, pid: PID, reference, sample_time: float, *, feedforward=None) -> LoopResult:
    """Sampled feedforward + PID loop on a ZOH-discretized SISO plant.

    Parameters
    ----------
    plant : LTI
        Continuous SISO plant.
    pid : PID
    reference : array_like
        r at the samples.
    sample_time : float
        h, s.
    feedforward : float, LTI or None
        u_ff = F r: a static gain (e.g. 1/plant DC gain) or a continuous LTI filter
        (discretized by Tustin).
    """
    from piezokit.design.discretize import discretize

    r = V.finite_array("reference", reference)
    h = V.positive("sample_time", sample_time)
    g = control.ss(plant) if not isinstance(plant, control.StateSpace) else plant
    if g.ninputs != 1 or g.noutputs != 1:
        raise ParameterError("plant: expected a SISO system")
    gd = discretize(g, 1.0 / h, "zoh")
    a, b, c, d = _ss.abcd(gd)
    if abs(d[0, 0]) > 0:
        raise ParameterError("plant: expected a strictly proper plant (the sampled loop would "
                             "be algebraic)")
    if isinstance(feedforward, (int, float)) and not isinstance(feedforward, bool):
        uff = float(feedforward) * r
    elif feedforward is None:
        uff = np.zeros_like(r)
    else:
        fd = discretize(feedforward, 1.0 / h, "tustin")
        uff = np.asarray(control.forced_response(fd, np.arange(r.size) * h, r).outputs).reshape(-1)
    x = np.zeros(a.shape[0])
    y = np.zeros_like(r)
    u = np.zeros_like(r)
    integ = 0.0
    deriv = 0.0
    e_prev = 0.0
    nsat = 0
    for k in range(r.size):
        yk = float(c[0] @ x)
        e = r[k] - yk
        if pid.kd:
            deriv = (pid.tf * deriv + pid.kd * (e - e_prev)) / (pid.tf + h)
        v = uff[k] + pid.kp * e + integ + deriv
        us = min(max(v, pid.u_min), pid.u_max)
        nsat += us != v
        integ += h * (pid.ki * e + pid.kaw * (us - v))
        e_prev = e
        u[k] = us
        y[k] = yk
        x = a @ x + b[:, 0] * us
    return LoopResult(np.arange(r.size) * h, r, y, u, uff, nsat / r.size)

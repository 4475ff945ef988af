"""Stick-slip slider driven by a piezo tip through LuGre friction.

The slider of a piezoelectric stick-slip actuator (seed 002, Oubellil et al. 2019, §4.1 and
Fig 18: PE dynamics → friction force F_f → slider) is a mass m carried by the friction between
it and the piezo tip. The friction is the LuGre model (Canudas de Wit et al., IEEE TAC 1995),
the usual choice for presliding (bristle) and sliding regimes:

.. math::

    v_r = \\dot x_p - v_s, \\quad
    g(v_r) = F_c + (F_s - F_c)\\, e^{-(v_r / v_s^*)^2}, \\quad
    \\dot z = v_r - \\sigma_0 \\frac{|v_r|}{g(v_r)} z,

    F_f = \\sigma_0 z + \\sigma_1 \\dot z + \\sigma_2 v_r, \\qquad
    m \\dot v_s = F_f - F_{load}, \\qquad \\dot x_s = v_s.

With a slow tip ramp the slider sticks (presliding: it follows the tip through the bristle
stiffness σ0); with a fast tip retraction the friction saturates near F_c and the slider
slips, keeping most of its displacement: the sawtooth drive makes it step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.dynamics import _friction_kernel as _k


@dataclass(frozen=True)
class LuGreParams:
    """LuGre friction and slider parameters (SI units).

    Attributes
    ----------
    mass : float
        Slider mass m (kg, > 0).
    sigma0 : float
        Bristle stiffness σ0 (N/m, > 0).
    sigma1 : float
        Bristle damping σ1 (N·s/m, >= 0).
    sigma2 : float
        Viscous friction σ2 (N·s/m, >= 0).
    coulomb : float
        Coulomb friction F_c (N, > 0).
    static : float
        Static (stiction) friction F_s (N, >= F_c).
    stribeck_velocity : float
        Stribeck velocity v_s* (m/s, > 0).
    load : float
        Constant external load F_load on the slider (N).
    """

    mass: float = 0.02
    sigma0: float = 2.0e5
    sigma1: float = 60.0
    sigma2: float = 0.4
    coulomb: float = 0.12
    static: float = 0.15
    stribeck_velocity: float = 1e-3
    load: float = 0.0

    def __post_init__(self) -> None:
        V.positive("mass", self.mass)
        V.positive("sigma0", self.sigma0)
        V.nonnegative("sigma1", self.sigma1)
        V.nonnegative("sigma2", self.sigma2)
        fc = V.positive("coulomb", self.coulomb)
        fs = V.positive("static", self.static)
        if fs < fc:
            raise V.ParameterError(f"static: expected static friction >= coulomb friction {fc}, got {fs}")
        V.positive("stribeck_velocity", self.stribeck_velocity)
        V.real("load", self.load)

    def pack(self) -> np.ndarray:
        """Kernel parameter vector ``[m, σ0, σ1, σ2, Fc, Fs, vs, F_load]``."""
        return np.array([self.mass, self.sigma0, self.sigma1, self.sigma2, self.coulomb, self.static,
                         self.stribeck_velocity, self.load], dtype=np.float64)

    def substeps(self, dt: float, max_tip_speed: float) -> int:
        """RK4 sub-steps per plant step ``dt`` that keep the bristle and mass dynamics resolved.

        The stiffest rates are σ0 |v_r| / F_c (bristle, at the largest relative speed) and
        sqrt(σ0/m) (presliding oscillation); each sub-step is kept to 0.5/rate.
        """
        dt = V.positive("dt", dt)
        vmax = V.nonnegative("max_tip_speed", max_tip_speed)
        rate = max(self.sigma0 * vmax / self.coulomb, np.sqrt(self.sigma0 / self.mass),
                   (self.sigma1 + self.sigma2) / self.mass)
        return max(1, int(np.ceil(dt * rate / 0.5)))


@dataclass(frozen=True)
class SliderResponse:
    """Open-loop slider response: tip positions ``tip`` (m), slider positions ``slider`` (m),
    final ``state`` [x_s, v_s, z]."""

    tip: np.ndarray
    slider: np.ndarray
    state: np.ndarray


def simulate_slider(params: LuGreParams, tip, dt: float, *, substeps: int | None = None,
                    state0=None) -> SliderResponse:
    """Slider position for the tip positions ``tip`` (m) sampled every ``dt`` (s).

    ``substeps`` defaults to :meth:`LuGreParams.substeps` for the largest tip speed of the record.
    """
    if not isinstance(params, LuGreParams):
        raise V.ParameterError(f"params: expected LuGreParams, got {type(params).__name__}")
    xp = V.finite_array("tip", tip, min_len=2)
    dt = V.positive("dt", dt)
    if substeps is None:
        substeps = params.substeps(dt, float(np.abs(np.diff(xp)).max() / dt))
    nsub = V.integer("substeps", substeps, minimum=1)
    x = np.zeros(3) if state0 is None else V.finite_array("state0", state0).copy()
    if x.shape != (3,):
        raise V.ParameterError(f"state0: expected shape (3,), got {x.shape}")
    out = np.empty_like(xp)
    _k.simulate_kernel(params.pack(), xp, dt, nsub, x, out)
    return SliderResponse(tip=xp, slider=out, state=x)

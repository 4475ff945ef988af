"""Linear building blocks of piezo positioners, as python-control state-space systems.

Every factory returns a :class:`control.StateSpace` (continuous time) whose states are those of
the paper's equations, so that matrices can be compared line by line with seed 000 eq 1–15.
Frequencies are in rad/s; use :func:`hz` to convert a value the paper gives in Hz.
"""

from __future__ import annotations

import math

import control
import numpy as np

from piezokit import _validate as V


def hz(f: float) -> float:
    """Convert a frequency in Hz to rad/s (2πf)."""
    return 2.0 * math.pi * V.real("f", f)


def first_order_lag(gain: float, bandwidth: float, *, name: str = "lag",
                    input: str = "u", output: str = "y") -> control.StateSpace:
    """First-order lag, the amplifier and sensor model of seed 000 eq 1, 4, 9, 14.

    .. math:: \\dot x = -\\omega x + G \\omega u, \\qquad y = x

    Parameters
    ----------
    gain : float
        Static gain G (output unit per input unit, e.g. V/V for an amplifier, V/m for a sensor).
    bandwidth : float
        Corner frequency ω (rad/s, > 0).
    """
    g = V.real("gain", gain)
    w = V.positive("bandwidth", bandwidth)
    return control.ss([[-w]], [[g * w]], [[1.0]], [[0.0]], name=name,
                      inputs=[input], outputs=[output], states=[f"{name}_x"])


def second_order(gain: float, omega_n: float, zeta: float, *, name: str = "mode",
                 input: str = "u", output: str = "y") -> control.StateSpace:
    """Second-order piezo mode of seed 000 eq 3 and eq 10.

    .. math::

        \\dot x_1 = x_2, \\quad
        \\dot x_2 = -\\omega_n^2 x_1 - 2\\zeta\\omega_n x_2 + G\\omega_n^2 u, \\quad y = x_1

    Parameters
    ----------
    gain : float
        Static gain G (e.g. m/V).
    omega_n : float
        Natural frequency ω_n (rad/s, > 0).
    zeta : float
        Damping ratio ζ (>= 0).
    """
    g = V.real("gain", gain)
    w = V.positive("omega_n", omega_n)
    z = V.nonnegative("zeta", zeta)
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    b = np.array([[0.0], [g * w * w]])
    c = np.array([[1.0, 0.0]])
    return control.ss(a, b, c, [[0.0]], name=name, inputs=[input], outputs=[output],
                      states=[f"{name}_pos", f"{name}_vel"])


def high_pass(gain: float, bandwidth: float, *, name: str = "hp",
              input: str = "u", output: str = "y") -> control.StateSpace:
    """First-order high-pass filter G·s/(s + ω).

    .. math:: \\dot x = -\\omega x + u, \\qquad y = -G\\omega x + G u

    This is the cross-coupling model the text of seed 000 §II-B describes ("the commonly used
    high-pass filter"); the extracted eq 5–8 print ``+G ω x``, which gives the lead-lag
    G (s + 2ω)/(s + ω) instead. :func:`coupling_eq5` builds that literal reading.
    """
    g = V.real("gain", gain)
    w = V.positive("bandwidth", bandwidth)
    return control.ss([[-w]], [[1.0]], [[-g * w]], [[g]], name=name,
                      inputs=[input], outputs=[output], states=[f"{name}_x"])


def coupling_eq5(gain: float, bandwidth: float, *, name: str = "cc",
                 input: str = "u", output: str = "y") -> control.StateSpace:
    """Cross-coupling exactly as printed in seed 000 eq 5–8.

    .. math:: \\dot x = -\\omega x + u, \\qquad y = G\\omega x + G u

    i.e. G (s + 2ω)/(s + ω): gain 2G at DC and G at high frequency.
    """
    g = V.real("gain", gain)
    w = V.positive("bandwidth", bandwidth)
    return control.ss([[-w]], [[1.0]], [[g * w]], [[g]], name=name,
                      inputs=[input], outputs=[output], states=[f"{name}_x"])


def static_gain(gain: float, *, name: str = "gain", input: str = "u",
                output: str = "y") -> control.StateSpace:
    """Static gain y = G u as a zero-state system."""
    g = V.real("gain", gain)
    return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[g]], name=name,
                      inputs=[input], outputs=[output])

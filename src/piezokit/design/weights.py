"""Weighting functions for H∞ loop shaping.

Seed 000 (Ahmad et al., IEEE Access 2021) eq 18–23 give two first-order weights in state-space
form, parameterized in dB and kHz:

* error (sensitivity) weight, eq 18–20:

  .. math:: \\dot z = -\\omega\\epsilon z + v, \\quad
            y = \\omega(1 - \\epsilon/N) z + v/N
            \\;\\Longleftrightarrow\\;
            W_e(s) = \\frac{s/N + \\omega}{s + \\omega\\epsilon}

  so :math:`1/W_e` is ε at low frequency ("maximum attenuation", −75 dB), crosses 0 dB near ω
  and tends to N at high frequency ("maximum amplification", 6 dB);

* output (complementary-sensitivity) weight, eq 21–23:

  .. math:: \\dot z = -(\\omega/\\epsilon) z + v/\\epsilon, \\quad
            y = \\omega(1/N - 1/\\epsilon) z + v/\\epsilon
            \\;\\Longleftrightarrow\\;
            W_t(s) = \\frac{s + \\omega/N}{\\epsilon s + \\omega}

  so :math:`1/W_t` is N at low frequency (3.5 dB) and ε at high frequency (−45 dB).

Both transfer functions follow from the printed state-space equations by direct elimination
(checked numerically in the tests). Two readings of the paper are left open and are parameters
here: ``frequency_unit`` (the paper writes "1 kHz"; ``"Hz"`` gives ω = 2π·1000 rad/s,
``"rad/s"`` takes the number literally as the printed equations would in a script) and
``db`` (``"amplitude"``: x_lin = 10^(x/20), the usual reading; ``"power"``: 10^(x/10)).
"""

from __future__ import annotations

import math

import control
import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError

_FREQ_UNITS = {"Hz": 2.0 * math.pi, "rad/s": 1.0}
_DB_READINGS = {"amplitude": 20.0, "power": 10.0}


def from_db(value_db: float, db: str = "amplitude") -> float:
    """Linear gain of a value in dB: 10^(x/20) (``"amplitude"``) or 10^(x/10) (``"power"``)."""
    if db not in _DB_READINGS:
        raise ParameterError(f"db: expected one of {sorted(_DB_READINGS)}, got {db!r}")
    return 10.0 ** (V.real("value_db", value_db) / _DB_READINGS[db])


def to_rad_s(value: float, frequency_unit: str = "Hz") -> float:
    """Frequency in rad/s of ``value`` given in ``frequency_unit`` (``"Hz"`` or ``"rad/s"``)."""
    if frequency_unit not in _FREQ_UNITS:
        raise ParameterError(f"frequency_unit: expected one of {sorted(_FREQ_UNITS)}, "
                             f"got {frequency_unit!r}")
    return V.positive("frequency", value) * _FREQ_UNITS[frequency_unit]


def error_weight(eps_db: float, bandwidth: float, n_db: float, *, frequency_unit: str = "Hz",
                 db: str = "amplitude", name: str = "We") -> control.StateSpace:
    """Sensitivity weight of seed 000 eq 18–20, :math:`W_e = (s/N + ω)/(s + ωε)`.

    Parameters
    ----------
    eps_db : float
        ε, the low-frequency level of 1/W_e (dB; −75 in the paper). Must be below ``n_db``.
    bandwidth : float
        ω, in ``frequency_unit`` (1000 for "1 kHz").
    n_db : float
        N, the high-frequency level of 1/W_e (dB; 6 in the paper).
    frequency_unit : {"Hz", "rad/s"}
        How to read ``bandwidth``.
    db : {"amplitude", "power"}
        How to read the dB values.

    Returns
    -------
    control.StateSpace
        One state, realization exactly as printed in eq 18.

    Raises
    ------
    ParameterError
        If ε ≥ N: 1/W_e must rise from its low-frequency attenuation to its high-frequency
        amplification, otherwise it does not bound a sensitivity function.
    """
    if V.real("eps_db", eps_db) >= V.real("n_db", n_db):
        raise ParameterError(f"eps_db: the low-frequency level of 1/We ({eps_db} dB) must be below "
                             f"its high-frequency level n_db ({n_db} dB)")
    eps = from_db(eps_db, db)
    nn = from_db(n_db, db)
    w = to_rad_s(bandwidth, frequency_unit)
    return control.ss([[-w * eps]], [[1.0]], [[w * (1.0 - eps / nn)]], [[1.0 / nn]],
                      name=name, inputs=["v"], outputs=["y"], states=[f"{name}_z"])


def output_weight(n_db: float, bandwidth: float, eps_db: float, *, frequency_unit: str = "Hz",
                  db: str = "amplitude", name: str = "Wt") -> control.StateSpace:
    """Complementary-sensitivity weight of seed 000 eq 21–23, :math:`W_t = (s + ω/N)/(εs + ω)`.

    Parameters
    ----------
    n_db : float
        N, the low-frequency level of 1/W_t (dB; 3.5 in the paper). Must be above ``eps_db``.
    bandwidth : float
        ω, in ``frequency_unit`` (2000 for "2 kHz").
    eps_db : float
        ε, the high-frequency level of 1/W_t (dB; −45 in the paper).
    frequency_unit : {"Hz", "rad/s"}
        How to read ``bandwidth``.
    db : {"amplitude", "power"}
        How to read the dB values.

    Returns
    -------
    control.StateSpace
        One state, realization exactly as printed in eq 21.

    Raises
    ------
    ParameterError
        If N ≤ ε (1/W_t must fall from N to the high-frequency attenuation ε).
    """
    if V.real("n_db", n_db) <= V.real("eps_db", eps_db):
        raise ParameterError(f"n_db: the low-frequency level of 1/Wt ({n_db} dB) must be above "
                             f"its high-frequency level eps_db ({eps_db} dB)")
    eps = from_db(eps_db, db)
    nn = from_db(n_db, db)
    w = to_rad_s(bandwidth, frequency_unit)
    return control.ss([[-w / eps]], [[1.0 / eps]], [[w * (1.0 / nn - 1.0 / eps)]], [[1.0 / eps]],
                      name=name, inputs=["v"], outputs=["y"], states=[f"{name}_z"])


def makeweight(dc_gain: float, crossover: float, hf_gain: float, *,
               name: str = "W") -> control.StateSpace:
    """First-order weight with given DC gain, 0 dB crossover and high-frequency gain.

    .. math:: W(s) = \\frac{g_\\infty s + g_0 b}{s + b}, \\qquad
              b = \\omega_c \\sqrt{\\frac{1 - g_\\infty^2}{g_0^2 - 1}}

    so that :math:`|W(0)| = g_0`, :math:`|W(j\\omega_c)| = 1`, :math:`|W(j\\infty)| = g_\\infty`
    (MATLAB's ``makeweight`` for first order).

    Parameters
    ----------
    dc_gain : float
        g_0 > 0 (linear, not dB).
    crossover : float
        ω_c > 0, rad/s.
    hf_gain : float
        g_∞ > 0 (linear). Exactly one of g_0, g_∞ must be above 1.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    ParameterError
        If both gains lie on the same side of 1 (no 0 dB crossing exists).
    """
    g0 = V.positive("dc_gain", dc_gain)
    wc = V.positive("crossover", crossover)
    gi = V.positive("hf_gain", hf_gain)
    if (g0 - 1.0) * (gi - 1.0) >= 0:
        raise ParameterError(f"dc_gain, hf_gain: a weight crossing 0 dB needs one gain above 1 and "
                             f"one below, got dc_gain={g0}, hf_gain={gi}")
    b = wc * math.sqrt((1.0 - gi * gi) / (g0 * g0 - 1.0))
    # W = gi + (g0 b - gi b)/(s + b)
    return control.ss([[-b]], [[1.0]], [[(g0 - gi) * b]], [[gi]], name=name,
                      inputs=["v"], outputs=["y"], states=[f"{name}_z"])


def weight_gains(w, omega: np.ndarray | None = None) -> tuple[float, float]:
    """Low- and high-frequency magnitude of a SISO weight (|W(j·1e-8)| and |W(j·1e12)|)."""
    if omega is None:
        omega = np.array([1e-8, 1e12])
    resp = control.frequency_response(w, omega)
    mag = np.abs(np.asarray(resp.frdata)).reshape(-1)
    return float(mag[0]), float(mag[-1])

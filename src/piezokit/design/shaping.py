"""Input shaping: ZV, ZVD and the m-impulse binomial shaper of seed 001 eq 5.

For a mode (ω_n, ξ) let :math:`\\beta = e^{-\\xi\\pi/\\sqrt{1-\\xi^2}}` and the half damped
period :math:`T_d = \\pi / (\\omega_n\\sqrt{1-\\xi^2})`. Seed 001 eq 5 (Rakotondrabe et al.
2011) gives m impulses at :math:`t_i = (i-1) T_d` with amplitudes

.. math:: A_i = \\frac{a_i}{(1 + \\beta)^{m-1}}, \\qquad a_i = \\binom{m-1}{i-1}\\beta^{i-1}

(a_i the monomials of :math:`(1+\\beta)^{m-1}`, :math:`a_1 = 1`, :math:`a_m = \\beta^{m-1}`).
m = 2 is the ZV shaper, m = 3 the ZVD shaper; the paper uses m = 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class Shaper:
    """Impulse sequence ∑ A_i δ(t − t_i).

    Attributes
    ----------
    amplitudes : ndarray
        A_i (sum to 1).
    times : ndarray
        t_i, s, increasing, t_1 = 0.
    """

    amplitudes: np.ndarray
    times: np.ndarray

    def __post_init__(self) -> None:
        a = V.finite_array("amplitudes", self.amplitudes)
        t = V.finite_array("times", self.times)
        if a.shape != t.shape:
            raise ParameterError(f"amplitudes, times: shapes differ ({a.shape} vs {t.shape})")
        if np.any(np.diff(t) < 0):
            raise ParameterError("times: expected non-decreasing impulse times")

    @property
    def duration(self) -> float:
        """Time of the last impulse, s (the delay the shaper adds)."""
        return float(self.times[-1])

    def on_grid(self, sample_time: float) -> "Shaper":
        """The shaper with impulse times rounded to the sample grid k·T (amplitudes merged)."""
        ts = V.positive("sample_time", sample_time)
        k = np.round(self.times / ts).astype(int)
        uniq = np.unique(k)
        amps = np.array([self.amplitudes[k == u].sum() for u in uniq])
        return Shaper(amps, uniq * ts)

    def apply(self, r, sample_time: float) -> np.ndarray:
        """Shaped command: r convolved with the impulses (times rounded to the grid)."""
        r = V.finite_array("r", r)
        g = self.on_grid(sample_time)
        out = np.zeros_like(r)
        for a, t in zip(g.amplitudes, g.times):
            k = int(round(t / sample_time))
            if k < r.size:
                out[k:] += a * r[: r.size - k]
        return out


def binomial_shaper(omega_n: float, zeta: float, m: int) -> Shaper:
    """m-impulse shaper of seed 001 eq 5 (m = 2: ZV, m = 3: ZVD).

    Parameters
    ----------
    omega_n : float
        Natural frequency, rad/s.
    zeta : float
        Damping ratio in [0, 1).
    m : int
        Number of impulses (≥ 2).
    """
    w = V.positive("omega_n", omega_n)
    z = V.real("zeta", zeta)
    if not 0 <= z < 1:
        raise ParameterError(f"zeta: expected 0 <= zeta < 1, got {z}")
    m = V.integer("m", m, minimum=2)
    beta = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    td = math.pi / (w * math.sqrt(1 - z * z))
    a = np.array([math.comb(m - 1, i) * beta**i for i in range(m)])
    return Shaper(a / (1 + beta) ** (m - 1), td * np.arange(m))


def zv_shaper(omega_n: float, zeta: float) -> Shaper:
    """Zero-vibration shaper: A = [1, β]/(1 + β) at [0, T_d]."""
    return binomial_shaper(omega_n, zeta, 2)


def zvd_shaper(omega_n: float, zeta: float) -> Shaper:
    """Zero-vibration-derivative shaper: A = [1, 2β, β²]/(1 + β)² at [0, T_d, 2T_d]."""
    return binomial_shaper(omega_n, zeta, 3)


def residual_vibration(shaper: Shaper, omega_n: float, zeta: float) -> float:
    """Residual vibration ratio V of a shaped impulse on the mode (ω_n, ξ).

    .. math:: V = e^{-\\xi\\omega_n t_m}\\left|\\sum_i A_i e^{\\xi\\omega_n t_i}
              e^{j\\omega_d t_i}\\right|, \\quad \\omega_d = \\omega_n\\sqrt{1 - \\xi^2}

    (1 for a single unit impulse, 0 for perfect cancellation).
    """
    w = V.positive("omega_n", omega_n)
    z = V.nonnegative("zeta", zeta)
    wd = w * math.sqrt(max(1 - z * z, 0.0))
    t = shaper.times
    s = np.sum(shaper.amplitudes * np.exp(z * w * (t - t[-1])) * np.exp(1j * wd * t))
    return float(abs(s))


def sensitivity_curve(shaper: Shaper, omega_n: float, zeta: float,
                      ratios: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Residual vibration versus frequency error: V(r·ω_n, ξ) for r in ``ratios``.

    Returns
    -------
    (ratios, V)
        Default ratios 0.5 … 1.5 (201 points).
    """
    r = np.linspace(0.5, 1.5, 201) if ratios is None else V.finite_array("ratios", ratios)
    return r, np.array([residual_vibration(shaper, x * omega_n, zeta) for x in r])

"""Frequency-response estimation (Welch / CSD) and rational fitting of multi-resonance data.

Seed 002 §3.1.1 (Oubellil et al. 2019) identifies the presliding dynamics of the stick-slip
X axis from PRBS data and finds resonances at 2061, 3652 and 6761 Hz. Here:

* :func:`estimate_frf`: H1 estimate :math:`\\hat H = S_{uy} / S_{uu}` with Welch averaging and
  the coherence :math:`\\gamma^2 = |S_{uy}|^2 / (S_{uu} S_{yy})`;
* :func:`fit_rational`: continuous-time :math:`H(s) = N(s)/D(s)` by Sanathanan-Koerner
  iterations (linear least squares on :math:`N - H D` weighted by :math:`1/|D_{k-1}|`), with
  frequencies normalized by the largest one for conditioning; the resonances are read from
  the poles.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.signal as sig

from piezokit import _validate as V
from piezokit.errors import IdentificationError, ParameterError


@dataclass(frozen=True)
class FrequencyResponse:
    """Estimated frequency response.

    Attributes
    ----------
    frequency : ndarray
        Hz.
    response : ndarray
        Complex H(j2πf).
    coherence : ndarray
        γ² in [0, 1].
    """

    frequency: np.ndarray
    response: np.ndarray
    coherence: np.ndarray


def estimate_frf(u, y, sample_rate: float, nperseg: int = 4096) -> FrequencyResponse:
    """H1 frequency-response estimate from input/output records (Welch, Hann window, 50 %).

    Parameters
    ----------
    u, y : array_like
        Input and output samples.
    sample_rate : float
        Hz.
    nperseg : int
        Segment length (frequency resolution f_s / nperseg).
    """
    u = V.finite_array("u", u, min_len=16)
    y = V.finite_array("y", y, min_len=16)
    V.same_length(u=u, y=y)
    fs = V.positive("sample_rate", sample_rate)
    nper = min(V.integer("nperseg", nperseg, minimum=16), u.size)
    f, puu = sig.welch(u, fs, nperseg=nper)
    _, pyy = sig.welch(y, fs, nperseg=nper)
    _, puy = sig.csd(u, y, fs, nperseg=nper)
    if np.any(puu[1:] <= 0):
        raise IdentificationError("estimate_frf: the input has no power at some frequencies")
    h = puy / np.where(puu > 0, puu, 1.0)
    coh = np.abs(puy) ** 2 / np.where(puu * pyy > 0, puu * pyy, 1.0)
    return FrequencyResponse(f[1:], h[1:], coh[1:])


@dataclass(frozen=True)
class RationalFit:
    """Rational model of a frequency response.

    Attributes
    ----------
    system : control.TransferFunction
        Continuous-time fit.
    poles : ndarray
        Poles, rad/s.
    resonances_hz : ndarray
        |p|/2π of the poles with positive imaginary part and ξ < 0.3, increasing.
    fit_percent : float
        100·(1 − ‖H − Ĥ‖/‖H − mean H‖) over the fitted points.
    """

    system: control.TransferFunction
    poles: np.ndarray
    resonances_hz: np.ndarray
    fit_percent: float


def fit_rational(frequency, response, n_poles: int, n_zeros: int | None = None, *,
                 weight=None, iterations: int = 30) -> RationalFit:
    """Fit H(s) = N(s)/D(s) (D monic of degree ``n_poles``) to samples H(j2πf).

    Parameters
    ----------
    frequency : array_like
        Hz (> 0).
    response : array_like
        Complex samples.
    n_poles : int
        Denominator degree (2 per resonance).
    n_zeros : int, optional
        Numerator degree (default n_poles − 1).
    weight : array_like, optional
        Per-sample weights (e.g. coherence).
    iterations : int
        Sanathanan-Koerner iterations.
    """
    f = V.finite_array("frequency", frequency, min_len=4)
    h = np.asarray(response, dtype=complex)
    if h.shape != f.shape:
        raise ParameterError(f"response: expected shape {f.shape}, got {h.shape}")
    if np.any(f <= 0):
        raise ParameterError("frequency: expected positive frequencies")
    npol = V.integer("n_poles", n_poles, minimum=1)
    nz = npol - 1 if n_zeros is None else V.integer("n_zeros", n_zeros, minimum=0)
    if nz > npol:
        raise ParameterError("n_zeros: expected n_zeros <= n_poles (proper model)")
    if 2 * f.size < npol + nz + 1:
        raise IdentificationError("fit_rational: too few frequency points for the model order")
    wts = np.ones_like(f) if weight is None else V.finite_array("weight", weight)
    w0 = 2 * np.pi * f.max()
    s = 1j * 2 * np.pi * f / w0
    vn = np.vander(s, nz + 1, increasing=True)          # N = sum b_k s^k
    vd = np.vander(s, npol, increasing=True)            # D = s^npol + sum a_k s^k
    dprev = np.ones_like(s)
    for _ in range(V.integer("iterations", iterations, minimum=1)):
        wk = wts / np.abs(dprev)
        m = np.hstack([vn, -h[:, None] * vd]) * wk[:, None]
        rhs = h * s**npol * wk
        mr = np.vstack([m.real, m.imag])
        rr = np.concatenate([rhs.real, rhs.imag])
        x, *_ = np.linalg.lstsq(mr, rr, rcond=None)
        b = x[: nz + 1]
        a = x[nz + 1:]
        dnew = vd @ a + s**npol
        if np.allclose(dnew, dprev, rtol=1e-10):
            dprev = dnew
            break
        dprev = dnew
    # back to physical s = w0·s_n: multiply N and D by w0^npol (D stays monic)
    den_full = np.concatenate([[1.0], (a * w0 ** (npol - np.arange(npol)))[::-1]])
    num_full = (b * w0 ** (npol - np.arange(nz + 1)))[::-1]
    sys = control.tf(num_full, den_full)
    poles = np.roots(den_full)
    hfit = np.polyval(num_full, 1j * 2 * np.pi * f) / np.polyval(den_full, 1j * 2 * np.pi * f)
    den_fit = np.linalg.norm(h - h.mean())
    fitp = float(100 * (1 - np.linalg.norm(h - hfit) / den_fit)) if den_fit > 0 else 0.0
    pw = np.abs(poles)
    zeta = -poles.real / np.where(pw > 0, pw, 1.0)
    res = np.sort(pw[(poles.imag > 0) & (zeta < 0.3)] / (2 * np.pi))
    return RationalFit(sys, poles, res, fitp)

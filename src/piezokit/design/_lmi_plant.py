"""Plant-side helpers of the LMI route (:mod:`piezokit.design.hinf_lmi`): size checks, the D22
loop, frequency scaling and balanced coordinates of the plant, timing."""

from __future__ import annotations

import math
import time

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError, SynthesisError


def _sym(e):
    return (e + e.T) / 2


def remove_d22(kk, d22):
    """Controller for the plant with D22 from one designed with D22 = 0: K = K̃(I + D22 K̃)⁻¹.

    Parameters
    ----------
    kk : tuple of ndarray
        (A_K, B_K, C_K, D_K) of K̃ (u = K̃ ỹ, ỹ = y − D22 u).
    d22 : ndarray
        Plant feedthrough from the controls to the measurements.

    Returns
    -------
    tuple of ndarray
        (A_K, B_K, C_K, D_K) of K.

    Raises
    ------
    SynthesisError
        I + D_K D22 is singular (the loop would be ill-posed).
    """
    ak, bk, ck, dk = kk
    if not np.any(d22):
        return kk
    mm = np.eye(dk.shape[0]) + dk @ d22
    if np.linalg.cond(mm) > 1e12:
        raise SynthesisError("LMI controller: I + D_K D22 is singular (ill-posed loop)")
    q = np.linalg.inv(mm)
    return (ak - bk @ d22 @ q @ ck, bk - bk @ d22 @ q @ dk, q @ ck, q @ dk)


def lmi_sizes(b, c, nmeas, ncon) -> tuple[int, int]:
    """Check nmeas / ncon against P's size (no rank condition): return them as ints."""
    nmeas = V.integer("nmeas", nmeas, minimum=1)
    ncon = V.integer("ncon", ncon, minimum=1)
    if ncon >= b.shape[1]:
        raise ParameterError(f"ncon: {ncon} controls leave no exogenous input in P with "
                             f"{b.shape[1]} inputs")
    if nmeas >= c.shape[0]:
        raise ParameterError(f"nmeas: {nmeas} measurements leave no performance output in P "
                             f"with {c.shape[0]} outputs")
    return nmeas, ncon


def frequency_scale(a: np.ndarray) -> float:
    """ω₀ (a power of 2): geometric mean of the largest and smallest nonzero |λ(A)|."""
    if a.shape[0] == 0:
        return 1.0
    ev = np.abs(np.linalg.eigvals(a))
    ev = ev[ev > 1e-12 * max(1.0, ev.max())]
    if ev.size == 0:
        return 1.0
    w0 = math.sqrt(float(ev.max()) * float(ev.min()))
    return float(2.0 ** round(math.log2(w0)))


def _psd_factor(w: np.ndarray, floor: float = 1e-15) -> np.ndarray:
    """L with L Lᵀ ≈ W for a symmetric positive semi-definite W, eigenvalues floored at
    floor·λ_max (a Gramian of a nearly uncontrollable mode is singular to rounding)."""
    lam, v = np.linalg.eigh(_sym(w))
    lam = np.maximum(lam, floor * max(lam.max(), 1e-300))
    return v * np.sqrt(lam)[None, :]


def balanced_coordinates(a, b, c):
    """(A, B, C) in balanced coordinates (equal, diagonal Gramians) when A is Hurwitz.

    The LMI variables R and S then have matched scales, which is what keeps the interior-point
    solver accurate on plants whose poles span many decades. An unstable A, or Gramians too
    ill-conditioned to factor, leave the realization unchanged.
    """
    import scipy.linalg as sl

    n = a.shape[0]
    if n == 0 or np.max(np.linalg.eigvals(a).real) >= 0:
        return a, b, c
    try:
        wc = sl.solve_continuous_lyapunov(a, -b @ b.T)
        wo = sl.solve_continuous_lyapunov(a.T, -c.T @ c)
        lc = _psd_factor(wc)
        lo = _psd_factor(wo)
    except (np.linalg.LinAlgError, ValueError):
        return a, b, c
    u, sv, vt = np.linalg.svd(lo.T @ lc)
    if sv[-1] <= 1e-30 * sv[0]:
        return a, b, c
    t = lc @ vt.T / np.sqrt(sv)[None, :]
    # any invertible T is an exact change of coordinates: invert it rather than use the
    # balancing formula for T⁻¹, which loses accuracy when the Gramians are ill-conditioned
    if not np.all(np.isfinite(t)) or np.linalg.cond(t) > 1e12:
        return a, b, c
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t


def timed(fn, *args):
    """Run fn(*args); return (result, wall seconds, CPU seconds of this process)."""
    t0, c0 = time.monotonic(), time.process_time()
    out = fn(*args)
    return out, time.monotonic() - t0, time.process_time() - c0

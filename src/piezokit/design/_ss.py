"""Private state-space helpers: conversion to float64 (A, B, C, D), LFT, H∞ norm, stability.

The public boundary of :mod:`piezokit.design` takes and returns python-control systems; inside,
everything works on contiguous float64 arrays converted once here.
"""

from __future__ import annotations

import math

import control
import numpy as np

from piezokit.errors import ParameterError


def abcd(sys, name: str = "sys") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the contiguous float64 ``(A, B, C, D)`` of a python-control LTI system.

    Transfer functions are converted with :func:`control.ss` (minimal realization is not
    attempted). Raises :class:`ParameterError` for anything else or for non-finite entries.
    """
    if isinstance(sys, control.TransferFunction):
        sys = control.ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise ParameterError(f"{name}: expected a python-control StateSpace or TransferFunction, "
                             f"got {type(sys).__name__}")
    mats = [np.ascontiguousarray(np.asarray(m, dtype=np.float64)) for m in (sys.A, sys.B, sys.C, sys.D)]
    n = mats[0].shape[0]
    mats[0] = mats[0].reshape(n, n)
    mats[1] = mats[1].reshape(n, sys.ninputs)
    mats[2] = mats[2].reshape(sys.noutputs, n)
    mats[3] = mats[3].reshape(sys.noutputs, sys.ninputs)
    for label, m in zip("ABCD", mats):
        if not np.all(np.isfinite(m)):
            raise ParameterError(f"{name}: matrix {label} contains NaN or inf")
    return mats[0], mats[1], mats[2], mats[3]


def timebase(sys) -> float:
    """Sample time of ``sys``: 0.0 for continuous time, dt > 0 for discrete time.

    ``dt=True`` (discrete with unspecified period) is rejected: a design needs the period.
    """
    dt = sys.dt
    if dt is None or dt == 0:
        return 0.0
    if dt is True:
        raise ParameterError("sys: discrete-time system with unspecified sample time (dt=True); "
                             "give the sample period in seconds")
    return float(dt)


def make_ss(a, b, c, d, dt: float = 0.0) -> control.StateSpace:
    """Build a python-control StateSpace from arrays (``dt = 0`` for continuous time)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float)
    c = np.asarray(c, dtype=float)
    d = np.atleast_2d(np.asarray(d, dtype=float))
    n = a.shape[0] if a.size else 0
    a = a.reshape(n, n)
    b = b.reshape(n, d.shape[1])
    c = c.reshape(d.shape[0], n)
    return control.ss(a, b, c, d, dt)


def lft_lower(p, k, nmeas: int, ncon: int):
    """Lower LFT F_l(P, K) of array realizations; returns ``(A, B, C, D)`` of the closed loop.

    P's last ``ncon`` inputs are the controls u and last ``nmeas`` outputs the measurements y;
    K maps y to u. Handles D22 ≠ 0 (raises :class:`ParameterError` if the loop is ill-posed,
    i.e. I − D_K D22 is singular). Closed-loop state ordering is ``[x_P, x_K]``.
    """
    a, b, c, d = p
    ak, bk, ck, dk = k
    n, nk = a.shape[0], ak.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    b1, b2 = b[:, :m1], b[:, m1:]
    c1, c2 = c[:p1], c[p1:]
    d11, d12 = d[:p1, :m1], d[:p1, m1:]
    d21, d22 = d[p1:, :m1], d[p1:, m1:]
    # [u; y] = M^-1 (R [x; xk; w]),  u - Dk y = Ck xk,  y - D22 u = C2 x + D21 w
    mm = np.block([[np.eye(ncon), -dk], [-d22, np.eye(nmeas)]])
    rhs = np.block([[np.zeros((ncon, n)), ck, np.zeros((ncon, m1))],
                    [c2, np.zeros((nmeas, nk)), d21]])
    if np.linalg.cond(mm) > 1e12:
        raise ParameterError("closed loop is ill-posed: I - D_K D22 is singular")
    lu = np.linalg.solve(mm, rhs)
    lu_u, lu_y = lu[:ncon], lu[ncon:]
    acl = np.block([[a, np.zeros((n, nk))], [np.zeros((nk, n)), ak]])
    acl = acl + np.vstack([b2 @ lu_u[:, :n + nk], bk @ lu_y[:, :n + nk]])
    bcl = np.vstack([b1 + b2 @ lu_u[:, n + nk:], bk @ lu_y[:, n + nk:]])
    ccl = np.hstack([c1, np.zeros((p1, nk))]) + d12 @ lu_u[:, :n + nk]
    dcl = d11 + d12 @ lu_u[:, n + nk:]
    return acl, bcl, ccl, dcl


def spectral_abscissa(a: np.ndarray, dt: float = 0.0) -> float:
    """max Re λ(A) (continuous) or max |λ(A)| (discrete); −inf / 0 for an empty A."""
    if a.shape[0] == 0:
        return -math.inf if dt == 0 else 0.0
    ev = np.linalg.eigvals(a)
    return float(np.max(ev.real)) if dt == 0 else float(np.max(np.abs(ev)))


def is_stable(a: np.ndarray, dt: float = 0.0, tol: float = 1e-14) -> bool:
    """True when all eigenvalues of A lie strictly inside the stability region.

    Continuous time: max Re λ < −tol·max(1, ρ(A)) (ρ the spectral radius, so the test is
    scale-invariant); discrete time: max |λ| < 1 − tol.
    """
    if a.shape[0] == 0:
        return True
    ev = np.linalg.eigvals(a)
    if not np.all(np.isfinite(ev)):
        return False
    if dt == 0:
        rho = max(1.0, float(np.max(np.abs(ev))))
        return bool(np.max(ev.real) < -tol * rho)
    return bool(np.max(np.abs(ev)) < 1.0 - tol)


def hinf_norm_abcd(a, b, c, d, dt: float = 0.0) -> tuple[float, float]:
    """H∞ norm and peak frequency (rad/s) of a stable realization, by SLICOT AB13DD.

    Returns ``(inf, nan)`` when A is not stable (the H∞ norm is then infinite; AB13DD would
    return the L∞ norm). Zero-state systems return σ̄(D).
    """
    if a.shape[0] == 0:
        return (float(np.linalg.norm(d, 2)) if d.size else 0.0), 0.0
    if not is_stable(a, dt):
        return math.inf, math.nan
    from slycot import ab13dd

    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    gpeak, fpeak = ab13dd("D" if dt else "C", "I", "S", "D", n, m, p,
                          a, np.eye(n), b, c, d)
    if dt:
        fpeak = fpeak / dt
    return float(gpeak), float(fpeak)


def hinf_norm(sys) -> float:
    """H∞ norm of a python-control system (inf when unstable), by SLICOT AB13DD.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous- or discrete-time system.

    Returns
    -------
    float
        :math:`\\|G\\|_\\infty = \\sup_\\omega \\bar\\sigma(G(j\\omega))` (or over the unit circle).
    """
    a, b, c, d = abcd(sys)
    return hinf_norm_abcd(a, b, c, d, timebase(sys))[0]


def freqresp_abcd(a, b, c, d, omega: np.ndarray, dt: float = 0.0) -> np.ndarray:
    """Frequency response G(jω) (or G(e^{jωdt})) as an array of shape (len(omega), p, m).

    Uses a Hessenberg reduction of A so each frequency costs one triangular-ish solve.
    """
    import scipy.linalg as sla

    omega = np.asarray(omega, dtype=float)
    n = a.shape[0]
    p, m = d.shape
    out = np.empty((omega.size, p, m), dtype=complex)
    if n == 0:
        out[:] = d
        return out
    h, q = sla.hessenberg(a, calc_q=True)
    bq = q.T @ b
    cq = c @ q
    s = 1j * omega if dt == 0 else np.exp(1j * omega * dt)
    eye = np.eye(n)
    for i, si in enumerate(s):
        out[i] = cq @ np.linalg.solve(si * eye - h, bq) + d
    return out


def _pow2(x: np.ndarray) -> np.ndarray:
    x = np.where((x > 0) & np.isfinite(x), x, 1.0)
    return 2.0 ** np.round(np.log2(x))


def balance_states(a, b, c, iters: int = 30) -> np.ndarray:
    """Diagonal state scaling t (powers of 2) equalizing row and column norms of [A B; C 0].

    With x = diag(t) x̃ the balanced realization is (T⁻¹AT, T⁻¹B, CT); only the vector t is
    returned (apply it with :func:`apply_state_scaling`).
    """
    n = a.shape[0]
    t = np.ones(n)
    if n == 0:
        return t
    aa, bb, cc = np.abs(a), np.abs(b), np.abs(c)
    off = aa - np.diag(np.diag(aa))
    for _ in range(iters):
        at = off * (t[None, :] / t[:, None])
        r = np.sqrt(np.sum(at**2, axis=1) + np.sum((bb / t[:, None]) ** 2, axis=1))
        col = np.sqrt(np.sum(at**2, axis=0) + np.sum((cc * t[None, :]) ** 2, axis=0))
        ok = (r > 0) & (col > 0)
        f = np.where(ok, _pow2(np.sqrt(np.where(ok, r, 1.0) / np.where(ok, col, 1.0))), 1.0)
        if np.all(f == 1.0):
            break
        t = t * f
    return t


def apply_state_scaling(a, b, c, t):
    """Return (T⁻¹AT, T⁻¹B, CT) for T = diag(t)."""
    return a * (t[None, :] / t[:, None]), b / t[:, None], c * t[None, :]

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
    """H∞ norm and peak frequency (rad/s) of a stable realization: SLICOT AB13DD, cross-checked.

    Returns ``(inf, nan)`` when A is not stable (the H∞ norm is then infinite; AB13DD would
    return the L∞ norm). Zero-state systems return σ̄(D).

    AB13DD can return a local peak: on a PID loop of a lightly damped plant it gave 0.505 where
    σ̄ reaches 0.682 nearby (``tests/design/test_structured.py``). Every value is therefore
    checked against σ̄ on a frequency grid (:func:`_grid_peak`: log-spaced over the pole
    magnitudes ×10⁻³…10³, DC, Nyquist for discrete time, and points around every pole's
    frequency at a spacing set by its damping); if the grid finds more than AB13DD, the grid's
    peak, refined by golden-section search, is returned. The returned norm is thus never below
    a value σ̄ actually reaches.
    """
    return hinf_norm_checked(a, b, c, d, dt)[:2]


def hinf_norm_checked(a, b, c, d, dt: float = 0.0) -> tuple[float, float, float]:
    """:func:`hinf_norm_abcd` and what AB13DD alone said: (norm, peak frequency, AB13DD's norm)."""
    if a.shape[0] == 0:
        g0 = float(np.linalg.norm(d, 2)) if d.size else 0.0
        return g0, 0.0, g0
    if not is_stable(a, dt):
        return math.inf, math.nan, math.inf
    gpeak, fpeak = ab13dd_norm(a, b, c, d, dt)
    g_grid, w_grid = _grid_peak(a, b, c, d, dt, fpeak)
    if g_grid > gpeak * (1.0 + 1e-9):
        return g_grid, w_grid, gpeak
    return gpeak, fpeak, gpeak


def ab13dd_norm(a, b, c, d, dt: float = 0.0) -> tuple[float, float]:
    """SLICOT AB13DD alone (no cross-check): (peak gain, peak frequency in rad/s) of a stable
    realization with at least one state. Use :func:`hinf_norm_abcd`; this is kept for tests and
    for reporting what AB13DD said."""
    from slycot import ab13dd

    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    gpeak, fpeak = ab13dd("D" if dt else "C", "I", "S", "D", n, m, p,
                          a, np.eye(n), b, c, d)
    if dt:
        fpeak = fpeak / dt
    return float(gpeak), float(fpeak)


def freqresp_batched(a, b, c, d, omega: np.ndarray, dt: float = 0.0) -> np.ndarray:
    """G(jω) (or G(e^{jωdt})) on ``omega`` by one batched solve, shape (len(omega), p, m).

    The same numbers as :func:`freqresp_abcd` up to rounding; faster on many frequencies of a
    small system (one LAPACK call for all of them), which is what grid searches need.
    """
    omega = np.asarray(omega, dtype=float)
    s = 1j * omega if dt == 0 else np.exp(1j * omega * dt)
    n = a.shape[0]
    if n == 0:
        return np.broadcast_to(d.astype(complex), (omega.size,) + d.shape).copy()
    m = s[:, None, None] * np.eye(n)[None] - a[None]
    return c[None] @ np.linalg.solve(m, np.broadcast_to(b.astype(complex), (omega.size,) + b.shape)) + d[None]


def _sigma_max(a, b, c, d, w: np.ndarray, dt: float) -> np.ndarray:
    """σ̄(G) at the frequencies w (rad/s), batched."""
    return np.linalg.svd(freqresp_batched(a, b, c, d, w, dt), compute_uv=False)[:, 0]


def _grid_peak(a, b, c, d, dt: float, w_hint: float) -> tuple[float, float]:
    """Largest σ̄ on a pole-aware grid, refined by golden-section search around the best point."""
    lam = np.linalg.eigvals(a)
    if dt:
        nyq = math.pi / dt
        lam = np.log(lam.astype(complex) + 0j) / dt  # equivalent continuous poles
    mag = np.abs(lam)
    mag = mag[np.isfinite(mag) & (mag > 0)]
    lo = float(np.min(mag)) * 1e-3 if mag.size else 1e-3
    hi = float(np.max(mag)) * 1e3 if mag.size else 1e3
    if dt:
        hi = min(hi, nyq)
        lo = min(lo, hi * 1e-3)
    pts = [np.logspace(math.log10(lo), math.log10(hi), 240), [0.0]]
    if dt:
        pts.append([nyq])
    for lm in lam:
        w0 = abs(lm.imag) if abs(lm.imag) > 0 else abs(lm)
        if not (math.isfinite(w0) and w0 > 0):
            continue
        z = min(max(-lm.real / max(abs(lm), 1e-300), 1e-6), 1.0)
        pts.append(w0 * (1.0 + z * np.array([-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0])))
    if math.isfinite(w_hint) and w_hint > 0:
        pts.append([w_hint])
    w = np.concatenate([np.ravel(x) for x in pts])
    w = np.unique(w[(w >= 0) & np.isfinite(w) & ((w <= nyq) if dt else True)])
    with np.errstate(all="ignore"):
        sv = _sigma_max(a, b, c, d, w, dt)
    sv = np.where(np.isfinite(sv), sv, -np.inf)
    i = int(np.argmax(sv))
    best, wbest = float(sv[i]), float(w[i])
    if w.size < 3:
        return best, wbest
    x0, x1 = float(w[max(i - 1, 0)]), float(w[min(i + 1, w.size - 1)])
    phi = (math.sqrt(5) - 1) / 2

    def f(x):
        with np.errstate(all="ignore"):
            v = float(_sigma_max(a, b, c, d, np.array([x]), dt)[0])
        return v if math.isfinite(v) else -math.inf

    xa, xb = x1 - phi * (x1 - x0), x0 + phi * (x1 - x0)
    fa, fb = f(xa), f(xb)
    for _ in range(60):
        if fa > fb:
            x1, xb, fb = xb, xa, fa
            xa = x1 - phi * (x1 - x0)
            fa = f(xa)
        else:
            x0, xa, fa = xa, xb, fb
            xb = x0 + phi * (x1 - x0)
            fb = f(xb)
    if max(fa, fb) > best:
        best, wbest = (fa, xa) if fa >= fb else (fb, xb)
    return best, wbest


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

"""Bounds of the structured singular value μ_Δ(M) of one complex matrix.

For a block structure Δ (:class:`~piezokit.design.mu.structure.BlockStructure`) and
M ∈ C^{n_out × n_in},

.. math:: \\mu_\\Delta(M) = \\left(\\min\\{\\bar\\sigma(\\Delta) : \\Delta \\in \\mathbf\\Delta,
          \\det(I - M\\Delta) = 0\\}\\right)^{-1}

(0 when no structured Δ makes I − MΔ singular). It is bracketed (Doyle 1982; Packard & Doyle,
"The complex structured singular value", Automatica 29, 1993) by

.. math:: \\max_{\\Delta} \\rho(M\\Delta) \\;\\le\\; \\mu_\\Delta(M) \\;\\le\\;
          \\inf_{D} \\bar\\sigma(D_L M D_R^{-1}),

the max over structured Δ with σ̄(Δ) ≤ 1, the inf over D_L = diag(d_i I_{cols_i}),
D_R = diag(d_i I_{rows_i}) (d_i > 0; for a repeated scalar block a Hermitian D_i > 0 in the LMI).

* **upper bound** — :func:`upper_bound`: Osborne's iteration on the block Frobenius norms (the d
  minimizing ‖D_L M D_R^{-1}‖_F, a few matrix-free sweeps), then a quasi-Newton descent of
  σ̄(D_L M D_R^{-1}) in log d with its exact gradient σ̄ (‖u_k‖² − ‖v_k‖²) (u, v the top singular
  vectors; u_k, v_k their block parts). ``method="lmi"`` solves instead
  min β s.t. M^H X_L M ⪯ β² X_R, X = D^H D of the structure (full Hermitian for repeated
  scalars) by bisection on β with cvxpy + Clarabel — the optimal D.
* **lower bound** — :func:`lower_bound`: a power iteration on the eigenvectors of MΔ (each step
  aligns every block with the first-order ascent direction of |λ_max(MΔ)|: Δ_i = e^{jφ} g_i z_i^H
  / (|g_i| |z_i|) for a full block, δ_i = e^{jφ_i} for a scalar, g = M^H η, η and z the left
  and right eigenvectors). Whatever the iteration does, the value returned is ρ(MΔ) of an
  explicit structured Δ with σ̄(Δ) = 1, kept in :attr:`MuPoint.delta`: a certified lower bound
  and the worst-case perturbation direction (Δ / μ makes I − MΔ singular).

Known exact cases (tested): one full block μ = σ̄(M); one scalar block μ = ρ(M); rank-one
M = a b^H, where μ = Σ_i ‖a_i‖ ‖b_i‖ and the bounds meet; 2Δ + F ≤ 3 complex blocks, where the
optimal-D upper bound equals μ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezokit.design.mu.structure import BlockStructure
from piezokit.errors import ParameterError

_LOG_D_MAX = 30.0


@dataclass(frozen=True)
class MuPoint:
    """μ bounds of one matrix.

    Attributes
    ----------
    upper : float
        σ̄(D_L M D_R^{-1}) for the returned scaling (≥ μ).
    lower : float
        ρ(M Δ) of :attr:`delta` (≤ μ).
    scaling : np.ndarray
        d_i > 0 per block (normalized so the last block has d = 1); for the LMI route with a
        repeated scalar block, the square root of the mean eigenvalue of its Hermitian X_i
        (reporting only; the bound uses the full X_i).
    delta : np.ndarray
        Structured Δ (n_in × n_out), σ̄(Δ) = 1, with ρ(MΔ) = ``lower``.
    """

    upper: float
    lower: float
    scaling: np.ndarray
    delta: np.ndarray


def _check(m, structure: BlockStructure) -> np.ndarray:
    if not isinstance(structure, BlockStructure):
        raise ParameterError(f"structure: expected a BlockStructure, got {type(structure).__name__}")
    m = np.asarray(m, dtype=complex)
    if m.ndim != 2:
        raise ParameterError(f"M: expected a 2-D matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ParameterError("M: contains NaN or inf")
    structure.check(m)
    return m


def _scale(m, structure, logd):
    dl = np.concatenate([np.full(b.cols, math.exp(x)) for b, x in zip(structure.blocks, logd)])
    dr = np.concatenate([np.full(b.rows, math.exp(x)) for b, x in zip(structure.blocks, logd)])
    return m * (dl[:, None] / dr[None, :])


def _osborne(m, structure, sweeps: int = 40) -> np.ndarray:
    """log d minimizing Σ_ij (d_i/d_j)² ‖M_ij‖_F² (block rows i = outputs, columns j = inputs)."""
    cs, rs = structure.col_slices(), structure.row_slices()
    k = len(structure.blocks)
    f = np.array([[np.sum(np.abs(m[cs[i], rs[j]]) ** 2) for j in range(k)] for i in range(k)])
    np.fill_diagonal(f, 0.0)
    x = np.ones(k)  # x_i = d_i²
    for _ in range(sweeps):
        x_old = x.copy()
        for i in range(k):
            num = float(f[:, i] @ x)          # Σ_j F_ji x_j : terms (d_j/d_i)²
            den = float(f[i, :] @ (1.0 / x))  # Σ_j F_ij / x_j : terms (d_i/d_j)²
            if num > 0 and den > 0:
                x[i] = math.sqrt(num / den)
        x = x / x[-1]
        if np.max(np.abs(np.log(x / x_old))) < 1e-6:
            break
    return np.clip(0.5 * np.log(x), -_LOG_D_MAX, _LOG_D_MAX)


def _sigma_and_grad(m, structure, logd):
    a = _scale(m, structure, logd)
    u, s, vh = np.linalg.svd(a)
    sig = float(s[0])
    uu, vv = np.abs(u[:, 0]) ** 2, np.abs(vh[0].conj()) ** 2
    g = np.array([sig * (uu[c].sum() - vv[r].sum())
                  for c, r in zip(structure.col_slices(), structure.row_slices())])
    return sig, g


def upper_bound(m, structure: BlockStructure, *, method: str = "osborne",
                logd0: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """D-scaling upper bound of μ_Δ(M).

    Parameters
    ----------
    m : array (n_out × n_in)
        Complex matrix.
    structure : BlockStructure
    method : {"osborne", "lmi"}
        ``"osborne"``: Osborne balancing + quasi-Newton descent on σ̄ (scalar d per block);
        ``"lmi"``: the optimal structured D by an LMI (cvxpy + Clarabel).
    logd0 : array, optional
        Starting log d per block (e.g. the previous frequency's), for ``"osborne"``.

    Returns
    -------
    (float, np.ndarray)
        The bound and d per block (last block normalized to 1).
    """
    m = _check(m, structure)
    k = len(structure.blocks)
    if method == "lmi":
        return _upper_lmi(m, structure)
    if method != "osborne":
        raise ParameterError(f"method: expected 'osborne' or 'lmi', got {method!r}")
    sig_full = float(np.linalg.norm(m, 2)) if m.size else 0.0
    if k == 1 or sig_full == 0.0:
        return sig_full, np.ones(k)
    cands = [_osborne(m, structure)]
    if logd0 is not None:
        cands.append(np.clip(np.asarray(logd0, dtype=float) - logd0[-1], -_LOG_D_MAX, _LOG_D_MAX))
    best = min(cands, key=lambda x: _sigma_and_grad(m, structure, x)[0])
    import scipy.optimize as so

    def fun(y):
        x = np.append(y, 0.0)
        s, g = _sigma_and_grad(m, structure, x)
        return s, g[:-1]

    r = so.minimize(fun, best[:-1], jac=True, method="L-BFGS-B",
                    bounds=[(-_LOG_D_MAX, _LOG_D_MAX)] * (k - 1), options={"maxiter": 200})
    x = np.append(r.x, 0.0)
    s = _sigma_and_grad(m, structure, x)[0]
    s0 = _sigma_and_grad(m, structure, best)[0]
    if s0 < s:
        x, s = best, s0
    return float(min(s, sig_full)), np.exp(x) if s <= sig_full else np.ones(k)


def _cplx(a):
    """Real embedding [[Re, −Im], [Im, Re]] of a complex matrix (C(AB) = C(A) C(B))."""
    return np.block([[a.real, -a.imag], [a.imag, a.real]])


def _upper_lmi(m, structure, rel_tol: float = 1e-4):
    import cvxpy as cp

    blocks = structure.blocks
    k = len(blocks)
    xr_l, xi_l, xr_r, xi_r, cons, xs = [], [], [], [], [], []
    for b in blocks:
        if b.kind == "full":
            x = cp.Variable(nonneg=True)
            xs.append(x)
            xr_l.append(x * np.eye(b.cols))
            xi_l.append(np.zeros((b.cols, b.cols)))
            xr_r.append(x * np.eye(b.rows))
            xi_r.append(np.zeros((b.rows, b.rows)))
        else:
            xr = cp.Variable((b.rows, b.rows), symmetric=True)
            xi = cp.Variable((b.rows, b.rows))
            cons.append(xi == -xi.T)
            xs.append(xr)
            xr_l.append(xr)
            xi_l.append(xi)
            xr_r.append(xr)
            xi_r.append(xi)

    def embed(re, im):
        def diag(parts):
            rows = []
            for i, p in enumerate(parts):
                row = [p if j == i else np.zeros((parts[i].shape[0], parts[j].shape[1]))
                       for j in range(len(parts))]
                rows.append(row)
            return cp.bmat(rows)
        R, I = diag(re), diag(im)
        return cp.bmat([[R, -I], [I, R]])

    XL, XR = embed(xr_l, xi_l), embed(xr_r, xi_r)
    cm = _cplx(m)
    beta2 = cp.Parameter(nonneg=True)
    lhs = beta2 * XR - cm.T @ XL @ cm
    n2 = 2 * structure.n_in
    cons = cons + [0.5 * (lhs + lhs.T) >> 0, XR >> np.eye(n2)]
    prob = cp.Problem(cp.Minimize(0), cons)
    lo = lower_bound(m, structure)[0]
    hi, d_hi = upper_bound(m, structure, method="osborne")
    if hi <= 0:
        return 0.0, np.ones(k)
    best_d = d_hi
    lo = max(lo, 0.0)
    for _ in range(60):
        if hi - lo <= rel_tol * hi:
            break
        mid = 0.5 * (lo + hi)
        beta2.value = mid**2
        verified = math.inf
        try:
            prob.solve(solver=cp.CLARABEL)
            if prob.status in ("optimal", "optimal_inaccurate"):
                # the bound kept is σ̄(D M D^{-1}) of the solver's D, recomputed on M
                verified = _verify_lmi(m, structure, xr_l, xi_l)
        except (cp.error.SolverError, np.linalg.LinAlgError):
            pass
        if verified <= mid * (1 + 1e-6):
            if verified < hi:
                hi, best_d = verified, _lmi_scaling(xs, structure.blocks)
        else:
            lo = mid
    return float(hi), best_d / best_d[-1]


def _lmi_scaling(xs, blocks) -> np.ndarray:
    out = []
    for x, b in zip(xs, blocks):
        v = np.asarray(x.value, dtype=float)
        lam = float(np.mean(np.linalg.eigvalsh(np.atleast_2d(v)))) if b.kind == "scalar" else float(v)
        out.append(math.sqrt(max(lam, 1e-300)))
    return np.array(out)


def _verify_lmi(m, structure, xr_l, xi_l) -> float:
    """σ̄(D M D^{-1}) with D = X^{1/2} from the LMI solution (full Hermitian per scalar block)."""
    import scipy.linalg as sla

    parts = []
    for b, re, im in zip(structure.blocks, xr_l, xi_l):
        re_v = np.asarray(re.value if hasattr(re, "value") else re, dtype=float).reshape(b.cols, b.cols)
        im_v = np.asarray(im.value if hasattr(im, "value") else im, dtype=float).reshape(b.cols, b.cols)
        x = re_v + 1j * im_v
        x = 0.5 * (x + x.conj().T)
        w, v = np.linalg.eigh(x)
        w = np.maximum(w, 1e-300)
        parts.append((v * np.sqrt(w)) @ v.conj().T)
    dl = sla.block_diag(*parts)
    # D_R has the same blocks for scalar blocks; for full blocks the identity size differs
    parts_r = []
    for b, p in zip(structure.blocks, parts):
        parts_r.append(p if b.kind == "scalar" else p[0, 0] * np.eye(b.rows))
    dr = sla.block_diag(*parts_r)
    return float(np.linalg.norm(dl @ m @ np.linalg.inv(dr), 2))


def _align(structure, g, z, phase) -> np.ndarray:
    parts = []
    for b, r, c in zip(structure.blocks, structure.row_slices(), structure.col_slices()):
        gi, zi = g[r], z[c]
        if b.kind == "full":
            ng, nz = np.linalg.norm(gi), np.linalg.norm(zi)
            if ng == 0 or nz == 0:
                gi = np.ones(b.rows) if ng == 0 else gi
                zi = np.ones(b.cols) if nz == 0 else zi
                ng, nz = np.linalg.norm(gi), np.linalg.norm(zi)
            parts.append(phase * np.outer(gi, zi.conj()) / (ng * nz))
        else:
            t = phase * np.vdot(gi, zi)
            parts.append(np.conj(t) / abs(t) if abs(t) > 0 else 1.0 + 0j)
    return structure.assemble(parts)


def _rho(md) -> tuple[float, np.ndarray, np.ndarray, complex]:
    import scipy.linalg as sla

    w, vl, vr = sla.eig(md, left=True, right=True)
    i = int(np.argmax(np.abs(w)))
    return float(abs(w[i])), vl[:, i], vr[:, i], w[i]


def lower_bound(m, structure: BlockStructure, *, iters: int = 60, starts: int = 3,
                seed: int = 0) -> tuple[float, np.ndarray]:
    """Certified lower bound ρ(MΔ) of μ_Δ(M) and its Δ (power iteration, several starts).

    Parameters
    ----------
    m : array (n_out × n_in)
    structure : BlockStructure
    iters : int
        Iterations per start.
    starts : int
        Starting points: the top singular vectors of M, then random ones.
    seed : int
        Seed of the random starts.

    Returns
    -------
    (float, np.ndarray)
        ρ(MΔ) and Δ (n_in × n_out, every block of norm 1), rotated so that ρ is an
        eigenvalue of MΔ: det(I − MΔ/ρ) = 0.
    """
    m = _check(m, structure)
    rng = np.random.default_rng(seed)
    best, best_delta = -1.0, None
    if not np.any(m):
        parts = [np.ones((b.rows, b.cols)) / math.sqrt(b.rows * b.cols) if b.kind == "full" else 1.0
                 for b in structure.blocks]
        return 0.0, structure.assemble(parts)
    u, s, vh = np.linalg.svd(m)
    if len(structure.blocks) == 1:      # exact: σ̄(M) (full) or ρ(M) (repeated scalar)
        b = structure.blocks[0]
        if b.kind == "full":
            return float(s[0]), np.outer(vh[0].conj(), u[:, 0].conj())
        lam = np.linalg.eigvals(m)
        lam = lam[int(np.argmax(np.abs(lam)))]
        ph = np.conj(lam) / abs(lam) if abs(lam) > 0 else 1.0
        return float(abs(lam)), ph * np.eye(b.rows, dtype=complex)
    for k in range(max(1, starts)):
        if k == 0:
            g, z = vh[0].conj(), u[:, 0]
        else:
            g = rng.standard_normal(structure.n_in) + 1j * rng.standard_normal(structure.n_in)
            z = rng.standard_normal(structure.n_out) + 1j * rng.standard_normal(structure.n_out)
        delta = _align(structure, g, z, 1.0)
        stall = 0
        for _ in range(iters):
            r, eta, zr, lam = _rho(m @ delta)
            if r > best * (1 + 1e-10):   # rotate Δ so that the eigenvalue is +ρ: det(I − MΔ/ρ) = 0
                best, best_delta = r, delta * (np.conj(lam) / abs(lam) if abs(lam) > 0 else 1.0)
                stall = 0
            else:
                stall += 1
            if r == 0 or stall >= 4:     # converged, or cycling without improvement
                break
            # first-order ascent of |λ|: dλ = η^H M dΔ z / (η^H z)
            den = np.vdot(eta, zr)
            ph = np.conj(lam / abs(lam)) * (den / abs(den)) if abs(den) > 0 else 1.0
            new = _align(structure, m.conj().T @ eta, zr, np.conj(ph))
            if np.max(np.abs(new - delta)) < 1e-12:
                break
            delta = new
    return float(best), best_delta


def mu_bounds(m, structure: BlockStructure, *, method: str = "osborne") -> MuPoint:
    """Both bounds of μ_Δ(M) for one matrix.

    Parameters
    ----------
    m : array (n_out × n_in)
        Complex matrix, e.g. N(jω) of an N-Δ loop.
    structure : BlockStructure
    method : {"osborne", "lmi"}
        Upper-bound route (see :func:`upper_bound`).

    Returns
    -------
    MuPoint
    """
    up, d = upper_bound(m, structure, method=method)
    lo, delta = lower_bound(m, structure)
    return MuPoint(float(up), float(lo), d, delta)

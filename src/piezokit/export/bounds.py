"""ℓ1 norms of impulse responses: the worst-case gains that scale fixed-point signals and
bound rounding errors.

For x' = A x + B u, s = C x + D u, the peak of |s_i| over every input with |u_j| ≤ U_j is
exactly Σ_j U_j (|D_ij| + Σ_k |(C A^k B)_ij|) — the ℓ1 norm of the impulse response, reached by
an input that takes the sign of the reversed impulse response. The sum is truncated once the
geometric tail, estimated from the last block of 1024 steps and the spectral radius ρ, is
below ``tol`` of the row's largest entry; that tail estimate is added.
"""

from __future__ import annotations

import numpy as np

from piezokit.errors import ExportError
from piezokit.export import _bounds_kernel as _k

_BLOCK = 1024


def _csr(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row pointers, column indices, values) of the nonzero entries of ``m``."""
    rows, cols = np.nonzero(m)
    ptr = np.zeros(m.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64), np.ascontiguousarray(m[rows, cols], dtype=float)


def l1_norms(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, *, tol: float = 1e-7,
             max_steps: int = 4_000_000) -> np.ndarray:
    """ℓ1 norm of each entry of the impulse response of (A, B, C, D), shape (rows of C, cols of B).

    Parameters
    ----------
    a, b, c, d : numpy.ndarray
        A stable discrete system.
    tol : float
        Relative truncation tolerance (module docstring).
    max_steps : int
        Give up beyond this many steps.

    Returns
    -------
    numpy.ndarray
    """
    acc = np.abs(d).astype(float)
    n = a.shape[0]
    if n == 0:
        return acc
    rho = float(np.max(np.abs(np.linalg.eigvals(a))))
    if rho >= 1.0:
        raise ExportError(f"controller: spectral radius {rho:.6g} >= 1, no finite worst-case bound")
    x = np.array(b, dtype=float, order="C")
    tmp = np.empty_like(x)
    csr_a, csr_c = _csr(a), _csr(c)
    steps = 0
    r_blk = rho ** _BLOCK
    while steps < max_steps:
        blk = np.zeros_like(acc)
        _k.l1_block(*csr_a, *csr_c, x, tmp, blk, _BLOCK)
        steps += _BLOCK
        acc += blk
        tail = blk * (r_blk / (1.0 - r_blk)) if r_blk < 1.0 else blk * np.inf
        scale = np.maximum(acc.max(axis=1, keepdims=True), 1e-300)
        if np.all(tail <= tol * scale) or not np.any(x):
            return acc + tail
    raise ExportError(f"controller: impulse response not decayed after {max_steps} steps "
                      f"(spectral radius {rho:.9f}); worst-case bounds unavailable")

"""Filling the empty cells of an image by smooth interpolation (sparse linear solves).

For the empty cells U of an image with known cells K, with L the 5-point Laplacian on the
grid (physical spacings dx, dy; zero-flux boundaries):

- ``"laplace"`` (harmonic): :math:`(L z)_U = 0`, z_K fixed: each empty cell is the mean of its
  neighbours — the membrane through the known cells;
- ``"biharmonic"``: minimize the discrete thin-plate energy
  :math:`E = \\|D_{xx} z\\|^2 + 2\\|D_{xy} z\\|^2 + \\|D_{yy} z\\|^2` (second differences
  where the stencil fits in the grid) over z_U with z_K fixed, i.e.
  :math:`(A^T A)_{UU} z_U = -(A^T A)_{UK} z_K` for the stacked operator A. Its interior
  Euler-Lagrange equation is the biharmonic ∇⁴z = 0 (the method of scikit-image's
  ``inpaint_biharmonic``), it continues slopes across holes and reproduces any plane exactly;
  solved with :func:`scipy.sparse.linalg.spsolve`, so no new dependency is needed.

Both are exact interpolants of the known cells, linear in the data, and cost one sparse solve
(about 0.1 s for 128 × 128 cells).
"""

from __future__ import annotations

import numpy as np

from piezokit.errors import DataError, ParameterError

METHODS = ("laplace", "biharmonic")


def _laplacian(ny: int, nx: int, dx: float, dy: float):
    import scipy.sparse as sp

    def d2(n, h):
        if n == 1:
            return sp.csr_matrix((1, 1))
        main = -2.0 * np.ones(n)
        main[0] = main[-1] = -1.0  # zero flux at the edges
        return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1]) / h**2

    return (sp.kron(sp.identity(ny), d2(nx, dx)) + sp.kron(d2(ny, dy), sp.identity(nx))).tocsr()


def _thin_plate(ny: int, nx: int, dx: float, dy: float):
    import scipy.sparse as sp

    def d2(n, h):  # (n-2) x n second differences
        if n < 3:
            return sp.csr_matrix((0, n))
        return sp.diags([np.ones(n - 2), -2 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n)) / h**2

    def d1(n, h):  # (n-1) x n first differences
        if n < 2:
            return sp.csr_matrix((0, n))
        return sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n)) / h

    dxx = sp.kron(sp.identity(ny), d2(nx, dx))
    dyy = sp.kron(d2(ny, dy), sp.identity(nx))
    dxy = sp.kron(d1(ny, dy), d1(nx, dx)) * np.sqrt(2.0)
    return sp.vstack([dxx, dyy, dxy]).tocsr()


def inpaint(data, dx: float = 1.0, dy: float = 1.0, method: str = "biharmonic") -> np.ndarray:
    """Fill the NaN cells of ``data`` (ny, nx) by a harmonic or biharmonic interpolant.

    Parameters
    ----------
    data : array_like, shape (ny, nx)
        Image with NaN in the cells to fill; not modified.
    dx, dy : float
        Cell sizes (any unit, > 0); only their ratio matters.
    method : str
        ``"laplace"`` or ``"biharmonic"`` (see the module docstring).

    Returns
    -------
    ndarray
        Copy with every NaN replaced; the known cells are unchanged.
    """
    from scipy.sparse.linalg import spsolve

    if method not in METHODS:
        raise ParameterError(f"method: expected one of {METHODS}, got {method!r}")
    if not (dx > 0 and dy > 0):
        raise ParameterError(f"dx, dy: expected positive cell sizes, got {dx!r}, {dy!r}")
    z = np.array(data, dtype=np.float64)
    if z.ndim != 2:
        raise DataError(f"data: expected a 2-D array, got shape {z.shape}")
    empty = np.isnan(z).ravel()
    if not empty.any():
        return z
    if empty.all():
        raise DataError("data: no finite cell to fill from")
    if np.isinf(z).any():
        raise DataError("data: contains inf")
    if method == "laplace":
        a = _laplacian(z.shape[0], z.shape[1], dx, dy)
    else:
        op = _thin_plate(z.shape[0], z.shape[1], dx, dy)
        a = (op.T @ op).tocsr()
    u = np.flatnonzero(empty)
    k = np.flatnonzero(~empty)
    flat = z.ravel()
    rhs = -(a[u][:, k] @ flat[k])
    flat[u] = spsolve(a[u][:, u].tocsc(), rhs)
    return flat.reshape(z.shape)

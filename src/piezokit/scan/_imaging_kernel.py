"""Private, pure numba kernels of image reconstruction.

``bin_kernel`` accumulates scattered samples into the cells of a regular grid: cell (k, j)
covers ``[x0 + j dx, x0 + (j+1) dx) × [y0 + k dy, y0 + (k+1) dy)``; a sample on the far edge
(within 1e-9 cell) is counted in the last cell; samples outside are skipped and counted.
"""

from __future__ import annotations

from numba import njit

_EDGE = 1e-9


@njit(cache=True)
def bin_kernel(x, y, z, x0, y0, dx, dy, sums, counts):
    """Add ``z[i]`` into ``sums[k, j]`` and 1 into ``counts[k, j]``; return the number skipped."""
    ny, nx = sums.shape
    skipped = 0
    for i in range(x.shape[0]):
        fx = (x[i] - x0) / dx
        fy = (y[i] - y0) / dy
        if fx < -_EDGE or fy < -_EDGE or fx > nx + _EDGE or fy > ny + _EDGE:
            skipped += 1
            continue
        j = int(fx) if fx > 0.0 else 0
        k = int(fy) if fy > 0.0 else 0
        if j >= nx:
            j = nx - 1
        if k >= ny:
            k = ny - 1
        sums[k, j] += z[i]
        counts[k, j] += 1
    return skipped

"""Slow, obvious reference implementations of the scan kernels (see STYLE.md)."""

import numpy as np
from scipy.integrate import quad


def bin_reference(x, y, z, x0, y0, dx, dy, nx, ny):
    """Cell sums and counts by np.add.at; far-edge samples go to the last cell."""
    sums = np.zeros((ny, nx))
    counts = np.zeros((ny, nx), dtype=np.int64)
    for xi, yi, zi in zip(x, y, z):
        fx, fy = (xi - x0) / dx, (yi - y0) / dy
        if fx < -1e-9 or fy < -1e-9 or fx > nx + 1e-9 or fy > ny + 1e-9:
            continue
        j = min(max(int(np.floor(fx)), 0), nx - 1)
        k = min(max(int(np.floor(fy)), 0), ny - 1)
        np.add.at(sums, (k, j), zi)
        np.add.at(counts, (k, j), 1)
    return sums, counts


def spiral_arc_length_reference(theta, a):
    """∫ sqrt(r² + (dr/dθ)²) dθ for r = aθ, by quadrature."""
    return quad(lambda th: a * np.sqrt(1 + th * th), 0.0, theta, limit=200, epsabs=0.0, epsrel=1e-13)[0]


REFERENCES = {
    "piezokit.scan._imaging_kernel.bin_kernel": bin_reference,
    "piezokit.scan.trajectories._arc_length": spiral_arc_length_reference,
}

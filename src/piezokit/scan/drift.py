"""Slow thermal drift and z creep in an image, and their correction from the scan's own data.

Drift moves the sample relative to the tip by :math:`\\mathbf d(t) = (d_x, d_y)` and the
height reference by :math:`d_z(t)`, so a tip at :math:`\\mathbf r` at time t measures

.. math:: z(\\mathbf r, t) = S(\\mathbf r - \\mathbf d(t)) + d_z(t).

:class:`Drift` is linear thermal drift plus the logarithmic creep of the z piezo after an
approach (:math:`d_z = v_z t + c \\log_{10}(1 + t/\\tau)`); :func:`height_seen` gives the
measured heights along a path.

**Correction** (:func:`correct_drift`) uses the points where a Lissajous (or any
self-crossing) path passes the same place twice, at times :math:`t_i < t_j`. There the
surface is the same, so to first order

.. math:: z_j - z_i - \\nabla S \\cdot (\\mathbf r_j - \\mathbf r_i)
          = -\\nabla S \\cdot (\\mathbf d(t_j) - \\mathbf d(t_i)) + d_z(t_j) - d_z(t_i),

linear in the coefficients of polynomial drifts :math:`d(t) = \\sum_{k=1}^{K} c_k (t/T)^k`
(a constant offset is unobservable and is just a shift of the image). ∇S is taken from the
image reconstructed from the samples; the estimate is refined by Gauss–Newton passes that
re-grid the drift-corrected samples and take the gradient again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError, ParameterError


@dataclass(frozen=True)
class Drift:
    """Thermal drift and z creep.

    Attributes
    ----------
    velocity_x, velocity_y : float
        Lateral drift of the sample (m/s); room-temperature STMs drift about 0.1–1 nm/min
        (2e-12 to 2e-11 m/s) once settled, ten times more just after a temperature change.
    velocity_z : float
        Vertical drift (m/s).
    creep_z : float
        z creep per decade of time (m): :math:`c \\log_{10}(1 + t/\\tau)`; a piezo creeps a few
        % of its last step per decade, e.g. 1e-10 m after a 5 nm approach.
    creep_tau : float
        τ (s, > 0): the time after the approach at which the scan starts.
    """

    velocity_x: float = 0.0
    velocity_y: float = 0.0
    velocity_z: float = 0.0
    creep_z: float = 0.0
    creep_tau: float = 1.0

    def __post_init__(self) -> None:
        for n in ("velocity_x", "velocity_y", "velocity_z", "creep_z"):
            V.real(n, getattr(self, n))
        V.positive("creep_tau", self.creep_tau)

    def offset(self, timepts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d_x, d_y, d_z)`` (m) at the times ``timepts`` (s, >= 0)."""
        t = np.maximum(np.asarray(timepts, dtype=np.float64), 0.0)
        dz = self.velocity_z * t + self.creep_z * np.log10(1.0 + t / self.creep_tau)
        return self.velocity_x * t, self.velocity_y * t, dz


def height_seen(surface, x, y, timepts, drift: Drift) -> np.ndarray:
    """Heights (m) measured at positions ``(x, y)`` (m) and times ``timepts`` (s) under ``drift``."""
    if not isinstance(drift, Drift):
        raise ParameterError(f"drift: expected a Drift, got {type(drift).__name__}")
    dx, dy, dz = drift.offset(timepts)
    return surface.height(np.asarray(x) - dx, np.asarray(y) - dy) + dz


@dataclass(frozen=True)
class DriftEstimate:
    """Result of :func:`correct_drift`.

    Attributes
    ----------
    coefficients : ndarray, shape (3, order)
        Polynomial coefficients (m) of d_x, d_y, d_z in powers 1..order of t/T.
    duration : float
        T (s), the time scale of the polynomials.
    pairs : int
        Number of crossing pairs used.
    x, y, z : ndarray
        The corrected samples: r − d̂(t), z − d̂_z(t).
    """

    coefficients: np.ndarray
    duration: float
    pairs: int
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    def offset(self, timepts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Estimated ``(d_x, d_y, d_z)`` (m) at ``timepts`` (s)."""
        s = np.asarray(timepts, dtype=np.float64) / self.duration
        p = np.stack([s ** (k + 1) for k in range(self.coefficients.shape[1])])
        d = self.coefficients @ p
        return d[0], d[1], d[2]


def crossing_pairs(timepts, x, y, radius: float, min_separation: float, max_pairs: int = 20000) -> np.ndarray:
    """Index pairs (i, j), i < j, of samples closer than ``radius`` (m) and at least
    ``min_separation`` (s) apart in time: where the path passes the same place twice.

    Samples are thinned to about one per ``radius/2`` of path before the search; at most
    ``max_pairs`` pairs are returned, evenly spread over the found ones.
    """
    from scipy.spatial import cKDTree

    t = np.asarray(timepts, dtype=np.float64)
    r = V.positive("radius", radius)
    V.positive("min_separation", min_separation)
    step = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate([[0.0], np.cumsum(step)])
    keep = np.flatnonzero(np.diff(np.floor(s / (r / 2)), prepend=-1.0) > 0)
    pts = np.column_stack([np.asarray(x)[keep], np.asarray(y)[keep]])
    pr = cKDTree(pts).query_pairs(r, output_type="ndarray")
    if len(pr) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = keep[pr[:, 0]], keep[pr[:, 1]]
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    ok = (t[hi] - t[lo]) >= min_separation
    out = np.column_stack([lo[ok], hi[ok]])
    if len(out) > max_pairs:
        out = out[np.linspace(0, len(out) - 1, max_pairs).astype(np.int64)]
    return out


def correct_drift(timepts, x, y, z, grid, order: int = 2, radius: float | None = None,
                  min_separation: float | None = None, iterations: int = 4) -> DriftEstimate:
    """Estimate polynomial drift from the crossing points of the path and remove it.

    Parameters
    ----------
    timepts, x, y, z : array_like, shape (n,)
        Sample times (s), measured positions (m) and heights (m).
    grid : Grid
        Grid used to reconstruct the image whose gradient enters the model.
    order : int
        Degree K of the drift polynomials (>= 1).
    radius : float, optional
        Crossing search radius (m); default a quarter of the grid cell.
    min_separation : float, optional
        Shortest time between two visits of a pair (s); default 2 % of the scan.
    iterations : int
        Gauss–Newton passes (>= 1).

    Returns
    -------
    DriftEstimate
    """
    from piezokit.scan.imaging import Grid, reconstruct

    if not isinstance(grid, Grid):
        raise ParameterError(f"grid: expected a Grid, got {type(grid).__name__}")
    t = V.finite_array("timepts", timepts)
    xa, ya, za = (V.finite_array(n, v) for n, v in (("x", x), ("y", y), ("z", z)))
    V.same_length(timepts=t, x=xa, y=ya, z=za)
    k = V.integer("order", order, minimum=1)
    its = V.integer("iterations", iterations, minimum=1)
    T = float(t[-1] - t[0])
    if T <= 0:
        raise DataError("timepts: expected increasing times")
    rad = 0.25 * min(grid.dx, grid.dy) if radius is None else radius
    sep = 0.02 * T if min_separation is None else min_separation
    pairs = crossing_pairs(t, xa, ya, rad, sep)
    if len(pairs) < 3 * k + 1:
        raise DataError(f"x, y: the path crosses itself {len(pairs)} times within {rad:.3g} m; "
                        f"{3 * k + 1} crossings are needed for order {k}")
    i, j = pairs[:, 0], pairs[:, 1]
    s = (t - t[0]) / T
    powers = np.stack([s ** (m + 1) for m in range(k)], axis=1)  # (n, k)
    dp = powers[j] - powers[i]
    coef = np.zeros((3, k))
    for _ in range(its):
        d = coef @ powers.T
        xc, yc, zc = xa - d[0], ya - d[1], za - d[2]
        img = reconstruct(xc, yc, zc, grid, fill="biharmonic")
        gy_img, gx_img = np.gradient(img.data, grid.dy, grid.dx)
        gxi = _at(gx_img, grid, xc[i], yc[i])
        gyi = _at(gy_img, grid, xc[i], yc[i])
        # residual of the current model at the pairs, then the update of the coefficients
        rhs = (zc[j] - zc[i]) - gxi * (xc[j] - xc[i]) - gyi * (yc[j] - yc[i])
        a = np.hstack([-gxi[:, None] * dp, -gyi[:, None] * dp, dp])
        sol, *_ = np.linalg.lstsq(a, rhs, rcond=None)
        coef = coef + sol.reshape(3, k)
    d = coef @ powers.T
    return DriftEstimate(coefficients=coef, duration=T, pairs=int(len(pairs)), x=xa - d[0], y=ya - d[1],
                         z=za - d[2])


def _at(img: np.ndarray, grid, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    from scipy.ndimage import map_coordinates

    cols = (x - grid.x0) / grid.dx - 0.5
    rows = (y - grid.y0) / grid.dy - 0.5
    return map_coordinates(img, [rows, cols], order=1, mode="nearest")


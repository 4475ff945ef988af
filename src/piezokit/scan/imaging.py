"""Images from scan samples: binning onto a regular grid, fill of empty cells, levelling.

Pixel convention (the Gwyddion one): an image of shape (ny, nx) covers
``[x0, x0 + xreal] × [y0, y0 + yreal]``; cell (k, j) covers
``[x0 + j·dx, x0 + (j+1)·dx) × [y0 + k·dy, y0 + (k+1)·dy)`` with dx = xreal/nx, dy = yreal/ny;
row 0 is at y0 (the bottom when drawn with y up).

Reconstruction of scattered samples :math:`(x_i, y_i, z_i)` is the cell mean

.. math:: Z_{kj} = \\frac{1}{|C_{kj}|}\\sum_{i \\in C_{kj}} z_i

computed by a numba kernel in one pass (no sort, no Python loop per sample), followed by an
optional fill of the cells without samples (inverse-distance weighting of the nearest filled
cells, or :func:`scipy.interpolate.griddata` on the filled cell centres).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError, ParameterError
from piezokit.scan import _imaging_kernel as _k

FILL_METHODS = ("none", "idw", "nearest", "linear", "cubic", "laplace", "biharmonic")


@dataclass(frozen=True)
class Grid:
    """A regular image grid.

    Attributes
    ----------
    nx, ny : int
        Number of cells along x and y (>= 1).
    xreal, yreal : float
        Physical size (m, > 0).
    x0, y0 : float
        Lower-left corner (m).
    """

    nx: int
    ny: int
    xreal: float
    yreal: float
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        V.integer("nx", self.nx, minimum=1)
        V.integer("ny", self.ny, minimum=1)
        V.positive("xreal", self.xreal)
        V.positive("yreal", self.yreal)
        V.real("x0", self.x0)
        V.real("y0", self.y0)

    @classmethod
    def from_bounds(cls, bounds, nx: int, ny: int | None = None) -> "Grid":
        """Grid over ``bounds = (xmin, xmax, ymin, ymax)`` (m), e.g. ``trajectory.bounds()``;
        ``ny`` defaults to ``nx``."""
        if len(bounds) != 4:
            raise ParameterError(f"bounds: expected (xmin, xmax, ymin, ymax), got {bounds!r}")
        xmin, xmax, ymin, ymax = (V.real(n, b) for n, b in zip(("xmin", "xmax", "ymin", "ymax"), bounds))
        if xmax <= xmin or ymax <= ymin:
            raise ParameterError(f"bounds: expected xmin < xmax and ymin < ymax, got {tuple(bounds)}")
        return cls(nx=nx, ny=nx if ny is None else ny, xreal=xmax - xmin, yreal=ymax - ymin,
                   x0=xmin, y0=ymin)

    @property
    def dx(self) -> float:
        """Cell width (m)."""
        return self.xreal / self.nx

    @property
    def dy(self) -> float:
        """Cell height (m)."""
        return self.yreal / self.ny

    def centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(xc (nx,), yc (ny,))`` (m)."""
        return (self.x0 + (np.arange(self.nx) + 0.5) * self.dx,
                self.y0 + (np.arange(self.ny) + 0.5) * self.dy)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates as two (ny, nx) arrays (m)."""
        xc, yc = self.centers()
        return np.meshgrid(xc, yc)


@dataclass(frozen=True, eq=False)
class ScanImage:
    """An image on a regular grid, with physical size and units.

    Attributes
    ----------
    data : ndarray, shape (ny, nx)
        Values (``units_z``); NaN marks cells without samples (when not filled).
    xreal, yreal : float
        Physical size (m).
    x0, y0 : float
        Lower-left corner (m).
    units_xy : str
        Lateral unit, ``"m"``.
    units_z : str
        Value unit: ``"m"`` (height), ``"A"`` (tunnelling current), ``"V"`` (voltage), ...
    coverage : float
        Share of the cells that held at least one sample, in [0, 1].
    counts : ndarray of int64, shape (ny, nx), optional
        Samples per cell, when the image comes from a reconstruction.
    meta : dict of str to str, optional
        Scan metadata (line rate, set-point, ...) written to and read from ``.gwy``/``.gsf``.
    """

    data: np.ndarray
    xreal: float
    yreal: float
    x0: float = 0.0
    y0: float = 0.0
    units_xy: str = "m"
    units_z: str = "m"
    coverage: float = 1.0
    counts: np.ndarray | None = None
    meta: dict | None = None

    def __post_init__(self) -> None:
        if self.meta is not None:
            if not isinstance(self.meta, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                          for k, v in self.meta.items()):
                raise ParameterError(f"meta: expected a dict of str to str, got {self.meta!r}")
            object.__setattr__(self, "meta", dict(self.meta))
        try:
            d = np.ascontiguousarray(self.data, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise DataError(f"data: expected an array of real numbers ({exc})") from None
        if d.ndim != 2 or d.shape[0] < 1 or d.shape[1] < 1:
            raise DataError(f"data: expected a non-empty 2-D array (ny, nx), got shape {d.shape}")
        if np.isinf(d).any():
            raise DataError("data: contains inf (NaN is allowed for empty cells)")
        object.__setattr__(self, "data", d)
        V.positive("xreal", self.xreal)
        V.positive("yreal", self.yreal)
        V.real("x0", self.x0)
        V.real("y0", self.y0)
        for n in ("units_xy", "units_z"):
            u = getattr(self, n)
            if not isinstance(u, str) or not u.isascii():
                raise ParameterError(f"{n}: expected an ASCII unit string such as 'm', got {u!r}")
        V.in_range("coverage", self.coverage, 0.0, 1.0)
        if self.counts is not None:
            c = np.asarray(self.counts)
            if c.shape != d.shape:
                raise DataError(f"counts: expected shape {d.shape}, got {c.shape}")
            object.__setattr__(self, "counts", c.astype(np.int64, copy=False))

    @property
    def ny(self) -> int:
        """Number of rows."""
        return int(self.data.shape[0])

    @property
    def nx(self) -> int:
        """Number of columns."""
        return int(self.data.shape[1])

    @property
    def grid(self) -> Grid:
        """The image's :class:`Grid`."""
        return Grid(nx=self.nx, ny=self.ny, xreal=self.xreal, yreal=self.yreal, x0=self.x0, y0=self.y0)

    def with_data(self, data) -> "ScanImage":
        """Copy with new ``data`` of the same shape (sizes, units and coverage kept)."""
        d = np.asarray(data, dtype=np.float64)
        if d.shape != self.data.shape:
            raise DataError(f"data: expected shape {self.data.shape}, got {d.shape}")
        return dataclasses.replace(self, data=d)


@dataclass(frozen=True)
class RasterImages:
    """Trace and retrace images of a raster scan (same grid).

    Attributes
    ----------
    trace : ScanImage
        Samples with x increasing (direction +1).
    retrace : ScanImage
        Samples with x decreasing (direction -1).
    """

    trace: ScanImage
    retrace: ScanImage


def _bin(x, y, z, grid: Grid) -> tuple[np.ndarray, np.ndarray, int]:
    sums = np.zeros((grid.ny, grid.nx))
    counts = np.zeros((grid.ny, grid.nx), dtype=np.int64)
    skipped = _k.bin_kernel(x, y, z, float(grid.x0), float(grid.y0), float(grid.dx), float(grid.dy),
                            sums, counts)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return mean, counts, int(skipped)


def fill_empty(data: np.ndarray, grid: Grid, method: str = "idw", neighbours: int = 8,
               power: float = 2.0) -> np.ndarray:
    """Fill the NaN cells of ``data`` (ny, nx) from the finite ones.

    Parameters
    ----------
    data : ndarray, shape (ny, nx)
        Image with NaN in empty cells; not modified.
    grid : Grid
        Its grid (for physical distances).
    method : str
        ``"idw"``: :math:`\\hat z = \\sum w_i z_i / \\sum w_i`, :math:`w_i = d_i^{-p}` over the
        ``neighbours`` nearest filled cells; ``"nearest"``, ``"linear"``, ``"cubic"``:
        :func:`scipy.interpolate.griddata` (linear and cubic fall back to nearest outside the
        convex hull of the filled cells); ``"laplace"``, ``"biharmonic"``: the smooth
        interpolants of :func:`piezokit.scan.inpaint.inpaint`; ``"none"``: return a copy.
    neighbours : int
        Number of neighbours for ``"idw"`` (>= 1).
    power : float
        Exponent p of ``"idw"`` (> 0).
    """
    if method not in FILL_METHODS:
        raise ParameterError(f"fill: expected one of {FILL_METHODS}, got {method!r}")
    kn = V.integer("neighbours", neighbours, minimum=1)
    p = V.positive("power", power)
    out = np.array(data, dtype=np.float64)
    empty = np.isnan(out)
    if method == "none" or not empty.any():
        return out
    if empty.all():
        raise DataError("data: no cell holds a sample, nothing to fill from")
    if method in ("laplace", "biharmonic"):
        from piezokit.scan.inpaint import inpaint

        return inpaint(out, grid.dx, grid.dy, method)
    gx, gy = grid.mesh()
    src = np.column_stack([gx[~empty], gy[~empty]])
    dst = np.column_stack([gx[empty], gy[empty]])
    vals = out[~empty]
    if method == "idw":
        from scipy.spatial import cKDTree

        k = min(kn, len(vals))
        dist, idx = cKDTree(src).query(dst, k=k)
        dist = dist.reshape(len(dst), k)
        idx = idx.reshape(len(dst), k)
        w = 1.0 / np.maximum(dist, 1e-300) ** p
        out[empty] = (w * vals[idx]).sum(axis=1) / w.sum(axis=1)
        return out
    from scipy.interpolate import griddata

    if method != "nearest" and len(vals) < 4:
        method = "nearest"
    filled = griddata(src, vals, dst, method=method)
    bad = np.isnan(filled)
    if bad.any():
        filled[bad] = griddata(src, vals, dst[bad], method="nearest")
    out[empty] = filled
    return out


def reconstruct(x, y, z, grid: Grid, fill: str = "idw", units_z: str = "m") -> ScanImage:
    """Image of the scattered samples ``(x, y, z)`` on ``grid``: cell means, then fill.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Sample positions (m), e.g. the measured (not the nominal) tip position.
    z : array_like, shape (n,)
        Sample values (``units_z``).
    grid : Grid
        Output grid; samples outside it are ignored.
    fill : str
        How to fill cells without samples, see :func:`fill_empty` (``"none"`` leaves NaN).
    units_z : str
        Unit of ``z``.

    Returns
    -------
    ScanImage
        With ``coverage`` the share of cells that held samples and ``counts`` per cell.

    Notes
    -----
    Binning costs O(n) in a compiled loop: about 10 ms for 1e6 samples on one core (see
    ``docs/scanning.md``); the fill costs O(m log m) in the number of empty cells m.
    """
    if not isinstance(grid, Grid):
        raise ParameterError(f"grid: expected a Grid, got {type(grid).__name__}")
    xa = V.finite_array("x", x)
    ya = V.finite_array("y", y)
    za = V.finite_array("z", z)
    V.same_length(x=xa, y=ya, z=za)
    mean, counts, _ = _bin(xa, ya, za, grid)
    filled_cells = counts > 0
    if not filled_cells.any():
        raise DataError(f"x, y: no sample falls inside the grid [{grid.x0}, {grid.x0 + grid.xreal}] x "
                        f"[{grid.y0}, {grid.y0 + grid.yreal}] m")
    data = fill_empty(mean, grid, fill)
    return ScanImage(data=data, xreal=grid.xreal, yreal=grid.yreal, x0=grid.x0, y0=grid.y0,
                     units_z=units_z, coverage=float(filled_cells.mean()), counts=counts)


def reconstruct_raster(raster, path, z, nx: int, x=None, fill: str = "idw",
                       units_z: str = "m") -> RasterImages:
    """Trace and retrace images of a raster scan, one image row per scan line.

    Samples go to row = their nominal line (``path.segment``) and to the column of their x
    position, so y errors within a line do not blur the image; trace and retrace
    (``path.direction`` = ±1) are separated.

    Parameters
    ----------
    raster : Raster
        The scan (gives the box and the line spacing Δy; row k is centred on line k).
    path : ScanPath
        ``raster.sample(t)``: nominal line index and direction of each sample.
    z : array_like, shape (n,)
        Sample values.
    nx : int
        Number of columns over ``raster.width``.
    x : array_like, shape (n,), optional
        Measured x position (m); ``path.x`` by default.
    fill, units_z
        As in :func:`reconstruct`.
    """
    from piezokit.scan.trajectories import Raster, ScanPath

    if not isinstance(raster, Raster):
        raise ParameterError(f"raster: expected a Raster, got {type(raster).__name__}")
    if not isinstance(path, ScanPath):
        raise ParameterError(f"path: expected a ScanPath, got {type(path).__name__}")
    ncol = V.integer("nx", nx, minimum=1)
    za = V.finite_array("z", z)
    xa = path.x if x is None else V.finite_array("x", x)
    V.same_length(path=path.t, z=za, x=xa)
    dy = raster.line_spacing
    grid = Grid(nx=ncol, ny=raster.lines, xreal=raster.width, yreal=raster.lines * dy,
                x0=raster.x0, y0=raster.y0 - dy / 2)
    row_grid = Grid(nx=ncol, ny=raster.lines, xreal=raster.width, yreal=float(raster.lines),
                    x0=raster.x0, y0=-0.5)
    rows = path.segment.astype(np.float64)
    out = {}
    for name, sign in (("trace", 1), ("retrace", -1)):
        m = path.direction == sign
        if not m.any():
            raise DataError(f"path: no {name} samples (direction {sign:+d})")
        mean, counts, _ = _bin(np.ascontiguousarray(xa[m]), np.ascontiguousarray(rows[m]),
                               np.ascontiguousarray(za[m]), row_grid)
        data = fill_empty(mean, grid, fill)
        out[name] = ScanImage(data=data, xreal=grid.xreal, yreal=grid.yreal, x0=grid.x0, y0=grid.y0,
                              units_z=units_z, coverage=float((counts > 0).mean()), counts=counts)
    return RasterImages(**out)


def surface_image(surface, grid: Grid) -> ScanImage:
    """The true surface evaluated at the cell centres of ``grid`` (heights in m)."""
    if not isinstance(grid, Grid):
        raise ParameterError(f"grid: expected a Grid, got {type(grid).__name__}")
    if not callable(getattr(surface, "height", None)):
        raise ParameterError(f"surface: expected a surface with height(x, y), got {type(surface).__name__}")
    gx, gy = grid.mesh()
    return ScanImage(data=surface.height(gx, gy), xreal=grid.xreal, yreal=grid.yreal,
                     x0=grid.x0, y0=grid.y0, units_z="m", coverage=1.0)


def _plane_fit(data: np.ndarray, grid: Grid) -> np.ndarray:
    """Least-squares plane a + b x + c y through the finite cells, evaluated on the grid."""
    gx, gy = grid.mesh()
    ok = np.isfinite(data)
    if ok.sum() < 3:
        raise DataError(f"image: a plane needs at least 3 finite cells, got {int(ok.sum())}")
    xs = (gx - gx.mean()) / grid.xreal
    ys = (gy - gy.mean()) / grid.yreal
    a = np.column_stack([np.ones(ok.sum()), xs[ok], ys[ok]])
    coef, *_ = np.linalg.lstsq(a, data[ok], rcond=None)
    return coef[0] + coef[1] * xs + coef[2] * ys


def level_plane(image: ScanImage) -> ScanImage:
    """Subtract the least-squares mean plane (Gwyddion "Level data by mean plane subtraction").

    .. math:: Z' = Z - (a + b x + c y), \\quad (a, b, c) = \\arg\\min \\sum (Z - a - bx - cy)^2

    NaN cells are ignored in the fit and stay NaN.
    """
    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    return image.with_data(image.data - _plane_fit(image.data, image.grid))


def level_lines(image: ScanImage, method: str = "median") -> ScanImage:
    """Align rows (Gwyddion "Align rows"): make every row's offset zero.

    Parameters
    ----------
    image : ScanImage
        Image whose rows are scan lines.
    method : str
        ``"median"`` or ``"mean"``: subtract each row's median / mean; ``"linear"``: subtract
        each row's least-squares line (offset and slope along x).
    """
    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    if method not in ("median", "mean", "linear"):
        raise ParameterError(f"method: expected 'median', 'mean' or 'linear', got {method!r}")
    d = image.data.copy()
    if method == "median":
        d -= _row_stat(d, np.median)
    elif method == "mean":
        d -= _row_stat(d, np.mean)
    else:
        xc, _ = image.grid.centers()
        xs = (xc - xc.mean()) / image.xreal
        for k in range(d.shape[0]):
            ok = np.isfinite(d[k])
            if ok.sum() >= 2:
                b, a = np.polyfit(xs[ok], d[k, ok], 1)
                d[k] -= a + b * xs
            elif ok.any():
                d[k] -= d[k, ok].mean()
    return image.with_data(d)


def _row_stat(d: np.ndarray, fn) -> np.ndarray:
    out = np.zeros((d.shape[0], 1))
    for k in range(d.shape[0]):
        ok = np.isfinite(d[k])
        if ok.any():
            out[k, 0] = fn(d[k, ok])
    return out


def rms(values) -> float:
    """Root mean square of the finite entries."""
    a = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(a)
    if not ok.any():
        raise DataError("values: no finite entry")
    return float(math.sqrt(np.mean(a[ok] ** 2)))

"""Figures of merit comparing a reconstructed image with the true surface.

With :math:`E = Z - Z_\\text{true} - P`, where P removes what levelling would remove from
the difference (nothing, its mean, or its least-squares plane):

.. math:: \\text{RMS} = \\sqrt{\\tfrac1m \\sum E^2}, \\qquad
          \\rho = \\frac{\\operatorname{cov}(Z - P, Z_\\text{true})}
                       {\\sigma(Z - P)\\,\\sigma(Z_\\text{true})}

over the m cells that are finite in both. Levelling the *difference* (rather than each image
alone) leaves the true surface's own tilt or mean untouched, so a tilted sample reconstructed
with only an offset error scores zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezokit.errors import DataError, ParameterError
from piezokit.scan.imaging import ScanImage, _plane_fit, surface_image

LEVELS = ("none", "mean", "plane")


@dataclass(frozen=True)
class ImageComparison:
    """Result of :func:`compare_images`.

    Attributes
    ----------
    rms_error : float
        RMS of the (levelled) difference (units_z).
    rms_error_percent : float
        rms_error as % of the true image's range (peak to valley).
    max_error : float
        Largest |difference| (units_z).
    correlation : float
        Pearson correlation of the levelled image with the truth, in [-1, 1].
    cells : int
        Number of cells compared.
    """

    rms_error: float
    rms_error_percent: float
    max_error: float
    correlation: float
    cells: int


def compare_images(image: ScanImage, truth, level: str = "plane") -> ImageComparison:
    """Compare ``image`` with ``truth`` (a ScanImage of the same shape, or a surface with
    ``height(x, y)``, then evaluated at the image's cell centres).

    Parameters
    ----------
    image : ScanImage
        Reconstructed image; NaN cells are skipped.
    truth : ScanImage or surface
        Reference.
    level : str
        ``"none"``, ``"mean"`` (remove the mean difference) or ``"plane"`` (remove the
        least-squares plane of the difference).
    """
    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    if level not in LEVELS:
        raise ParameterError(f"level: expected one of {LEVELS}, got {level!r}")
    if not isinstance(truth, ScanImage):
        truth = surface_image(truth, image.grid)
    if truth.data.shape != image.data.shape:
        raise DataError(f"truth: expected shape {image.data.shape}, got {truth.data.shape}")
    z = image.data
    zt = truth.data
    diff = z - zt
    ok = np.isfinite(diff)
    m = int(ok.sum())
    if m < 3:
        raise DataError(f"image: fewer than 3 cells are finite in both images ({m})")
    if level == "mean":
        corr = np.nanmean(np.where(ok, diff, np.nan))
    elif level == "plane":
        corr = _plane_fit(np.where(ok, diff, np.nan), image.grid)
    else:
        corr = 0.0
    e = (diff - corr)[ok]
    zl = (z - corr)[ok]
    t = zt[ok]
    rng = float(t.max() - t.min())
    rmse = float(math.sqrt(np.mean(e**2)))
    sa, sb = zl.std(), t.std()
    rho = float(np.mean((zl - zl.mean()) * (t - t.mean())) / (sa * sb)) if sa > 0 and sb > 0 else float("nan")
    return ImageComparison(rms_error=rmse, rms_error_percent=100 * rmse / rng if rng > 0 else float("inf"),
                           max_error=float(np.abs(e).max()), correlation=rho, cells=m)


# ------------------------------------------------------------------ the microscopist's metrics


def level_standard(image: ScanImage, rows: bool = True) -> ScanImage:
    """The usual first processing of an SPM image: mean-plane subtraction, then row alignment
    by the median of each row (Gwyddion "Level data by mean plane subtraction" followed by
    "Align rows", method *median*).

    The median row alignment removes the line-to-line offsets of a raster (z drift, the slow
    part of the cross-coupling) and leaves terraces intact where a row crosses a step
    (the median keeps to the terrace holding most of the row). ``rows=False`` stops after
    the plane: for spiral and Lissajous images, whose rows are not scan lines.
    """
    from piezokit.scan.imaging import level_lines, level_plane

    p = level_plane(image)
    return level_lines(p, "median") if rows else p


def levelled_comparison(image: ScanImage, truth, rows: bool = True) -> ImageComparison:
    """:func:`compare_images` of ``image`` and ``truth`` after :func:`level_standard` of both
    (the truth as a ScanImage or a surface evaluated on the image grid; ``rows`` as there),
    with only the mean of the difference removed: what the user sees against what is there.
    Cells that are NaN in ``image`` are left out of the truth's levelling too."""
    if not isinstance(truth, ScanImage):
        truth = surface_image(truth, image.grid)
    truth = truth.with_data(np.where(np.isfinite(image.data), truth.data, np.nan))
    return compare_images(level_standard(image, rows), level_standard(truth, rows), level="mean")


@dataclass(frozen=True)
class LatticeFit:
    """Lattice geometry measured from the first-order peaks of an image's Fourier transform.

    Attributes
    ----------
    constant : float
        Lattice constant a (m): the mean over the three peak pairs of 2/(√3 |f_i|), f_i the
        spatial frequency of the i-th row family (a triangular lattice's rows are a√3/2 apart).
    angle : float
        Orientation of a_1 (rad, in [0, π/3)): the mean of arg(f_i) − 30° − i·60°.
    anisotropy : float
        (max − min) / mean of the three row spacings: 0 for an undistorted lattice; a stretch
        of one axis by ε gives about ε.
    frequencies : ndarray, shape (3, 2)
        The three peak frequencies (1/m), sorted by angle in [0, π).
    """

    constant: float
    angle: float
    anisotropy: float
    frequencies: np.ndarray


def measure_lattice(image: ScanImage, constant_hint: float, highpass: float | None = None,
                    pad: int = 8) -> LatticeFit:
    """Measure a triangular lattice's constant and angle from ``image`` (FFT peaks).

    Parameters
    ----------
    image : ScanImage
        Image (NaN cells are set to the mean); square pixels are not required.
    constant_hint : float
        Expected lattice constant (m); peaks are searched for at row spacings within ±30 %.
    highpass : float, optional
        σ (m) of the Gaussian whose smoothed image is subtracted first, so that steps and
        tilt do not leak into the peaks; default ``constant_hint``.
    pad : int
        Zero-padding factor of the FFT (>= 1); the peak is then refined by a parabola through
        its neighbours along each axis, giving sub-bin precision.

    Notes
    -----
    The image is high-passed, multiplied by a Hann window and zero-padded; the three
    strongest local maxima of |F| in the annulus are taken 60° apart (one per row family),
    each refined to sub-bin precision.
    """
    from scipy.ndimage import gaussian_filter

    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    a0 = float(constant_hint)
    if not (math.isfinite(a0) and a0 > 0):
        raise ParameterError(f"constant_hint: expected a positive length in m, got {constant_hint!r}")
    if not isinstance(pad, int) or pad < 1:
        raise ParameterError(f"pad: expected an integer >= 1, got {pad!r}")
    dx, dy = image.xreal / image.nx, image.yreal / image.ny
    if 2 * max(dx, dy) >= math.sqrt(3) / 2 * a0:
        raise DataError(f"image: pixels of {max(dx, dy):.3g} m cannot resolve rows {math.sqrt(3) / 2 * a0:.3g} m "
                        "apart (fewer than two pixels per period)")
    d = np.where(np.isfinite(image.data), image.data, np.nanmean(image.data))
    s = a0 if highpass is None else float(highpass)
    d = d - gaussian_filter(d, (s / dy, s / dx), mode="nearest")
    w = np.outer(np.hanning(image.ny), np.hanning(image.nx))
    ny, nx = pad * image.ny, pad * image.nx
    spec = np.abs(np.fft.fftshift(np.fft.fft2(d * w, s=(ny, nx))))
    fx = np.fft.fftshift(np.fft.fftfreq(nx, dx))
    fy = np.fft.fftshift(np.fft.fftfreq(ny, dy))
    FX, FY = np.meshgrid(fx, fy)
    fr = np.hypot(FX, FY)
    f0 = 2 / (math.sqrt(3) * a0)
    ring = (fr > f0 / 1.3) & (fr < f0 * 1.3) & (FY >= 0)
    found = []
    masked = np.where(ring, spec, 0.0)
    for _ in range(3):
        k = np.unravel_index(int(np.argmax(masked)), masked.shape)
        if masked[k] <= 0:
            raise DataError("image: fewer than three lattice peaks found in the Fourier transform")
        found.append(_refine(spec, k, fx, fy))
        ang = math.atan2(FY[k], FX[k])
        th = np.arctan2(FY, FX)
        dth = np.abs((th - ang + math.pi / 2) % math.pi - math.pi / 2)
        masked = np.where(dth < math.radians(20), 0.0, masked)  # the same row family (and its mirror)
    f = np.array(found)
    ang = np.mod(np.arctan2(f[:, 1], f[:, 0]), math.pi)
    order = np.argsort(ang)
    f, ang = f[order], ang[order]
    spacing = 1 / np.hypot(f[:, 0], f[:, 1])
    const = float(np.mean(2 / math.sqrt(3) * spacing))
    # arg(f_i) = β + 30° + i·60° (mod 60°): circular mean on the 60° circle
    phase = np.exp(6j * (ang - math.pi / 6))
    beta = float(np.mod(np.angle(phase.mean()) / 6, math.pi / 3))
    return LatticeFit(constant=const, angle=beta, anisotropy=float(np.ptp(spacing) / spacing.mean()),
                      frequencies=f)


def _refine(spec: np.ndarray, k, fx: np.ndarray, fy: np.ndarray) -> tuple[float, float]:
    """Sub-bin peak position (parabola through the log-magnitudes of the neighbours)."""
    i, j = k
    out = []
    for axis, (n, grid, c) in enumerate(((spec.shape[1], fx, j), (spec.shape[0], fy, i))):
        if 0 < c < n - 1:
            a = [spec[i, c - 1], spec[i, c], spec[i, c + 1]] if axis == 0 else [spec[c - 1, j], spec[c, j], spec[c + 1, j]]
            la = np.log(np.maximum(a, 1e-300))
            den = la[0] - 2 * la[1] + la[2]
            delta = 0.5 * (la[0] - la[2]) / den if den < 0 else 0.0
        else:
            delta = 0.0
        out.append(grid[c] + delta * (grid[1] - grid[0]))
    return out[0], out[1]


def step_height(image: ScanImage, terrace_index: np.ndarray, exclude: np.ndarray | None = None) -> float:
    """Step height (units_z) fitted as Gwyddion's step tools do with marked terraces.

    Least squares of :math:`Z = a + b x + c y + h\\,n` over the cells, n the terrace index of
    each cell (``terrace_index``, integers, e.g. from the true surface's
    :class:`~piezokit.scan.surfaces.Terraces`), so the plane and the step height are fitted
    together; ``exclude`` (bool, same shape) drops cells, e.g. near step edges.
    """
    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    n = np.asarray(terrace_index, dtype=np.float64)
    if n.shape != image.data.shape:
        raise DataError(f"terrace_index: expected shape {image.data.shape}, got {n.shape}")
    ok = np.isfinite(image.data)
    if exclude is not None:
        ex = np.asarray(exclude, dtype=bool)
        if ex.shape != image.data.shape:
            raise DataError(f"exclude: expected shape {image.data.shape}, got {ex.shape}")
        ok &= ~ex
    if len(np.unique(n[ok])) < 2:
        raise DataError("terrace_index: the kept cells lie on fewer than two terraces")
    return _plane_and_steps(image, n, ok)[1]


def _plane_and_steps(image: ScanImage, n: np.ndarray, ok: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The fitted plane a + b x + c y on the grid and the step height h of :func:`step_height`."""
    if ok is None:
        ok = np.isfinite(image.data)
    gx, gy = image.grid.mesh()
    xs = (gx - gx.mean()) / image.xreal
    ys = (gy - gy.mean()) / image.yreal
    a = np.column_stack([np.ones(ok.sum()), xs[ok], ys[ok], n[ok]])
    coef, *_ = np.linalg.lstsq(a, image.data[ok], rcond=None)
    return coef[0] + coef[1] * xs + coef[2] * ys, float(coef[3])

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

"""AFM tip convolution: the image of a surface taken with a tip of finite size.

A rigid tip of apex shape :math:`t(\\mathbf r) \\le 0` (apex at 0) touching the surface S
from above rests at the height

.. math:: I(\\mathbf r) = \\max_{\\boldsymbol\\rho} \\big[S(\\mathbf r + \\boldsymbol\\rho)
          + t(\\boldsymbol\\rho)\\big],

the grey-scale (morphological) dilation of S by t (Villarrubia, J. Res. NIST 102, 425,
1997), computed by :func:`scipy.ndimage.grey_dilation` with the tip as the structuring
element. Edges of a grating are broadened by the tip's flanks; trenches narrower than the
tip are not reached.

Tips: ``"parabolic"`` :math:`t = -\\rho^2/(2R)`, ``"spherical"``
:math:`t = \\sqrt{R^2 - \\rho^2} - R` (−∞ beyond ρ = R, i.e. the sphere's flanks are vertical
there), both with apex radius R; ``"cone"`` of half angle θ with a spherical apex of radius
R.
"""

from __future__ import annotations

import math

import numpy as np

from piezokit.errors import ParameterError
from piezokit.scan.imaging import ScanImage

SHAPES = ("parabolic", "spherical", "cone")


def tip_profile(shape: str, radius: float, dx: float, dy: float, half_width: float,
                half_angle: float = math.radians(20)) -> np.ndarray:
    """The tip height t(ρ) ≤ 0 (m) on a (2m+1) × (2n+1) pixel stencil reaching ``half_width``.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    radius : float
        Apex radius R (m, > 0); commercial AFM tips: 2–10 nm sharp, 20–50 nm standard.
    dx, dy : float
        Pixel sizes (m).
    half_width : float
        Lateral reach of the stencil (m); the tip is ignored beyond it.
    half_angle : float
        Cone half angle θ (rad, in (0, π/2)), for ``"cone"`` only.
    """
    if shape not in SHAPES:
        raise ParameterError(f"shape: expected one of {SHAPES}, got {shape!r}")
    if not (radius > 0 and math.isfinite(radius)):
        raise ParameterError(f"radius: expected a positive tip radius in m, got {radius!r}")
    if not (0 < half_angle < math.pi / 2):
        raise ParameterError(f"half_angle: expected an angle in (0, pi/2) rad, got {half_angle!r}")
    m = max(int(math.ceil(half_width / dx)), 1)
    n = max(int(math.ceil(half_width / dy)), 1)
    px, py = np.meshgrid(np.arange(-m, m + 1) * dx, np.arange(-n, n + 1) * dy)
    rho = np.hypot(px, py)
    if shape == "parabolic":
        return -rho**2 / (2 * radius)
    if shape == "spherical":
        with np.errstate(invalid="ignore"):
            return np.where(rho <= radius, np.sqrt(np.maximum(radius**2 - rho**2, 0.0)) - radius, -np.inf)
    # cone tangent to the apex sphere at rho_t = R cos(theta)
    rt = radius * math.cos(half_angle)
    sphere = np.sqrt(np.maximum(radius**2 - np.minimum(rho, rt) ** 2, 0.0)) - radius
    cone = sphere - (rho - rt) / math.tan(half_angle)
    return np.where(rho <= rt, sphere, cone)


def _reach(shape: str, radius: float, span: float, half_angle: float) -> float:
    """Distance (m) at which the tip has risen by ``span``: beyond it, it cannot touch."""
    span = max(span, 1e-300)
    if shape == "parabolic":
        return math.sqrt(2 * radius * span)
    if span >= radius:  # the sphere's equator, or the cone's flank
        return radius if shape == "spherical" else _cone_reach(radius, span, half_angle)
    sphere = math.sqrt(2 * radius * span - span**2)
    return sphere if shape == "spherical" else min(sphere, _cone_reach(radius, span, half_angle))


def _cone_reach(radius: float, span: float, half_angle: float) -> float:
    drop = radius * (1 - math.sin(half_angle))  # the sphere's drop where the cone takes over
    if span <= drop:
        return math.sqrt(2 * radius * span - span**2)
    return radius * math.cos(half_angle) + (span - drop) * math.tan(half_angle)


def tip_dilation(image: ScanImage, radius: float, shape: str = "parabolic",
                 half_angle: float = math.radians(20), half_width: float | None = None) -> ScanImage:
    """The image ``image`` (true heights, m) would give with a tip of apex ``radius`` (m).

    ``half_width`` (m) bounds the stencil; by default the distance at which the tip has
    risen by the image's full height range (beyond it the tip cannot touch).
    """
    from scipy.ndimage import grey_dilation

    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    d = image.data
    if not np.isfinite(d).all():
        raise ParameterError("image: tip dilation needs an image without empty (NaN) cells")
    dx, dy = image.xreal / image.nx, image.yreal / image.ny
    if half_width is None:
        half_width = _reach(shape, radius, float(d.max() - d.min()), half_angle)
        half_width = max(half_width, max(dx, dy))
        half_width = min(half_width, max(image.xreal, image.yreal))
    t = tip_profile(shape, radius, dx, dy, half_width, half_angle)
    finite = np.isfinite(t)
    out = grey_dilation(d, footprint=finite, structure=np.where(finite, t, 0.0), mode="nearest")
    return image.with_data(out)


def tip_surface(surface, grid, radius: float, shape: str = "parabolic",
                half_angle: float = math.radians(20)):
    """``surface`` as seen through the tip: the dilated image on ``grid`` as an
    :class:`~piezokit.scan.surfaces.ImageSurface`, usable wherever a surface is (e.g. the
    sample of a simulated AFM scan of the seed 004 grating)."""
    from piezokit.scan.imaging import surface_image
    from piezokit.scan.surfaces import ImageSurface

    return ImageSurface.from_image(tip_dilation(surface_image(surface, grid), radius, shape, half_angle))

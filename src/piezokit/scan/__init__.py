"""Scan trajectories, sample surfaces, image reconstruction and image metrics.

See ``docs/scanning.md``. Gwyddion files: :mod:`piezokit.io.gwy`.
"""

from piezokit.scan.imaging import (
    Grid,
    RasterImages,
    ScanImage,
    fill_empty,
    level_lines,
    level_plane,
    reconstruct,
    reconstruct_raster,
    rms,
    surface_image,
)
from piezokit.scan.metrics import ImageComparison, compare_images
from piezokit.scan.render import render_image_png, render_path_png
from piezokit.scan.surfaces import (
    HexagonalLattice,
    ImageSurface,
    Plane,
    PointDefects,
    RoughSurface,
    STEP_HEIGHTS,
    Sinusoid,
    StripeGrating,
    SurfaceSum,
    Terraces,
    along_path,
)
from piezokit.scan.trajectories import Lissajous, Raster, ScanPath, Spiral, path_coverage

__all__ = [
    "Grid", "RasterImages", "ScanImage", "fill_empty", "level_lines", "level_plane", "reconstruct",
    "reconstruct_raster", "rms", "surface_image",
    "ImageComparison", "compare_images",
    "render_image_png", "render_path_png",
    "HexagonalLattice", "ImageSurface", "Plane", "PointDefects", "RoughSurface", "STEP_HEIGHTS", "Sinusoid", "StripeGrating", "SurfaceSum", "Terraces",
    "along_path",
    "Lissajous", "Raster", "ScanPath", "Spiral", "path_coverage",
]

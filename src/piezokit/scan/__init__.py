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
from piezokit.scan.drift import Drift, DriftEstimate, correct_drift, crossing_pairs, height_seen
from piezokit.scan.inpaint import inpaint
from piezokit.scan.metrics import (ImageComparison, LatticeFit, compare_images, level_standard, levelled_comparison,
                                   measure_lattice, step_height)
from piezokit.scan.tip import tip_dilation, tip_profile, tip_surface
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
    "Drift", "DriftEstimate", "correct_drift", "crossing_pairs", "height_seen", "inpaint",
    "ImageComparison", "LatticeFit", "compare_images", "level_standard", "levelled_comparison", "measure_lattice",
    "step_height", "tip_dilation", "tip_profile", "tip_surface",
    "render_image_png", "render_path_png",
    "HexagonalLattice", "ImageSurface", "Plane", "PointDefects", "RoughSurface", "STEP_HEIGHTS", "Sinusoid", "StripeGrating", "SurfaceSum", "Terraces",
    "along_path",
    "Lissajous", "Raster", "ScanPath", "Spiral", "path_coverage",
]

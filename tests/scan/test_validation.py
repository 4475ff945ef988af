"""Bad input gets a one-line error that names the argument."""

import math

import numpy as np
import pytest

from piezokit.errors import DataError, ParameterError
from piezokit.scan import (Grid, HexagonalLattice, ImageSurface, Lissajous, Raster, ScanImage, Sinusoid, Spiral,
                           StripeGrating, SurfaceSum, Terraces, compare_images, reconstruct, reconstruct_raster)

G = Grid(nx=8, ny=8, xreal=1e-6, yreal=1e-6)
OK = np.linspace(0, 1e-6, 10)

CASES = [
    (lambda: Raster(width=-1e-6), ParameterError, "width"),
    (lambda: Raster(height=0.0), ParameterError, "height"),
    (lambda: Raster(lines=1), ParameterError, "lines"),
    (lambda: Raster(lines=3.0), ParameterError, "lines"),
    (lambda: Raster(line_rate=math.nan), ParameterError, "line_rate"),
    (lambda: Raster(turnaround=0.5), ParameterError, "turnaround"),
    (lambda: Raster(step_fraction=1.5), ParameterError, "step_fraction"),
    (lambda: Raster.for_duration(1e-6, 1e-6, 10, 0.0), ParameterError, "duration"),
    (lambda: Spiral(duration=0.0), ParameterError, "duration"),
    (lambda: Spiral(radius=-1.0), ParameterError, "radius"),
    (lambda: Spiral(timing="fast"), ParameterError, "timing"),
    (lambda: Spiral.from_pitch(1e-6, 0.0, 1.0), ParameterError, "pitch"),
    (lambda: Lissajous(fx=0.0), ParameterError, "fx"),
    (lambda: Lissajous(duration=-1.0), ParameterError, "duration"),
    (lambda: Lissajous.for_coverage(1e-6, 1e-6, 1.0, 16, coverage=1.5), ParameterError, "coverage"),
    (lambda: Raster().sample([0.0, math.nan]), DataError, "timepts"),
    (lambda: Raster().time_grid(0.0), ParameterError, "dt"),
    (lambda: StripeGrating(period=1e-6, depth=1e-8, duty_cycle=1.0), ParameterError, "duty_cycle"),
    (lambda: StripeGrating(period=-1e-6, depth=1e-8), ParameterError, "period"),
    (lambda: HexagonalLattice(constant=0.0), ParameterError, "constant"),
    (lambda: Terraces(step_height=1e-10, terrace_width=1e-8, edge_width=2e-8), ParameterError, "edge_width"),
    (lambda: Sinusoid.from_temporal(1e-10, 1000.0, 0.0), ParameterError, "speed"),
    (lambda: Sinusoid(wavelength=0.0), ParameterError, "wavelength"),
    (lambda: ImageSurface(np.full((3, 3), np.nan), 1e-6, 1e-6), DataError, "data"),
    (lambda: SurfaceSum(()), ParameterError, "parts"),
    (lambda: SurfaceSum((1.0,)), ParameterError, "parts[0]"),
    (lambda: Grid(nx=0, ny=8, xreal=1e-6, yreal=1e-6), ParameterError, "nx"),
    (lambda: Grid.from_bounds((1.0, 0.0, 0.0, 1.0), 8), ParameterError, "bounds"),
    (lambda: reconstruct(OK, OK[:-1], OK, G), DataError, "x has 10, y has 9"),
    (lambda: reconstruct(OK, OK, np.r_[OK[:-1], math.nan], G), DataError, "z: contains NaN"),
    (lambda: reconstruct(OK + 1.0, OK, OK, G), DataError, "no sample falls inside"),
    (lambda: reconstruct(OK, OK, OK, G, fill="magic"), ParameterError, "fill"),
    (lambda: reconstruct(OK, OK, OK, (8, 8)), ParameterError, "grid"),
    (lambda: reconstruct_raster(Raster(), Raster().sample(OK), OK[:5], nx=8), DataError, "z has 5"),
    (lambda: ScanImage(np.zeros(4), 1e-6, 1e-6), DataError, "data"),
    (lambda: ScanImage(np.zeros((2, 2)), -1e-6, 1e-6), ParameterError, "xreal"),
    (lambda: ScanImage(np.zeros((2, 2)), 1e-6, 1e-6, coverage=2.0), ParameterError, "coverage"),
    (lambda: compare_images(ScanImage(np.zeros((4, 4)), 1e-6, 1e-6), ScanImage(np.zeros((3, 3)), 1e-6, 1e-6)),
     DataError, "truth"),
    (lambda: compare_images(ScanImage(np.zeros((4, 4)), 1e-6, 1e-6), Sinusoid(), level="tilt"),
     ParameterError, "level"),
]


@pytest.mark.parametrize("make, exc, needle", CASES, ids=[c[2] for c in CASES])
def test_bad_input_raises_a_named_one_line_error(make, exc, needle):
    with pytest.raises(exc) as info:
        make()
    msg = str(info.value)
    assert needle in msg and "\n" not in msg

"""Image metrics of piezokit.scan.metrics against independent constructions."""

import math

import numpy as np
import pytest

from piezokit.errors import DataError, ParameterError
from piezokit.scan import (Grid, HexagonalLattice, Plane, Raster, ScanImage, SurfaceSum, Terraces, along_path,
                           reconstruct_raster, surface_image)
from piezokit.scan.metrics import (level_standard, levelled_comparison, measure_lattice, step_height)

GRID = Grid(nx=128, ny=128, xreal=10e-9, yreal=10e-9, x0=-5e-9, y0=-5e-9)


@pytest.mark.parametrize("constant,angle", [(0.246e-9, 0.0), (0.246e-9, 0.2), (0.25e-9, 0.7), (0.24e-9, 1.0)])
def test_lattice_constant_and_angle_measured_back_within_one_percent(constant, angle):
    lat = HexagonalLattice(constant=constant, corrugation=30e-12, angle=angle, x0=0.1e-9)
    steps = Terraces.monatomic("hopg", 4e-9, angle=0.3, edge_width=0.3e-9)
    img = surface_image(SurfaceSum((lat, steps, Plane(slope_x=0.01))), GRID)
    fit = measure_lattice(img, 0.246e-9)
    assert fit.constant == pytest.approx(constant, rel=0.01)
    assert abs((fit.angle - angle + math.pi / 6) % (math.pi / 3) - math.pi / 6) < math.radians(0.5)
    assert fit.anisotropy < 0.01


def test_lattice_stretch_shows_as_constant_and_anisotropy():
    # a 5 % stretch along x of the image (x positions of the samples scaled by 1.05)
    lat = HexagonalLattice.hopg(angle=0.2)
    gx, gy = GRID.mesh()
    img = ScanImage(lat.height(gx / 1.05, gy), GRID.xreal, GRID.yreal, GRID.x0, GRID.y0)
    fit = measure_lattice(img, 0.246e-9)
    assert 0.02 < fit.anisotropy < 0.08
    assert fit.constant > 0.246e-9 * 1.01


def test_lattice_needs_two_pixels_per_row():
    img = surface_image(HexagonalLattice.hopg(), Grid(nx=64, ny=64, xreal=20e-9, yreal=20e-9))
    with pytest.raises(DataError, match="pixels"):
        measure_lattice(img, 0.246e-9)
    with pytest.raises(ParameterError, match="constant_hint"):
        measure_lattice(img, -1.0)


def test_step_height_fit_recovers_the_step_under_a_tilt():
    ter = Terraces.monatomic("si111", 3e-9, angle=-0.4, offset=0.2e-9)
    img = surface_image(SurfaceSum((ter, Plane(offset=1e-9, slope_x=0.02, slope_y=-0.01), HexagonalLattice.hopg())), GRID)
    gx, gy = GRID.mesh()
    h = step_height(img, ter.index(gx, gy))
    assert h == pytest.approx(0.3136e-9, abs=3e-12)


def test_standard_levelling_removes_plane_and_line_offsets():
    rng = np.random.default_rng(0)
    truth = surface_image(HexagonalLattice.hopg(), GRID)
    offsets = rng.normal(0, 1e-10, (GRID.ny, 1))
    tilted = truth.with_data(truth.data + 0.01 * GRID.mesh()[0] + offsets)
    c = levelled_comparison(tilted, truth)
    assert c.rms_error < 2e-12 and c.correlation > 0.99
    assert level_standard(tilted).data.shape == truth.data.shape


def test_perfect_tracker_reproduces_the_surface_within_interpolation_error():
    # a tip that follows the reference exactly: the image differs from the surface only by the
    # cell averaging of the raster (bounded by the slope times the pixel, |grad z| dx / sqrt(12))
    surf = SurfaceSum((HexagonalLattice.hopg(angle=0.2), Terraces.monatomic("hopg", 4e-9, angle=0.3, edge_width=0.3e-9)))
    dy = 10e-9 / 128
    r = Raster(width=10e-9, height=10e-9 - dy, lines=128, line_rate=50.0, turnaround=0.1, x0=-5e-9,
               y0=-5e-9 + dy / 2)
    p = r.sample(r.time_grid(r.duration / 1_000_000))
    img = reconstruct_raster(r, p, along_path(surf, p), 128, fill="nearest").trace
    truth = surface_image(surf, img.grid)
    err = img.data - truth.data
    gx, gy = np.gradient(truth.data, img.xreal / 128)
    bound = np.sqrt(np.mean(gx**2)) * (img.xreal / 128) / math.sqrt(12)
    assert np.sqrt(np.mean(err**2)) < 1.5 * bound
    assert levelled_comparison(img, truth).correlation > 0.99
    # and the lattice seen by that image is the true one
    assert measure_lattice(img, 0.246e-9).constant == pytest.approx(0.246e-9, rel=0.01)


# --------------------------------------------------------------------- non-raster reconstruction
from piezokit.scan import Lissajous, RoughSurface, path_coverage, reconstruct  # noqa: E402
from piezokit.scan.inpaint import inpaint  # noqa: E402


def test_inpaint_is_exact_on_known_cells_and_on_a_plane():
    rng = np.random.default_rng(3)
    gx, gy = np.meshgrid(np.arange(40.0), np.arange(30.0))
    plane = 0.3 * gx - 0.2 * gy + 1.0
    holes = plane.copy()
    holes[rng.uniform(size=plane.shape) < 0.6] = np.nan
    for m in ("laplace", "biharmonic"):
        out = inpaint(holes, method=m)
        known = np.isfinite(holes)
        np.testing.assert_array_equal(out[known], plane[known])
    # the thin plate reproduces a plane through its holes (the membrane does not, at the edges)
    np.testing.assert_allclose(inpaint(holes, method="biharmonic"), plane, atol=1e-8)


def test_lissajous_at_half_coverage_beats_nearest_neighbour():
    surf = SurfaceSum((RoughSurface(rms=0.1e-9, correlation_length=0.8e-9, extent=12e-9, seed=4), HexagonalLattice.hopg()))
    grid = Grid(nx=64, ny=64, xreal=10e-9, yreal=10e-9, x0=-5e-9, y0=-5e-9)
    liss = Lissajous.for_coverage(10e-9, 10e-9, 1.0, 64, coverage=0.5)
    p = liss.sample(liss.time_grid(2e-6))
    cov = path_coverage(p.x, p.y, liss.bounds(), (64, 64))
    assert 0.45 < cov < 0.6
    z = along_path(surf, p)
    truth = surface_image(surf, grid)
    err = {m: np.sqrt(np.mean((reconstruct(p.x, p.y, z, grid, fill=m).data - truth.data) ** 2))
           for m in ("nearest", "linear", "biharmonic")}
    assert err["linear"] < 0.85 * err["nearest"]
    assert err["biharmonic"] < 0.85 * err["nearest"]

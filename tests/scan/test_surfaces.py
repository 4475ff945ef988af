import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from piezokit.scan import (Grid, HexagonalLattice, ImageSurface, Plane, Raster, Sinusoid, StripeGrating,
                           SurfaceSum, Terraces, along_path, surface_image)

rng = np.random.default_rng(0)


@given(angle=st.floats(-math.pi, math.pi), constant=st.floats(1e-10, 1e-8),
       x0=st.floats(-1e-9, 1e-9), y0=st.floats(-1e-9, 1e-9))
def test_hexagonal_lattice_is_periodic_with_its_lattice_vectors(angle, constant, x0, y0):
    lat = HexagonalLattice(constant=constant, corrugation=1e-10, angle=angle, x0=x0, y0=y0)
    a1, a2 = lat.lattice_vectors()
    assert np.linalg.norm(a1) == pytest.approx(constant) and np.linalg.norm(a2) == pytest.approx(constant)
    assert np.dot(a1, a2) == pytest.approx(0.5 * constant**2)  # 60° apart
    x = x0 + rng.uniform(-5, 5, 200) * constant
    y = y0 + rng.uniform(-5, 5, 200) * constant
    z = lat.height(x, y)
    for v in (a1, a2, 3 * a1 - 2 * a2):
        np.testing.assert_allclose(lat.height(x + v[0], y + v[1]), z, atol=1e-9 * 1e-10)
    # maxima (= corrugation) on the lattice points, everything in [0, corrugation]
    assert lat.height(x0, y0) == pytest.approx(1e-10)
    assert z.min() >= -1e-22 and z.max() <= 1e-10 * (1 + 1e-12)
    # not periodic with half a lattice vector
    assert not np.allclose(lat.height(x + a1[0] / 2, y + a1[1] / 2), z, atol=1e-12)


def test_graphite_lattice_period_seen_along_x():
    lat = HexagonalLattice()  # graphite, a = 0.246 nm
    x = np.linspace(0, 20 * 0.246e-9, 20 * 64 + 1)
    z = lat.height(x, 0.0)
    spec = np.abs(np.fft.rfft(z - z.mean()))
    k = np.argmax(spec)
    assert k == 20  # 20 periods over the line: the period is a


@given(period=st.floats(1e-8, 1e-5), duty=st.floats(0.05, 0.95), angle=st.floats(-1.5, 1.5))
def test_stripe_grating_period_and_duty_cycle(period, duty, angle):
    g = StripeGrating(period=period, depth=20e-9, duty_cycle=duty, angle=angle, offset=0.3 * period)
    u = np.linspace(0, 50 * period, 200_001)[:-1]
    x, y = u * math.cos(angle), u * math.sin(angle)
    z = g.height(x, y)
    assert set(np.unique(z)) <= {0.0, 20e-9}
    assert np.mean(z > 0) == pytest.approx(duty, abs=2e-3)
    # shifting by one period across the stripes, or anywhere along them, changes nothing
    shift = np.array([math.cos(angle), math.sin(angle)]) * period
    along = np.array([-math.sin(angle), math.cos(angle)]) * 7.3 * period
    f = ((u - 0.3 * period) / period) % 1
    interior = (np.abs(f - duty) > 1e-6) & (f > 1e-6) & (f < 1 - 1e-6)  # away from the edges
    for v in (shift, along):
        np.testing.assert_array_equal(g.height(x + v[0], y + v[1])[interior], z[interior])


def test_sinusoid_from_temporal_is_seen_as_a_sine_in_time_along_a_raster_sweep():
    r = Raster.seed000()
    s = Sinusoid.seed000(speed=r.sweep_speed)
    assert r.sweep_speed == pytest.approx(20e-6)
    assert s.wavelength == pytest.approx(2 * math.pi * 20e-6 / 1000)
    t = np.linspace(0.0, r.period / 2, 1001)  # the first trace: x = v t, y = 0
    z = along_path(s, r.sample(t))
    np.testing.assert_allclose(z, 0.5e-10 * np.sin(1000.0 * t), atol=1e-22)


def test_terraces_step_by_step_height_and_smoothed_edges_are_monotone():
    ter = Terraces(step_height=2.36e-10, terrace_width=50e-9)
    x = np.array([1e-9, 49e-9, 51e-9, 101e-9, -1e-9])
    np.testing.assert_allclose(ter.height(x, 0), [0, 0, 2.36e-10, 2 * 2.36e-10, -2.36e-10])
    smooth = Terraces(step_height=2.36e-10, terrace_width=50e-9, edge_width=10e-9)
    xs = np.linspace(-100e-9, 200e-9, 30001)
    zs = smooth.height(xs, 0)
    assert np.all(np.diff(zs) >= -1e-25)
    assert np.abs(np.diff(zs)).max() < 2.36e-10 * 0.01  # continuous
    np.testing.assert_allclose(smooth.height([25e-9, 75e-9], 0), [0, 2.36e-10])


def test_image_surface_bilinear_is_exact_for_a_plane_and_holds_edges():
    plane = Plane(offset=1e-9, slope_x=1e-3, slope_y=-2e-3)
    grid = Grid(nx=17, ny=11, xreal=1e-6, yreal=0.5e-6, x0=-0.2e-6, y0=0.1e-6)
    img = surface_image(plane, grid)
    surf = ImageSurface.from_image(img)
    xc, yc = grid.centers()
    x = rng.uniform(xc[0], xc[-1], 500)
    y = rng.uniform(yc[0], yc[-1], 500)
    np.testing.assert_allclose(surf.height(x, y), plane.height(x, y), rtol=1e-12, atol=1e-22)
    # outside the pixel-centre hull the edge value is held
    assert surf.height(-10e-6, yc[3]) == pytest.approx(img.data[3, 0])
    assert surf.data.flags.writeable is False


def test_surface_sum_adds_parts_and_broadcasts():
    a, b = Plane(offset=1e-9), Sinusoid(amplitude=1e-10, wavelength=1e-7)
    s = SurfaceSum((a, b))
    x = np.linspace(0, 1e-6, 7)[:, None]
    y = np.linspace(0, 1e-6, 5)[None, :]
    z = s.height(x, y)
    assert z.shape == (7, 5)
    np.testing.assert_allclose(z, a.height(x, y) + b.height(x, y))


# --------------------------------------------------------------------- presets, rough, defects
from piezokit.scan import STEP_HEIGHTS, PointDefects, RoughSurface  # noqa: E402
from piezokit.errors import ParameterError  # noqa: E402


def test_monatomic_step_heights_from_the_lattice_constants():
    # Si a = 0.5431 nm, Au a = 0.4078 nm: (111) spacing a/sqrt(3); graphite c/2 = 0.335 nm
    assert STEP_HEIGHTS["si111"] == pytest.approx(0.3136e-9, abs=1e-13)
    assert STEP_HEIGHTS["au111"] == pytest.approx(0.2355e-9, abs=1e-13)
    t = Terraces.monatomic("au111", terrace_width=5e-9)
    z = t.height(np.array([1e-9, 6e-9, 11e-9]), 0.0)
    np.testing.assert_allclose(np.diff(z), STEP_HEIGHTS["au111"])
    with pytest.raises(ParameterError, match="material"):
        Terraces.monatomic("cu100", 5e-9)


def test_real_sample_composes_as_a_sum():
    a, b, c = Plane(offset=1e-9), HexagonalLattice.hopg(), Terraces.monatomic("hopg", 4e-9)
    d = PointDefects.random(3, (0, 1e-8, 0, 1e-8), amplitude=-3e-11, width=2e-10, seed=2)
    s = SurfaceSum((a, b, c, d))
    x, y = rng.uniform(0, 1e-8, 50), rng.uniform(0, 1e-8, 50)
    np.testing.assert_allclose(s.height(x, y), a.height(x, y) + b.height(x, y) + c.height(x, y) + d.height(x, y))


def test_rough_surface_rms_correlation_and_seed():
    xi = 1e-9
    acf = []
    for seed in range(6):
        r = RoughSurface(rms=0.2e-9, correlation_length=xi, extent=40 * xi, seed=seed)
        z = r.tile
        assert z.std() == pytest.approx(0.2e-9, rel=1e-9)
        n = z.shape[0]
        lag = n // 40  # one correlation length in cells (8 cells per xi)
        acf.append(np.mean(z * np.roll(z, lag, axis=1)) / z.var())
    # Gaussian autocorrelation: exp(-1) at rho = xi (sample mean over 6 tiles of 40 xi)
    assert np.mean(acf) == pytest.approx(math.exp(-1), abs=0.05)
    same = RoughSurface(rms=0.2e-9, correlation_length=xi, extent=40 * xi, seed=2)
    np.testing.assert_array_equal(same.tile, RoughSurface(0.2e-9, xi, 40 * xi, seed=2).tile)
    assert not np.allclose(same.tile, RoughSurface(0.2e-9, xi, 40 * xi, seed=3).tile, atol=0.0)
    # bilinear on the tile: the tile's own nodes come back, and it is periodic
    n = same.tile.shape[0]
    h = same.extent / n
    np.testing.assert_allclose(same.height(5 * h, 7 * h), same.tile[7, 5], rtol=1e-9)
    np.testing.assert_allclose(same.height(5 * h + same.extent, 7 * h), same.tile[7, 5], rtol=1e-9)
    with pytest.raises(ParameterError, match="extent"):
        RoughSurface(rms=1e-10, correlation_length=1e-9, extent=2e-9)


def test_point_defects_sum_of_gaussians():
    d = PointDefects(positions=np.array([[0.0, 0.0], [3e-9, 0.0]]), amplitude=-30e-12, width=0.25e-9)
    assert d.height(0.0, 0.0) == pytest.approx(-30e-12, rel=1e-9)
    # one width from the centre: exp(-1/2)
    assert d.height(0.0, 0.25e-9) == pytest.approx(-30e-12 * math.exp(-0.5), rel=1e-6)
    r = PointDefects.random(20, (0, 1e-8, 0, 2e-8), amplitude=1e-10, width=1e-10, seed=1)
    assert r.positions.shape == (20, 2)
    assert (r.positions[:, 0] >= 0).all() and (r.positions[:, 1] <= 2e-8).all()
    with pytest.raises(ParameterError, match="positions"):
        PointDefects(positions=np.zeros((3, 3)), amplitude=1e-10, width=1e-10)


def test_seed004_grating_preset():
    g = StripeGrating.seed004()
    assert g.period == pytest.approx(4e-6) and g.depth == pytest.approx(100e-9)

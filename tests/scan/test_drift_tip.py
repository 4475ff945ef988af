"""Drift and creep correction from crossing points; AFM tip dilation."""

import math

import numpy as np
import pytest

from piezokit.errors import DataError, ParameterError
from piezokit.scan import (Grid, HexagonalLattice, Lissajous, Raster, RoughSurface, StripeGrating, SurfaceSum,
                           reconstruct, surface_image)
from piezokit.scan.drift import Drift, correct_drift, crossing_pairs, height_seen
from piezokit.scan.tip import tip_dilation, tip_profile, tip_surface

SURF = SurfaceSum((RoughSurface(rms=0.1e-9, correlation_length=1.0e-9, extent=12e-9, seed=4), HexagonalLattice.hopg()))
GRID = Grid(nx=64, ny=64, xreal=10e-9, yreal=10e-9, x0=-5e-9, y0=-5e-9)


def _rms_about_mean(d):
    return float(np.sqrt(np.mean(np.sum((d - d.mean(axis=1, keepdims=True)) ** 2, axis=0))))


def test_drift_correction_from_lissajous_crossings_reduces_drift_five_fold():
    liss = Lissajous.for_coverage(10e-9, 10e-9, 2.0, 64, coverage=0.9)
    p = liss.sample(liss.time_grid(1e-5))
    dr = Drift(velocity_x=0.1e-9, velocity_y=-0.06e-9, velocity_z=0.3e-9, creep_z=0.1e-9, creep_tau=0.5)
    z = height_seen(SURF, p.x, p.y, p.t, dr)
    est = correct_drift(p.t, p.x, p.y, z, GRID, order=2)
    true = np.array(dr.offset(p.t))
    left = true - np.array(est.offset(p.t))
    assert _rms_about_mean(true) / _rms_about_mean(left) >= 5          # x, y and z together
    assert _rms_about_mean(true[:2]) / _rms_about_mean(left[:2]) >= 5  # the lateral part alone
    # and the image made from the corrected samples is closer to the surface
    truth = surface_image(SURF, GRID).data

    def err(x, y, zz):
        d = reconstruct(x, y, zz, GRID, fill="biharmonic").data - truth
        return np.sqrt(np.mean((d - d.mean()) ** 2))

    assert err(est.x, est.y, est.z) < 0.5 * err(p.x, p.y, z)


def test_drift_model_and_crossings():
    d = Drift(velocity_x=1e-9, velocity_z=2e-9, creep_z=1e-10, creep_tau=1.0)
    dx, dy, dz = d.offset([0.0, 9.0])
    assert dx[1] == pytest.approx(9e-9) and dy[1] == 0.0
    assert dz[1] == pytest.approx(18e-9 + 1e-10)  # one decade of creep
    # a raster never passes the same place twice at a later time: no crossings
    r = Raster(width=10e-9, height=10e-9, lines=16, line_rate=50.0)
    p = r.sample(r.time_grid(1e-5))
    trace = p.direction > 0
    assert len(crossing_pairs(p.t[trace], p.x[trace], p.y[trace], 0.05e-9, 0.05)) == 0
    with pytest.raises(DataError, match="crosses itself"):
        correct_drift(p.t[trace], p.x[trace], p.y[trace], np.zeros(trace.sum()), GRID, radius=0.05e-9,
                      min_separation=0.05)
    with pytest.raises(ParameterError, match="creep_tau"):
        Drift(creep_tau=0.0)


def test_parabolic_tip_broadens_grating_stripes_as_sqrt_2_r_h():
    g = StripeGrating.seed004()  # 4 um period, 100 nm deep
    grid = Grid(nx=2000, ny=4, xreal=20e-6, yreal=0.4e-6, x0=-9e-6)  # five whole stripes inside
    img = surface_image(g, grid)
    for radius in (0.2e-6, 1e-6, 3e-6):
        out = tip_dilation(img, radius)
        # at half depth the stripe is wider by 2 sqrt(2 R h/2) (each edge: rho^2 / 2R = h/2)
        widen = 2 * math.sqrt(2 * radius * 50e-9)
        frac = (out.data[2] > 50e-9).mean()
        assert frac == pytest.approx(0.5 + widen / 4e-6, abs=2 * 10e-9 / 4e-6 + 1e-3)
        assert out.data.max() == pytest.approx(100e-9) and out.data.min() == 0.0
    # a sharp tip changes nothing at this pixel size
    np.testing.assert_allclose(tip_dilation(img, 0.1e-9).data, img.data)  # t(10 nm) = -500 nm


def test_spherical_and_cone_tips_and_tip_surface():
    t = tip_profile("spherical", 1.0, 0.1, 0.1, 2.0)
    assert t[20, 20] == 0.0 and np.isinf(t[20, 0]) and t.max() == 0.0
    c = tip_profile("cone", 1.0, 0.1, 0.1, 3.0, half_angle=math.radians(30))
    assert c[30, 30] == 0.0 and np.all(np.diff(c[30, 30:]) < 0)
    s = tip_surface(StripeGrating.seed004(), Grid(nx=400, ny=4, xreal=20e-6, yreal=0.4e-6, x0=-10e-6), 1e-6)
    assert s.height(1e-6, 0.2e-6) == pytest.approx(100e-9) and s.height(-1e-6, 0.2e-6) == pytest.approx(0.0)
    with pytest.raises(ParameterError, match="radius"):
        tip_profile("parabolic", -1.0, 1.0, 1.0, 1.0)

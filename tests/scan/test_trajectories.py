import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from piezokit.scan import Lissajous, Raster, Spiral, path_coverage
from piezokit.scan.trajectories import _arc_length
from scan.reference import spiral_arc_length_reference

raster_params = dict(
    width=st.floats(1e-8, 1e-4), height=st.floats(1e-8, 1e-4), lines=st.integers(2, 64),
    line_rate=st.floats(0.5, 500.0), turnaround=st.floats(0.0, 0.45), step_fraction=st.floats(0.0, 1.0),
    x0=st.floats(-1e-5, 1e-5), y0=st.floats(-1e-5, 1e-5),
)


@given(**raster_params)
def test_raster_stays_in_box_and_staircase_is_monotone_and_reaches_every_line(**kw):
    r = Raster(**kw)
    t = np.linspace(0, r.duration, 40 * r.lines + 1)
    t = np.union1d(t, (np.arange(r.lines) + 0.5) * r.period)
    p = r.sample(t)
    tol = 1e-12 * (abs(r.x0) + r.width + abs(r.y0) + r.height)
    assert p.x.min() >= r.x0 - tol and p.x.max() <= r.x0 + r.width + tol
    assert p.y.min() >= r.y0 - tol and p.y.max() <= r.y0 + r.height + tol
    assert np.all(np.diff(p.y) >= -tol)
    # at the middle of line k (the x peak) y is exactly on line k, and x at its maximum
    xm, ym = r.position((np.arange(r.lines) + 0.5) * r.period)
    np.testing.assert_allclose(ym, r.line_positions(), rtol=0, atol=tol)
    np.testing.assert_allclose(xm, r.x0 + r.width, rtol=0, atol=tol)
    assert p.y[0] == r.y0 and abs(p.y[-1] - (r.y0 + r.height)) <= tol


@given(**raster_params)
def test_raster_triangle_is_periodic_with_the_line_rate(**kw):
    r = Raster(**kw)
    tp = 1.0 / r.line_rate
    t = np.linspace(0, r.duration - tp, 997)
    x1, _ = r.position(t)
    x2, _ = r.position(t + tp)
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-9 * r.width)
    # minima at t = kT and only there
    xk, _ = r.position(np.arange(r.lines) * tp)
    np.testing.assert_allclose(xk, r.x0, rtol=0, atol=1e-9 * r.width)


def test_raster_sharp_triangle_speed_and_segments():
    r = Raster(width=1e-6, height=2e-6, lines=10, line_rate=10.0, turnaround=0.0)
    assert r.duration == pytest.approx(1.0)
    t = r.time_grid(1e-4)
    p = r.sample(t)
    vx, _ = r.velocity(t)
    np.testing.assert_allclose(np.abs(vx[:-1]), 2 * r.width * r.line_rate)
    assert set(np.unique(p.segment)) == set(range(10))
    counts = np.bincount(p.segment)
    assert counts.min() >= 999 and counts.max() <= 1002
    inner = (np.mod(t, r.period) > 1e-3) & (np.abs(np.mod(t, r.period) - r.period / 2) > 1e-3)
    assert np.all(np.sign(vx[inner]) == p.direction[inner])


def test_raster_smoothed_turnaround_is_c2_with_the_stated_peak_acceleration():
    r = Raster(width=1e-6, height=1e-6, lines=4, line_rate=10.0, turnaround=0.1, step_fraction=0.2)
    t = r.time_grid(1e-6)[:-2]
    x, y = r.position(t)
    vx, vy = r.velocity(t)
    ax, ay = r.acceleration(t)
    np.testing.assert_allclose(np.gradient(x, t)[1:-1], vx[1:-1], atol=1e-4 * np.abs(vx).max())
    np.testing.assert_allclose(np.gradient(y, t)[1:-1], vy[1:-1], atol=1e-4 * np.abs(vy).max())
    np.testing.assert_allclose(np.gradient(vx, t)[1:-1], ax[1:-1], atol=1e-3 * np.abs(ax).max())
    tau = r.turnaround * r.period
    assert np.abs(ax).max() == pytest.approx(math.pi * r.sweep_speed / tau, rel=1e-6)
    assert np.abs(vx).max() == pytest.approx(r.sweep_speed, rel=1e-9)
    # x continuous and smooth at the turn-arounds: no speed jump
    assert np.abs(np.diff(vx)).max() < 1e-3 * r.sweep_speed * 10


def test_raster_for_duration_and_holds_outside_the_scan():
    r = Raster.for_duration(1e-6, 2e-6, 20, 2.0)
    assert r.line_rate == pytest.approx(10.0) and r.duration == pytest.approx(2.0)
    x, y = r.position([-1.0, 5.0])
    assert (x[0], y[0]) == (0.0, 0.0)
    assert x[1] == pytest.approx(0.0, abs=1e-18) and y[1] == pytest.approx(2e-6)
    vx, vy = r.velocity([-1.0, 5.0])
    assert np.all(vx == 0) and np.all(vy == 0)
    xr, yr = r.reference(r.time_grid(1e-3))
    assert xr.dtype == np.float64 and xr.flags.c_contiguous and len(xr) == 2001


@pytest.mark.parametrize("timing", ["cav", "clv"])
@given(radius=st.floats(1e-8, 1e-4), turns=st.floats(0.5, 300), duration=st.floats(0.01, 100))
def test_spiral_radius_grows_linearly_with_angle(timing, radius, turns, duration):
    s = Spiral(radius=radius, turns=turns, duration=duration, timing=timing, xc=1e-6, yc=-2e-6)
    t = np.linspace(0, duration, 501)
    x, y = s.position(t)
    th = s.angle(t)
    r = np.hypot(x - s.xc, y - s.yc)
    np.testing.assert_allclose(r, s.pitch / (2 * math.pi) * th, rtol=1e-9, atol=1e-12 * radius)
    assert th[-1] == pytest.approx(2 * math.pi * turns, rel=1e-9)
    assert r[-1] == pytest.approx(radius, rel=1e-9)
    assert np.all(np.diff(th) > 0)


def test_constant_linear_velocity_spiral_has_constant_speed():
    s = Spiral(radius=0.5e-6, turns=40, duration=1.0, timing="clv")
    t = np.linspace(0, 1.0, 200_001)
    vx, vy = s.velocity(t[:-1])
    speed = np.hypot(vx, vy)
    np.testing.assert_allclose(speed, s.speed, rtol=1e-9)
    x, y = s.position(t)
    chord = np.hypot(np.diff(x), np.diff(y)) / np.diff(t)
    np.testing.assert_allclose(chord[100:], s.speed, rtol=1e-4)  # independent of the analytic velocity
    # while the constant-angular-velocity one speeds up from the centre outwards
    c = Spiral(radius=0.5e-6, turns=40, duration=1.0, timing="cav")
    cs = np.hypot(*c.velocity(t[1:-1]))
    assert cs[-1] / cs[len(cs) // 10] > 5


@pytest.mark.parametrize("timing", ["cav", "clv"])
def test_spiral_analytic_derivatives_match_finite_differences(timing):
    s = Spiral(radius=0.25e-6, turns=5, duration=1.0, timing=timing)
    t = np.linspace(0.05, 0.95, 90_001)
    x, _ = s.position(t)
    vx, _ = s.velocity(t)
    ax, _ = s.acceleration(t)
    np.testing.assert_allclose(np.gradient(x, t)[2:-2], vx[2:-2], atol=1e-5 * np.abs(vx).max())
    np.testing.assert_allclose(np.gradient(vx, t)[2:-2], ax[2:-2], atol=1e-4 * np.abs(ax).max())


@pytest.mark.parametrize("theta", [0.0, 0.3, 2.0, 40.0, 1256.0])
def test_spiral_arc_length_matches_quadrature(theta):
    a = 1e-8
    assert _arc_length(np.array(theta), a) == pytest.approx(spiral_arc_length_reference(theta, a), rel=1e-10, abs=1e-30)


def test_spiral_seed004_parameters():
    s = Spiral.seed004()
    assert s.radius == pytest.approx(11.8e-6)
    assert s.turns == 200 and s.timing == "clv"
    assert s.speed == pytest.approx(3.6875e-3)
    assert 1.9 < s.duration < 2.1
    p = s.sample(np.linspace(0, s.duration, 1001))
    assert p.segment[0] == 0 and p.segment[-1] == 199


def test_lissajous_for_coverage_reaches_the_target_with_the_smallest_n():
    liss = Lissajous.for_coverage(1e-6, 1e-6, 1.0, pixels=32, coverage=0.9)
    n = round(liss.fx * liss.duration)
    assert liss.fy == pytest.approx((n - 1) / liss.duration)

    def cov(traj):
        x, y = traj.position(np.linspace(0, traj.duration, 400_000))
        return path_coverage(x, y, traj.bounds(), (32, 32))

    assert cov(liss) >= 0.9
    fewer = Lissajous(fx=(n - 1) / 1.0, fy=(n - 2) / 1.0, duration=1.0, ax=0.5e-6, ay=0.5e-6)
    assert cov(fewer) < 0.9


def test_lissajous_closes_and_stays_in_its_box():
    liss = Lissajous.seed000()
    t = np.linspace(0, liss.duration, 100_001)
    x, y = liss.position(t)
    assert abs(x[-1] - x[0]) < 1e-15 and abs(y[-1] - y[0]) < 1e-15
    xmin, xmax, ymin, ymax = liss.bounds()
    assert x.min() >= xmin and x.max() <= xmax and y.min() >= ymin and y.max() <= ymax
    assert x.max() > 0.999 * xmax and y.min() < 0.999 * ymin
    p = liss.sample(t)
    assert p.segment[0] == 0 and p.segment[-1] == 2 * 10  # 2 fx T sweeps, the last one just begun
    vx, vy = liss.velocity(t)
    np.testing.assert_allclose(np.gradient(x, t)[1:-1], vx[1:-1], atol=1e-4 * np.abs(vx).max())

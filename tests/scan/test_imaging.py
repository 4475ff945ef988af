import numpy as np
import pytest

from piezokit.scan import (Grid, Lissajous, Plane, Raster, ScanImage, Sinusoid, Spiral, SurfaceSum, along_path,
                           compare_images, fill_empty, level_lines, level_plane, reconstruct, reconstruct_raster,
                           render_image_png, render_path_png, surface_image)
from piezokit.scan import _imaging_kernel as K
from scan.reference import bin_reference

rng = np.random.default_rng(1)

SMOOTH = SurfaceSum((Sinusoid(amplitude=2e-9, wavelength=400e-9, angle=0.4),
                     Sinusoid(amplitude=1e-9, wavelength=300e-9, angle=2.0, phase=1.0)))


def test_bin_kernel_matches_reference_including_edges_and_outside():
    g = Grid(nx=7, ny=5, xreal=1.0, yreal=2.0, x0=-0.5, y0=1.0)
    x = np.concatenate([rng.uniform(-0.7, 0.7, 400), [-0.5, 0.5, 0.5 + 1e-12, 0.5 + 1e-6, 0.0]])
    y = np.concatenate([rng.uniform(0.8, 3.2, 400), [1.0, 3.0, 3.0, 2.0, 1.0 - 1e-6]])
    z = rng.normal(size=x.size)
    sums = np.zeros((5, 7))
    counts = np.zeros((5, 7), dtype=np.int64)
    skipped = K.bin_kernel(x, y, z, g.x0, g.y0, g.dx, g.dy, sums, counts)
    rs, rc = bin_reference(x, y, z, g.x0, g.y0, g.dx, g.dy, 7, 5)
    np.testing.assert_array_equal(counts, rc)
    np.testing.assert_allclose(sums, rs, rtol=1e-12)
    assert skipped == x.size - rc.sum() and skipped >= 2


@pytest.mark.parametrize("traj", [Raster(width=1e-6, height=1e-6, lines=128, line_rate=64.0, turnaround=0.05),
                                  Lissajous.for_coverage(1e-6, 1e-6, 2.0, 64, coverage=0.99)],
                         ids=["raster", "lissajous"])
def test_ideal_scan_of_a_smooth_surface_reconstructs_it(traj):
    p = traj.sample(traj.time_grid(traj.duration / 400_000))
    z = along_path(SMOOTH, p)
    grid = Grid.from_bounds(traj.bounds(), 64)
    img = reconstruct(p.x, p.y, z, grid, fill="linear")
    assert img.data.shape == (64, 64) and np.isfinite(img.data).all()
    c = compare_images(img, SMOOTH, level="none")
    assert c.rms_error_percent < 1.5, c
    assert c.correlation > 0.999
    # a shifted surface does not match: the test can fail
    wrong = SurfaceSum((SMOOTH, Sinusoid(amplitude=1e-9, wavelength=200e-9)))
    assert compare_images(img, wrong).rms_error_percent > 5


def test_spiral_reconstruction_inside_the_disc():
    s = Spiral(radius=0.5e-6, turns=64, duration=1.0, timing="clv")
    p = s.sample(s.time_grid(2e-6))
    img = reconstruct(p.x, p.y, along_path(SMOOTH, p), Grid.from_bounds(s.bounds(), 64), fill="none")
    assert img.coverage == pytest.approx(np.pi / 4, abs=0.03)  # a disc in its box
    c = compare_images(img, SMOOTH, level="none")
    assert c.rms_error_percent < 1.5 and c.cells == int(np.isfinite(img.data).sum())


def test_sparse_scan_coverage_below_one_and_fill():
    g = Grid(nx=64, ny=64, xreal=1e-6, yreal=1e-6)
    x = rng.uniform(0, 1e-6, 1000)
    y = rng.uniform(0, 1e-6, 1000)
    z = Plane(slope_x=1e-2).height(x, y)
    raw = reconstruct(x, y, z, g, fill="none")
    cells = np.unique(np.floor(y / g.dy).astype(int) * 64 + np.floor(x / g.dx).astype(int)).size
    assert raw.coverage == pytest.approx(cells / 64**2) and raw.coverage < 0.3
    assert np.isnan(raw.data).sum() == 64**2 - cells
    assert raw.counts.sum() == 1000
    for method in ("idw", "nearest", "linear", "cubic"):
        f = reconstruct(x, y, z, g, fill=method)
        assert np.isfinite(f.data).all() and f.coverage == raw.coverage
        filled = ~np.isnan(raw.data)
        np.testing.assert_array_equal(f.data[filled], raw.data[filled])
    lin = fill_empty(raw.data, g, "linear")
    assert compare_images(raw.with_data(lin), Plane(slope_x=1e-2), level="none").rms_error_percent < 3


def test_raster_trace_and_retrace_are_separated():
    r = Raster(width=1e-6, height=1e-6, lines=16, line_rate=20.0, turnaround=0.1)
    p = r.sample(r.time_grid(1e-5))
    # a lagging sensor: measured x lags by 20 nm on the trace, leads on the retrace
    lag = 20e-9 * p.direction
    z = Sinusoid(amplitude=1e-9, wavelength=250e-9).height(p.x, 0.0)
    imgs = reconstruct_raster(r, p, z, nx=100, x=p.x - lag)
    assert imgs.trace.data.shape == (16, 100)
    assert imgs.trace.coverage == pytest.approx(0.98)  # x lags by 20 nm: the last 2 columns are never reached
    xc, _ = imgs.trace.grid.centers()
    assert imgs.trace.y0 == pytest.approx(-r.line_spacing / 2)
    truth_tr = Sinusoid(amplitude=1e-9, wavelength=250e-9).height(xc + 20e-9, 0.0)
    truth_re = Sinusoid(amplitude=1e-9, wavelength=250e-9).height(xc - 20e-9, 0.0)
    inner = slice(5, 95)
    err_tr = np.abs(imgs.trace.data[:, inner] - truth_tr[inner]).max()
    err_re = np.abs(imgs.retrace.data[:, inner] - truth_re[inner]).max()
    assert err_tr < 0.1e-9 and err_re < 0.1e-9
    assert np.abs(imgs.trace.data - imgs.retrace.data)[:, inner].max() > 0.5e-9  # they differ


def test_level_plane_and_lines():
    g = Grid(nx=40, ny=30, xreal=1e-6, yreal=1e-6)
    base = surface_image(Sinusoid(amplitude=1e-9, wavelength=1e-7), g)
    tilt = surface_image(Plane(offset=3e-9, slope_x=5e-3, slope_y=-2e-3), g)
    tilted = base.with_data(base.data + tilt.data)
    lev = level_plane(tilted)
    assert np.abs(lev.data - level_plane(base).data).max() < 1e-21
    assert abs(np.mean(lev.data)) < 1e-20
    offsets = rng.normal(scale=1e-9, size=(30, 1))
    lines = level_lines(base.with_data(base.data + offsets), method="median")
    np.testing.assert_allclose(lines.data, level_lines(base, method="median").data, atol=1e-22)
    lin = level_lines(base.with_data(base.data + offsets + 1e-3 * g.mesh()[0]), method="linear")
    np.testing.assert_allclose(lin.data, level_lines(base, method="linear").data, atol=1e-21)


def test_compare_images_levelling_options():
    g = Grid(nx=20, ny=20, xreal=1e-6, yreal=1e-6)
    truth = surface_image(Sinusoid(amplitude=1e-9, wavelength=3e-7), g)
    shifted = truth.with_data(truth.data + 1e-9 + 1e-3 * g.mesh()[1])
    assert compare_images(shifted, truth, level="plane").rms_error < 1e-20
    assert compare_images(shifted, truth, level="mean").rms_error > 1e-10
    none = compare_images(shifted, truth, level="none")
    assert none.rms_error > 1e-9 and none.max_error >= none.rms_error
    assert compare_images(truth, truth).correlation == pytest.approx(1.0)


def test_binning_a_million_samples_matches_histogram2d():
    # correctness at scale; the speed of binning belongs in bench/, not in a wall-clock assert
    n = 1_000_000
    x = rng.uniform(0, 1e-6, n)
    y = rng.uniform(0, 1e-6, n)
    z = rng.normal(size=n)
    g = Grid(nx=256, ny=256, xreal=1e-6, yreal=1e-6)
    img = reconstruct(x, y, z, g, fill="none")
    rng_xy = [[0.0, 1e-6], [0.0, 1e-6]]
    counts, _, _ = np.histogram2d(y, x, bins=(256, 256), range=rng_xy)
    sums, _, _ = np.histogram2d(y, x, bins=(256, 256), range=rng_xy, weights=z)
    np.testing.assert_array_equal(img.counts, counts)
    assert img.counts.sum() == n
    np.testing.assert_allclose(img.data, sums / counts, rtol=1e-9, atol=1e-12)


def test_render_png_files(tmp_path):
    r = Raster(width=1e-6, height=1e-6, lines=32, line_rate=32.0)
    p = r.sample(r.time_grid(1e-4))
    img = reconstruct_raster(r, p, along_path(SMOOTH, p), nx=64).trace
    out = render_image_png(img, tmp_path / "img.png", title="trace")
    out2 = render_path_png(p, tmp_path / "path.png", every=2)
    for f in (out, out2):
        head = f.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000
    current = ScanImage(data=img.data * 1e-3, xreal=img.xreal, yreal=img.yreal, units_z="A")
    render_image_png(current, tmp_path / "cur.png")


def test_raster_rows_are_the_scan_lines_in_order():
    r = Raster(width=1e-6, height=2e-6, lines=10, line_rate=10.0, step_fraction=0.3)
    p = r.sample(r.time_grid(1e-4))
    plane = Plane(slope_x=1e-3, slope_y=4e-3)
    imgs = reconstruct_raster(r, p, plane.height(p.x, p.y), nx=50)
    # rows centred on the lines; y during the steps blurs only the first/last columns
    truth = surface_image(plane, imgs.trace.grid)
    # the y step (15 % of the period each side of the line boundary) ends at x = 30 % of the width
    np.testing.assert_allclose(imgs.trace.data[:, 16:], truth.data[:, 16:], atol=2e-12)
    np.testing.assert_allclose(imgs.retrace.data[:, 16:], truth.data[:, 16:], atol=2e-12)
    assert compare_images(imgs.trace, truth, level="none").rms_error_percent < 2.0
    _, yc = imgs.trace.grid.centers()
    np.testing.assert_allclose(yc, r.line_positions(), atol=1e-15)

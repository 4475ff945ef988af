"""Metrics, figures and the HTML page of the STM imaging run (:mod:`piezokit.cases.stm.imaging`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from piezokit import scan
from piezokit.cases.stm.imaging import IMAGE_METRICS, LABEL, measured_positions
from piezokit.cases.stm.scenario import CASES
from piezokit.errors import DataError
from piezokit.report.html import Figure, Report, Table
from piezokit.scan.metrics import level_standard, levelled_comparison, measure_lattice, step_height
from piezokit.scan.render import _figure

def artefacts(sc, im) -> dict[str, scan.ScanImage]:
    """The height image split by what produced it: with the gap d (eq 11),
    z_zp = d_0 + z_S + z_c − d, so image − surface = z_c (the coupling motion the z loop
    follows, z_zx + z_zy) + (d_0 − d) (the z loop's own error, noise included)."""
    res = im.result
    mdl = sc.plant.model(CASES[im.case][1])
    coupling = res["d"] - mdl.gap - res["z_S"] + res["z_zp"]
    ts = sc.sim.settle
    return {"coupling": im.image_of(sc, coupling, ts), "gap_error": im.image_of(sc, mdl.gap - res["d"], ts)}


def _label(im) -> str:
    t = "" if im.trajectory == "raster" else f", {im.trajectory}"
    return f"Case {im.case}: {LABEL[im.case]} H∞{t}"


def image_metrics(sc, images, truth: scan.ScanImage) -> dict:
    """Flat metrics of every case: levelled RMS error and correlation, lattice constant and
    angle errors, anisotropy, step-height error, coupling artefact, tracking figures."""
    lat = sc.sample.lattice()
    ter = sc.sample.terraces(sc.frame.size)
    gx, gy = truth.grid.mesh()
    n_ter = ter.index(gx, gy)
    near_edge = ter.edge_distance(gx, gy) < min(max(2 * sc.sample.step_edge, 0.5e-9), 0.25 * ter.terrace_width)
    h_true = step_height(truth, n_ter, near_edge)
    out = {"frame_nm": sc.frame.size * 1e9, "pixels": sc.frame.pixels, "line_rate_hz": sc.frame.line_rate,
           "true_step_height_nm": h_true * 1e9, "true_lattice_nm": lat.constant * 1e9}
    for im in images:
        c = im.key
        rows = im.trajectory == "raster"
        cmp = levelled_comparison(im.height, truth, rows)
        raw = scan.compare_images(im.height, truth, level="mean")
        art = artefacts(sc, im)
        fit = measure_lattice(im.height, lat.constant)
        dang = (fit.angle - lat.angle + math.pi / 6) % (math.pi / 3) - math.pi / 6
        res = im.result
        win = res.time >= sc.sim.settle
        mdl = sc.plant.model(CASES[im.case][1])
        ex = measured_positions(res, mdl, win)[0] - res["x"][win]
        out.update({
            f"{c}_rms_error_levelled_pm": cmp.rms_error * 1e12,
            f"{c}_correlation_levelled": cmp.correlation,
            f"{c}_rms_error_raw_pm": raw.rms_error * 1e12,
            f"{c}_lattice_error_pct": 100 * (fit.constant / lat.constant - 1),
            f"{c}_lattice_angle_error_deg": math.degrees(dang),
            f"{c}_lattice_anisotropy_pct": 100 * fit.anisotropy,
            f"{c}_step_height_error_pm": (step_height(im.height, n_ter, near_edge) - h_true) * 1e12,
            f"{c}_coupling_artefact_rms_pm": scan.rms(art["coupling"].data - np.nanmean(art["coupling"].data)) * 1e12,
            f"{c}_coupling_artefact_levelled_rms_pm": scan.rms(level_standard(art["coupling"], rows).data) * 1e12,
            f"{c}_gap_error_rms_pm": scan.rms(art["gap_error"].data - np.nanmean(art["gap_error"].data)) * 1e12,
            f"{c}_coverage_pct": 100 * im.height.coverage,
            f"{c}_trace_retrace_rms_pm": (scan.rms(level_standard(im.height).data - level_standard(im.retrace).data)
                                          * 1e12 if im.retrace is not None else float("nan")),
            f"{c}_x_tracking_rms_pm": float(np.std(res["x_ref"][win] - res["x"][win])) * 1e12,
            f"{c}_y_tracking_rms_pm": float(np.std(res["y_ref"][win] - res["y"][win])) * 1e12,
            f"{c}_x_sensor_error_rms_pm": float(np.sqrt(np.mean(ex**2))) * 1e12,
            f"{c}_sd_current_pA": float(res["i_t"][win].std()) * 1e12,
            f"{c}_path_mismatch_pm": im.path_mismatch * 1e12,
        })
        if im.trajectory != "raster" and sc.drift != type(sc.drift)():
            out.update(drift_metrics(sc, im, truth, c))
    return out


def drift_metrics(sc, im, truth: scan.ScanImage, key: str) -> dict:
    """Drift left after :func:`piezokit.scan.correct_drift` on the crossing points of a
    spiral or Lissajous scan, and the image error before and after the correction."""
    res = im.result
    mdl = sc.plant.model(CASES[im.case][1])
    win = res.time >= sc.sim.settle - 1e-12
    t = res.time[win] - sc.sim.settle
    x, y = measured_positions(res, mdl, win)
    z = res["z_zp"][win]
    grid = sc.frame.grid()
    try:
        est = scan.correct_drift(t, x, y, z, grid, order=2)
    except DataError as exc:  # too few crossings (a spiral barely crosses itself)
        return {f"{key}_drift_correction": f"not possible: {exc}"}
    true = np.array(sc.drift.offset(t))
    left = true - np.array(est.offset(t))

    def spread(d):
        return float(np.sqrt(np.mean(np.sum((d - d.mean(axis=1, keepdims=True)) ** 2, axis=0))))

    fixed = scan.reconstruct(est.x, est.y, est.z - est.z.mean(), grid, fill=sc.frame.fill)
    if im.trajectory == "spiral":
        fixed = fixed.with_data(np.where(np.isfinite(im.height.data), fixed.data, np.nan))
    return {f"{key}_drift_injected_pm": spread(true) * 1e12, f"{key}_drift_left_pm": spread(left) * 1e12,
            f"{key}_drift_crossings": est.pairs,
            f"{key}_drift_corrected_rms_error_levelled_pm": levelled_comparison(fixed, truth, False).rms_error * 1e12}


def _panel(fig, ax, img: scan.ScanImage, title: str, vmin: float, vmax: float, fz: float, uz: str,
           profile=None, interpolation: str = "nearest"):
    ext = [img.x0 * 1e9, (img.x0 + img.xreal) * 1e9, img.y0 * 1e9, (img.y0 + img.yreal) * 1e9]
    m = ax.imshow(img.data / fz, origin="lower", extent=ext, cmap="afmhot", interpolation=interpolation,
                  aspect="equal", vmin=vmin / fz, vmax=vmax / fz)
    ax.set_xlabel("x (nm)")
    ax.set_ylabel("y (nm)")
    ax.set_title(title, fontsize=10)
    if profile is not None:
        (x0, y0), (x1, y1) = profile
        ax.plot([x0 * 1e9, x1 * 1e9], [y0 * 1e9, y1 * 1e9], color="c", lw=1.0, ls="--")
    cb = fig.colorbar(m, ax=ax, fraction=0.046, pad=0.03)
    cb.set_label(f"z ({uz})")
    return m


def _scan_direction(ax):
    ax.annotate("", xy=(0.30, -0.20), xytext=(0.02, -0.20), xycoords="axes fraction",
                arrowprops={"arrowstyle": "->", "color": "k"})
    ax.text(0.32, -0.20, "fast scan (trace), lines bottom to top", transform=ax.transAxes,
            fontsize=7, va="center")


def _profile_line(sc):
    """A line through the frame centre, perpendicular to the steps, 80 % of the frame long."""
    ang = sc.sample.step_angle
    h = 0.4 * sc.frame.size
    return ((-h * math.cos(ang), -h * math.sin(ang)), (h * math.cos(ang), h * math.sin(ang)))


def _zoom_box(sc, side: float = 2.0e-9):
    """A ``side`` square on the middle of the terrace that holds the frame centre."""
    ter = sc.sample.terraces(sc.frame.size)
    k = math.floor((0.0 - ter.offset) / ter.terrace_width)
    u = ter.offset + (k + 0.5) * ter.terrace_width
    cx, cy = u * math.cos(ter.angle), u * math.sin(ter.angle)
    h = min(side, 0.5 * ter.terrace_width, 0.4 * sc.frame.size) / 2
    return (cx - h, cx + h, cy - h, cy + h)


def crop(img: scan.ScanImage, box) -> scan.ScanImage:
    """The cells of ``img`` whose centres lie in ``box = (xmin, xmax, ymin, ymax)`` (m)."""
    xc, yc = img.grid.centers()
    jx = np.flatnonzero((xc >= box[0]) & (xc <= box[1]))
    ky = np.flatnonzero((yc >= box[2]) & (yc <= box[3]))
    dx, dy = img.xreal / img.nx, img.yreal / img.ny
    return scan.ScanImage(data=img.data[ky[0]:ky[-1] + 1, jx[0]:jx[-1] + 1], xreal=len(jx) * dx,
                          yreal=len(ky) * dy, x0=img.x0 + jx[0] * dx, y0=img.y0 + ky[0] * dy,
                          units_xy=img.units_xy, units_z=img.units_z)


def _sample_line(img: scan.ScanImage, line, n: int = 400):
    from scipy.ndimage import map_coordinates

    (x0, y0), (x1, y1) = line
    s = np.linspace(0, 1, n)
    x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
    cols = (x - img.x0) / (img.xreal / img.nx) - 0.5
    rows = (y - img.y0) / (img.yreal / img.ny) - 0.5
    z = map_coordinates(img.data, [rows, cols], order=1, mode="nearest")
    return s * math.hypot(x1 - x0, y1 - y0), z


def level_terraces(img: scan.ScanImage, terrace_index: np.ndarray, exclude: np.ndarray) -> scan.ScanImage:
    """Subtract the plane of the joint plane + step fit (:func:`step_height`) over the cells
    away from the step edges (``exclude``), so that terraces come out flat (what a
    microscopist does by levelling on marked terraces)."""
    from piezokit.scan.metrics import _plane_and_steps

    return img.with_data(img.data - _plane_and_steps(img, terrace_index, np.isfinite(img.data) & ~exclude)[0])


def figures(sc, images, truth: scan.ScanImage, out_dir: Path) -> tuple[Figure, ...]:
    """``images.png`` (true surface and every case, levelled, one colour scale),
    ``profile.png`` (line profile across the steps) and ``artefacts.png`` (raw images and
    what the coupling adds)."""
    out_dir = Path(out_dir)
    line = _profile_line(sc)
    ter = sc.sample.terraces(sc.frame.size)
    gx, gy = truth.grid.mesh()
    n_ter = ter.index(gx, gy)
    edge = ter.edge_distance(gx, gy) < min(max(2 * sc.sample.step_edge, 0.5e-9), 0.25 * ter.terrace_width)
    lv = [("True surface", level_terraces(truth, n_ter, edge))] + [
        (_label(im), level_terraces(im.height, n_ter, edge)) for im in images]
    allv = np.concatenate([d.data[np.isfinite(d.data)] for _, d in lv])
    vmin, vmax = np.percentile(allv, [0.5, 99.5])
    fz, uz = scan.render.si_scale(vmax - vmin, "m")
    k = len(lv)
    fig = _figure((4.6 * k, 9.0))
    box = _zoom_box(sc)
    zooms = [scan.level_plane(crop(img, box)) for _, img in lv]
    zall = np.concatenate([z.data.ravel() for z in zooms])
    zmin, zmax = np.percentile(zall, [0.5, 99.5])
    f2, u2 = scan.render.si_scale(zmax - zmin, "m")
    for i, (t, img) in enumerate(lv):
        ax = fig.add_subplot(2, k, i + 1)
        _panel(fig, ax, img, t, vmin, vmax, fz, uz, profile=line)
        (bx0, bx1, by0, by1) = box
        ax.plot(np.array([bx0, bx1, bx1, bx0, bx0]) * 1e9, np.array([by0, by0, by1, by1, by0]) * 1e9,
                color="w", lw=0.8)
        if i == 0:
            _scan_direction(ax)
        ax = fig.add_subplot(2, k, k + i + 1)
        _panel(fig, ax, zooms[i], f"{t}: zoom (white box)", zmin, zmax, f2, u2, interpolation="bicubic")
    fig.suptitle(f"Constant-current STM of HOPG, {sc.frame.size * 1e9:g} nm × {sc.frame.size * 1e9:g} nm, "
                 f"{sc.frame.pixels} × {sc.frame.pixels} px, {sc.frame.line_rate:g} lines/s, trace; levelled on the "
                 "terraces (plane of a plane + steps fit), one colour scale per row", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "images.png", dpi=100)

    fig = _figure((9.0, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    s, zt = _sample_line(lv[0][1], line)
    ax.plot(s * 1e9, (zt - zt[:40].mean()) * 1e9, "k", lw=1.6, label="true surface")
    for (t, img), im in zip(lv[1:], images):
        _, z = _sample_line(img, line)
        ax.plot(s * 1e9, (z - z[:40].mean()) * 1e9, lw=1.0, label=t)
    ax.set_xlabel("distance along the dashed line (nm)")
    ax.set_ylabel("height (nm)")
    ax.set_title(f"Profile across the steps ({sc.sample.step_material}, true step height "
                 f"{scan.STEP_HEIGHTS[sc.sample.step_material] * 1e9:.3f} nm), levelled images", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "profile.png", dpi=100)

    fig = _figure((4.6 * len(images), 8.6))
    for i, im in enumerate(images):
        art = artefacts(sc, im)
        raw = im.height.with_data(im.height.data - np.nanmean(im.height.data))
        for r, (t, img) in enumerate(((f"{_label(im)}: raw image", raw),
                                      (f"{_label(im)}: coupling z_zx + z_zy",
                                       art["coupling"].with_data(art["coupling"].data - np.nanmean(art["coupling"].data))))):
            ax = fig.add_subplot(2, len(images), r * len(images) + i + 1)
            lo, hi = np.nanpercentile(img.data, [0.5, 99.5])
            f2, u2 = scan.render.si_scale(hi - lo, "m")
            _panel(fig, ax, img, t, lo, hi, f2, u2)
    fig.suptitle("Before levelling: the image is the surface plus the coupling motion the z loop follows",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "artefacts.png", dpi=100)
    return (Figure("images.png", "True surface and the images of each controller, levelled on the terraces; "
                   "dashed: the profile line; bottom: the white box enlarged (bicubic display), the atomic lattice"),
            Figure("profile.png", "Line profile across the steps"),
            Figure("artefacts.png", "Raw images (mean removed) and the coupling motion z_zx + z_zy that the "
                   "z loop adds to them"))


def report(sc, images, metrics: dict, figs) -> Report:
    """The HTML page of the imaging run."""
    from piezokit.cases.stm.imaging import default_line_rate_note

    cases = [im.key for im in images]
    names = IMAGE_METRICS
    rows = tuple((label,) + tuple(_fmt(metrics[f"{c}_{k}"]) for c in cases) for k, label in names)
    intro = (f"{sc.frame.size * 1e9:g} nm × {sc.frame.size * 1e9:g} nm, {sc.frame.pixels} lines of "
             f"{sc.frame.pixels} px; {default_line_rate_note(sc.frame)}. Sample: HOPG lattice (a = 0.246 nm, "
             f"corrugation {sc.sample.lattice_corrugation * 1e12:g} pm), {sc.sample.step_material} monatomic steps "
             f"every {sc.sample.terrace_width * 1e9:g} nm, {sc.sample.defects} vacancies. Seed 000 plant with "
             f"cross-couplings ({sc.plant.coupling}), noise {sc.plant.noise_asd:g} V/√Hz; plant step "
             f"{sc.sim.dt:g} s. The image is the z-piezo displacement at the measured x (sensor), one row per "
             "trace line (sensor lag inverted); the surface is evaluated under the simulated tip (two passes, "
             "see docs/scanning.md).")
    return Report(title=sc.title, intro=intro, sections=findings(sc, images, metrics),
                  tables=(Table("Image metrics against the true surface", ("metric",) + tuple(
                      _label(im) for im in images), rows),),
                  figures=tuple(figs))


def findings(sc, images, metrics: dict) -> tuple[tuple[str, str], ...]:
    """What the metrics say, in words computed from them: SISO against MIMO where both ran,
    and a warning for every image whose tip path moved by more than half a pixel between the
    two passes (its surface was then seen at a path the tip did not follow)."""
    out = []
    keys = {im.key: im for im in images}
    for t in sc.trajectories:
        s_key = next((k for k, im in keys.items() if im.trajectory == t and CASES[im.case][0] == "siso"
                      and CASES[im.case][1]), None)
        m_key = next((k for k, im in keys.items() if im.trajectory == t and im.case == "III"), None)
        if s_key is None or m_key is None:
            continue
        es, em = metrics[f"{s_key}_rms_error_levelled_pm"], metrics[f"{m_key}_rms_error_levelled_pm"]
        ls, lm = abs(metrics[f"{s_key}_lattice_error_pct"]), abs(metrics[f"{m_key}_lattice_error_pct"])
        verdict = "closer to" if em < es else "farther from"
        out.append((f"SISO or MIMO ({t})",
                    f"With the couplings on, the MIMO image is {verdict} the true surface than the SISO image: "
                    f"height error after levelling {em:.3g} pm vs {es:.3g} pm, lattice constant error {lm:.3g} % vs "
                    f"{ls:.3g} %, y tracking error {metrics[f'{m_key}_y_tracking_rms_pm']:.3g} pm vs "
                    f"{metrics[f'{s_key}_y_tracking_rms_pm']:.3g} pm. The coupling artefact in the raw images is "
                    f"{metrics[f'{m_key}_coupling_artefact_rms_pm']:.3g} pm vs "
                    f"{metrics[f'{s_key}_coupling_artefact_rms_pm']:.3g} pm: the z piezo has to follow the coupling "
                    "motion to hold the gap, whatever the controller."))
    half = 0.5 * sc.frame.size / sc.frame.pixels * 1e12
    for k, im in keys.items():
        mm = metrics[f"{k}_path_mismatch_pm"]
        if mm > half:
            out.append((f"Caveat: {_label(im)}",
                        f"Its tip path moved by {mm:.3g} pm RMS between the path pass and the image pass (more than "
                        f"half a pixel, {half:.3g} pm): the controller feeds the current error back into x-y, so the "
                        "surface should be evaluated inside the loop, which the engine cannot do; this image saw the "
                        "surface along the pass-1 path, a one-iteration estimate (docs/scanning.md, 'The default run')."))
    return tuple(out)


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)

"""Constant-current STM imaging of a real sample with the seed 000 microscope: the default run.

``piezokit run`` (scenario ``stm-imaging``) images graphite (HOPG): its triangular atomic
lattice (a = 0.246 nm), monatomic steps (0.335 nm) and a few vacancies, over a 10 nm × 10 nm
frame of 128 × 128 pixels, once with the SISO and once with the MIMO H∞ controller of seed 000,
both with the cross-couplings on (cases II and III). The report shows both images beside the
true surface, a line profile across a step and the image metrics of
:mod:`piezokit.scan.metrics`.

Why 10 nm and not 20 nm: the lattice's row spacing along x is a = 0.246 nm; 128 pixels over
20 nm are 0.156 nm each, fewer than two per period, so the lattice would alias. 10 nm gives
0.078 nm pixels (3.1 per period).

The surface is seen where the tip *is*, not where it is asked to be: the engine takes z_S(t)
as a precomputed source, so each image is simulated twice. Pass 1 (plant step
``sim.dt_path``) evaluates the surface under the reference path and gives the tip's x–y
path; pass 2 (step ``sim.dt``) evaluates it under that path. With a SISO controller the x–y
loops do not see z, so the pass-1 path is exact; with the MIMO controller z feeds back into
x–y, and ``path_mismatch_pm`` reports how far the pass-2 tip path is from the pass-1 one.

The image is the z-piezo displacement z_zp (the calibrated z channel), placed at the
*measured* positions (capacitive sensor output / sensor gain, its known lag inverted:
:func:`measured_positions`), one image row per trace line for rasters; spiral and Lissajous
samples are binned at those positions and the empty pixels filled (``frame.fill``).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from piezokit import _validate as V
from piezokit import scan
from piezokit.cases.runfolder import RunSummary, write_run_folder
from piezokit.cases.stm.designs import designs
from piezokit.cases.stm.scenario import CASES, TRAJECTORIES, PlantSettings
from piezokit.errors import ParameterError

#: Case → short label of its controller.
LABEL = {"I": "SISO, no coupling", "II": "SISO", "III": "MIMO"}

#: Per-image metric key suffix → label with its unit (the report table, the CLI table).
IMAGE_METRICS = (("rms_error_levelled_pm", "height RMS error after levelling (pm)"),
                 ("correlation_levelled", "correlation with the levelled truth"),
                 ("rms_error_raw_pm", "height RMS error before levelling (pm)"),
                 ("lattice_error_pct", "lattice constant error (%)"),
                 ("lattice_angle_error_deg", "lattice angle error (°)"),
                 ("lattice_anisotropy_pct", "lattice anisotropy (%)"),
                 ("step_height_error_pm", "step-height error (pm)"),
                 ("coupling_artefact_rms_pm", "coupling artefact RMS, raw (pm)"),
                 ("coupling_artefact_levelled_rms_pm", "coupling artefact RMS left after levelling (pm)"),
                 ("gap_error_rms_pm", "z-loop gap error RMS (pm)"),
                 ("coverage_pct", "pixels holding a sample (%)"),
                 ("trace_retrace_rms_pm", "trace − retrace RMS (pm)"),
                 ("x_tracking_rms_pm", "x tracking error RMS (pm)"),
                 ("x_sensor_error_rms_pm", "x measured − actual RMS (pm)"),
                 ("y_tracking_rms_pm", "y tracking error RMS (pm)"),
                 ("sd_current_pA", "SD of the tunnelling current (pA)"),
                 ("path_mismatch_pm", "tip path, pass 2 vs pass 1 (pm RMS)"))


def _split(label: str) -> tuple[str, str]:
    m = re.fullmatch(r"(.*?)\s*\(([^()]*)\)", label)
    return (m.group(1), m.group(2)) if m else (label, "")


#: metrics.json key → (description, unit), for every case of the default run.
METRICS = {"frame_nm": ("side of the square frame", "nm"), "pixels": ("pixels per line and lines", ""),
           "line_rate_hz": ("lines per second (trace + retrace)", "Hz"),
           "true_step_height_nm": ("step height of the true surface", "nm"),
           "true_lattice_nm": ("lattice constant of the true surface", "nm"),
           **{f"{c}_{k}": (f"case {c} ({LABEL[c]}): {_split(lab)[0]}", _split(lab)[1])
              for c in LABEL for k, lab in IMAGE_METRICS}}


@dataclass(frozen=True)
class ImagingSim:
    """``dt``: plant step of the image pass (s); ``dt_path``: plant step of the pass that finds
    the tip path (s); ``settle``: time at the start point before the scan (s); ``log_every``:
    logging period of the image pass (steps); ``seed`` of the noise."""

    dt: float = 2e-6
    dt_path: float = 2e-6
    settle: float = 0.02
    log_every: int = 5
    seed: int = 0

    def __post_init__(self):
        V.positive("dt", self.dt)
        V.positive("dt_path", self.dt_path)
        V.nonnegative("settle", self.settle)
        V.integer("log_every", self.log_every, minimum=1)
        V.integer("seed", self.seed, minimum=0)


@dataclass(frozen=True)
class Frame:
    """The raster: ``size`` × ``size`` (m) centred on the origin, ``pixels`` lines of ``pixels``
    columns, ``line_rate`` (Hz, one trace + retrace per period), ``turnaround`` (fraction of
    the line period in each smoothed x reversal)."""

    size: float = 10e-9
    pixels: int = 128
    line_rate: float = 50.0
    turnaround: float = 0.1
    lissajous_coverage: float = 0.95
    spiral_turns: float = 64.0
    fill: str = "biharmonic"

    def __post_init__(self):
        V.positive("size", self.size)
        V.integer("pixels", self.pixels, minimum=8)
        V.positive("line_rate", self.line_rate)
        V.in_range("turnaround", self.turnaround, 0.0, 0.45)
        V.in_range("lissajous_coverage", self.lissajous_coverage, 0.05, 0.995)
        V.positive("spiral_turns", self.spiral_turns)
        if self.fill not in scan.imaging.FILL_METHODS or self.fill == "none":
            raise ParameterError(f"fill: expected one of {', '.join(scan.imaging.FILL_METHODS[1:])}, got {self.fill!r}")

    @property
    def duration(self) -> float:
        """Frame time of the raster (s); the spiral and Lissajous scans take the same time."""
        return self.pixels / self.line_rate

    def grid(self) -> scan.Grid:
        """The image grid: ``pixels`` × ``pixels`` over the frame."""
        h = self.size / 2
        return scan.Grid(nx=self.pixels, ny=self.pixels, xreal=self.size, yreal=self.size, x0=-h, y0=-h)

    def trajectory(self, kind: str):
        """The scan of ``kind`` (``raster``, ``spiral``, ``lissajous``) over the frame, all of one
        duration: the Lissajous path is the one of :meth:`Lissajous.for_coverage` reaching
        ``lissajous_coverage`` of the pixels; the spiral has ``spiral_turns`` at constant
        linear velocity over the inscribed disc."""
        if kind == "raster":
            return self.raster()
        if kind == "lissajous":
            return scan.Lissajous.for_coverage(self.size, self.size, self.duration, self.pixels,
                                               coverage=self.lissajous_coverage)
        if kind == "spiral":
            return scan.Spiral(radius=self.size / 2, turns=self.spiral_turns, duration=self.duration, timing="clv")
        raise ParameterError(f"trajectory: expected one of {', '.join(TRAJECTORIES)}, got {kind!r}")

    def raster(self) -> scan.Raster:
        """The :class:`~piezokit.scan.Raster`: one lead-in line below the frame, then line k
        centred in image row k (k = 0 … pixels − 1). The lead-in line is scanned and dropped,
        as SPMs do: during it the couplings' high-pass (corner 10 Hz, 16 ms) settles on the
        slow y ramp, which would otherwise offset the first row."""
        dy = self.size / self.pixels
        return scan.Raster(width=self.size, height=self.size, lines=self.pixels + 1,
                           line_rate=self.line_rate, turnaround=self.turnaround,
                           x0=-self.size / 2, y0=-self.size / 2 - dy / 2)


@dataclass(frozen=True)
class Sample:
    """The sample: ``lattice_corrugation`` (m) and ``lattice_angle`` (rad) of the HOPG lattice;
    monatomic steps of ``step_material`` (``hopg``, ``si111``, ``au111``) every
    ``terrace_width`` (m) across the direction ``step_angle`` (rad), edges ``step_edge`` wide
    (m); ``defects`` vacancies of depth ``defect_depth`` (m) and width ``defect_width`` (m,
    Gaussian σ) placed with ``seed``; and a sample tilt ``tilt_x``, ``tilt_y`` (m/m)."""

    lattice_corrugation: float = 30e-12
    lattice_angle: float = 0.2
    step_material: str = "hopg"
    terrace_width: float = 4e-9
    step_angle: float = 0.3
    step_edge: float = 0.3e-9
    defects: int = 4
    defect_depth: float = 40e-12
    defect_width: float = 0.2e-9
    tilt_x: float = 0.0
    tilt_y: float = 0.0
    seed: int = 0

    def __post_init__(self):
        V.nonnegative("lattice_corrugation", self.lattice_corrugation)
        V.real("lattice_angle", self.lattice_angle)
        if self.step_material not in scan.STEP_HEIGHTS:
            raise ParameterError(f"step_material: expected one of {', '.join(scan.STEP_HEIGHTS)}, "
                                 f"got {self.step_material!r}")
        V.positive("terrace_width", self.terrace_width)
        V.real("step_angle", self.step_angle)
        V.nonnegative("step_edge", self.step_edge)
        V.integer("defects", self.defects, minimum=0)
        V.nonnegative("defect_depth", self.defect_depth)
        V.positive("defect_width", self.defect_width)
        V.real("tilt_x", self.tilt_x)
        V.real("tilt_y", self.tilt_y)
        V.integer("seed", self.seed, minimum=0)

    def lattice(self) -> scan.HexagonalLattice:
        """The atomic lattice alone."""
        return scan.HexagonalLattice.hopg(corrugation=self.lattice_corrugation, angle=self.lattice_angle)

    def terraces(self, size: float) -> scan.Terraces:
        """The steps, the first one a quarter of the frame left of its centre."""
        return scan.Terraces.monatomic(self.step_material, self.terrace_width, angle=self.step_angle,
                                       offset=-size / 4, edge_width=min(self.step_edge, 0.5 * self.terrace_width))

    def surface(self, size: float):
        """The whole surface over a ``size`` frame centred on the origin."""
        parts = [self.lattice(), self.terraces(size)]
        if self.defects:
            h = size / 2 * 0.9
            parts.append(scan.PointDefects.random(self.defects, (-h, h, -h, h), -self.defect_depth,
                                                  self.defect_width, seed=self.seed))
        if self.tilt_x or self.tilt_y:
            parts.append(scan.Plane(slope_x=self.tilt_x, slope_y=self.tilt_y))
        return scan.SurfaceSum(parts=tuple(parts))


@dataclass(frozen=True)
class Scenario:
    """STM imaging (sections as in ``stm-imaging.toml``); ``cases``: which seed 000 cases to
    image (I: SISO without couplings, II: SISO with, III: MIMO with); ``trajectories``: the
    scans, each taking the raster's frame time; ``drift``: thermal drift and z creep of the
    sample during the scan (:class:`piezokit.scan.Drift`, none by default), time counted from
    the start of the scan."""

    title: str = "STM constant-current image of HOPG with steps: SISO vs MIMO H-infinity"
    cases: list[str] = field(default_factory=lambda: ["II", "III"])
    trajectories: list[str] = field(default_factory=lambda: ["raster"])
    drift: scan.Drift = field(default_factory=scan.Drift)
    sim: ImagingSim = field(default_factory=ImagingSim)
    plant: PlantSettings = field(default_factory=PlantSettings)
    frame: Frame = field(default_factory=Frame)
    sample: Sample = field(default_factory=Sample)

    def __post_init__(self):
        if not self.cases or any(c not in CASES for c in self.cases) or len(set(self.cases)) != len(self.cases):
            raise ParameterError(f"cases: expected distinct entries of {', '.join(CASES)}, got {self.cases!r}")
        if (not self.trajectories or any(t not in TRAJECTORIES for t in self.trajectories)
                or len(set(self.trajectories)) != len(self.trajectories)):
            raise ParameterError(f"trajectories: expected distinct entries of {', '.join(TRAJECTORIES)}, "
                                 f"got {self.trajectories!r}")

    def runs(self) -> list[tuple[str, str]]:
        """Every (case, trajectory) imaged, cases outermost."""
        return [(c, t) for c in self.cases for t in self.trajectories]


@dataclass(frozen=True)
class CaseImage:
    """One simulated image.

    Attributes
    ----------
    case, trajectory : str
        Seed 000 case and scan kind.
    height : ScanImage
        z_zp image (m, mean removed): raster trace, or the samples of a spiral/Lissajous scan
        binned at their measured positions and the empty cells filled.
    retrace : ScanImage or None
        The raster retrace (None for other scans).
    result : SimulationResult
        Pass 2 (the image pass).
    scan : object
        The trajectory.
    path_mismatch : float
        RMS distance (m) of the pass-2 tip path from the pass-1 path it was imaged along.
    cpu_s, wall_s : float
        Simulation time of both passes (s).
    """

    case: str
    trajectory: str
    height: scan.ScanImage
    retrace: object
    result: object
    scan: object
    path_mismatch: float
    cpu_s: float
    wall_s: float

    @property
    def key(self) -> str:
        """Metric prefix: the case, with the trajectory when it is not the raster."""
        return self.case if self.trajectory == "raster" else f"{self.case}_{self.trajectory}"

    def image_of(self, sc: "Scenario", values, settle: float) -> scan.ScanImage:
        """Image of any logged signal ``values`` placed like :attr:`height`."""
        res = self.result
        mdl = sc.plant.model(CASES[self.case][1])
        win = res.time >= settle - 1e-12
        x, y = measured_positions(res, mdl, win)
        v = np.asarray(values)[win]
        if self.trajectory == "raster":
            path = self.scan.sample(res.time[win] - settle)
            img = scan.reconstruct_raster(self.scan, path, v, sc.frame.pixels, x=x, fill="nearest").trace
            return drop_lead_in(img)
        img = scan.reconstruct(x, y, v, sc.frame.grid(), fill=sc.frame.fill)
        if self.trajectory == "spiral":  # nothing was measured outside the disc
            gx, gy = img.grid.mesh()
            img = img.with_data(np.where(np.hypot(gx, gy) <= self.scan.radius, img.data, np.nan))
        return img


def _simulate(model, K, dt, surface_fn, traj, settle, seed, log_every):
    from piezokit.cases.stm.model import build_diagram

    def pos_ref(t):
        x, y = traj.reference(t - settle)
        return np.column_stack([x, y])

    d = build_diagram(model, K, dt, surface=surface_fn, pos_ref=pos_ref)
    return d.build().simulate(settle + traj.duration, seed=seed, log_every=log_every)


def image_case(sc: Scenario, case: str, surface, trajectory: str = "raster") -> CaseImage:
    """Simulate one case on one trajectory (two passes, see the module docstring) and
    reconstruct its images from the measured positions."""
    c0, w0 = time.process_time(), time.perf_counter()
    kind, coupled = CASES[case]
    mdl = sc.plant.model(coupled)
    K = designs(sc.plant.coupling, sc.plant.frequency_unit).controller(kind)
    traj = sc.frame.trajectory(trajectory)
    ts = sc.sim.settle

    def under_reference(t):
        x, y = traj.reference(t - ts)
        return scan.height_seen(surface, x, y, t - ts, sc.drift)

    p1 = _simulate(mdl, K, sc.sim.dt_path, under_reference, traj, ts, sc.sim.seed, sc.sim.log_every)
    t1, x1, y1 = p1.time, p1["x"], p1["y"]

    def under_tip(t):
        return scan.height_seen(surface, np.interp(t, t1, x1), np.interp(t, t1, y1), t - ts, sc.drift)

    res = _simulate(mdl, K, sc.sim.dt, under_tip, traj, ts, sc.sim.seed, sc.sim.log_every)
    mismatch = float(np.sqrt(np.mean((np.interp(res.time, t1, x1) - res["x"]) ** 2
                                     + (np.interp(res.time, t1, y1) - res["y"]) ** 2)))
    z = res["z_zp"] - res["z_zp"][res.time >= ts].mean()
    if trajectory == "raster":
        height, retrace = raster_images(res, traj, mdl, ts, sc.frame.pixels)
    else:
        retrace = None
        height = CaseImage(case, trajectory, None, None, res, traj, 0.0, 0.0, 0.0).image_of(sc, z, ts)
    return CaseImage(case, trajectory, height, retrace, res, traj, mismatch, time.process_time() - c0,
                     time.perf_counter() - w0)


def measured_positions(res, mdl, win) -> tuple[np.ndarray, np.ndarray]:
    """Tip positions (m) from the capacitive sensors, with their known first-order lag
    (eq 4, bandwidth ω_s) inverted: x̂ = (v + v̇/ω_s)/G_c, v̇ by central differences of the log.

    Without the inversion, the 8.5 kHz sensor places every sample 1/ω_s = 18.7 µs behind the
    tip along its path: a uniform shift on raster trace lines, but on Lissajous and spiral paths,
    which cross each place in several directions, two or more copies of the lattice shifted
    against each other (measured: 10 % lattice-constant error and 28 % anisotropy on the
    Lissajous image, none once inverted).
    """
    t = res.time[win]
    w = mdl.w(mdl.table1.sensor_bw)
    out = []
    for a in ("v_x", "v_y"):
        v = res[a][win]
        out.append((v + np.gradient(v, t) / w) / mdl.sensor_gain)
    return out[0], out[1]


def raster_images(res, traj, mdl, settle: float, pixels: int) -> tuple[scan.ScanImage, scan.ScanImage]:
    """Trace and retrace images of z_zp at the measured x (sensor output / gain), mean removed."""
    win = res.time >= settle - 1e-12
    path = traj.sample(res.time[win] - settle)
    x_meas, _ = measured_positions(res, mdl, win)
    z = res["z_zp"][win]
    imgs = scan.reconstruct_raster(traj, path, z - z.mean(), pixels, x=x_meas, fill="nearest")
    return drop_lead_in(imgs.trace), drop_lead_in(imgs.retrace)


def drop_lead_in(img: scan.ScanImage) -> scan.ScanImage:
    """The image without its first row (the lead-in line of :meth:`Frame.raster`)."""
    dy = img.yreal / img.ny
    counts = None if img.counts is None else img.counts[1:]
    cov = float((counts > 0).mean()) if counts is not None else img.coverage
    return scan.ScanImage(data=img.data[1:], xreal=img.xreal, yreal=img.yreal - dy, x0=img.x0, y0=img.y0 + dy,
                          units_xy=img.units_xy, units_z=img.units_z, coverage=cov, counts=counts, meta=img.meta)


def run(sc: Scenario, out_dir: Path) -> RunSummary:
    """Image the sample with every case of the scenario and write the run folder."""
    from piezokit.cases.stm import imaging_report as R
    from piezokit.io.gwy import save_gwy
    from piezokit.io.gsf import save_gsf

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    surface = sc.sample.surface(sc.frame.size)
    images = [image_case(sc, c, surface, t) for c, t in sc.runs()]
    truth = scan.surface_image(surface, sc.frame.grid())
    metrics = R.image_metrics(sc, images, truth)
    meta = {"instrument": "piezokit STM (seed 000 model)", "mode": "constant current",
            "frame_time_s": f"{sc.frame.duration:g}", "line_rate_hz": f"{sc.frame.line_rate:g}",
            "pixels": f"{sc.frame.pixels}", "positions": "capacitive sensors (measured)",
            "setpoint_A": "5e-10", "channel": "z piezo displacement z_zp"}
    channels = {"True surface": truth}
    for im in images:
        channels[f"Height, case {im.case} ({CASES[im.case][0].upper()}), {im.trajectory}"] = im.height
    extra = (save_gwy(out_dir / "topography.gwy", channels, meta=meta),)
    for im in images:
        extra += (save_gsf(out_dir / f"topography_{im.key}.gsf", im.height,
                           title=f"Height, case {im.case}, {im.trajectory}", meta=meta),)
    figs = R.figures(sc, images, truth, out_dir)
    timing = {"wall_s": time.perf_counter() - t0}
    for im in images:   # times differ from run to run: timing.json, never metrics.json
        timing[f"{im.key}_sim_cpu_s"] = im.cpu_s
        timing[f"{im.key}_sim_wall_s"] = im.wall_s
    rep = R.report(sc, images, metrics, figs)
    main = images[-1]
    return write_run_folder(out_dir, metrics, main.result, rep, extra_files=extra, timing=timing)


def default_line_rate_note(frame: Frame) -> str:
    """One sentence on what the line rate means for the sample (sweep speed, lattice frequency)."""
    v = frame.raster().sweep_speed
    f_lat = v / 0.246e-9
    return (f"{frame.line_rate:g} lines/s (trace + retrace), sweep speed {v * 1e9:.0f} nm/s, so the lattice "
            f"passes under the tip at {f_lat / 1e3:.1f} kHz; {frame.pixels / frame.line_rate:.1f} s per frame")



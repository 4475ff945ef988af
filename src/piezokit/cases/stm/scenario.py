"""One STM run of seed 000 as a scenario: ``piezokit run stm-raster-mimo`` etc.

A scenario names the trajectory and the case (I: SISO without cross-coupling, II: SISO with,
III: MIMO with), the plant readings, the surface and the simulation settings; :func:`run`
designs (cached), simulates the full nonlinear model, computes the §V figures and writes the
run folder (metrics.json, signals.h5, figures, topography PNG + .gwy, report.html).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from piezokit import _validate as V
from piezokit.cases.runfolder import RunSummary, write_run_folder
from piezokit.cases.stm import metrics as MT
from piezokit.cases.stm.designs import designs
from piezokit.cases.stm.model import StmModel
from piezokit.errors import ParameterError
from piezokit import scan

CASES = {"I": ("siso", False), "II": ("siso", True), "III": ("mimo", True)}
TRAJECTORIES = ("raster", "spiral", "lissajous")
SURFACES = ("temporal", "sinusoid", "grating", "lattice", "flat")


@dataclass(frozen=True)
class SimSettings:
    """``dt`` plant step (s), ``settle`` time at the start point before the scan (s, excluded
    from the metrics), ``duration`` of the scan (s; 0 = the trajectory's own), ``log_every``
    (steps), ``seed`` of the noise."""

    dt: float = 1e-6
    settle: float = 0.02
    duration: float = 0.0
    log_every: int = 10
    seed: int = 0

    def __post_init__(self):
        V.positive("dt", self.dt)
        V.nonnegative("settle", self.settle)
        V.nonnegative("duration", self.duration)
        V.integer("log_every", self.log_every, minimum=1)
        V.integer("seed", self.seed, minimum=0)


@dataclass(frozen=True)
class PlantSettings:
    """Readings of the model (see :mod:`piezokit.cases.stm.model`): ``frequency_unit``,
    ``coupling`` (eq5 | high_pass), ``compensator`` (amplifier | unfiltered | literal | none),
    ``compensator_lead`` (b/a of the lead on the eq 16 term, 0 = off),
    ``reference_filter`` (sensor | none), operating ``gap`` d_p (m), ``noise_asd`` (V/√Hz, the
    level calibrated on case I by :func:`piezokit.cases.stm.calibrate.calibrate_noise`) and
    ``noise_bandwidth`` (Hz, 0 = white to the Nyquist frequency, eq 14 as printed)."""

    frequency_unit: str = "Hz"
    coupling: str = "eq5"
    compensator: str = "amplifier"
    reference_filter: str = "sensor"
    compensator_lead: float = 10.0
    gap: float = 0.5e-9
    noise_asd: float = 1.65e-6
    noise_bandwidth: float = 0.0

    def __post_init__(self):
        if self.coupling not in ("high_pass", "eq5"):
            raise ParameterError(f"coupling: expected 'high_pass' or 'eq5', got {self.coupling!r}")
        self.model(True)

    def model(self, coupled: bool) -> StmModel:
        """The :class:`StmModel` (couplings removed when ``coupled`` is False: case I)."""
        return StmModel(frequency_unit=self.frequency_unit,
                        coupling=self.coupling if coupled else "none",
                        compensator=self.compensator, reference_filter=self.reference_filter,
                        compensator_lead=self.compensator_lead,
                        gap=self.gap, noise_asd=self.noise_asd,
                        noise_bandwidth=self.noise_bandwidth)


@dataclass(frozen=True)
class ScanSettings:
    """Trajectory (SI units). Raster: ``width`` × ``height``, ``lines`` at ``line_rate`` (Hz),
    ``turnaround`` (fraction of the line period in each smoothed x reversal, 0 = sharp triangle).
    Spiral: ``radius``, ``turns``, ``spiral_duration`` (s). Lissajous: ``fx``, ``fy`` (Hz),
    ``lissajous_duration`` (s), amplitude ``lissajous_amplitude`` on both axes (1 µm × 1 µm). Defaults: the seed000 constructors
    of :mod:`piezokit.scan` (about 1 s each)."""

    width: float = 1e-6
    height: float = 2e-6
    lines: int = 10
    line_rate: float = 10.0
    turnaround: float = 0.0
    radius: float = 0.25e-6
    turns: float = 10.0
    spiral_duration: float = 1.0
    fx: float = 10.0
    fy: float = 9.0
    lissajous_duration: float = 1.0
    lissajous_amplitude: float = 0.5e-6

    def __post_init__(self):
        for f in ("width", "height", "line_rate", "radius", "turns", "spiral_duration", "fx", "fy",
                  "lissajous_duration", "lissajous_amplitude"):
            V.positive(f, getattr(self, f))
        V.integer("lines", self.lines, minimum=2)

    def trajectory(self, kind: str):
        """The :mod:`piezokit.scan` trajectory of ``kind``."""
        if kind == "raster":
            return scan.Raster(width=self.width, height=self.height, lines=self.lines,
                               line_rate=self.line_rate, turnaround=self.turnaround)
        if kind == "spiral":
            return scan.Spiral(radius=self.radius, turns=self.turns, duration=self.spiral_duration,
                               timing="cav")
        if kind == "lissajous":
            return scan.Lissajous(fx=self.fx, fy=self.fy, duration=self.lissajous_duration,
                                  ax=self.lissajous_amplitude, ay=self.lissajous_amplitude)
        raise ParameterError(f"trajectory: expected one of {', '.join(TRAJECTORIES)}, got {kind!r}")


@dataclass(frozen=True)
class SurfaceSettings:
    """Sample z_S. ``kind``: ``temporal`` (the paper: amplitude · sin(omega t), omega in rad/s),
    ``sinusoid`` (a spatial sinusoid of wavelength 2π v/ω for the raster sweep speed v, the
    same signal on the raster lines), ``grating`` (stripes of depth 2·amplitude, period
    ``period``), ``lattice`` (graphite-like hexagonal lattice, corrugation 2·amplitude,
    constant ``period``) or ``flat``."""

    kind: str = "temporal"
    amplitude: float = 0.5e-10
    omega: float = 1000.0
    period: float = 0.2e-6

    def __post_init__(self):
        if self.kind not in SURFACES:
            raise ParameterError(f"kind: expected one of {', '.join(SURFACES)}, got {self.kind!r}")
        V.nonnegative("amplitude", self.amplitude)
        V.positive("omega", self.omega)
        V.positive("period", self.period)

    def surface(self, speed: float):
        """A :mod:`piezokit.scan.surfaces` surface (None for ``temporal``/``flat``)."""
        if self.kind == "sinusoid":
            return scan.Sinusoid.from_temporal(self.amplitude, self.omega, speed)
        if self.kind == "grating":
            return scan.StripeGrating(period=self.period, depth=2 * self.amplitude)
        if self.kind == "lattice":
            return scan.HexagonalLattice(constant=self.period, corrugation=2 * self.amplitude)
        return None


@dataclass(frozen=True)
class ImageSettings:
    """Topographic image: ``pixels`` per side, recorded ``channel`` (``z_piezo``: the z piezo
    displacement z_zp in m, i.e. the control effort through the known z chain)."""

    pixels: int = 128

    def __post_init__(self):
        V.integer("pixels", self.pixels, minimum=4)


@dataclass(frozen=True)
class Scenario:
    """An STM run (sections as in ``stm-raster-mimo.toml``)."""

    title: str = "STM of seed 000: raster scan, case III (MIMO H-infinity, with cross-coupling)"
    trajectory: str = "raster"
    case: str = "III"
    sim: SimSettings = field(default_factory=SimSettings)
    plant: PlantSettings = field(default_factory=PlantSettings)
    scan: ScanSettings = field(default_factory=ScanSettings)
    surface: SurfaceSettings = field(default_factory=SurfaceSettings)
    image: ImageSettings = field(default_factory=ImageSettings)

    def __post_init__(self):
        if self.trajectory not in TRAJECTORIES:
            raise ParameterError(f"trajectory: expected one of {', '.join(TRAJECTORIES)}, "
                                 f"got {self.trajectory!r}")
        if self.case not in CASES:
            raise ParameterError(f"case: expected one of {', '.join(CASES)}, got {self.case!r}")


@dataclass(frozen=True)
class StmRun:
    """A simulated run: the result, the trajectory, the scan window, the model and metrics."""

    scenario: Scenario
    model: StmModel
    trajectory: object
    result: object
    window: np.ndarray
    metrics: dict


def _speed(traj) -> float:
    return float(getattr(traj, "sweep_speed", 20e-6))


def simulate(sc: Scenario, *, duration: float | None = None, plant: StmModel | None = None,
             delay: float = 0.0, controllers=None, compiled=None) -> StmRun:
    """Design (cached), build and simulate one scenario.

    Parameters
    ----------
    sc : Scenario
        The scenario; its plant readings give the nominal model the controllers are designed
        for and that the controller side (references, feedforward) uses.
    duration : float, optional
        Overrides the scan time (s).
    plant : StmModel, optional
        The true plant, when it differs from the nominal one (a robustness sweep); the
        metrics (current band around the nominal set-point) are unchanged in meaning.
    delay : float
        Loop delay (s, whole plant steps) before the amplifiers; 0 = none.
    controllers : StmDesigns, optional
        The designs to use (default: :func:`~piezokit.cases.stm.designs.designs` of the
        scenario's readings, cached per process). A sweep synthesizes them once and ships the
        same controllers to every worker: a synthesis redone in another process with another
        number of BLAS threads can differ in the last bits, which a bisection on γ amplifies.
    compiled : callable, optional
        Called as ``compiled(make)``, where ``make()`` builds and compiles the closed loop of
        these arguments; returns the compiled diagram to run. A sweep passes its per-process
        cache, which calls ``make()`` once per structure and re-parameterizes the result for
        each plant (:meth:`~piezokit.sim.compile.CompiledDiagram.with_parameters`). Default:
        ``make()``.

    Returns
    -------
    StmRun
    """
    kind, coupled = CASES[sc.case]
    mdl = sc.plant.model(coupled)
    ds = controllers if controllers is not None else designs(sc.plant.coupling, sc.plant.frequency_unit)
    traj = sc.scan.trajectory(sc.trajectory)
    t_scan = duration or sc.sim.duration or traj.duration
    ts = sc.sim.settle

    def pos_ref(t):
        x, y = traj.reference(t - ts)
        return np.column_stack([x, y])

    surf = sc.surface.surface(_speed(traj))
    if sc.surface.kind == "temporal":
        a, w = sc.surface.amplitude, sc.surface.omega
        zs = (lambda t: a * np.sin(w * np.maximum(t - ts, 0.0)))
    elif surf is None:
        zs = 0.0
    else:
        zs = (lambda t: surf.height(*traj.reference(t - ts)))
    from piezokit.cases.stm.model import build_diagram

    def make():
        return build_diagram(mdl if plant is None else plant, ds.controller(kind), sc.sim.dt, surface=zs,
                             pos_ref=pos_ref, delay=delay, controller_model=mdl).build()

    cd = make() if compiled is None else compiled(make)
    res = cd.simulate(ts + t_scan, seed=sc.sim.seed, log_every=sc.sim.log_every)
    win = res.time >= ts - 1e-12
    m = scan_metrics(res, win, traj, mdl)
    m.update(trajectory=sc.trajectory, case=sc.case, steps=int(round((ts + t_scan) / sc.sim.dt)) + 1)
    return StmRun(sc, mdl, traj, res, win, m)


#: metrics.json key → (description, unit) shown in the report (eq 27, eq 28 of seed 000).
METRICS = {
    "mae_x_nm": ("mean absolute x tracking error over the scan (eq 27)", "nm"),
    "mae_y_nm": ("mean absolute y tracking error over the scan (eq 27)", "nm"),
    "mae_x_pct": ("mean absolute x tracking error over the scan", "% of x range"),
    "mae_y_pct": ("mean absolute y tracking error over the scan", "% of y range"),
    "sd_z_pA": ("standard deviation of the tunneling current (eq 28)", "pA"),
    "in_band": ("share of the scan with the tunneling current within ±5 % of its set-point",
                "fraction (0–1)"),
    "max_dev_pct": ("largest deviation of the tunneling current from its set-point", "% of set-point"),
    "max_dev_t_s": ("time of the largest deviation, from the start of the scan", "s"),
    "samples": ("logged samples over the scan (every log_every plant steps)", ""),
    "samples_outside_band": ("logged samples with the current outside ±5 % of its set-point", ""),
    "mean_i_nA": ("mean tunneling current over the scan", "nA"),
    "trajectory": ("scan trajectory", ""),
    "case": ("control case (I, II, III of the paper)", ""),
    "steps": ("simulated plant steps, settling included", ""),
    "image_correlation": ("correlation of the recorded image with the true surface", ""),
}


def scan_metrics(res, win, traj, mdl: StmModel) -> dict:
    """MAE x, y (nm and % of range), SD of i_t (pA), share inside ±5 %, over the scan window."""
    xmin, xmax, ymin, ymax = traj.bounds()
    rx, ry = xmax - xmin, ymax - ymin
    ex = MT.mae(res["x_ref"][win], res["x"][win])
    ey = MT.mae(res["y_ref"][win], res["y"][win])
    i = res["i_t"][win]
    dev = np.abs(i / mdl.i_p - 1)
    k = int(np.argmax(dev))
    t = res.time[win]
    return {"mae_x_nm": ex * 1e9, "mae_y_nm": ey * 1e9, "mae_x_pct": ex / rx * 100,
            "mae_y_pct": ey / ry * 100, "sd_z_pA": MT.sd(i) * 1e12,
            "in_band": MT.in_band(i, mdl.i_p), "max_dev_pct": float(dev[k] * 100),
            "max_dev_t_s": float(t[k] - t[0]), "samples": int(i.size),
            "samples_outside_band": int(np.count_nonzero(np.abs(i - mdl.i_p) > MT.BAND * mdl.i_p)),
            "mean_i_nA": float(i.mean() * 1e9)}


def topography(run: StmRun, pixels: int):
    """Images on x–y of the z piezo displacement (m) and the z control effort u_z (V), from the
    measured tip positions, as an SPM records them.

    Raster scans give one image row per scan line from the trace (left-to-right) samples only,
    so the staircase moves between lines and the retrace do not smear the image; spiral and
    Lissajous scans are binned on the grid. ``height_levelled`` is the height after the usual
    first processing step of SPM software (row alignment by a least-squares line per row for
    rasters, mean-plane subtraction otherwise), which removes the slow tilt that the
    cross-coupled x/y motion puts into z.
    """
    res, win, traj = run.result, run.window, run.trajectory
    xmin, xmax, ymin, ymax = traj.bounds()
    x, y = res["x"][win], res["y"][win]
    z = res["z_zp"][win]
    uz = res["u"][win, 2]
    grid = scan.Grid(nx=pixels, ny=pixels, xreal=xmax - xmin, yreal=ymax - ymin, x0=xmin, y0=ymin)
    path = traj.sample(res.time[win] - run.scenario.sim.settle) if isinstance(traj, scan.Raster) else None
    if path is not None and (path.direction > 0).any() and (path.direction < 0).any():
        height = scan.reconstruct_raster(traj, path, z - z.mean(), pixels, x=x, fill="nearest").trace
        effort = scan.reconstruct_raster(traj, path, uz, pixels, x=x, fill="nearest", units_z="V").trace
        levelled = scan.level_lines(height, "linear")
    else:
        height = scan.reconstruct(x, y, z - z.mean(), grid, fill="nearest", units_z="m")
        effort = scan.reconstruct(x, y, uz, grid, fill="nearest", units_z="V")
        levelled = scan.level_plane(height)
    return {"height": height, "height_levelled": levelled, "u_z": effort}, grid


def run(sc: Scenario, out_dir: Path, *, plant: StmModel | None = None, delay: float = 0.0,
        controllers=None) -> RunSummary:
    """Simulate the scenario and write the run folder.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    out_dir : Path
        The run folder.
    plant, delay, controllers
        A true plant and a loop delay differing from the nominal ones, given designs (see
        :func:`simulate`).

    Returns
    -------
    RunSummary
    """
    from piezokit.cases.stm import report as R
    from piezokit.io.gwy import save_gwy

    t0 = time.perf_counter()
    r = simulate(sc, plant=plant, delay=delay, controllers=controllers)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    imgs, grid = topography(r, sc.image.pixels)
    surf = sc.surface.surface(_speed(r.trajectory))
    if surf is not None:
        cmp = scan.compare_images(imgs["height"], surf)
        r.metrics["image_correlation"] = float(cmp.correlation)
    gwy = save_gwy(out_dir / "topography.gwy", imgs, title="Height")
    figs = R.run_figures(r, out_dir, imgs)
    timing = {"simulation_s": float(r.result.wall_time), "total_s": time.perf_counter() - t0}
    rep = R.run_report(r, figs)
    return write_run_folder(out_dir, r.metrics, r.result, rep, extra_files=(gwy,), timing=timing)

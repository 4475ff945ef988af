"""The default scenario: one scanner axis of seed 000 tracking a raster line.

Loop (seed 000 eq 1–4, x axis, no cross-coupling)::

    r ─►(+)─► PI ─► amplifier ─► Bouc-Wen ─► piezo ─► z_p ─► sensor ─► v_x
         ▲(−)                                                             │
         └────────────────────────────────────────────────────────────────┘

The reference is a triangle of ``range`` metres peak-to-peak (trace and retrace of one raster
line) at ``line_rate`` lines per second, expressed in sensor volts (r = G_c · x_ref). The PI
controller is analog (merged with the linear blocks and discretized exactly) or, with
``sample_rate > 0``, a discrete PI (Tustin) at that rate with its output held (a DAC).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np

from piezokit import _validate as V
from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.cases.runfolder import RunSummary, write_run_folder
from piezokit.hysteresis.bouc_wen import BoucWenParams
from piezokit.report.figures import plot_signals, plot_xy
from piezokit.report.html import Figure, Report, metric_table


@dataclass(frozen=True)
class SimSettings:
    """Simulation settings: ``dt`` plant step (s), ``duration`` (s), ``log_every`` (steps), ``seed``."""

    dt: float = 1e-6
    duration: float = 0.05
    log_every: int = 10
    seed: int = 0

    def __post_init__(self):
        V.positive("dt", self.dt)
        V.positive("duration", self.duration)
        V.integer("log_every", self.log_every, minimum=1)
        V.integer("seed", self.seed, minimum=0)
        if self.duration < 2 * self.dt:
            raise V.ParameterError(f"duration: expected at least two steps dt = {self.dt} s, got {self.duration}")


@dataclass(frozen=True)
class LagSettings:
    """A first-order lag: static ``gain`` (output unit per input unit), ``bandwidth_hz`` (Hz)."""

    gain: float = 15.0
    bandwidth_hz: float = 4000.0

    def __post_init__(self):
        V.real("gain", self.gain)
        V.positive("bandwidth_hz", self.bandwidth_hz)


@dataclass(frozen=True)
class HysteresisSettings:
    """Bouc-Wen parameters (seed 000 eq 2): Γ, Φ (1/V), Ψ (1/V), G_h."""

    gamma: float = 0.7091
    phi: float = 2.0476
    psi: float = 0.1949
    gain: float = 1.143

    def params(self) -> BoucWenParams:
        """As :class:`~piezokit.hysteresis.bouc_wen.BoucWenParams`."""
        return BoucWenParams(gamma=self.gamma, phi=self.phi, psi=self.psi, gain=self.gain)

    def __post_init__(self):
        self.params()


@dataclass(frozen=True)
class PiezoSettings:
    """Piezo mode: ``gain`` (m/V), ``natural_frequency_hz`` (Hz), ``damping`` ζ."""

    gain: float = 235e-9
    natural_frequency_hz: float = 630.0
    damping: float = 0.7

    def __post_init__(self):
        V.positive("gain", self.gain)
        V.positive("natural_frequency_hz", self.natural_frequency_hz)
        V.nonnegative("damping", self.damping)


@dataclass(frozen=True)
class ControllerSettings:
    """PI controller C(s) = kp + ki/s; ``sample_rate`` in Hz, 0 for an analog controller."""

    kp: float = 0.3
    ki: float = 3000.0
    sample_rate: float = 0.0

    def __post_init__(self):
        V.real("kp", self.kp)
        V.real("ki", self.ki)
        V.nonnegative("sample_rate", self.sample_rate)


@dataclass(frozen=True)
class ReferenceSettings:
    """Raster line: ``range`` (m, peak-to-peak), ``line_rate`` (Hz, trace+retrace per second)."""

    range: float = 1e-6
    line_rate: float = 20.0

    def __post_init__(self):
        V.positive("range", self.range)
        V.positive("line_rate", self.line_rate)


@dataclass(frozen=True)
class Scenario:
    """The single-axis scenario (sections as in ``single-axis-raster.toml``)."""

    title: str = "Single-axis scanner tracking a raster line"
    sim: SimSettings = field(default_factory=SimSettings)
    amplifier: LagSettings = field(default_factory=LagSettings)
    hysteresis: HysteresisSettings = field(default_factory=HysteresisSettings)
    piezo: PiezoSettings = field(default_factory=PiezoSettings)
    sensor: LagSettings = field(default_factory=lambda: LagSettings(gain=2e5, bandwidth_hz=8500.0))
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)


#: Probe name → legend text of the figures.
SIGNAL_LABELS = {
    "ref": "reference (sensor volts)",
    "z_ref": "reference position",
    "z_p": "piezo position",
    "v_x": "sensor output",
    "u": "controller output",
    "v_amp": "amplifier output",
    "v_p": "hysteresis (Bouc-Wen) output",
}


def triangle(t: np.ndarray, rate: float) -> np.ndarray:
    """Triangle wave 0 → 1 → 0 with ``rate`` periods per second, starting at 0."""
    ph = np.mod(t * rate, 1.0)
    return 1.0 - np.abs(2.0 * ph - 1.0)


def controller(c: ControllerSettings) -> control.StateSpace:
    """The PI controller as a python-control system (discrete Tustin if sampled)."""
    pi = control.tf([c.kp, c.ki], [1.0, 0.0])
    if c.sample_rate > 0:
        return control.ss(control.c2d(pi, 1.0 / c.sample_rate, method="tustin"))
    return control.ss(pi)


def build(sc: Scenario) -> sim.Diagram:
    """The loop as a :class:`~piezokit.sim.Diagram` (probes: ref, v_x, u, v_amp, v_p, z_p, z_ref)."""
    d = sim.Diagram(sc.sim.dt)
    rng_v = sc.sensor.gain * sc.reference.range
    ref = d.add(sim.Source(lambda t: rng_v * triangle(t, sc.reference.line_rate), "ref", unit="V",
                           hold="linear"))
    zref = d.add(sim.Source(lambda t: sc.reference.range * triangle(t, sc.reference.line_rate), "z_ref", unit="m",
                            hold="linear"))
    err = d.add(sim.Sum("+-", "err", unit="V"))
    pi = d.add(sim.LTI(controller(sc.controller), "pi", unit="V"))
    amp = d.add(sim.LTI(dyn.first_order_lag(sc.amplifier.gain, dyn.hz(sc.amplifier.bandwidth_hz)), "amp", unit="V"))
    hyst = d.add(sim.BoucWen(sc.hysteresis.params(), "hyst"))
    pz = d.add(sim.LTI(dyn.second_order(sc.piezo.gain, dyn.hz(sc.piezo.natural_frequency_hz), sc.piezo.damping),
                       "piezo", unit="m"))
    sen = d.add(sim.LTI(dyn.first_order_lag(sc.sensor.gain, dyn.hz(sc.sensor.bandwidth_hz)), "sensor", unit="V"))
    d.connect(ref.output, err.inputs[0])
    d.connect(sen.output, err.inputs[1])
    d.connect(err.output, pi.input)
    d.connect(pi.output, amp.input)
    d.connect(amp.output, hyst.input)
    d.connect(hyst.output, pz.input)
    d.connect(pz.output, sen.input)
    for port, name in ((ref.output, "ref"), (sen.output, "v_x"), (pi.output, "u"), (amp.output, "v_amp"),
                       (hyst.output, "v_p"), (pz.output, "z_p"), (zref.output, "z_ref")):
        d.probe(port, name)
    return d


#: metrics.json key → (description, unit) shown in the report.
METRICS = {
    "rms_error_nm": ("RMS position error (reference − piezo position), whole run", "nm"),
    "max_error_nm": ("largest position error, whole run", "nm"),
    "rms_error_pct": ("RMS position error, whole run", "% of range"),
    "rms_error_after_startup_pct": ("RMS position error after the first quarter line", "% of range"),
    "max_error_after_startup_pct": ("largest position error after the first quarter line", "% of range"),
    "max_control_V": ("largest controller output", "V"),
    "max_amplifier_V": ("largest amplifier output", "V"),
    "hysteresis_state_peak_V": ("largest hysteresis offset G_h·v − Bouc-Wen output", "V"),
    "steps": ("simulated plant steps", ""),
}


def metrics(sc: Scenario, res: sim.SimulationResult) -> dict:
    """Tracking figures: position error z_ref − z_p over the whole run and after the first quarter line."""
    e = res["z_ref"] - res["z_p"]
    rng = sc.reference.range
    late = res.time >= 0.25 / sc.reference.line_rate  # after the start-up (first quarter line)
    if not late.any():
        late = np.ones_like(e, dtype=bool)
    hx = sc.hysteresis.gain * res["v_amp"] - res["v_p"]
    return {
        "rms_error_nm": float(np.sqrt(np.mean(e**2)) * 1e9),
        "max_error_nm": float(np.abs(e).max() * 1e9),
        "rms_error_pct": float(np.sqrt(np.mean(e**2)) / rng * 100),
        "rms_error_after_startup_pct": float(np.sqrt(np.mean(e[late] ** 2)) / rng * 100),
        "max_error_after_startup_pct": float(np.abs(e[late]).max() / rng * 100),
        "max_control_V": float(np.abs(res["u"]).max()),
        "max_amplifier_V": float(np.abs(res["v_amp"]).max()),
        "hysteresis_state_peak_V": float(np.abs(hx).max()),
        "steps": int(round(sc.sim.duration / sc.sim.dt)) + 1,
    }


def run(sc: Scenario, out_dir: Path) -> RunSummary:
    """Simulate the scenario and write the run folder (wall times in timing.json, not metrics.json)."""
    import time

    t0 = time.perf_counter()
    model = build(sc).build()
    res = model.simulate(sc.sim.duration, seed=sc.sim.seed, log_every=sc.sim.log_every)
    m = metrics(sc, res)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plot_signals(res, [["z_ref", "z_p"], ["u", "v_amp"]], out_dir / "tracking.png",
                 title="Raster line: reference and piezo position; control and amplifier voltage",
                 labels=SIGNAL_LABELS, ylabels=("position", "voltage"))
    from piezokit.sim.result import SimulationResult

    err = SimulationResult(time=res.time, signals={"error": res["z_ref"] - res["z_p"]}, units={"error": "m"},
                           final_state=res.final_state, dt=res.dt, log_every=res.log_every)
    plot_signals(err, [["error"]], out_dir / "error.png", title="Tracking error: reference minus piezo position",
                 labels={"error": "position error"}, ylabels=("error",))
    plot_xy(res["v_amp"], res["v_p"], out_dir / "hysteresis.png", xlabel="amplifier output (V)",
            ylabel="hysteresis (Bouc-Wen) output (V)", title="Hysteresis loop seen by the piezo")
    ctrl = "analog" if sc.controller.sample_rate == 0 else f"digital at {sc.controller.sample_rate:g} Hz"
    rep = Report(
        title=sc.title,
        intro=(f"{m['steps']} steps of {sc.sim.dt:g} s simulated in {res.wall_time:.3f} s wall. "
               f"PI controller kp = {sc.controller.kp:g}, ki = {sc.controller.ki:g} 1/s ({ctrl})."),
        tables=(metric_table("Tracking", m, METRICS),),
        figures=(Figure("tracking.png", "Reference and position; control effort"),
                 Figure("error.png", "Tracking error"),
                 Figure("hysteresis.png", "Hysteresis loop (Bouc-Wen block input/output)")),
    )
    timing = {"simulation_s": float(res.wall_time), "total_s": time.perf_counter() - t0}
    return write_run_folder(out_dir, m, res, rep, timing=timing)

"""The virtual piezoelectric tube scanner of seed 004 (the "experiment") and its AFM bench.

Seed 004 (a Benyuan CSPM 4000 AFM) drives the X/Y electrodes of a tube with ±160 V and reads
them with capacitive microsensors sampled every 50 µs. We have no scanner, so this module
builds one in the simulation engine. What the paper says about the measured behaviour, and how
the plant was set to match it (``docs/cases/afm.md`` has the measured values):

* Hysteresis loop at 5 Hz, 150 V p-p (the step I record): the only quantitative description
  of the paper's loops is Table 1, the model identified on them. The plant's hysteresis is a
  *modified PI* (12 plays on the voltage, then a dead-zone superposition; a different
  structure from the direct-inverse model the procedure identifies, so the fit is not exact)
  fitted once, offline, to the loops that Table 1 produces for outputs up to ±1.3 µm with
  r_i = (i-1)·1.3 µm/10 (the 150 V p-p record spans ±1.26 µm under Table 1). Measured h/H
  ≈ 20 %, ±1.2 µm at ±75 V.
* Gain at full range: the spiral's scale factor k = 2.36/160 · 75/15 µm/V says the sensor
  moves 2.36 µm at 160 V and the sample (on the calibration block) 75/15 = 5 times that. Two
  outer dead zones at ±1.11 (in units of the play output) with weight -0.381 bend the
  characteristic so that a ±160 V, 5 Hz sine gives ±2.36 µm at the sensor (Table 1 alone
  would extrapolate to ±2.8 µm; a saturating tube at full voltage is the usual reading).
* Dynamics (the paper gives none): HV amplifier lag at 1.2 kHz, a lightly damped first
  bending mode (850 Hz on X, 820 Hz on Y, ζ = 0.04, the usual range for a 20 µm tube), a
  small creep (2 % over 0.2 s and 2 s), 2 % X/Y cross-coupling. The amplifier lag and the
  mode are what make the loops rate dependent between 4 and 45 Hz (the k of eq 3).
* Y axis: 4 % more gain than X (tube electrodes are never equal).
* Sensor: capacitive, sampled at 50 µs, 5 nm RMS white noise, 1 nm resolution ("the PTS output
  signals generally contain much noise" — hence the median filter of §3.1).
* Topography: constant-force contact mode with an ideal z loop: the recorded height is the
  sample's height at the *true* tip position (sample coordinates = 75/15 × the sensor's), plus
  0.5 nm RMS noise.

Engine layout (plant step = the 50 µs sample period, so the held DAC voltages make the linear
part exact)::

    u_x ─ sat ±160 V ─ MPI_x ─┬─(+)─ amplifier·creep·mode_x ─► x ─ +noise ─ q ─► X sensor
    u_y ─ sat ±160 V ─ MPI_y ─┼─(+)─ amplifier·creep·mode_y ─► y ─ +noise ─ q ─► Y sensor
                              └ 2 % cross-coupling ┘

The procedure never sees any of this: it receives a :class:`Bench` (``measure`` for open-loop
records, ``run_loop`` to close its own digital controller around the scanner while the AFM
records topography), whose public attributes are the specifications the paper gives
(sample period, voltage range, lever factor, the calibration grating), not the plant's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import control
import numpy as np

from piezokit import hysteresis as H
from piezokit import sim
from piezokit.cases.bench import LoopWiring, closed_loop_diagram, open_loop_diagram
from piezokit.errors import ParameterError
from piezokit.scan import StripeGrating

#: Capacitive sensor sample period (s), seed 004 §4; the plant and the controller run at it.
SAMPLE_PERIOD = 50e-6
#: Voltage range of the X/Y electrodes (V).
VOLTAGE_LIMIT = 160.0
#: Displacement at the sample per displacement at the sensor (the 75/15 of k_factor).
LEVER = 75.0 / 15.0
#: The calibration sample: equidistant stripes (period and depth are our choice; the paper
#: marks six stripe lines across the 23.6 µm wide image, so a period of about 23.6/6 ≈ 4 µm).
GRATING = StripeGrating(period=4.0e-6, depth=100e-9, duty_cycle=0.5, angle=0.0, offset=0.0)


# ------------------------------------------------------------------------------------------
# the plant's (hidden) parameters

# Modified-PI fit (12 plays, 7 dead zones, fit_mpi) to Table 1's loops up to ±1.3 µm, then the
# two outer dead zones that set ±2.36 µm at ±160 V (module docstring).
_R = np.arange(12) * 6.3367738
_W = np.array([0.010221, 0.0, 0.0033266, 0.0010765, 0.0007039, 0.0017787, 0.000574, 0.0006834,
               0.0015784, 0.0011638, 0.0002202, 0.0001305])
_DZ_S = np.array([-1.1130922, -0.9469255, -0.6312837, -0.3156418, 0.0, 0.3226354, 0.6452708,
                  0.9679062, 1.1130922])
_DZ_W = np.array([-0.381431, 0.0302976, 0.0102197, -0.0083255, 1.0, 0.0102768, -0.0042892,
                  -0.0082149, -0.381431])


def _hysteresis(gain: float) -> H.MPIParams:
    """Voltage → displacement at the sensor (µm), scaled by ``gain``."""
    return H.MPIParams(thresholds=_R, weights=_W, dz_thresholds=_DZ_S, dz_weights=_DZ_W * gain)


@dataclass(frozen=True)
class _Params:
    amp_hz: float = 1200.0            # HV amplifier bandwidth
    mode_hz: tuple = (850.0, 820.0)   # first bending mode, X and Y
    zeta: float = 0.04
    creep_tau: tuple = (0.2, 2.0)     # s
    creep: tuple = (0.01, 0.01)       # fraction of the strain per lag
    gain: tuple = (1.0, 1.04)         # X, Y
    coupling: float = 0.02            # X <-> Y
    noise_rms: float = 5e-3           # µm at the sensor, per 50 µs sample
    resolution: float = 1e-3          # µm
    z_noise_rms: float = 0.5e-9       # m, topography channel


def _axis_dynamics(p: _Params, mode_hz: float) -> control.StateSpace:
    s = control.tf("s")
    wa, wn = 2 * np.pi * p.amp_hz, 2 * np.pi * mode_hz
    amp = wa / (s + wa)
    mode = wn**2 / (s**2 + 2 * p.zeta * wn * s + wn**2)
    creep = 1 + sum(c / (t * s + 1) for t, c in zip(p.creep_tau, p.creep))
    creep = creep / (1 + sum(p.creep))            # unit DC gain: the loops set the gain
    return control.ss(control.minreal(amp * mode * creep, verbose=False))


class _Plant:
    def __init__(self, p: _Params) -> None:
        self.p = p

    def add_to(self, d: sim.Diagram):
        """Add the scanner; returns (actuator saturation, sensor quantizer, true-position sum)."""
        p = self.p
        a = d.add
        sat = a(sim.Saturation(-VOLTAGE_LIMIT, VOLTAGE_LIMIT, "actuator", width=2, unit="V"))
        noise = a(sim.WhiteNoise(p.noise_rms * np.sqrt(2.0 * SAMPLE_PERIOD), "p_noise", width=2))
        sensor = a(sim.Quantizer(p.resolution, "sensor", width=2, unit="um"))
        true = []
        for i, ax in enumerate("xy"):
            h = a(sim.Hysteresis(_hysteresis(p.gain[i]), f"p_h{ax}", unit="um"))
            d.connect(sat.output[i], h.input)
            true.append(h)
        for i, ax in enumerate("xy"):
            other = true[1 - i]
            cpl = a(sim.Gain(p.coupling, f"p_c{ax}"))
            s_in = a(sim.Sum("++", f"p_in{ax}"))
            dyn = a(sim.LTI(_axis_dynamics(p, p.mode_hz[i]), f"p_d{ax}"))
            s_out = a(sim.Sum("++", f"p_o{ax}"))
            d.connect(other.output, cpl.input)
            d.connect(true[i].output, s_in.inputs[0])
            d.connect(cpl.output, s_in.inputs[1])
            d.connect(s_in.output, dyn.input)
            d.connect(dyn.output, s_out.inputs[0])
            d.connect(noise.output[i], s_out.inputs[1])
            d.connect(s_out.output, sensor.inputs[0][i])
            d.probe(dyn.output, f"p_true_{ax}", "um")
        return sat, sensor


# ------------------------------------------------------------------------------------------
# what the procedure sees


@dataclass(frozen=True)
class Measurement:
    """One open-loop record, sampled every 50 µs.

    Attributes
    ----------
    time : ndarray
        s, from 0.
    u_x, u_y : ndarray
        Applied voltages (V, after the ±160 V range).
    x, y : ndarray
        Capacitive sensor outputs (µm at the sensor).
    """

    time: np.ndarray
    u_x: np.ndarray
    u_y: np.ndarray
    x: np.ndarray
    y: np.ndarray


#: What the AFM's controller may run around the scanner (:class:`~piezokit.cases.bench.LoopWiring`):
#: sources, sums, gains, saturations, hysteresis operators (the feedforward), delays and *discrete*
#: LTI systems sampled at 50 µs.
_WIRING = {"sample_rate": 1.0 / SAMPLE_PERIOD,
           "allowed": (sim.Source, sim.Sum, sim.Gain, sim.Saturation, sim.Hysteresis, sim.Delay)}


class Bench:
    """The virtual AFM: apply voltages, read the capacitive sensors and the topography.

    Obtain one with :func:`make_bench`. Public attributes are the setup's specifications.

    Attributes
    ----------
    dt : float
        Sample period, 50 µs.
    voltage_limit : float
        ±160 V.
    lever : float
        Sample displacement per sensor displacement (75/15).
    sample : StripeGrating
        The calibration grating mounted on the scanner (its datasheet).
    experiments : int
        Records taken so far.
    """

    __slots__ = ("_measure", "_loop", "dt", "voltage_limit", "lever", "sample", "experiments")

    def __init__(self, measure: Callable, loop: Callable) -> None:
        self._measure = measure
        self._loop = loop
        self.dt = SAMPLE_PERIOD
        self.voltage_limit = VOLTAGE_LIMIT
        self.lever = LEVER
        self.sample = GRATING
        self.experiments = 0

    def measure(self, u_x, u_y=None) -> Measurement:
        """Apply voltage samples (held for 50 µs each) and record both sensors.

        Parameters
        ----------
        u_x, u_y : array_like, shape (N,)
            Voltages (V); ``u_y`` defaults to zero.
        """
        ux = np.asarray(u_x, dtype=float)
        if ux.ndim != 1 or ux.size < 2 or not np.all(np.isfinite(ux)):
            raise ParameterError("u_x: expected a finite 1-D array of at least 2 samples")
        uy = np.zeros_like(ux) if u_y is None else np.asarray(u_y, dtype=float)
        if uy.shape != ux.shape:
            raise ParameterError(f"u_y: expected {ux.size} samples like u_x, got shape {uy.shape}")
        self.experiments += 1
        t, u, xy = self._measure(np.column_stack([ux, uy]), self.experiments)
        return Measurement(t, u[:, 0], u[:, 1], xy[:, 0], xy[:, 1])

    def run_loop(self, attach: Callable[[LoopWiring], None], duration: float) -> sim.SimulationResult:
        """Close a digital controller around the scanner and scan the sample.

        Parameters
        ----------
        attach : callable
            ``attach(wiring)`` adds the controller blocks with ``wiring.add`` and wires them to
            ``wiring.sensor`` (two capacitive measurements [x, y], µm at the sensor) /
            ``wiring.actuator`` (two voltages [u_x, u_y], V; the bench clips to ±160 V); see
            :class:`LoopWiring`.
        duration : float
            s.

        Returns
        -------
        SimulationResult
            The controller probes plus ``X``, ``Y`` (sensors, µm at the sensor), ``U`` (applied
            voltages, V) and ``Z`` (topography channel, m).
        """
        self.experiments += 1
        return self._loop(attach, float(duration), self.experiments)


def make_bench(seed: int = 1) -> Bench:
    """A fresh virtual tube scanner on its AFM (noise streams seeded by ``seed``)."""
    plant = _Plant(_Params())
    p = plant.p
    dt = SAMPLE_PERIOD
    compiled = {}

    def open_loop(u, k):
        if "ol" not in compiled:
            src = sim.Source(np.zeros((2, 2)), "u_in", width=2, unit="V")
            compiled["ol"] = open_loop_diagram(dt, plant.add_to, src, actuator_probe=("U", "V"),
                                               sensor_probe=("XY", "um"))
        n = u.shape[0]
        res = compiled["ol"].simulate((n - 1) * dt, inputs={"u_in": u}, seed=seed * 100003 + k)
        return res.time[:n], res["U"][:n], res["XY"][:n]

    def closed_loop(attach, duration, k):
        m = closed_loop_diagram(dt, plant.add_to, attach, sensor_probe=("XY", "um"), actuator_probe=("U", "V"),
                                **_WIRING)
        res = m.simulate(duration, seed=seed * 100003 + k)
        xs = res["p_true_x"] * LEVER * 1e-6
        ys = res["p_true_y"] * LEVER * 1e-6
        rng = np.random.default_rng(seed * 7919 + k)
        z = GRATING.height(xs, ys) + p.z_noise_rms * rng.standard_normal(xs.shape)
        sig = {n: v for n, v in res.signals.items() if not n.startswith("p_") and n != "XY"}
        sig["X"], sig["Y"], sig["Z"] = res["XY"][:, 0], res["XY"][:, 1], z
        units = {n: res.units.get(n, "") for n in sig}
        units.update(X="um", Y="um", Z="m")
        return sim.SimulationResult(time=res.time, signals=sig, units=units, final_state=res.final_state,
                                    dt=res.dt, wall_time=res.wall_time)

    return Bench(open_loop, closed_loop)


#: Mean slope of the X hysteresis loop at 5 Hz, ±75 V → ±1.2 µm at the sensor (module docstring), µm/V.
LINEAR_GAIN = 1.2 / 75.0


def linear_axis_model(axis: str = "x") -> control.StateSpace:
    """Linear small-signal model of one scanner axis, voltage (V) → sensor (µm).

    The mean hysteresis slope :data:`LINEAR_GAIN` (× 1.04 on Y) times the axis dynamics of
    the virtual scanner: HV amplifier lag (1.2 kHz), first bending mode (850 Hz on X, 820 Hz
    on Y, ζ = 0.04) and creep (unit DC gain). Hysteresis, cross-coupling, noise and the
    ±160 V range are left out. This is the model the damping designs of
    ``bench/damping.py`` are tuned on.

    Parameters
    ----------
    axis : {"x", "y"}

    Returns
    -------
    control.StateSpace
        5 states (amplifier 1, mode 2, creep 2).
    """
    if axis not in ("x", "y"):
        raise ParameterError(f"axis: expected 'x' or 'y', got {axis!r}")
    p = _Params()
    i = 0 if axis == "x" else 1
    return LINEAR_GAIN * p.gain[i] * _axis_dynamics(p, p.mode_hz[i])

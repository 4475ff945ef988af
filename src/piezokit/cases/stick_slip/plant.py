"""The virtual stick-slip axis of seed 002 (the "experiment") and its bench interface.

Seed 002 (Oubellil, Voda, Boudaoud, Régnier, Sensors and Actuators A 2019) works on the X axis
of a SmarAct SLC-1720-S-HV stick-slip positioner (0–100 V piezo, ~2 µm scanning range,
12 mm stepping range, 5 nm interpolated optical encoder, 25 kHz controller board, home-made
sawtooth generator 0–5 V / up to 20 kHz followed by a ×20 amplifier). We have none, so this
module builds one in the simulation engine:

* **Piezo element**: the 0–100 V input goes through a modified PI operator (24 plays, an
  asymmetric dead-zone part) giving the free tip stroke, about 2.5 µm at 100 V, loop width about
  10 % of the stroke. The piezo's own modes are far above the band (ignored): the tip position is
  the operator output.
* **Friction contact**: LuGre friction between the tip and a 20 g slider
  (:class:`piezokit.sim.StickSlip`). In stick, the slider rides on the bristle stiffness σ0:
  that is the first presliding resonance, sqrt(σ0/m)/2π = 2061 Hz. F_c = 1.0 N, F_s = 1.3 N
  (presliding range F_s/σ0 ≈ 0.39 µm), so a sawtooth with a fast return steps the slider.
* **Carried structure**: the encoder reads the robot axis carried by the slider, which adds two
  lightly damped structural modes (resonances 3652 and 6761 Hz, each with an antiresonance just
  below it, as a collocated sensor gives). They are linear and act on the measured position
  only; they do not change the friction.
* **Encoder**: one 25 kHz sample (40 µs) of transport delay in the interface board, then the
  5 nm quantization of the interpolated encoder.

The plant runs at a 2 µs step (the sawtooth generator's return phase at 20 kHz lasts 5 µs; the
paper's DAC updates every 1.6 µs); the controller board at 25 kHz is every 20th step.

The procedure never sees any of this: it receives a :class:`Bench` (``measure`` for open-loop
experiments at 25 kHz, ``run_loop`` to close its own 25 kHz controller and sawtooth generator
around the axis) whose public attributes are the setup's specifications, not the plant's
parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import control
import numpy as np

from piezokit import hysteresis as H
from piezokit import sim
from piezokit.cases.bench import LoopWiring, closed_loop_diagram, open_loop_diagram
from piezokit.dynamics import LuGreParams
from piezokit.errors import ParameterError

#: Controller board sample rate (Hz).
SAMPLE_RATE = 25_000.0
#: Plant (engine) step, s.
PLANT_STEP = 2e-6
#: Engine steps per controller sample.
STEPS_PER_SAMPLE = int(round(1.0 / (SAMPLE_RATE * PLANT_STEP)))
#: Encoder resolution after interpolation (µm).
RESOLUTION = 0.005
#: Piezo voltage range (V).
VOLTAGE_RANGE = (0.0, 100.0)
#: Sawtooth generator limits and amplifier (§4.2.1).
SAWTOOTH_MAX_AMPLITUDE = 5.0
SAWTOOTH_MAX_FREQUENCY = 20e3
AMPLIFIER_GAIN = 20.0
#: Share of a sawtooth period spent on the slow ramp (the generator's waveform).
SAWTOOTH_RAMP = 0.9


# ------------------------------------------------------------------------------------------
# the plant's (hidden) parameters


def _piezo_hysteresis() -> H.MPIParams:
    """Asymmetric V → tip stroke (µm) operator: 24 plays over 0–50 V, then dead zones that
    stiffen the upper part of the range (loops steeper near 100 V than near 0 V)."""
    n = 24
    r = np.arange(n) * 50.0 / n
    w = np.full(n, 0.00040)
    w[0] = 0.0150
    return H.MPIParams(thresholds=r, weights=w, dz_thresholds=np.array([-1.0, 0.0, 0.9, 1.8]),
                       dz_weights=np.array([0.3, 1.0, 0.12, 0.10]))


@dataclass(frozen=True)
class _Params:
    mass: float = 0.02                 # slider + carried axis, kg
    f_bristle: float = 2061.0          # presliding resonance sqrt(σ0/m)/2π, Hz
    zeta_bristle: float = 0.04
    coulomb: float = 1.0               # N
    static: float = 1.3                # N
    stribeck_velocity: float = 2e-3    # m/s
    sigma2: float = 0.5                # N s/m
    modes_hz: tuple = (3652.0, 6761.0)
    modes_zeta: tuple = (0.03, 0.02)
    antiresonance_ratio: float = 0.85  # ω_z / ω_p of each structural mode
    delay: float = 40e-6               # encoder interface, s
    substeps: int = 16                 # LuGre RK4 sub-steps per 2 µs


def _lugre(p: _Params) -> LuGreParams:
    w0 = 2 * np.pi * p.f_bristle
    s0 = p.mass * w0**2
    return LuGreParams(mass=p.mass, sigma0=s0, sigma1=2 * p.zeta_bristle * np.sqrt(s0 * p.mass),
                       sigma2=p.sigma2, coulomb=p.coulomb, static=p.static,
                       stribeck_velocity=p.stribeck_velocity)


def _structure(p: _Params) -> control.StateSpace:
    s = control.tf("s")
    g = control.tf([1.0], [1.0])
    for f, z in zip(p.modes_hz, p.modes_zeta):
        wp = 2 * np.pi * f
        wz = p.antiresonance_ratio * wp
        g = g * ((s**2 / wz**2 + 2 * z * s / wz + 1) / (s**2 / wp**2 + 2 * z * s / wp + 1))
    return control.ss(g)


class _Plant:
    """Adds the virtual axis to a diagram; returns its voltage input block and encoder block."""

    def __init__(self, params: _Params) -> None:
        self.p = params
        self.hyst = _piezo_hysteresis()
        self.lugre = _lugre(params)
        self.structure = _structure(params)

    def add_to(self, d: sim.Diagram):
        a, c = d.add, d.connect
        sat = a(sim.Saturation(*VOLTAGE_RANGE, "piezo", unit="V"))
        hy = a(sim.Hysteresis(self.hyst, "p_hyst", unit="um"))
        to_m = a(sim.Gain(1e-6, "p_to_m"))
        slider = a(sim.StickSlip(self.lugre, "p_slider", substeps=self.p.substeps))
        to_um = a(sim.Gain(1e6, "p_to_um"))
        struct = a(sim.LTI(self.structure, "p_structure"))
        delay = a(sim.Delay(self.p.delay, "p_delay"))
        enc = a(sim.Quantizer(RESOLUTION, "p_encoder", unit="um"))
        board = a(sim.LTI(control.ss([], [], [], [[1.0]], 1.0 / SAMPLE_RATE), "encoder", unit="um"))
        for x, y in ((sat, hy), (hy, to_m), (to_m, slider), (slider, to_um), (to_um, struct),
                     (struct, delay), (delay, enc), (enc, board)):
            c(x.output, y.input)
        return sat, board


# ------------------------------------------------------------------------------------------
# what the procedure sees


@dataclass(frozen=True)
class Measurement:
    """One open-loop experiment, sampled at 25 kHz.

    Attributes
    ----------
    time : ndarray
        s, from 0.
    voltage : ndarray
        Applied piezo voltage (V, after the 0–100 V range).
    position : ndarray
        Encoder reading of the slider (µm, 5 nm resolution).
    """

    time: np.ndarray
    voltage: np.ndarray
    position: np.ndarray


#: What the processor board and the sawtooth generator may run around the axis
#: (:class:`~piezokit.cases.bench.LoopWiring`): sources, sums, gains, saturations, dead zones,
#: switches, products, sawtooth generators and *discrete* LTI systems sampled at 25 kHz.
_WIRING = {"sample_rate": SAMPLE_RATE,
           "allowed": (sim.Source, sim.Step, sim.Sine, sim.Sum, sim.Gain, sim.Saturation, sim.Switch,
                       sim.Product, sim.Sawtooth, sim.DeadZone)}


class Bench:
    """The virtual experiment: drive the piezo, read the encoder.

    Obtain one with :func:`make_bench`. Public attributes are the setup's specifications (§2,
    §4.2.1, §5.3 of the paper).

    Attributes
    ----------
    sample_rate : float
        25 kHz controller board.
    plant_step : float
        Simulation step of the hardware (s); controller blocks update every
        ``sample_rate⁻¹``, the sawtooth generator every step.
    resolution : float
        Encoder resolution, µm.
    voltage_range : (float, float)
        Piezo range, V.
    amplifier_gain, sawtooth_max_amplitude, sawtooth_max_frequency, sawtooth_ramp : float
        Sawtooth generator and amplifier.
    experiments : int
        Number of experiments run.
    """

    __slots__ = ("_measure", "_loop", "sample_rate", "plant_step", "resolution", "voltage_range",
                 "amplifier_gain", "sawtooth_max_amplitude", "sawtooth_max_frequency",
                 "sawtooth_ramp", "experiments")

    def __init__(self, measure: Callable, loop: Callable) -> None:
        self._measure = measure
        self._loop = loop
        self.sample_rate = SAMPLE_RATE
        self.plant_step = PLANT_STEP
        self.resolution = RESOLUTION
        self.voltage_range = VOLTAGE_RANGE
        self.amplifier_gain = AMPLIFIER_GAIN
        self.sawtooth_max_amplitude = SAWTOOTH_MAX_AMPLITUDE
        self.sawtooth_max_frequency = SAWTOOTH_MAX_FREQUENCY
        self.sawtooth_ramp = SAWTOOTH_RAMP
        self.experiments = 0

    @property
    def dt(self) -> float:
        """Controller sample period, s."""
        return 1.0 / self.sample_rate

    def measure(self, voltage) -> Measurement:
        """Apply piezo voltage samples at 25 kHz (held between samples), record the encoder.

        Parameters
        ----------
        voltage : array_like, shape (N,)
            V; clipped to the 0–100 V range by the amplifier.
        """
        v = np.asarray(voltage, dtype=float)
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)):
            raise ParameterError("voltage: expected a finite 1-D array of at least 2 samples")
        self.experiments += 1
        return self._measure(v)

    def run_loop(self, attach: Callable[[LoopWiring], None], duration: float, *,
                 log_every: int = STEPS_PER_SAMPLE) -> sim.SimulationResult:
        """Close a controller around the bench and run it for ``duration`` s.

        ``attach(wiring)`` adds the controller blocks with ``wiring.add`` and wires them to
        ``wiring.sensor`` (encoder, µm, held at 25 kHz) / ``wiring.actuator`` (piezo voltage, V; the bench
        clips to 0–100 V); see :class:`LoopWiring`. The result holds the controller probes plus
        ``x`` (encoder, µm) and ``v`` (applied piezo voltage, V), logged every ``log_every``
        plant steps (default: at 25 kHz).
        """
        self.experiments += 1
        return self._loop(attach, float(duration), int(log_every))


def make_bench() -> Bench:
    """A fresh virtual stick-slip axis on its bench (slider at 0, piezo at 0 V)."""
    plant = _Plant(_Params())
    dt = PLANT_STEP
    compiled = {}

    def open_loop(v):
        if "ol" not in compiled:
            compiled["ol"] = open_loop_diagram(dt, plant.add_to, sim.Source(np.zeros(2), "v_in", unit="V"),
                                               actuator_probe=("v", "V"), sensor_probe=("x", "um"))
        n = v.size
        res = compiled["ol"].simulate(n / SAMPLE_RATE - dt, inputs={"v_in": np.repeat(v, STEPS_PER_SAMPLE)},
                                      log_every=STEPS_PER_SAMPLE)
        # the sample k of the board is logged at step 20 k; the encoder reading of sample k is
        # taken at the sampling instant (before the voltage of sample k acts)
        return Measurement(res.time[:n], res["v"].ravel()[:n], res["x"].ravel()[:n])

    def closed_loop(attach, duration, log_every):
        m = closed_loop_diagram(dt, plant.add_to, attach, sensor_probe=("x", "um"), actuator_probe=("v", "V"),
                                **_WIRING)
        return m.simulate(duration, log_every=log_every)

    return Bench(open_loop, closed_loop)

"""The virtual 2-DOF piezocantilever of seed 001 (the "experiment") and its bench interface.

Seed 001 (Rakotondrabe et al., IEEE T-ASE 2011) works on a physical PZT cantilever driven by
V_Y, V_Z (±40 V used of ±100 V, a 5 kHz dSPACE board) and measured by two Keyence optical
sensors (10 nm resolution). We have none, so this module builds one in the simulation
engine. Its parameters were chosen so that the measurements the paper reports come out of
*measurements* of this plant (the table in ``docs/cases/cantilever.md`` lists each one):

* V_Y → Y: asymmetric hysteresis h/H ≈ 17 % at 0.05 Hz, ±40 V, Y peak-to-peak ≈ 42 µm
  (Fig. 5-a). Modelled by a modified PI operator (plays followed by an asymmetric dead-zone
  superposition), so that a *classical* (symmetric) PI fit cannot remove all of it (Fig. 7-a).
* V_Z → Z: symmetric hysteresis h/H ≈ 16.67 %, Z peak-to-peak ≈ 120 µm (Fig. 5-d). A PI
  operator with 40 plays (more than the 15 the procedure identifies, so the fit is not exact).
* Y dynamics: one lightly damped bending mode (ξ = 0.02, ω_n between the paper's 5400 rad/s
  read on Fig. 9 and the 6101 rad/s it identifies), behind the amplifier's first-order lag;
  the lag, plus sampling the response at 5 kHz (five samples per period), is why the
  *measured* step overshoot is about 77 % although a ξ = 0.02 mode alone overshoots 94 %.
* Z dynamics: a well-damped mode at 2670 rad/s, step overshoot ≈ 4.8 % (Fig. 9-d).
* Couplings: V_Y → Z negligible (−0.02 µm/µm, Fig. 16-b −0.4 µm for 20 µm) but with a
  coupling creep (Fig. 18-b); V_Z → Y through the Y mode (so it oscillates, Fig. 16-c),
  asymmetric: slope ≈ 0.067 for positive and ≈ 0.333 for negative Z strain, so its linear
  approximation over ±60 µm is a_ZY ≈ 0.2 (eq 7) while a +60 µm step gives ≈ 4 µm (Fig. 16-c).
* Creep: log-spaced lags (0.3 … 300 s) after each hysteresis: ≈ 4 µm (Y, 20 µm step) and
  ≈ 15 µm (Z, 60 µm step) of drift between the end of the transient and 600 s (Fig. 18).
* Manipulation forces F_Y, F_Z (mN) at the tip: compliances c_Y = 0.625 µm/mN and
  c_Z = 5 µm/mN [34], through the bending modes.
* Sensors: white noise (5 nm RMS) then 10 nm quantization, sampled at 5 kHz.

Engine layout (plant step = the 5 kHz sample period, so the held DAC voltages make the
linear part exact)::

    V_Y ─ sat ±100 V ─ MPI_Y ──┬──────────────────────────────► linear MIMO group ─► +n ─ q ─► Y
    V_Z ─ sat ±100 V ─ PI_Z  ──┼─ max(·, 0) ─► (asymmetric coupling)      ▲              ─► Z
    F_Y, F_Z (mN) ─────────────┴──────────────────────────────────────────┘

The hysteresis operators act on the held voltage (ahead of the amplifier lag) — a virtual-plant
simplification that keeps every block exact at the 5 kHz step.

The procedure never sees any of this: it receives a :class:`Bench` (``measure`` for open-loop
experiments, ``run_loop`` to close its own digital controller around the plant), whose public
attributes are the specifications the paper gives for the setup (sample rate, sensor
resolution, voltage range), not the plant parameters.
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

#: dSPACE sample rate of the seed (Hz); the plant runs at this step.
SAMPLE_RATE = 5000.0
#: Keyence LK2420 resolution (µm).
RESOLUTION = 0.01
#: Voltage range of the piezocantilever (V); the paper uses ±40 V of it.
VOLTAGE_LIMIT = 100.0


# ------------------------------------------------------------------------------------------
# the plant's (hidden) parameters


def _y_hysteresis() -> H.MPIParams:
    """Asymmetric V_Y → Y strain (µm per V): 30 plays, then a dead-zone superposition whose
    slope is 1.3 below the centre of the loop and 0.75 above (loops wider at the bottom)."""
    n = 30
    r = np.arange(n) * 40.0 / n
    w = np.full(n, 0.0081)
    w[0] = 0.368
    return H.MPIParams(thresholds=r, weights=w,
                       dz_thresholds=np.array([-6.1, 0.0, 6.1]),
                       dz_weights=np.array([0.3, 1.0, -0.25]))


def _z_hysteresis() -> H.PIParams:
    """Symmetric V_Z → Z strain (µm per V): 40 plays, weights growing with the threshold."""
    n = 40
    r = np.arange(n) * 40.0 / n
    w = 0.01644 * (0.5 + np.arange(n) / n)
    w[0] = 1.0976
    return H.PIParams(thresholds=r, weights=w)


@dataclass(frozen=True)
class _Params:
    """Linear part of the plant (units µm, V, mN, s, rad/s)."""

    amp_tau: float = 1.0e-4          # amplifier lag (s), one per line
    omega_y: float = 5900.0           # Y bending mode
    zeta_y: float = 0.02
    omega_z: float = 2670.0           # Z bending mode
    zeta_z: float = 0.62
    creep_tau: tuple = (0.3, 3.0, 30.0, 300.0)
    creep_y: tuple = (0.03, 0.065, 0.08, 0.115)   # fraction of the strain, per lag
    creep_z: tuple = (0.055, 0.065, 0.085, 0.12)
    zy_neg: float = 0.366             # V_Z → Y coupling slope (µm Y per µm Z strain), z < 0
    zy_pos: float = 0.0737             # ... and z > 0
    zy_creep: float = -0.25          # coupling creep Z → Y (fraction, slow lags)
    yz_gain: float = -0.02            # V_Y → Z static coupling (µm Z per µm Y strain)
    yz_creep: tuple = (0.125, 0.33)     # coupling creep Y → Z (fraction, 30 s and 300 s lags)
    c_y: float = 0.625                # compliance (µm/mN) [34]
    c_z: float = 5.0
    noise_rms: float = 0.005          # sensor noise (µm RMS at 5 kHz)


def _lags(taus, weights) -> control.TransferFunction:
    s = control.tf("s")
    out = 0 * s
    for t, c in zip(taus, weights):
        out = out + c / (t * s + 1)
    return out


def _linear_blocks(p: _Params) -> dict:
    """The linear paths as python-control systems (each wired in the diagram)."""
    s = control.tf("s")
    amp = 1 / (p.amp_tau * s + 1)
    my = p.omega_y**2 / (s**2 + 2 * p.zeta_y * p.omega_y * s + p.omega_y**2)
    mz = p.omega_z**2 / (s**2 + 2 * p.zeta_z * p.omega_z * s + p.omega_z**2)
    slow = p.creep_tau[2:]
    cy = 1 + _lags(p.creep_tau, p.creep_y)
    cz = 1 + _lags(p.creep_tau, p.creep_z)
    # coupling Z -> Y: asymmetric static part (two inputs) with a small slow creep of its own
    kzy = 1 + _lags(slow, [p.zy_creep / 2] * 2)
    # coupling Y -> Z: negligible static part, but creeping (Fig. 18-b)
    kyz = p.yz_gain + _lags(slow, p.yz_creep)
    return {"dyn_y": amp * my, "dyn_z": amp * mz, "creep_y": cy, "creep_z": cz,
            "kzy": kzy, "kyz": kyz, "force_y": p.c_y * my, "force_z": p.c_z * mz}


def _ss(sys) -> control.StateSpace:
    return control.ss(control.minreal(control.tf(sys), verbose=False))


class _Plant:
    """Adds the virtual plant to a diagram; returns its actuator and sensor ports."""

    def __init__(self, params: _Params) -> None:
        self.p = params
        self.lin = {k: _ss(v) for k, v in _linear_blocks(params).items()}
        self.hy = _y_hysteresis()
        self.hz = _z_hysteresis()

    def add_to(self, d: sim.Diagram, f_y, f_z):
        p = self.p
        a = d.add
        sat = a(sim.Saturation(-VOLTAGE_LIMIT, VOLTAGE_LIMIT, "actuator", width=2, unit="V"))
        hy = a(sim.Hysteresis(self.hy, "p_hy", unit="um"))
        hz = a(sim.Hysteresis(self.hz, "p_hz", unit="um"))
        pos = a(sim.DeadZone(-1e9, 0.0, "p_zpos", unit="um"))
        cy = a(sim.LTI(self.lin["creep_y"], "p_cy"))
        cz = a(sim.LTI(self.lin["creep_z"], "p_cz"))
        kzy = a(sim.LTI(self.lin["kzy"], "p_kzy"))
        kyz = a(sim.LTI(self.lin["kyz"], "p_kyz"))
        g_neg = a(sim.Gain(p.zy_neg, "p_gneg"))
        g_pos = a(sim.Gain(p.zy_pos - p.zy_neg, "p_gpos"))
        sum_zy = a(sim.Sum("++", "p_szy"))
        in_y = a(sim.Sum("++", "p_iny"))
        in_z = a(sim.Sum("++", "p_inz"))
        dy = a(sim.LTI(self.lin["dyn_y"], "p_dy"))
        dz = a(sim.LTI(self.lin["dyn_z"], "p_dz"))
        fy_src = a(sim.Source(f_y, "f_y", unit="mN"))
        fz_src = a(sim.Source(f_z, "f_z", unit="mN"))
        fy = a(sim.LTI(self.lin["force_y"], "p_fy"))
        fz = a(sim.LTI(self.lin["force_z"], "p_fz"))
        noise = a(sim.WhiteNoise(p.noise_rms * np.sqrt(2.0 / SAMPLE_RATE), "p_noise", width=2))
        out_y = a(sim.Sum("+++", "p_oy"))
        out_z = a(sim.Sum("+++", "p_oz"))
        sensor = a(sim.Quantizer(RESOLUTION, "sensor", width=2, unit="um"))
        c = d.connect
        c(sat.output[0], hy.input)
        c(sat.output[1], hz.input)
        c(hy.output, cy.input)
        c(hz.output, cz.input)
        c(hz.output, pos.input)
        c(hz.output, g_neg.input)
        c(pos.output, g_pos.input)
        c(g_neg.output, sum_zy.inputs[0])
        c(g_pos.output, sum_zy.inputs[1])
        c(sum_zy.output, kzy.input)
        c(hy.output, kyz.input)
        c(cy.output, in_y.inputs[0])
        c(kzy.output, in_y.inputs[1])
        c(cz.output, in_z.inputs[0])
        c(kyz.output, in_z.inputs[1])
        c(in_y.output, dy.input)
        c(in_z.output, dz.input)
        c(fy_src.output, fy.input)
        c(fz_src.output, fz.input)
        c(dy.output, out_y.inputs[0])
        c(fy.output, out_y.inputs[1])
        c(noise.output[0], out_y.inputs[2])
        c(dz.output, out_z.inputs[0])
        c(fz.output, out_z.inputs[1])
        c(noise.output[1], out_z.inputs[2])
        c(out_y.output, sensor.inputs[0][0])
        c(out_z.output, sensor.inputs[0][1])
        return sat, sensor


# ------------------------------------------------------------------------------------------
# what the procedure sees


@dataclass(frozen=True)
class Measurement:
    """One open-loop experiment, sampled at 5 kHz.

    Attributes
    ----------
    time : ndarray
        s, from 0.
    v_y, v_z : ndarray
        Applied voltages (V, after the ±100 V range).
    y, z : ndarray
        Sensor outputs (µm, 10 nm resolution, with noise).
    f_y, f_z : ndarray
        Applied tip forces (mN).
    """

    time: np.ndarray
    v_y: np.ndarray
    v_z: np.ndarray
    y: np.ndarray
    z: np.ndarray
    f_y: np.ndarray
    f_z: np.ndarray


#: What the dSPACE board may run around the bench (:class:`~piezokit.cases.bench.LoopWiring`):
#: sources, sums, gains, saturations, hysteresis operators, quantizers, delays and *discrete* LTI
#: systems sampled at 5 kHz (the controller is digital); ``f_y``, ``f_z`` are the bench's.
_WIRING = {"sample_rate": SAMPLE_RATE, "reserved_names": ("f_y", "f_z"),
           "allowed": (sim.Source, sim.Step, sim.Sine, sim.Sum, sim.Gain, sim.Saturation, sim.Hysteresis,
                       sim.Quantizer, sim.Delay)}


class Bench:
    """The virtual experiment: apply voltages (and tip forces), read the two sensors.

    Obtain one with :func:`make_bench`. Public attributes are the setup's specifications.

    Attributes
    ----------
    sample_rate : float
        5000 Hz (dSPACE).
    resolution : float
        Sensor resolution, µm.
    voltage_limit : float
        ±100 V.
    """

    __slots__ = ("_measure", "_loop", "sample_rate", "resolution", "voltage_limit", "experiments")

    def __init__(self, measure: Callable, loop: Callable) -> None:
        self._measure = measure
        self._loop = loop
        self.sample_rate = SAMPLE_RATE
        self.resolution = RESOLUTION
        self.voltage_limit = VOLTAGE_LIMIT
        self.experiments = 0

    @property
    def dt(self) -> float:
        """Sample period, s."""
        return 1.0 / self.sample_rate

    def measure(self, v_y, v_z=None, *, f_y=None, f_z=None) -> Measurement:
        """Apply sampled voltages (held between samples) and record both sensors.

        Parameters
        ----------
        v_y, v_z : array_like, shape (N,)
            Voltage samples at 5 kHz (V); ``v_z`` defaults to zero.
        f_y, f_z : array_like, shape (N,), optional
            Tip forces, mN (default zero).
        """
        vy = np.asarray(v_y, dtype=float)
        if vy.ndim != 1 or vy.size < 2:
            raise ParameterError("v_y: expected a 1-D array of at least 2 samples")
        n = vy.size
        zeros = np.zeros(n)

        def arr(x, name):
            if x is None:
                return zeros
            a = np.asarray(x, dtype=float)
            if a.shape != (n,):
                raise ParameterError(f"{name}: expected {n} samples like v_y, got shape {a.shape}")
            return a

        vz, fy, fz = arr(v_z, "v_z"), arr(f_y, "f_y"), arr(f_z, "f_z")
        self.experiments += 1
        t, vv, yz = self._measure(np.column_stack([vy, vz]), fy, fz, self.experiments)
        return Measurement(t, vv[:, 0], vv[:, 1], yz[:, 0], yz[:, 1], fy, fz)

    def run_loop(self, attach: Callable[[LoopWiring], None], duration: float, *, f_y=0.0,
                 f_z=0.0) -> sim.SimulationResult:
        """Close a digital controller around the bench and run it.

        Parameters
        ----------
        attach : callable
            ``attach(wiring)`` adds the controller blocks with ``wiring.add`` and wires them to
            ``wiring.sensor`` (two measurements [Y, Z], µm) / ``wiring.actuator`` (two voltages
            [V_Y, V_Z], V; the bench clips to ±100 V); see :class:`LoopWiring`.
        duration : float
            s.
        f_y, f_z : float, callable or (t, v) table
            Tip forces (mN), as accepted by :class:`piezokit.sim.Source`.

        Returns
        -------
        SimulationResult
            The controller probes plus ``Y``, ``Z`` (sensor, µm) and ``V`` (applied voltages).
        """
        self.experiments += 1
        return self._loop(attach, float(duration), f_y, f_z, self.experiments)


def make_bench(seed: int = 1) -> Bench:
    """A fresh virtual piezocantilever on its bench (noise streams seeded by ``seed``)."""
    plant = _Plant(_Params())
    dt = 1.0 / SAMPLE_RATE
    compiled = {}

    def open_loop(v, fy, fz, k):
        if "ol" not in compiled:
            compiled["ol"] = open_loop_diagram(
                dt, lambda d: plant.add_to(d, 0.0, 0.0), sim.Source(np.zeros((2, 2)), "v_in", width=2, unit="V"),
                actuator_probe=("V", "V"), sensor_probe=("YZ", "um"))
        m = compiled["ol"]
        n = v.shape[0]
        res = m.simulate((n - 1) * dt, inputs={"v_in": v, "f_y": fy, "f_z": fz}, seed=seed * 100003 + k)
        return res.time[:n], res["V"][:n], res["YZ"][:n]

    def closed_loop(attach, duration, fy, fz, k):
        m = closed_loop_diagram(dt, lambda d: plant.add_to(d, fy, fz), attach, sensor_probe=("YZ", "um"),
                                actuator_probe=("V", "V"), **_WIRING)
        res = m.simulate(duration, seed=seed * 100003 + k)
        sig = {k2: v2 for k2, v2 in res.signals.items() if k2 not in ("YZ",)}
        sig["Y"], sig["Z"] = res["YZ"][:, 0], res["YZ"][:, 1]
        units = {k2: res.units.get(k2, "um") for k2 in sig}
        return sim.SimulationResult(time=res.time, signals=sig, units=units,
                                    final_state=res.final_state, dt=res.dt, wall_time=res.wall_time)

    return Bench(open_loop, closed_loop)


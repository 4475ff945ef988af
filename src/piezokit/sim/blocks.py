"""Block kinds of the simulation engine.

A block is a description: its parameters and ports. It holds no simulation state; the state
lives in the arrays of a run (see :class:`piezokit.sim.compile.CompiledDiagram`), so one built
diagram serves any number of runs.

Linear blocks (:class:`LTI`, :class:`Gain`, :class:`Sum`) that are wired to each other are
merged at build time into one linear system, discretized exactly (ZOH) at the plant step, so a
chain of linear blocks adds no sampling error. Everything else is one of a closed set of
nonlinear kinds with a compiled implementation (:mod:`piezokit.sim.kinds`).
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable

import control
import numpy as np

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError
from piezokit.sim import kinds
from piezokit.sim.ports import InputPort, OutputPort

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Packed:
    """What a nonlinear block hands to the compiler.

    Attributes
    ----------
    kind : int
        Code from :mod:`piezokit.sim.kinds`.
    fp, ip : ndarray
        Float64 and int64 parameter vectors read by the kernel.
    x0 : ndarray
        Initial state vector (float64).
    feedthrough : bool
        Whether the output at step k depends on the input at step k.
    period : int
        Steps between updates (1 for blocks that run at the plant step).
    """

    kind: int
    fp: np.ndarray
    ip: np.ndarray
    x0: np.ndarray
    feedthrough: bool
    period: int = 1


class Block(ABC):
    """Base class: a named block with typed input and output ports.

    Parameters
    ----------
    name : str
        Unique name within a diagram (ASCII identifier).
    input_widths, output_widths : sequence of int
        Number of scalar signals of each input and output port.
    input_labels, output_labels : sequence of str, optional
        Port labels used in messages (default ``u``/``u0``.., ``y``/``y0``..).
    unit : str
        Unit of the outputs (for results and figures).
    """

    def __init__(self, name: str, input_widths=(), output_widths=(1,), *,
                 input_labels=None, output_labels=None, unit: str = "") -> None:
        if not isinstance(name, str) or not _NAME.match(name):
            raise ParameterError(f"name: expected an identifier (letters, digits, _), got {name!r}")
        self.name = name
        self.unit = str(unit)
        in_labels = input_labels or (["u"] if len(input_widths) == 1 else
                                     [f"u{i}" for i in range(len(input_widths))])
        out_labels = output_labels or (["y"] if len(output_widths) == 1 else
                                       [f"y{i}" for i in range(len(output_widths))])
        self.inputs = tuple(InputPort(self, i, int(w), lab)
                            for i, (w, lab) in enumerate(zip(input_widths, in_labels)))
        self.outputs = tuple(OutputPort(self, i, int(w), lab)
                             for i, (w, lab) in enumerate(zip(output_widths, out_labels)))

    @property
    def input(self) -> InputPort:
        """The input port (only for blocks with exactly one)."""
        if len(self.inputs) != 1:
            raise DiagramError(f"{self.name}: has {len(self.inputs)} input ports; use .inputs[i]")
        return self.inputs[0]

    @property
    def output(self) -> OutputPort:
        """The output port (only for blocks with exactly one)."""
        if len(self.outputs) != 1:
            raise DiagramError(f"{self.name}: has {len(self.outputs)} output ports; use .outputs[i]")
        return self.outputs[0]

    @property
    def n_in(self) -> int:
        """Total number of scalar inputs (all ports)."""
        return sum(p.width for p in self.inputs)

    @property
    def n_out(self) -> int:
        """Total number of scalar outputs (all ports)."""
        return sum(p.width for p in self.outputs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


# --------------------------------------------------------------------------- linear blocks

class LinearBlock(Block):
    """A block that is linear: merged with its linear neighbours at build time."""

    @abstractmethod
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous-time (A, B, C, D) of the block (static blocks: zero states)."""


def _as_statespace(name: str, sys) -> control.StateSpace:
    if isinstance(sys, control.TransferFunction):
        sys = control.ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise ParameterError(
            f"{name}: expected a python-control StateSpace or TransferFunction, got {type(sys).__name__}"
        )
    for m, lab in ((sys.A, "A"), (sys.B, "B"), (sys.C, "C"), (sys.D, "D")):
        if not np.all(np.isfinite(np.asarray(m, dtype=float))):
            raise ParameterError(f"{name}: matrix {lab} contains NaN or inf")
    return sys


class LTI(LinearBlock):
    """A linear system from python-control.

    Continuous systems (``sys.dt == 0``) are discretized exactly by ZOH at the plant step
    (after merging with the linear blocks they are wired to). Discrete systems
    (``sys.dt > 0``) run at their own sample period, which must be a whole multiple of the
    plant step, and hold their output between samples (a DAC).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        The system. Its input and output counts set the port widths.
    name : str
        Block name.
    unit : str
        Unit of the outputs.
    """

    def __init__(self, sys, name: str, *, unit: str = "") -> None:
        sys = _as_statespace(name, sys)
        if sys.dt is True:
            raise ParameterError(f"{name}: a discrete system needs a numeric sample period, got dt=True")
        self.sys = sys
        self.sample_period = float(sys.dt) if sys.dt else 0.0
        super().__init__(name, (sys.ninputs,), (sys.noutputs,), unit=unit)

    @property
    def is_sampled(self) -> bool:
        """True for a discrete-time system (runs at its own sample period)."""
        return self.sample_period > 0

    def matrices(self):
        s = self.sys
        return (np.asarray(s.A, float).reshape(s.nstates, s.nstates),
                np.asarray(s.B, float).reshape(s.nstates, s.ninputs),
                np.asarray(s.C, float).reshape(s.noutputs, s.nstates),
                np.asarray(s.D, float).reshape(s.noutputs, s.ninputs))


class Gain(LinearBlock):
    """Static gain y = K u (K scalar or matrix).

    Parameters
    ----------
    gain : float or array_like, shape (p, m)
        The gain; a scalar applies to each of ``width`` elements.
    """

    def __init__(self, gain, name: str, *, width: int = 1, unit: str = "") -> None:
        k = np.asarray(gain, dtype=float)
        if k.ndim == 0:
            w = V.integer("width", width, minimum=1)
            k = float(V.real("gain", float(k))) * np.eye(w)
        elif k.ndim != 2:
            raise ParameterError(f"gain: expected a scalar or a 2-D matrix, got shape {k.shape}")
        if not np.all(np.isfinite(k)):
            raise ParameterError("gain: contains NaN or inf")
        self.k = k
        super().__init__(name, (k.shape[1],), (k.shape[0],), unit=unit)

    def matrices(self):
        p, m = self.k.shape
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), self.k.copy()


class Sum(LinearBlock):
    """Summing junction y = Σ s_i u_i.

    Parameters
    ----------
    signs : str
        One ``+`` or ``-`` per input port, e.g. ``"+-"`` for a tracking error r − y.
    width : int
        Number of elements of each input and of the output.
    """

    def __init__(self, signs: str, name: str, *, width: int = 1, unit: str = "") -> None:
        if not isinstance(signs, str) or not signs or set(signs) - {"+", "-"}:
            raise ParameterError(f"signs: expected a string of '+' and '-', got {signs!r}")
        w = V.integer("width", width, minimum=1)
        self.signs = signs
        self.width = w
        super().__init__(name, [w] * len(signs), (w,), unit=unit)

    def matrices(self):
        w = self.width
        d = np.hstack([(1.0 if s == "+" else -1.0) * np.eye(w) for s in self.signs])
        return np.zeros((0, 0)), np.zeros((0, d.shape[1])), np.zeros((w, 0)), d


# --------------------------------------------------------------------------- sources

class SourceBlock(Block):
    """A block without inputs whose samples are computed chunk by chunk during the run.

    ``hold`` tells the linear groups the source drives what the signal does between two plant
    steps: ``"linear"`` (a continuous signal sampled at the steps: the group sees it
    interpolated linearly to the next sample, a first-order hold, which is exact for ramps)
    or ``"zoh"`` (a signal that is constant over each step by definition: steps, white noise
    held over dt, arrays of DAC samples).
    """

    hold = "zoh"

    def __init__(self, name: str, width: int, unit: str) -> None:
        super().__init__(name, (), (V.integer("width", width, minimum=1),), unit=unit)

    @abstractmethod
    def samples(self, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Samples at the plant steps ``t``: array of shape (len(t), width)."""

    def check_steps(self, n: int) -> None:
        """Raise if the source cannot give ``n`` samples (one per step of a run)."""

    def chunk(self, start: int, t: np.ndarray, rng: np.random.Generator, dt: float) -> np.ndarray:
        """Samples of steps ``start .. start + len(t) - 1`` of a run, at the times ``t``.

        Parameters
        ----------
        start : int
            Index of the first sample within the run (0 at the run's first step).
        t : ndarray
            Times of the samples (s).
        rng : numpy.random.Generator
            The source's own stream, drawn from in order across the chunks of a run.
        dt : float
            Plant step (s).

        Returns
        -------
        ndarray, shape (len(t), width)
        """
        return self.samples(t, rng)


class Source(SourceBlock):
    """Signal given as a constant, samples, a (time, value) table, or a function of time.

    Parameters
    ----------
    values : float, array_like, callable, (t, v) tuple or scan trajectory
        - a scan trajectory of :mod:`piezokit.scan` (anything with ``reference(timepts)``
          returning the x and y arrays): a width-2 source [x_ref, y_ref] (m);
        - a scalar or 1-D vector: constant;
        - a callable ``f(t)`` of the time vector, returning shape (n,) or (n, width);
        - a tuple ``(t_table, v_table)``: linear interpolation, held beyond the table;
        - an ndarray with one row per plant step (at least as many as the run has steps).
    hold : {"linear", "zoh"}, optional
        Behaviour between plant steps as seen by linear groups (see :class:`SourceBlock`):
        default ``"linear"`` for functions, tables and trajectories, ``"zoh"`` for constants
        and arrays of samples (held like a DAC's).
    """

    def __init__(self, values, name: str, *, width: int | None = None, unit: str = "",
                 hold: str | None = None) -> None:
        if hold not in (None, "linear", "zoh"):
            raise ParameterError(f"hold: expected 'linear' or 'zoh', got {hold!r}")
        smooth = callable(values) or isinstance(values, tuple) or hasattr(values, "reference")
        self.hold = hold or ("linear" if smooth else "zoh")
        if hasattr(values, "reference") and callable(values.reference):
            traj = values
            values = lambda t: np.column_stack(traj.reference(t))  # noqa: E731
            width = width or 2
        self.values = values
        if callable(values):
            w = width or 1
        elif isinstance(values, tuple):
            if len(values) != 2:
                raise ParameterError(f"{name}: a table source is a (t, v) pair, got {len(values)} items")
            tt = V.time_vector(f"{name}: table time", values[0])
            vv = np.asarray(values[1], dtype=float)
            vv = vv.reshape(len(vv), -1) if vv.ndim <= 2 else vv
            if vv.shape[0] != len(tt):
                raise ParameterError(f"{name}: table has {len(tt)} times and {vv.shape[0]} values")
            V.finite_array(f"{name}: table values", vv, ndim=2)
            self._table = (tt, vv)
            w = vv.shape[1]
        else:
            a = np.asarray(values, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"{name}: values contain NaN or inf")
            w = 1 if a.ndim == 0 else (a.shape[0] if a.ndim == 1 and width and width > 1 and a.shape[0] == width
                                       else (1 if a.ndim == 1 else a.shape[1]))
            if width is not None and w != width:
                raise ParameterError(f"{name}: values have width {w}, expected {width}")
        super().__init__(name, w, unit)

    def check_steps(self, n):
        v = self.values
        if callable(v) or isinstance(v, tuple):
            return
        a = np.asarray(v, dtype=float)
        if not (a.ndim == 0 or (a.ndim == 1 and a.shape[0] == self.outputs[0].width and a.shape[0] > 1)):
            if a.shape[0] < n:
                raise ParameterError(
                    f"{self.name}: {a.shape[0]} samples given, the run needs {n} (one per plant step)")

    def chunk(self, start, t, rng, dt):
        v = self.values
        if callable(v) or isinstance(v, tuple):
            return self.samples(t, rng)
        a = np.asarray(v, dtype=float)
        w = self.outputs[0].width
        if a.ndim == 0 or (a.ndim == 1 and a.shape[0] == w and w > 1):
            return self.samples(t, rng)
        a = a.reshape(a.shape[0], -1)[start:start + len(t)]
        if a.shape[0] < len(t):  # the row after the run's last step (never read for a held source)
            a = np.vstack([a, np.repeat(a[-1:], len(t) - a.shape[0], axis=0)])
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"{self.name}: samples contain NaN or inf")
        return np.ascontiguousarray(a, dtype=float)

    def samples(self, t, rng):
        n, w = len(t), self.outputs[0].width
        v = self.values
        if callable(v):
            out = np.asarray(v(t), dtype=float)
            if out.shape == (n,) and w == 1:
                out = out[:, None]
            if out.shape != (n, w):
                raise ParameterError(f"{self.name}: function returned shape {out.shape}, expected ({n}, {w})")
        elif isinstance(v, tuple):
            tt, vv = self._table
            out = np.column_stack([np.interp(t, tt, vv[:, j]) for j in range(w)])
        else:
            a = np.asarray(v, dtype=float)
            if a.ndim == 0 or (a.ndim == 1 and a.shape[0] == w and w > 1):
                out = np.broadcast_to(a.reshape(1, w), (n, w))
            else:
                a = a.reshape(a.shape[0], -1)
                if a.shape[0] < n:
                    raise ParameterError(
                        f"{self.name}: {a.shape[0]} samples given, the run needs {n} (one per plant step)")
                out = a[:n]
        if not np.all(np.isfinite(out)):
            raise ParameterError(f"{self.name}: samples contain NaN or inf")
        return np.ascontiguousarray(out, dtype=float)


class Step(SourceBlock):
    """Step of ``amplitude`` at time ``t0`` (s) on top of ``offset``."""

    def __init__(self, amplitude: float, name: str, *, t0: float = 0.0, offset: float = 0.0,
                 unit: str = "") -> None:
        self.amplitude = V.real("amplitude", amplitude)
        self.t0 = V.nonnegative("t0", t0)
        self.offset = V.real("offset", offset)
        super().__init__(name, 1, unit)

    def samples(self, t, rng):
        return (self.offset + self.amplitude * (t >= self.t0 - 1e-15))[:, None].astype(float)


class Sine(SourceBlock):
    """``offset + amplitude sin(2π frequency t + phase)``; frequency in Hz, phase in rad."""

    hold = "linear"

    def __init__(self, amplitude: float, frequency: float, name: str, *, phase: float = 0.0,
                 offset: float = 0.0, unit: str = "") -> None:
        self.amplitude = V.real("amplitude", amplitude)
        self.frequency = V.positive("frequency", frequency)
        self.phase = V.real("phase", phase)
        self.offset = V.real("offset", offset)
        super().__init__(name, 1, unit)

    def samples(self, t, rng):
        return (self.offset + self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase))[:, None]


class WhiteNoise(SourceBlock):
    """Band-limited white noise of one-sided amplitude spectral density ``asd``.

    The samples are independent Gaussians held over each plant step dt, with standard
    deviation σ = asd / sqrt(2 dt): their one-sided PSD is asd² up to the Nyquist frequency
    1/(2 dt). Example: a current-sensor noise of 10 mV/√Hz is ``WhiteNoise(10e-3, ...)``.

    Parameters
    ----------
    asd : float
        Amplitude spectral density (unit/√Hz, >= 0).
    width : int
        Number of independent channels.
    """

    def __init__(self, asd: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.asd = V.nonnegative("asd", asd)
        super().__init__(name, width, unit)

    def samples(self, t, rng):
        return self.chunk(0, t, rng, t[1] - t[0] if len(t) > 1 else 1.0)

    def chunk(self, start, t, rng, dt):
        sigma = self.asd / math.sqrt(2.0 * dt)
        return sigma * rng.standard_normal((len(t), self.outputs[0].width))


# --------------------------------------------------------------------------- nonlinear blocks

class NonlinearBlock(Block):
    """A block of one of the compiled nonlinear kinds."""

    @abstractmethod
    def pack(self, dt: float) -> Packed:
        """Parameters for the kernel at plant step ``dt``."""


class _Elementwise(NonlinearBlock):
    def __init__(self, name, width, unit):
        w = V.integer("width", width, minimum=1)
        super().__init__(name, (w,), (w,), unit=unit)


class Saturation(_Elementwise):
    """y = clip(u, lower, upper) elementwise (amplifier rails, DAC range)."""

    def __init__(self, lower: float, upper: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.lower, self.upper = V.real("lower", lower), V.real("upper", upper)
        if self.lower >= self.upper:
            raise ParameterError(f"lower, upper: expected lower < upper, got {self.lower} >= {self.upper}")
        super().__init__(name, width, unit)

    def pack(self, dt):
        return Packed(kinds.SATURATION, np.array([self.lower, self.upper]), np.zeros(0, np.int64),
                      np.zeros(0), True)


class DeadZone(_Elementwise):
    """y = u − clip(u, lower, upper) elementwise: zero inside [lower, upper]."""

    def __init__(self, lower: float, upper: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.lower, self.upper = V.real("lower", lower), V.real("upper", upper)
        if self.lower > self.upper:
            raise ParameterError(f"lower, upper: expected lower <= upper, got {self.lower} > {self.upper}")
        super().__init__(name, width, unit)

    def pack(self, dt):
        return Packed(kinds.DEAD_ZONE, np.array([self.lower, self.upper]), np.zeros(0, np.int64),
                      np.zeros(0), True)


class Quantizer(_Elementwise):
    """y = q·floor(u/q + 1/2): a sensor or ADC of resolution ``step`` (> 0)."""

    def __init__(self, step: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.step = V.positive("step", step)
        super().__init__(name, width, unit)

    def pack(self, dt):
        return Packed(kinds.QUANTIZER, np.array([self.step]), np.zeros(0, np.int64), np.zeros(0), True)


class Tunneling(NonlinearBlock):
    """Tunneling current from the tip–sample distance (seed 000 eq 12).

    .. math::

        i_t = i_0 e^{-k d} \\;\\text{for}\\; 0 \\le d \\le d_{max}, \\qquad i_t = 0
        \\;\\text{for}\\; d > d_{max}

    A negative distance (tip crash) is clamped to d = 0, i.e. i_t = i_0.

    Parameters
    ----------
    i0 : float
        Current at zero distance (A, > 0).
    k : float
        Decay constant (1/m, > 0); seed 000: 1.65 Å⁻¹ = 1.65e10 m⁻¹.
    d_max : float
        Distance beyond which no current flows (m); seed 000: 1 nm.
    """

    def __init__(self, i0: float, k: float, name: str, *, d_max: float = 1e-9, unit: str = "A") -> None:
        self.i0, self.k = V.positive("i0", i0), V.positive("k", k)
        self.d_max = V.positive("d_max", d_max)
        super().__init__(name, (1,), (1,), input_labels=["d"], output_labels=["i"], unit=unit)

    def pack(self, dt):
        return Packed(kinds.TUNNELING, np.array([self.i0, self.k, self.d_max]), np.zeros(0, np.int64),
                      np.zeros(0), True)


class Delay(_Elementwise):
    """Pure delay y(t) = u(t − T), T a whole number of plant steps (>= 1 step)."""

    def __init__(self, time: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.time = V.positive("time", time)
        super().__init__(name, width, unit)

    def pack(self, dt):
        n = round(self.time / dt)
        if n < 1 or abs(n * dt - self.time) > 1e-6 * self.time:
            raise DiagramError(
                f"{self.name}: delay {self.time} s is not a whole number (>= 1) of plant steps dt = {dt} s")
        w = self.outputs[0].width
        # state: [position, buffer (n rows of w)]
        return Packed(kinds.DELAY, np.zeros(0), np.array([n], np.int64), np.zeros(1 + n * w), False)


class BoucWen(NonlinearBlock):
    """Bouc-Wen hysteresis (seed 000 eq 2) as an engine block: input v (V), output G_h v − x_h.

    Between plant steps the input is interpolated linearly and eq 2 is integrated exactly in
    closed form (:mod:`piezokit.hysteresis._bouc_wen_kernel`): no sub-steps are needed, for
    any increment (noise included), and the state stays within its bound.
    """

    def __init__(self, params, name: str, *, unit: str = "V") -> None:
        from piezokit.hysteresis.bouc_wen import BoucWenParams

        if not isinstance(params, BoucWenParams):
            raise ParameterError(f"params: expected BoucWenParams, got {type(params).__name__}")
        self.params = params
        super().__init__(name, (1,), (1,), input_labels=["v"], unit=unit)

    def pack(self, dt):
        # state: [x_h, v_prev]
        return Packed(kinds.BOUC_WEN, self.params.pack(), np.zeros(0, np.int64), np.zeros(2), True)


class Product(_Elementwise):
    """y = u0 · u1 elementwise (two inputs of ``width`` elements)."""

    def __init__(self, name: str, *, width: int = 1, unit: str = "") -> None:
        w = V.integer("width", width, minimum=1)
        NonlinearBlock.__init__(self, name, (w, w), (w,), unit=unit)

    def pack(self, dt):
        return Packed(kinds.PRODUCT, np.zeros(0), np.zeros(0, np.int64), np.zeros(0), True)


class Switch(NonlinearBlock):
    """Two-way switch: y = u_a where the control s > ``threshold``, else u_b (elementwise).

    Ports: ``inputs[0]`` the control s, ``inputs[1]`` u_a, ``inputs[2]`` u_b. Use it for mode
    switching (e.g. seed 002's stepping/scanning switch). The switch itself is memoryless; a
    bumpless transfer is obtained by the diagram around it (tracking of the offline controller).
    """

    def __init__(self, name: str, *, threshold: float = 0.5, width: int = 1, unit: str = "") -> None:
        self.threshold = V.real("threshold", threshold)
        w = V.integer("width", width, minimum=1)
        super().__init__(name, (w, w, w), (w,), input_labels=["s", "a", "b"], unit=unit)

    def pack(self, dt):
        return Packed(kinds.SWITCH, np.array([self.threshold]), np.zeros(0, np.int64), np.zeros(0), True)


class Sawtooth(NonlinearBlock):
    """Sawtooth voltage generator of a stick-slip drive (seed 002 §4.2.1, Fig 19).

    Inputs: ``inputs[0]`` amplitude A (V), ``inputs[1]`` frequency f (Hz, clipped to
    [0, ``max_frequency``]), ``inputs[2]`` direction d (forward where d >= 0). The phase φ ∈ [0, 1)
    advances by f·dt each step; each period is a slow ramp over the share ``ramp`` of the period
    and a fast return over the rest:

    forward: v = A φ/ramp for φ < ramp, A (1 − φ)/(1 − ramp) after; backward: v = A − forward.

    A is clipped to [0, ``max_amplitude``].
    """

    def __init__(self, name: str, *, ramp: float = 0.9, max_amplitude: float = 5.0,
                 max_frequency: float = 20e3, unit: str = "V") -> None:
        self.ramp = V.in_range("ramp", ramp, 0.0, 1.0)
        if not 0.0 < self.ramp < 1.0:
            raise ParameterError(f"ramp: expected a share strictly between 0 and 1, got {self.ramp}")
        self.max_amplitude = V.positive("max_amplitude", max_amplitude)
        self.max_frequency = V.positive("max_frequency", max_frequency)
        super().__init__(name, (1, 1, 1), (1,), input_labels=["amplitude", "frequency", "direction"],
                         unit=unit)

    def pack(self, dt):
        if self.max_frequency * dt > 0.5:
            raise DiagramError(f"{self.name}: max_frequency {self.max_frequency} Hz needs a plant step "
                               f"<= {0.5 / self.max_frequency:g} s, got dt = {dt}")
        return Packed(kinds.SAWTOOTH, np.array([self.ramp, self.max_amplitude, self.max_frequency]),
                      np.zeros(0, np.int64), np.zeros(1), True)


class StickSlip(NonlinearBlock):
    """LuGre stick-slip slider (:mod:`piezokit.dynamics.friction`) as an engine block.

    Input: the piezo tip position x_p (m); output: the slider position x_s (m). Fixed RK4
    sub-steps per plant step (``substeps``; see :meth:`LuGreParams.substeps` for a choice).
    """

    def __init__(self, params, name: str, *, substeps: int = 1, unit: str = "m") -> None:
        from piezokit.dynamics.friction import LuGreParams

        if not isinstance(params, LuGreParams):
            raise ParameterError(f"params: expected LuGreParams, got {type(params).__name__}")
        self.params = params
        self.substeps = V.integer("substeps", substeps, minimum=1)
        super().__init__(name, (1,), (1,), input_labels=["x_p"], unit=unit)

    def pack(self, dt):
        # state: [x_s, v_s, z, x_p previous]
        return Packed(kinds.STICK_SLIP, self.params.pack(), np.array([self.substeps], np.int64),
                      np.zeros(4), True)


#: Operator models the kernel knows: dataclass name -> sub-kind code (see _kernel.run).
OPERATOR_CODES = {
    "PIParams": 1, "MPIParams": 2, "MPIInverseParams": 3, "RDPIParams": 4,
    "RDPIInverseParams": 5, "PreisachParams": 6, "CreepParams": 7, "BoucWenCompensator": 8,
}


class Hysteresis(NonlinearBlock):
    """A discrete hysteresis or creep operator of :mod:`piezokit.hysteresis` as an engine block.

    Accepts the parameter dataclasses of the PI model and its inverse (``PIParams``; the exact
    inverse is ``params.inverse()``), the modified PI and its inverse, the rate-dependent PI
    and its direct inverse, Preisach, the LTI creep operator, and the seed 000 eq 16 Bouc-Wen
    compensator. The operator memory starts as ``model.engine_spec(u0)`` gives it (a first
    input ``u0``); ``dt`` passed to rate-dependent models is the plant step.

    Parameters
    ----------
    model : dataclass of piezokit.hysteresis
        The operator.
    name : str
        Block name.
    u0 : float
        Input the memory is initialised for (default 0: the virgin state).
    """

    def __init__(self, model, name: str, *, u0: float = 0.0, unit: str = "") -> None:
        code = OPERATOR_CODES.get(type(model).__name__)
        if code is None or not hasattr(model, "engine_spec"):
            raise ParameterError(f"model: expected one of {', '.join(OPERATOR_CODES)}, got {type(model).__name__}")
        self.model = model
        self.code = code
        self.u0 = V.real("u0", u0)
        super().__init__(name, (1,), (1,), unit=unit)

    def pack(self, dt):
        fp, ip, st = self.model.engine_spec(self.u0)
        fp = np.ascontiguousarray(fp, np.float64)
        ip = np.ascontiguousarray(ip, np.int64)
        st = np.ascontiguousarray(st, np.float64)
        head = np.array([self.code, len(fp), len(ip), len(st)], np.int64)
        return Packed(kinds.OPERATOR, fp, np.concatenate([head, ip]), st.copy(), True)


BlockFactory = Callable[..., Block]

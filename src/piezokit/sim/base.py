"""Base classes of the engine's blocks: ports, parameters handed to the compiler.

A block is a description: its parameters and ports. It holds no simulation state; the state
lives in the arrays of a run (see :class:`piezokit.sim.compile.CompiledDiagram`), so one built
diagram serves any number of runs. Each block kind lives in its own module of
:mod:`piezokit.sim.kinds`.
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError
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

    def with_parameters(self, value) -> "Block":
        """A block like this one (same name, ports and unit) with the parameters ``value``.

        What :meth:`piezokit.sim.compile.CompiledDiagram.with_parameters` calls for each
        override; the compiled diagram then re-packs the new block exactly as a build would.
        This default accepts a block of the same class and name; kinds whose constructor takes
        one parameter object also accept that object (an :class:`LTI` a python-control system,
        a :class:`BoucWen` its ``BoucWenParams``, a :class:`Delay` its time, ...).

        Parameters
        ----------
        value : Block
            A block of the same class and name.

        Returns
        -------
        Block

        Raises
        ------
        ParameterError
            ``value`` is not a block of this class and name.
        """
        return self._same_block(value, f"a {type(self).__name__} block")

    def _same_block(self, value, expected: str) -> "Block":
        """``value`` if it is a block of this class and name, else a one-line ParameterError
        saying that ``expected`` was expected."""
        if type(value) is not type(self):
            raise ParameterError(f"{self.name}: expected {expected}, got {type(value).__name__}")
        if value.name != self.name:
            raise ParameterError(f"{self.name}: the new block is named {value.name!r}; give it the "
                                 f"name of the block it replaces")
        return value


class LinearBlock(Block):
    """A block that is linear: merged with its linear neighbours at build time."""

    @abstractmethod
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous-time (A, B, C, D) of the block (static blocks: zero states)."""


class SourceBlock(Block):
    """A block without inputs whose samples are computed chunk by chunk during the run.

    ``hold`` tells the linear groups the source drives what the signal does between two plant
    steps: ``"linear"`` (a continuous signal sampled at the steps: the group sees it
    interpolated linearly to the next sample, a first-order hold, which is exact for ramps)
    or ``"zoh"`` (a signal that is constant over each step by definition: steps, white noise
    held over dt, arrays of DAC samples).

    ``random`` tells the run whether the source draws from the random stream it is given
    (``True``, the safe default for a new kind of source); a deterministic source sets it to
    ``False`` and receives ``rng=None``, which spares the generator's set-up (~50 µs per source
    and run).
    """

    hold = "zoh"
    random = True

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
        rng : numpy.random.Generator or None
            The source's own stream, drawn from in order across the chunks of a run (None
            for a source whose ``random`` is False).
        dt : float
            Plant step (s).

        Returns
        -------
        ndarray, shape (len(t), width)
        """
        return self.samples(t, rng)


class NonlinearBlock(Block):
    """A block of one of the compiled nonlinear kinds.

    ``hold_rule`` says how its output behaves between plant steps, for the hold rule of the
    linear groups it drives (:func:`piezokit.sim.diagram._held_outputs`): ``"hold"``
    constant by construction (an ADC), ``"pass"`` constant whenever all its inputs are
    (memoryless or rate-independent maps: a held input gives a held output), ``""`` neither
    (generators, rate-dependent dynamics).
    """

    hold_rule = ""

    @abstractmethod
    def pack(self, dt: float) -> Packed:
        """Parameters for the kernel at plant step ``dt``."""


class _Elementwise(NonlinearBlock):
    def __init__(self, name, width, unit):
        w = V.integer("width", width, minimum=1)
        super().__init__(name, (w,), (w,), unit=unit)

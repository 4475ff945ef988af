"""What the virtual-plant case studies share around their benches.

Each bench case (``cantilever``, ``afm``, ``stick_slip``) hides a virtual plant behind a
``Bench`` whose ``run_loop(attach, ...)`` lets the procedure close its own digital controller
around the plant. The controller is added through a :class:`LoopWiring`, which enforces what a
real controller board could do: only some block kinds, LTI systems discrete at the board rate,
and no access to (or impersonation of) the plant's blocks. :func:`open_loop_diagram` and
:func:`closed_loop_diagram` build the two diagrams every bench runs.

A case passes its specifics (board rate, allowed blocks, reserved names) as arguments; the
plant itself stays in the case's ``plant.py``.
"""

from __future__ import annotations

import math
from typing import Callable

from piezokit import sim
from piezokit.errors import DiagramError, ParameterError
from piezokit.sim.ports import InputPort, OutputPort

#: Block kinds every bench accepts in a controller (discrete LTI systems are always accepted).
BASIC_BLOCKS = (sim.Source, sim.Sum, sim.Gain, sim.Saturation)

#: Tolerance on an LTI block's sample period against the board's (s).
_PERIOD_TOLERANCE = 1e-12


class LoopWiring:
    """What a controller may touch when it is closed around a bench.

    Parameters
    ----------
    diagram : piezokit.sim.Diagram
        The diagram that already holds the plant.
    actuator : InputPort
        The plant input the controller drives (the bench's range block).
    sensor : OutputPort
        The plant output the controller reads.
    sample_rate : float
        Controller board rate, Hz; LTI blocks must be discrete at ``1 / sample_rate``.
    allowed : tuple of type, optional
        Block kinds, besides discrete LTI systems, that may run on the board
        (default :data:`BASIC_BLOCKS`).
    reserved_prefix : str, optional
        Prefix of the plant's internal block names: such blocks cannot be connected or probed,
        and controller blocks and probes cannot take such a name.
    reserved_names : iterable of str, optional
        Further names controller blocks cannot take (the bench's sources, ...). The names of
        the ``actuator`` and ``sensor`` blocks are always reserved.

    Attributes
    ----------
    actuator : InputPort
        As given.
    sensor : OutputPort
        As given.

    Raises
    ------
    ParameterError
        On an argument of the wrong kind or value.
    """

    def __init__(self, diagram: sim.Diagram, actuator: InputPort, sensor: OutputPort, *,
                 sample_rate: float, allowed: tuple = BASIC_BLOCKS, reserved_prefix: str = "p_",
                 reserved_names=()) -> None:
        if not isinstance(diagram, sim.Diagram):
            raise ParameterError(f"diagram: expected a piezokit.sim.Diagram, got {type(diagram).__name__}")
        if not isinstance(actuator, InputPort):
            raise ParameterError(f"actuator: expected an input port, got {type(actuator).__name__}")
        if not isinstance(sensor, OutputPort):
            raise ParameterError(f"sensor: expected an output port, got {type(sensor).__name__}")
        rate = float(sample_rate)
        if not (math.isfinite(rate) and rate > 0):
            raise ParameterError(f"sample_rate: expected a finite rate > 0 Hz, got {sample_rate!r}")
        allowed = tuple(allowed)
        if not all(isinstance(k, type) for k in allowed):
            raise ParameterError("allowed: expected a tuple of block classes")
        if not isinstance(reserved_prefix, str) or not reserved_prefix:
            raise ParameterError(f"reserved_prefix: expected a non-empty string, got {reserved_prefix!r}")
        names = tuple(reserved_names)
        if not all(isinstance(n, str) for n in names):
            raise ParameterError("reserved_names: expected strings")
        self._d = diagram
        self._rate = rate
        self._allowed = allowed
        self._prefix = reserved_prefix
        self._reserved = frozenset((actuator.block.name, sensor.block.name, *names))
        self.actuator = actuator
        self.sensor = sensor

    def add(self, block):
        """Add a controller block and return it.

        Raises
        ------
        DiagramError
            If the block cannot run on the board (its kind, or an LTI system that is not
            discrete at the board rate) or takes a name reserved by the bench.
        """
        if isinstance(block, sim.LTI):
            dt = 1.0 / self._rate
            if abs(block.sample_period - dt) > _PERIOD_TOLERANCE:
                got = ("a continuous system" if block.sample_period == 0
                       else f"dt = {block.sample_period:g}")
                raise DiagramError(f"{block.name}: controller systems must be discrete at {self._rate:g} Hz "
                                   f"(dt = {dt:g} s), got {got}")
        elif not isinstance(block, self._allowed):
            raise DiagramError(f"{block.name}: {type(block).__name__} blocks cannot run on the controller board")
        if block.name.startswith(self._prefix) or block.name in self._reserved:
            raise DiagramError(f"{block.name}: name reserved by the bench")
        return self._d.add(block)

    def connect(self, src, dst) -> None:
        """Wire two ports (controller ports, ``actuator`` or ``sensor``).

        Raises
        ------
        DiagramError
            If either port belongs to a plant block.
        """
        for port in (src, dst):
            self._check_public(port, "connect")
        self._d.connect(src, dst)

    def probe(self, port, name: str, unit: str | None = None) -> None:
        """Log a controller signal as ``name`` (``unit`` defaults to the block's).

        Raises
        ------
        DiagramError
            If the port belongs to a plant block or ``name`` has the plant's prefix.
        """
        self._check_public(port, "probe")
        if name.startswith(self._prefix):
            raise DiagramError(f"probe: {name!r} is a name reserved by the bench")
        self._d.probe(port, name, unit)

    def _check_public(self, port, what: str) -> None:
        name = port.block.name
        if name.startswith(self._prefix):
            raise DiagramError(f"{what}: {name} is inside the plant (plant internals are not accessible)")


def open_loop_diagram(dt: float, add_plant: Callable, source, *, actuator_probe: tuple,
                      sensor_probe: tuple) -> sim.CompiledDiagram:
    """The compiled open-loop experiment: ``source`` drives the plant's actuator.

    Parameters
    ----------
    dt : float
        Plant step, s.
    add_plant : callable
        ``add_plant(diagram) -> (actuator_block, sensor_block)`` adds the plant.
    source : piezokit.sim.Source
        The input block (added first, fed at simulation time).
    actuator_probe, sensor_probe : (str, str)
        Name and unit of the probes on the actuator block's and sensor block's outputs.
    """
    d = sim.Diagram(dt)
    src = d.add(source)
    actuator, sensor = add_plant(d)
    d.connect(src.output, actuator.inputs[0])
    d.probe(actuator.output, *actuator_probe)
    d.probe(sensor.output, *sensor_probe)
    return d.build()


def closed_loop_diagram(dt: float, add_plant: Callable, attach: Callable[[LoopWiring], None], *,
                        sensor_probe: tuple, actuator_probe: tuple, **wiring) -> sim.CompiledDiagram:
    """The compiled closed-loop experiment: the plant and the controller ``attach`` adds.

    Parameters
    ----------
    dt : float
        Plant step, s.
    add_plant : callable
        ``add_plant(diagram) -> (actuator_block, sensor_block)`` adds the plant.
    attach : callable
        ``attach(wiring)`` adds the controller through a :class:`LoopWiring` on the actuator
        block's input and the sensor block's output.
    sensor_probe, actuator_probe : (str, str)
        Name and unit of the probes on the sensor block's and actuator block's outputs.
    **wiring
        The :class:`LoopWiring` keywords (``sample_rate``, ``allowed``, ``reserved_names`` ...).
    """
    d = sim.Diagram(dt)
    actuator, sensor = add_plant(d)
    attach(LoopWiring(d, actuator.inputs[0], sensor.output, **wiring))
    d.probe(sensor.output, *sensor_probe)
    d.probe(actuator.output, *actuator_probe)
    return d.build()

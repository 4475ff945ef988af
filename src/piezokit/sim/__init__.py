"""Compiled, fixed-step, multi-rate closed-loop simulation.

Build a :class:`Diagram` from blocks, wire typed ports, :meth:`Diagram.build` it, then
``simulate``. See ``docs/architecture.md`` for how the loop is compiled.
"""

from piezokit.sim.blocks import (
    LTI, BoucWen, DeadZone, Delay, Gain, Hysteresis, Product, Quantizer, Saturation, Sawtooth, Sine,
    Source, Step, StickSlip, Sum, Switch, Tunneling, WhiteNoise,
)
from piezokit.sim.compile import CompiledDiagram
from piezokit.sim.diagram import Diagram, zoh
from piezokit.sim.result import SimulationResult, SimulationState, StreamedResult

__all__ = [
    "LTI", "BoucWen", "CompiledDiagram", "DeadZone", "Delay", "Diagram", "Gain", "Hysteresis", "Quantizer",
    "Product", "Saturation", "Sawtooth", "SimulationResult", "SimulationState", "Sine", "Source", "Step",
    "StickSlip", "StreamedResult", "Sum", "Switch", "Tunneling", "WhiteNoise", "zoh",
]

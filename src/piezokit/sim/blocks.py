"""The engine's block classes, gathered from their kind modules.

A block is a description: its parameters and ports. It holds no simulation state; the state
lives in the arrays of a run (see :class:`piezokit.sim.compile.CompiledDiagram`), so one built
diagram serves any number of runs. The base classes are in :mod:`piezokit.sim.base`; each
kind (its block class, code and compiled functions) in a module of :mod:`piezokit.sim.kinds`.

Linear blocks (:class:`LTI`, :class:`Gain`, :class:`Sum`) that are wired to each other are
merged at build time into one linear system, discretized exactly at the plant step, so a
chain of linear blocks adds no sampling error.
"""

from __future__ import annotations

from typing import Callable

from piezokit.sim.base import Block, LinearBlock, NonlinearBlock, Packed, SourceBlock
from piezokit.sim.kinds.bouc_wen import BoucWen
from piezokit.sim.kinds.dead_zone import DeadZone
from piezokit.sim.kinds.delay import Delay
from piezokit.sim.kinds.lti import LTI, Gain, Sum
from piezokit.sim.kinds.operator import OPERATOR_CODES, Hysteresis
from piezokit.sim.kinds.product import Product
from piezokit.sim.kinds.quantizer import Quantizer
from piezokit.sim.kinds.saturation import Saturation
from piezokit.sim.kinds.sawtooth import Sawtooth
from piezokit.sim.kinds.source import Sine, Source, Step, WhiteNoise
from piezokit.sim.kinds.stick_slip import StickSlip
from piezokit.sim.kinds.switch import Switch
from piezokit.sim.kinds.tunneling import Tunneling

__all__ = [
    "LTI", "OPERATOR_CODES", "Block", "BoucWen", "DeadZone", "Delay", "Gain", "Hysteresis", "LinearBlock",
    "NonlinearBlock", "Packed", "Product", "Quantizer", "Saturation", "Sawtooth", "Sine", "Source",
    "SourceBlock", "Step", "StickSlip", "Sum", "Switch", "Tunneling", "WhiteNoise",
]

BlockFactory = Callable[..., Block]

"""Controller export: from a verified discrete design to C code (float64, float32, Q15, Q31),
a JSON of the realization's coefficients, or a PyRPL IIR configuration — verified by compiling
the C and running it against piezokit's own models (see docs/export.md).

Modules: :mod:`~piezokit.export.controller` (input checks), :mod:`~piezokit.export.realization`
(ss, sos, balanced, modal; sensitivity and noise gain), :mod:`~piezokit.export.bounds` (ℓ1
norms), :mod:`~piezokit.export.fixed_point` (scaling plan and the integer reference model),
:mod:`~piezokit.export.reference` (float reference with saturation and anti-windup),
:mod:`~piezokit.export.c_codegen`, :mod:`~piezokit.export.build` (cc + ctypes),
:mod:`~piezokit.export.reports`, :mod:`~piezokit.export.verify` (closed loops),
:mod:`~piezokit.export.targets` (the ``export`` entry point behind the CLI).
"""

from piezokit.export.controller import DiscreteController, check_exportable, from_system, load_design
from piezokit.export.realization import Realization, Section, choose, realize

__all__ = ["DiscreteController", "Realization", "Section", "check_exportable", "choose", "from_system",
           "load_design", "realize"]

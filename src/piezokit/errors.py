"""Exception types of piezokit.

All are subclasses of :class:`ValueError` or :class:`RuntimeError` so that callers who do not
know piezokit can still catch them generically.
"""

from __future__ import annotations


class PiezokitError(Exception):
    """Base class of every error raised on purpose by piezokit."""


class ParameterError(PiezokitError, ValueError):
    """A parameter, argument or configuration field has an invalid value or type."""


class DataError(PiezokitError, ValueError):
    """Measured data is unusable (NaN, non-increasing time, mismatched lengths, ...)."""


class DiagramError(PiezokitError, ValueError):
    """A block diagram cannot be built (unconnected port, size mismatch, algebraic loop)."""


class ScenarioError(PiezokitError, ValueError):
    """A scenario file or name is invalid."""


class SimulationError(PiezokitError, RuntimeError):
    """A simulation failed while running (for example a non-finite state)."""


class SynthesisError(PiezokitError, RuntimeError):
    """A controller synthesis failed (assumption violated, infeasible, time limit)."""


class IdentificationError(PiezokitError, RuntimeError):
    """A fit did not converge or the data does not determine the model."""


class ExportError(PiezokitError, ValueError):
    """A controller cannot be exported to the requested target (unstable, non-causal, order
    beyond the target's limit, word length too short)."""


class ToolchainError(PiezokitError, RuntimeError):
    """A build tool needed at run time (the C compiler) is missing or failed."""

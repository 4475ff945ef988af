"""Containers of the case study: reported quantities (ours beside the paper's) and records."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Quantity:
    """One reported number.

    Attributes
    ----------
    name : str
        What it is, with the paper's figure / equation.
    ours : float
        Our value, measured on the virtual plant or produced by the procedure.
    paper : float or None
        The paper's value (None when the paper gives none, e.g. a spec or our extra check).
    unit : str
        Unit ("%", "µm", "rad/s", "ms", "dB", "" ...).
    note : str
        Why ours differs, or how it was read.
    """

    name: str
    ours: float
    paper: float | None
    unit: str
    note: str = ""

    def to_dict(self) -> dict:
        def num(x):
            if x is None:
                return None
            x = float(x)
            return x if math.isfinite(x) else None
        return {"name": self.name, "ours": num(self.ours), "paper": num(self.paper), "unit": self.unit,
                "note": self.note}


@dataclass
class StepResult:
    """Output of one procedure step: its quantities and what later steps / figures need."""

    quantities: list = field(default_factory=list)
    data: dict = field(default_factory=dict)

    def add(self, name: str, ours: float, paper: float | None, unit: str, note: str = "") -> None:
        self.quantities.append(Quantity(name, float(ours), paper, unit, note))

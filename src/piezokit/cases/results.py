"""What the case studies report: quantities ours beside the paper's, step records, the printed
table, ``results.json``, the report's quantity table and the figure helpers."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from piezokit.report.html import Table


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


def quantity_table(quantities, title: str = "Ours beside the paper's") -> Table:
    """The report table of ``quantities``: name, ours, paper ("—" when none), unit, note."""
    rows = tuple((q.name, q.ours, "—" if q.paper is None else q.paper, q.unit, q.note) for q in quantities)
    return Table(title, ("quantity", "ours", "paper", "unit", "note"), rows)


def print_table(quantities) -> None:
    """Print ``quantities`` as a plain-text table, ours beside the paper's."""
    w = max(len(q.name) for q in quantities)
    print(f"{'quantity':<{w}}  {'ours':>10}  {'paper':>9}  unit")
    for q in quantities:
        paper = "—" if q.paper is None else f"{q.paper:.4g}"
        print(f"{q.name:<{w}}  {q.ours:>10.4g}  {paper:>9}  {q.unit}")


def write_results(out_dir: Path, *, case: str, seed: str, started: float, report: Path, quantities,
                  as_json: bool, **extra) -> dict:
    """Write a case's ``results.json`` into ``out_dir``; print the table unless ``as_json``.

    Parameters
    ----------
    out_dir : Path
        The report folder.
    case, seed : str
        Case name (as ``piezokit reproduce`` takes it) and seed paper number ("001").
    started : float
        ``time.perf_counter()`` at the start of the run (the wall time is taken now).
    report : Path
        The written ``report.html``.
    quantities : list of Quantity
        Everything the case reports.
    as_json : bool
        Do not print (the command prints the returned result as JSON).
    **extra
        Further JSON-ready entries of the result (after the quantities).

    Returns
    -------
    dict
        ``case``, ``seed``, ``wall_time_s``, ``report`` (the file name, relative to ``out_dir``:
        the folder is renamed when the command finishes), ``quantities`` (as dicts), then
        ``extra``. ``piezokit reproduce`` prints the report's final path.
    """
    result = {"case": case, "seed": seed, "wall_time_s": time.perf_counter() - started, "report": Path(report).name,
              "quantities": [q.to_dict() for q in quantities], **extra}
    (Path(out_dir) / "results.json").write_text(json.dumps(result, indent=2, ensure_ascii=False), encoding="utf-8")
    if not as_json:
        print_table(quantities)
    return result


# ------------------------------------------------------------------------------------------
# figures


def pyplot():
    """``matplotlib.pyplot`` on the Agg back-end (no screen needed), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> str:
    """Lay out, save (90 dpi) and close ``fig``; return the file name for the report."""
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)
    return path.name

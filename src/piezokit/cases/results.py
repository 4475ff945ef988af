"""What the case studies report, in one schema, and the one renderer of it.

Every number a case reports is a :class:`Quantity` row ``name, ours, paper, unit, kind,
note``. ``kind`` says what kind of number it is:

* ``calibrated`` — a plant setting taken from the paper and measured back (the virtual plant
  was set so that it measures as the paper's: compliances, h/H, overshoots, creeps,
  resonances). Agreement is by construction; it checks the bench, not the method.
* ``design-fixed`` — set by the printed weights whatever the plant (e.g. seed 001's γ_Y, γ_Z:
  the same γ comes out for a plant 0.5× and 2× as large, a test checks it). Agreement shows
  the synthesis is the paper's, not that the plant is.
* ``predicted`` — everything else: what the procedure produces from its measurements. Only
  these rows are scored (:func:`summarize`: how many are within 10 % and within 25 % of the
  paper's number).
* ``not-identifiable`` — a fitted parameter that the paper's data do not determine (shown by
  a test on data made with the paper's own model: e.g. seed 004's rate weights k_i); printed
  beside the paper's value, not scored, the case compares model outputs instead.

One renderer serves every case: :func:`text_table` (printed by ``piezokit reproduce``),
:func:`quantity_tables` (the HTML report), :func:`case_result` (``results.json`` and
``--json``) and :func:`markdown_tables` / :func:`update_doc` (the tables of
``docs/cases/*.md``). The figure helpers (:func:`pyplot`, :func:`save_figure`) are at the end.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from piezokit.errors import ParameterError
from piezokit.report.html import Table

#: The kinds of reported number, in the order the report shows them.
KINDS = ("predicted", "calibrated", "design-fixed", "not-identifiable")
#: Relative deviations the summary counts predicted rows within.
BANDS = (0.10, 0.25)
#: What each kind means (the report prints it above each table).
KIND_TEXT = {
    "predicted": "produced by the procedure from its measurements (scored against the paper)",
    "calibrated": "plant settings taken from the paper and measured back (agree by construction)",
    "design-fixed": "set by the printed weights whatever the plant (agree by construction of the design)",
    "not-identifiable": "fitted parameters the paper's data do not determine (a test on data made with the "
                        "paper's model shows it); not scored",
}


def _number(x, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: expected a number, got {x!r}") from None
    return v


@dataclass(frozen=True)
class Quantity:
    """One reported number, ours beside the paper's.

    Attributes
    ----------
    name : str
        What it is, with the paper's figure / equation.
    ours : float
        Our value, measured on the virtual plant or produced by the procedure (nan when the
        run could not produce it; written as null).
    paper : float or None
        The paper's value (None when the paper gives none, e.g. a spec or our extra check).
    unit : str
        Unit ("%", "µm", "rad/s", "ms", "dB", "" ...).
    note : str
        Why ours differs, how it was read, or why the kind was chosen when it is arguable.
    kind : str
        One of :data:`KINDS` (keyword only; default ``"predicted"``, the kind of every number
        that is neither calibrated nor design-fixed).
    """

    name: str
    ours: float
    paper: float | None
    unit: str
    note: str = ""
    kind: str = field(default="predicted", kw_only=True)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"name: expected a non-empty string, got {self.name!r}")
        object.__setattr__(self, "ours", _number(self.ours, f"ours of {self.name!r}"))
        if self.paper is not None:
            p = _number(self.paper, f"paper of {self.name!r}")
            if not math.isfinite(p):
                raise ParameterError(f"paper of {self.name!r}: expected a finite number or None, got {p}")
            object.__setattr__(self, "paper", p)
        if not isinstance(self.unit, str):
            raise ParameterError(f"unit of {self.name!r}: expected a string, got {self.unit!r}")
        if not isinstance(self.note, str):
            raise ParameterError(f"note of {self.name!r}: expected a string, got {self.note!r}")
        if self.kind not in KINDS:
            raise ParameterError(f"kind of {self.name!r}: expected one of {', '.join(KINDS)}, got {self.kind!r}")

    @property
    def deviation(self) -> float | None:
        """|ours / paper − 1|, or None when there is no paper number, it is 0, or ours is not finite."""
        if self.paper is None or self.paper == 0.0 or not math.isfinite(self.ours):
            return None
        return abs(self.ours / self.paper - 1.0)

    def to_dict(self) -> dict:
        """The row as JSON: ``name, ours, paper, unit, kind, note`` (non-finite numbers as null)."""
        ours = self.ours if math.isfinite(self.ours) else None
        return {"name": self.name, "ours": ours, "paper": self.paper, "unit": self.unit, "kind": self.kind,
                "note": self.note}


#: The keys of a row in JSON, in order.
ROW_KEYS = ("name", "ours", "paper", "unit", "kind", "note")


@dataclass
class StepResult:
    """Output of one procedure step: its quantities and what later steps / figures need."""

    quantities: list = field(default_factory=list)
    data: dict = field(default_factory=dict)

    def add(self, name: str, ours: float, paper: float | None, unit: str, note: str = "", *,
            kind: str = "predicted") -> None:
        """Append a :class:`Quantity` (see there for the arguments)."""
        self.quantities.append(Quantity(name, float(ours), paper, unit, note, kind=kind))


def summarize(quantities) -> dict:
    """Counts of the rows by kind, and how the predicted rows compare with the paper.

    Returns
    -------
    dict
        ``rows``; ``calibrated``, ``design-fixed``, ``predicted`` (rows of each kind);
        ``predicted_with_paper`` (predicted rows with a nonzero paper number and a finite ours:
        the scored ones); ``predicted_within_10pct``, ``predicted_within_25pct`` (of those, how
        many have |ours/paper − 1| ≤ 0.10, ≤ 0.25); ``predicted_paper_zero`` (predicted rows
        whose paper number is 0, which a relative deviation cannot score: listed, not counted).
    """
    qs = list(quantities)
    out = {"rows": len(qs), **{k: sum(q.kind == k for q in qs) for k in KINDS}}
    pred = [q for q in qs if q.kind == "predicted"]
    scored = [q.deviation for q in pred if q.deviation is not None]
    out["predicted_with_paper"] = len(scored)
    for b in BANDS:
        out[f"predicted_within_{round(100 * b)}pct"] = sum(d <= b + 1e-12 for d in scored)
    out["predicted_paper_zero"] = sum(q.paper == 0.0 for q in pred)
    return out


def summary_text(s: dict) -> str:
    """One line of :func:`summarize`'s counts."""
    return (f"{s['rows']} rows: {s['predicted']} predicted, {s['calibrated']} calibrated, "
            f"{s['design-fixed']} design-fixed"
            + (f", {s['not-identifiable']} not identifiable" if s.get("not-identifiable") else "")
            + f"; of {s['predicted_with_paper']} predicted rows with a paper "
            f"number, {s['predicted_within_10pct']} within 10 % and {s['predicted_within_25pct']} within 25 % "
            f"({s['predicted_paper_zero']} more have a paper value of 0 and are not scored)")


def _fmt(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "n/a"
    return f"{x:.4g}"


def _dev(q: Quantity) -> str:
    d = q.deviation
    return "" if d is None else f"{100 * d:.0f} %"


def _by_kind(quantities):
    qs = list(quantities)
    return [(k, [q for q in qs if q.kind == k]) for k in KINDS if any(q.kind == k for q in qs)]


def text_table(quantities, width: int = 60) -> str:
    """The plain-text tables (one per kind) and the summary line, as ``piezokit reproduce`` prints them."""
    qs = list(quantities)
    w = max([len("quantity")] + [len(q.name) for q in qs])
    lines = []
    for kind, rows in _by_kind(qs):
        lines.append(f"{kind}: {KIND_TEXT[kind]}")
        lines.append(f"{'quantity':<{w}}  {'ours':>10}  {'paper':>9}  {'|dev|':>6}  {'unit':<10}  note")
        for q in rows:
            note = q.note if len(q.note) <= width else q.note[: width - 1] + "…"
            lines.append(f"{q.name:<{w}}  {_fmt(q.ours):>10}  {_fmt(q.paper):>9}  {_dev(q):>6}  {q.unit:<10}  {note}")
        lines.append("")
    lines.append(summary_text(summarize(qs)))
    return "\n".join(lines)


def print_table(quantities) -> None:
    """Print :func:`text_table` of ``quantities``."""
    print(text_table(quantities))


def quantity_tables(quantities) -> tuple[Table, ...]:
    """The report tables: one per kind (name, ours, paper, |ours/paper − 1|, unit, note), then the summary."""
    tables = []
    for kind, rows in _by_kind(quantities):
        cells = tuple((q.name, _fmt(q.ours), _fmt(q.paper), _dev(q), q.unit, q.note) for q in rows)
        tables.append(Table(f"{kind.capitalize()} numbers ({len(rows)})",
                            ("quantity", "ours", "paper", "|ours/paper − 1|", "unit", "note"), cells,
                            KIND_TEXT[kind]))
    s = summarize(quantities)
    tables.append(Table("Summary", ("count", "rows"), tuple((k, v) for k, v in s.items()), summary_text(s)))
    return tuple(tables)


# ------------------------------------------------------------------------------------------
# JSON and docs


def case_result(*, case: str, seed: str, quantities, wall_time_s: float, report: str, **extra) -> dict:
    """The JSON document of one case: ``case``, ``seed``, ``wall_time_s``, ``report``, ``summary``
    (:func:`summarize`), ``quantities`` (rows as :meth:`Quantity.to_dict`), then ``extra``."""
    qs = list(quantities)
    for q in qs:
        if not isinstance(q, Quantity):
            raise ParameterError(f"quantities: expected Quantity rows, got {type(q).__name__}")
    return {"case": case, "seed": seed, "wall_time_s": float(wall_time_s), "report": report,
            "summary": summarize(qs), "quantities": [q.to_dict() for q in qs], **extra}


def quantities_from_json(rows) -> list[Quantity]:
    """Rows of a ``results.json`` back as :class:`Quantity` (null ours → nan); checks the schema."""
    out = []
    for i, r in enumerate(rows):
        if not isinstance(r, dict) or set(r) != set(ROW_KEYS):
            raise ParameterError(f"quantities[{i}]: expected the keys {', '.join(ROW_KEYS)}, got "
                                 f"{sorted(r) if isinstance(r, dict) else type(r).__name__}")
        out.append(Quantity(r["name"], math.nan if r["ours"] is None else r["ours"], r["paper"], r["unit"],
                            r["note"], kind=r["kind"]))
    return out


def write_results(out_dir: Path, *, case: str, seed: str, started: float, report: Path, quantities,
                  as_json: bool, **extra) -> dict:
    """Write a case's ``results.json`` into ``out_dir``; print the tables unless ``as_json``.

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
        :func:`case_result`, with ``report`` the file name relative to ``out_dir`` (the folder
        is renamed when the command finishes; ``piezokit reproduce`` prints the final path).
    """
    qs = list(quantities)
    result = case_result(case=case, seed=seed, quantities=qs, wall_time_s=time.perf_counter() - started,
                         report=Path(report).name, **extra)
    (Path(out_dir) / "results.json").write_text(json.dumps(result, indent=2, ensure_ascii=False), encoding="utf-8")
    if not as_json:
        print_table(qs)
    return result


def _md(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_tables(quantities) -> str:
    """The Markdown of ``docs/cases/*.md``: the summary line, then one table per kind."""
    qs = list(quantities)
    parts = [summary_text(summarize(qs)) + "."]
    for kind, rows in _by_kind(qs):
        parts.append(f"\n**{kind.capitalize()}** ({len(rows)}): {KIND_TEXT[kind]}.\n")
        parts.append("| quantity | ours | paper | \\|ours/paper − 1\\| | unit | note |")
        parts.append("|---|---:|---:|---:|---|---|")
        for q in rows:
            parts.append(f"| {_md(q.name)} | {_fmt(q.ours)} | {_fmt(q.paper)} | {_dev(q)} | {_md(q.unit)} | "
                         f"{_md(q.note)} |")
    return "\n".join(parts) + "\n"


#: The markers around the generated tables of a ``docs/cases/*.md`` page.
DOC_BEGIN = "<!-- begin: tables generated by `piezokit reproduce --docs`; edit the code, not these lines -->"
DOC_END = "<!-- end: generated tables -->"


def update_doc(path: Path, result: dict) -> Path:
    """Replace the generated tables of the page ``path`` by those of ``result`` (prose kept).

    Parameters
    ----------
    path : Path
        A ``docs/cases/<case>.md`` page holding :data:`DOC_BEGIN` and :data:`DOC_END` once each.
    result : dict
        A case's JSON document (:func:`case_result`).

    Raises
    ------
    ParameterError
        When the page lacks the markers or the result is not in the common schema.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if text.count(DOC_BEGIN) != 1 or text.count(DOC_END) != 1 or text.index(DOC_BEGIN) > text.index(DOC_END):
        raise ParameterError(f"{path}: expected one '{DOC_BEGIN}' line followed by one '{DOC_END}' line")
    qs = quantities_from_json(result.get("quantities", ()))
    head, rest = text.split(DOC_BEGIN)
    _, tail = rest.split(DOC_END)
    stamp = (f"Case `{result.get('case')}` (seed {result.get('seed')}), one run, "
             f"{result.get('wall_time_s', math.nan):.0f} s wall.\n\n")
    path.write_text(head + DOC_BEGIN + "\n" + stamp + markdown_tables(qs) + DOC_END + tail, encoding="utf-8")
    return path


def total_summary(results) -> dict:
    """:func:`summarize` over the rows of several case documents."""
    return summarize([q for r in results for q in quantities_from_json(r["quantities"])])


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

"""A self-contained HTML report: title, metric tables, figures (PNG files beside it)."""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Table:
    """A table of the report: header row and rows of cells (already formatted or numbers)."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple, ...]
    note: str = ""


@dataclass(frozen=True)
class Figure:
    """A PNG figure of the report (file name relative to the report) with its caption."""

    file: str
    caption: str


@dataclass(frozen=True)
class Report:
    """Content of a report page."""

    title: str
    intro: str = ""
    tables: tuple[Table, ...] = ()
    figures: tuple[Figure, ...] = ()
    sections: tuple[tuple[str, str], ...] = field(default=())  # (heading, paragraph text)


def metric_table(title: str, metrics: dict, info: dict, note: str = "") -> Table:
    """A report table of figures of merit: description, value, unit, and the key as in metrics.json.

    Parameters
    ----------
    title : str
        Table heading.
    metrics : dict
        Name → value, as written to metrics.json.
    info : dict
        Name → (description in words, unit); the unit is "" for pure numbers and labels.
    note : str
        Text under the table.

    Returns
    -------
    Table

    Raises
    ------
    ParameterError
        A metric has no entry in ``info`` (every number a reader sees must say what it is).
    """
    from piezokit.errors import ParameterError

    missing = [k for k in metrics if k not in info]
    if missing:
        raise ParameterError(f"metrics: no description and unit for {', '.join(missing)}")
    rows = tuple((info[k][0], v, info[k][1], k) for k, v in metrics.items())
    return Table(title, ("quantity", "value", "unit", "key in metrics.json"), rows, note)


def _cell(v) -> str:
    """A table cell: numbers right-aligned (4 significant digits), long texts left-aligned."""
    if isinstance(v, float):
        return f"<td>{v:.4g}</td>"
    text = str(v)
    cls = " class='text'" if isinstance(v, str) and len(text) > 40 else ""
    return f"<td{cls}>{html.escape(text)}</td>"


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #3b6ea8;padding-bottom:.3em}
h2{font-size:1.2em;margin-top:1.6em;color:#3b6ea8}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.3em .7em;text-align:right}
th{background:#eef3f9} td:first-child,th:first-child,td.text{text-align:left}
figure{margin:1.2em 0} figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#555} .note{font-size:.9em;color:#555}
"""


def write_html(report: Report, path: str | Path) -> Path:
    """Write ``report`` as one HTML file at ``path`` (figures are referenced, not embedded)."""
    path = Path(path)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(report.title)}</title>",
             f"<style>{_CSS}</style></head><body><h1>{html.escape(report.title)}</h1>"]
    if report.intro:
        parts.append(f"<p>{html.escape(report.intro)}</p>")
    for t in report.tables:
        parts.append(f"<h2>{html.escape(t.title)}</h2><table><tr>")
        parts.extend(f"<th>{html.escape(h)}</th>" for h in t.header)
        parts.append("</tr>")
        for r in t.rows:
            parts.append("<tr>" + "".join(_cell(c) for c in r) + "</tr>")
        parts.append("</table>")
        if t.note:
            parts.append(f"<p class='note'>{html.escape(t.note)}</p>")
    for heading, text in report.sections:
        parts.append(f"<h2>{html.escape(heading)}</h2><p>{html.escape(text)}</p>")
    for f in report.figures:
        parts.append(f"<figure><img src='{html.escape(f.file)}' alt='{html.escape(f.caption)}'>"
                     f"<figcaption>{html.escape(f.caption)}</figcaption></figure>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path

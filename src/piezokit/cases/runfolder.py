"""The run folder every scenario writes: metrics.json, signals.h5, figures, report.html."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from piezokit.report.html import Report, write_html
from piezokit.sim.result import SimulationResult


@dataclass(frozen=True)
class RunSummary:
    """What a scenario run produced.

    Attributes
    ----------
    metrics : dict
        Flat name → number (or string) of the figures of merit, as in metrics.json.
    out_dir : Path
        The run folder.
    files : tuple of Path
        Every file written.
    """

    metrics: dict
    out_dir: Path
    files: tuple[Path, ...]


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if hasattr(v, "item"):
        return v.item()
    return v


def write_run_folder(out_dir: Path, metrics: dict, result: SimulationResult, report: Report,
                     extra_files: tuple[Path, ...] = ()) -> RunSummary:
    """Write metrics.json, signals.h5 and report.html into ``out_dir`` (figures already there)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    m = out_dir / "metrics.json"
    m.write_text(json.dumps(_clean(metrics), indent=2) + "\n")
    h = result.save(out_dir / "signals.h5")
    r = write_html(report, out_dir / "report.html")
    figs = tuple(out_dir / f.file for f in report.figures)
    return RunSummary(metrics=metrics, out_dir=out_dir, files=(m, h, r) + figs + tuple(extra_files))

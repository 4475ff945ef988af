"""``piezokit reproduce CASE``: run a case study end to end and print ours beside the paper's.

Each case module listed in :data:`CASES` exposes
``reproduce(out_dir: Path, *, as_json: bool) -> dict`` which runs the case, writes its report
into ``out_dir`` and returns the JSON-ready result (printed with ``--json``; otherwise the case
prints its own tables). The command gives the case a temporary folder beside ``--out`` and
renames it to ``--out`` only when the case has finished, so an interrupted run leaves no
report that looks complete; the result's ``report`` entry names the final ``report.html``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from piezokit.cli._common import fail, one_line_errors, print_json

#: case name -> module with ``reproduce(out_dir, *, as_json)``.
CASES = {
    "stm": "piezokit.cases.stm.reproduce",
    "cantilever": "piezokit.cases.cantilever.reproduce",
    "stick-slip": "piezokit.cases.stick_slip.reproduce",
    "afm": "piezokit.cases.afm.reproduce",
}


def register(app: typer.Typer) -> None:
    """Add the ``reproduce`` command to ``app``."""

    @app.command("reproduce")
    @one_line_errors
    def reproduce_cmd(
        case: str = typer.Argument(..., help=f"Case study: {', '.join(CASES)}."),
        as_json: bool = typer.Option(False, "--json", help="Print the results as JSON."),
        out: Optional[Path] = typer.Option(None, "--out", help="Report folder (default: runs/reproduce-<case>); "
                                           "an existing non-empty folder is refused unless --overwrite."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing report folder as a "
                                       "whole (only when the new one is complete)."),
    ) -> None:
        """Reproduce a seed paper's case study; write its report and print ours beside the paper's."""
        import importlib
        import time

        from piezokit.cases.runfolder import staged_folder

        t0 = time.perf_counter()
        if case not in CASES:
            fail(f"unknown case {case!r}; cases: {', '.join(CASES)}")
        try:
            mod = importlib.import_module(CASES[case])
        except ModuleNotFoundError as exc:
            fail(f"case {case!r} is not available in this version ({exc.name} missing)")
        target = out or Path("runs") / f"reproduce-{case}"
        # checked (and the temporary folder created) before the case starts
        with staged_folder(target, overwrite=overwrite) as st:
            result = mod.reproduce(st.path, as_json=as_json)
        report = target / "report.html"
        if isinstance(result, dict) and "report" in result:
            result["report"] = str(report)
        if as_json:
            print_json(result)
        else:
            typer.echo(f"report: {report}   ({time.perf_counter() - t0:.1f} s)")

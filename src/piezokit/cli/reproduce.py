"""``piezokit reproduce CASE``: run a case study end to end and print ours beside the paper's.

Each case module listed in :data:`CASES` exposes
``reproduce(out_dir: Path, *, as_json: bool) -> dict`` which runs the case, writes its report
into ``out_dir`` and returns its result in the common schema of
:func:`piezokit.cases.results.case_result` (rows ``name, ours, paper, unit, kind, note``). The
command gives the case a temporary folder beside ``--out`` and renames it to ``--out`` only when
the case has finished, so an interrupted run leaves no report that looks complete; the result's
``report`` entry names the final ``report.html``.

``piezokit reproduce all`` runs the four cases one after the other, each into
``--out/<case>``, and prints one document: ``cases`` (the four results) and ``summary`` (the
row counts over all of them). ``--docs DIR`` rewrites the generated tables of
``DIR/<case>.md`` (``docs/cases``) from the results, keeping the prose.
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
#: The name that runs every case.
ALL = "all"


def doc_page(docs: Path, case: str) -> Path:
    """The page of ``case`` in the docs folder ``docs`` (``stick-slip`` → ``stick_slip.md``)."""
    return Path(docs) / f"{case.replace('-', '_')}.md"


def _run_case(case: str, target: Path, *, overwrite: bool, as_json: bool) -> dict:
    import importlib

    from piezokit.cases.runfolder import staged_folder

    try:
        mod = importlib.import_module(CASES[case])
    except ModuleNotFoundError as exc:
        fail(f"case {case!r} is not available in this version ({exc.name} missing)")
    # checked (and the temporary folder created) before the case starts
    with staged_folder(target, overwrite=overwrite) as st:
        result = mod.reproduce(st.path, as_json=as_json)
    if isinstance(result, dict) and "report" in result:
        result["report"] = str(target / "report.html")
    return result


def register(app: typer.Typer) -> None:
    """Add the ``reproduce`` command to ``app``."""

    @app.command("reproduce")
    @one_line_errors
    def reproduce_cmd(
        case: str = typer.Argument(..., help=f"Case study: {', '.join(CASES)}, or {ALL} for the four."),
        as_json: bool = typer.Option(False, "--json", help="Print the results as JSON."),
        out: Optional[Path] = typer.Option(None, "--out", help="Report folder (default: runs/reproduce-<case>; "
                                           "with 'all', one sub-folder per case); an existing non-empty folder "
                                           "is refused unless --overwrite."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing report folder as a "
                                       "whole (only when the new one is complete)."),
        docs: Optional[Path] = typer.Option(None, "--docs", help="Docs folder (docs/cases) whose <case>.md "
                                            "tables are regenerated from the results (prose kept)."),
    ) -> None:
        """Reproduce a seed paper's case study; write its report and print ours beside the paper's."""
        import time

        from piezokit.cases.results import summary_text, total_summary, update_doc

        t0 = time.perf_counter()
        if case != ALL and case not in CASES:
            fail(f"unknown case {case!r}; cases: {', '.join(CASES)}, {ALL}")
        names = list(CASES) if case == ALL else [case]
        if docs is not None:
            for name in names:
                page = doc_page(docs, name)
                if not page.is_file():
                    fail(f"--docs: {page} is not a file")
        target = out or Path("runs") / f"reproduce-{case}"
        if case == ALL and target.exists() and not target.is_dir():
            fail(f"--out: {target} is a file, expected a folder")
        if case == ALL:
            from piezokit.cases.runfolder import check_out_dir

            for name in names:     # every case folder checked before the first case runs
                check_out_dir(target / name, overwrite=overwrite, name=f"--out ({name})")
            target.mkdir(parents=True, exist_ok=True)
        results = []
        for name in names:
            where = target / name if case == ALL else target
            results.append(_run_case(name, where, overwrite=overwrite, as_json=as_json))
            if not as_json:
                typer.echo(f"report: {where / 'report.html'}   ({time.perf_counter() - t0:.1f} s)")
        if docs is not None:
            for name, result in zip(names, results):
                update_doc(doc_page(docs, name), result)
        if case == ALL:
            summary = total_summary(results)
            if as_json:
                print_json({"cases": results, "summary": summary, "wall_time_s": time.perf_counter() - t0})
            else:
                typer.echo(f"all cases: {summary_text(summary)}")
        elif as_json:
            print_json(results[0])

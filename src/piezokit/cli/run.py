"""``piezokit run`` and ``piezokit scenarios``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from piezokit.cli._common import one_line_errors


def register(app: typer.Typer) -> None:
    """Add the ``run`` and ``scenarios`` commands to ``app``."""

    @app.command("run")
    @one_line_errors
    def run_cmd(
        scenario: Optional[str] = typer.Argument(None, help="Built-in scenario name or path of a .toml file "
                                                 "(default: the built-in default scenario)."),
        out: Optional[Path] = typer.Option(None, "--out", help="Run folder (default: runs/<scenario>); "
                                           "an existing non-empty folder is refused unless --overwrite."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing run folder as a whole "
                                       "(only when the new one is complete)."),
    ) -> None:
        """Simulate a scenario; write metrics.json, timing.json, figures (PNG), report.html and signals.h5.

        The folder is written beside the target under a temporary name and renamed at the end, so
        an interrupted or failed run leaves no folder that looks complete.
        """
        import importlib
        import time

        from rich.console import Console
        from rich.table import Table

        from piezokit import scenarios
        from piezokit.cases.runfolder import staged_folder

        t0 = time.perf_counter()
        name = scenario or scenarios.DEFAULT
        label, sc = scenarios.load(name)
        mod = importlib.import_module(scenarios.MODELS[_model_of(name)])
        target = out or Path("runs") / Path(label).stem
        # checked (and the temporary folder created) before the simulation starts
        with staged_folder(target, overwrite=overwrite) as st:
            summary = mod.run(sc, st.path)
        summary = summary.moved_to(target)
        con = Console()
        con.print(f"[bold]{label}[/bold]: {getattr(sc, 'title', '')}")
        info = getattr(mod, "METRICS", {})
        tab = Table()
        tab.add_column("metric")
        tab.add_column("value", justify="right")
        tab.add_column("unit")
        for k, v in summary.metrics.items():
            tab.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v), info.get(k, ("", ""))[1])
        con.print(tab)
        con.print(f"run folder: {summary.out_dir}  (report: {summary.out_dir / 'report.html'}); "
                  f"{time.perf_counter() - t0:.1f} s")

    @app.command("scenarios")
    def scenarios_cmd() -> None:
        """List the built-in scenarios."""
        from piezokit import scenarios

        for n in scenarios.builtin_names():
            mark = " (default)" if n == scenarios.DEFAULT else ""
            typer.echo(f"{n}{mark}")


def _model_of(name: str) -> str:
    from piezokit import scenarios

    _, data = scenarios._read(name)
    return data["model"]

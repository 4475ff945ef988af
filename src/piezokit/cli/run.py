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
        out: Optional[Path] = typer.Option(None, "--out", help="Run folder (default: runs/<scenario>)."),
    ) -> None:
        """Simulate a scenario; write metrics.json, figures (PNG), report.html and signals.h5."""
        import importlib
        import time

        from rich.console import Console
        from rich.table import Table

        from piezokit import scenarios

        t0 = time.perf_counter()
        name = scenario or scenarios.DEFAULT
        label, sc = scenarios.load(name)
        mod = importlib.import_module(scenarios.MODELS[_model_of(name)])
        out_dir = out or Path("runs") / Path(label).stem
        summary = mod.run(sc, out_dir)
        con = Console()
        con.print(f"[bold]{label}[/bold]: {getattr(sc, 'title', '')}")
        tab = Table()
        tab.add_column("metric")
        tab.add_column("value", justify="right")
        for k, v in summary.metrics.items():
            tab.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v))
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

"""``piezokit sweep``: Monte Carlo robustness sweeps (see ``docs/sweep.md``)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from piezokit.cli._common import one_line_errors


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""

    @app.command("sweep")
    @one_line_errors
    def sweep_cmd(
        file: Path = typer.Argument(..., help="Sweep file (.toml): scenario, varied parameters, metrics."),
        samples: Optional[int] = typer.Option(None, "--samples", help="Number of samples (default: the file's)."),
        workers: int = typer.Option(1, "--workers", help="Worker processes (loky), or LocalCluster workers."),
        backend: str = typer.Option("loky", "--backend", help="loky (local processes) or dask."),
        address: Optional[str] = typer.Option(None, "--address", help="Dask scheduler address "
                                              "(tcp://host:8786); without it --backend dask starts a "
                                              "LocalCluster."),
        out: Optional[Path] = typer.Option(None, "--out", help="Sweep folder (default: runs/sweep-<file stem>)."),
        resume: bool = typer.Option(False, "--resume", help="Continue the sweep in --out: run only the "
                                    "missing samples."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing sweep folder."),
        report: bool = typer.Option(True, "--report/--no-report", help="Write report.html (and re-run "
                                    "the worst sample) when the sweep is complete."),
        progress: bool = typer.Option(True, "--progress/--no-progress", help="Progress bar with ETA."),
    ) -> None:
        """Run a scenario over sampled parameters; rows go to OUT/results/*.parquet as they finish.

        A failed or diverging sample is a row with its reason. Ctrl-C keeps every finished row;
        --resume then runs the missing ones only.
        """
        from rich.console import Console
        from rich.table import Table

        from piezokit import sweep as SW
        from piezokit.sweep.report import pass_fractions, summarize, write_report
        from piezokit.sweep.store import ResultStore, schema, to_columns

        spec = SW.load(file)
        if samples is not None:
            spec = spec.with_samples(samples)
        target = out or Path("runs") / f"sweep-{file.stem}"
        o = SW.run_sweep(spec, target, workers=workers, backend=backend, address=address, resume=resume,
                         overwrite=overwrite, progress=progress)
        con = Console()
        con.print(f"{o.rows} rows ({o.new_rows} new, {o.failed} failed) in {o.out_dir}/results; "
                  f"{o.wall_s:.1f} s")
        plan = SW.prepare(spec)
        tbl = ResultStore(o.out_dir, schema(spec.param_paths(), spec.metrics)).read()
        cols = to_columns(tbl)
        tab = Table()
        for c in ("metric", "variant", "ok", "failed", "p50", "p95", "worst"):
            tab.add_column(c, justify="left" if c in ("metric", "variant") else "right")
        for s in summarize(cols, spec.metrics, list(spec.variants), plan.adapter.lower_is_worse):
            tab.add_row(s.metric, s.variant, str(s.ok), str(s.failed), f"{s.percentiles[1]:.4g}",
                        f"{s.percentiles[2]:.4g}", f"{s.worst:.4g}")
        con.print(tab)
        if spec.limits:
            crit = " and ".join(lim.text() for lim in spec.limits)
            for v, f in pass_fractions(cols, spec.limits, list(spec.variants)).items():
                con.print(f"{v}: {f * 100:.1f} % of the samples with {crit}")
        if report and o.complete:
            rep = write_report(plan, tbl, o.out_dir)
            con.print(f"report: {rep}")
        elif not o.complete:
            con.print("sweep incomplete: rerun with --resume")

"""``piezokit fit`` and ``piezokit compensate``: hysteresis identification from measured data.

The model kinds, their fits, default sizes and compensators come from
:data:`piezokit.hysteresis.registry.OPERATORS`. ``fit`` writes files only into ``--out``:
without it, it prints the metrics and writes nothing.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from piezokit.cli import _record as R
from piezokit.cli._common import fail, one_line_errors, print_json

#: Points drawn per curve in the fit figure (longer records are decimated for drawing only).
PLOT_POINTS = 20_000

#: Kinds named in ``fit --help``: the registry's kinds with a fit (a test keeps them equal;
#: the registry itself is imported only when a command runs, since importing the models
#: imports numba and ``piezokit --help`` must answer at once).
FIT_KINDS_HELP = "pi, mpi, bouc_wen, preisach, creep, rdpi_inverse"

#: How a column is named on the command line (see piezokit.io.data).
COLUMN_HELP = ("A name (CSV header, HDF5 dataset, TDMS channel) or a 0-based index: 0 is the first column; "
               "a headerless CSV needs indices.")

# The record options shared by fit, compensate and validate (one definition each).
TIME_COL = typer.Option("time", "--time-col", help=f"Time column ('' if none). {COLUMN_HELP}")
INPUT_COL = typer.Option("input", "--input-col", help=f"Input column. {COLUMN_HELP}")
OUTPUT_COL = typer.Option("output", "--output-col", help=f"Output column. {COLUMN_HELP}")
TIME_UNIT = typer.Option("s", "--time-unit", help="Unit of the time column.")
INPUT_UNIT = typer.Option("V", "--input-unit", help="Unit of the input column ('1' keeps numbers).")
OUTPUT_UNIT = typer.Option("um", "--output-unit", help="Unit of the output column ('1' keeps numbers).")


def fit_figure(result, direction: str, input_unit: str, output_unit: str, dt):
    """Measured and model loop, and the error over time, in the units of the command line.

    Parameters
    ----------
    result : FitResult
        The fit (samples in canonical units).
    direction : str
        ``"forward"`` or ``"inverse"`` (the registry's direction of the model kind).
    input_unit, output_unit : str
        Units given on the command line; the axes show values in them.
    dt : float or None
        Sample period (s) for the error's time axis; None plots against the sample index.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    (ul, uf), (yl, yf) = R.display_unit(input_unit, "input"), R.display_unit(output_unit, "output")
    # the fit's "input" is what the model reads: the record's output for an inverse model
    (xl, xf, xn), (ml, mf, mn) = (((ul, uf, "input"), (yl, yf, "output")) if direction == "forward"
                                  else ((yl, yf, "output"), (ul, uf, "input")))
    step = max(1, result.measured.shape[0] // PLOT_POINTS)
    x = result.input[::step] / xf
    meas, pred = result.measured[::step] / mf, result.predicted[::step] / mf
    fig = Figure(figsize=(10, 4), dpi=120)
    FigureCanvasAgg(fig)
    a, b = fig.subplots(1, 2)
    a.plot(x, meas, ".", ms=1.5, label="measured")
    a.plot(x, pred, "-", lw=0.8, label="model")
    a.set_xlabel(f"{xn} ({xl})" if xl else xn)
    a.set_ylabel(f"{mn} ({ml})" if ml else mn)
    a.set_title(f"{result.kind}: RMS {result.rms_pct:.3g} %, max {result.max_pct:.3g} % of range")
    a.legend()
    idx = np.arange(0, result.measured.shape[0], step)
    if dt is not None:
        b.plot(idx * dt, pred - meas, lw=0.6, label="model minus measured")
        b.set_xlabel("time from the first fitted sample (s)")
    else:
        b.plot(idx, pred - meas, lw=0.6, label="model minus measured")
        b.set_xlabel("sample")
    b.set_ylabel(f"error ({ml})" if ml else "error")
    b.set_title("model error")
    b.legend()
    fig.tight_layout()
    return fig


def _check_out(out: Optional[Path]) -> None:
    """Refuse an ``--out`` that cannot become a folder, before the work starts (nothing created)."""
    if out is None:
        return
    if out.exists():
        if not out.is_dir():
            fail(f"--out: {out} is a file, expected a folder")
        if not os.access(out, os.W_OK):
            fail(f"--out: the folder {out} is not writable")
        return
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        fail(f"--out: {out} is inside the file {parent}, expected a folder")
    if not os.access(parent, os.W_OK):
        fail(f"--out: cannot create {out}, the folder {parent} is not writable")


def _make_out(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"--out: cannot create the folder {out} ({exc.strerror or exc})")
    return out


def register(app: typer.Typer) -> None:
    """Add the ``fit`` and ``compensate`` commands to ``app``."""

    @app.command("fit")
    @one_line_errors
    def fit(
        model: str = typer.Argument(..., help=f"Model to fit: {FIT_KINDS_HELP}."),
        data: Path = typer.Option(..., "--data", help="CSV, HDF5 or TDMS record."),
        time_col: str = TIME_COL,
        input_col: str = INPUT_COL,
        output_col: str = OUTPUT_COL,
        time_unit: str = TIME_UNIT,
        input_unit: str = INPUT_UNIT,
        output_unit: str = OUTPUT_UNIT,
        n: int = typer.Option(0, "--n", help="Operators (plays, Preisach levels, creep lags); 0 = model default."),
        window: Optional[str] = typer.Option(None, "--window", help="Fit only T0:T1 (seconds)."),
        warmup: str = typer.Option("auto", "--warmup",
                                   help="Warm-up left out of the cost: 'auto' (first input cycle) or seconds."),
        skip: Optional[int] = typer.Option(None, "--skip", help="Warm-up in samples instead of --warmup."),
        as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON."),
        out: Optional[Path] = typer.Option(None, "--out",
                                           help="Folder for the model JSON and the figure (none: no files)."),
    ) -> None:
        """Fit MODEL to a measured record; print metrics; with --out, save the model JSON and a figure."""
        from piezokit.hysteresis.registry import OPERATORS, fittable

        kinds = fittable()
        if model not in kinds:
            fail(f"unknown model {model!r}; expected one of {', '.join(kinds)}")
        if n < 0:
            fail(f"--n: expected 0 (model default) or a positive count, got {n}")
        entry = OPERATORS[model]
        _check_out(out)
        t_start = time.perf_counter()
        d = R.load_record(data, time_col, input_col, output_col, time_unit, input_unit, output_unit)
        stages = R.Stages(f"fit {model}", d.input.shape[0], t_start)
        stages(f"loaded {d.input.shape[0]:,} samples from {data}")
        prep = R.prepare(d, window, warmup, skip, entry.uses_warmup)
        rec = prep.record
        if entry.needs_time and rec.time is None:
            fail(f"{model}: the record needs a time column (--time-col)")
        del d
        sizes = ", ".join(f"{k} = {v}" for k, v in entry.default_sizes(n).items())
        stages(f"fitting {model}{' (' + sizes + ')' if sizes else ''} "
               f"on {rec.input.shape[0] - prep.warmup:,} samples after a {prep.warmup}-sample warm-up")
        with stages.heartbeat(f"fitting {model}"):
            res = entry.fit(rec, entry.default_sizes(n), prep.warmup)
        stages(f"fitted: RMS {res.rms_pct:.4g} %")
        summary = res.to_dict()
        summary.update(window_s=list(prep.window) if prep.window else None, warmup=prep.warmup_dict(),
                       record_start=prep.start.to_dict(), input_unit=input_unit, output_unit=output_unit,
                       model_file=None, figure=None)
        if out is not None:
            from piezokit.hysteresis.serialize import save_model

            mpath = save_model(_make_out(out) / f"{model}.json", res.model, res.offset)
            fpath = out / f"{model}_fit.png"
            stages(f"drawing {fpath}")
            fit_figure(res, entry.direction, input_unit, output_unit,
                       rec.dt if rec.time is not None else None).savefig(fpath)
            summary.update(model_file=str(mpath), figure=str(fpath))
        stages("done")
        if as_json:
            print_json(summary)
            return
        typer.echo(f"{model}: RMS {res.rms_pct:.4g} %  max {res.max_pct:.4g} %  of output p-p; "
                   f"measured hysteresis {R.fmt_pct(res.hysteresis_pct)} %  ({res.elapsed:.2f} s)")
        for line in prep.notes():
            typer.echo(line)
        if out is None:
            typer.echo("no files written (give --out DIR to save the model JSON and the figure)")
        else:
            typer.echo(f"model: {summary['model_file']}  figure: {summary['figure']}")

    @app.command("compensate")
    @one_line_errors
    def compensate(
        model_json: Path = typer.Argument(..., help="Model JSON written by 'piezokit fit'."),
        data: Path = typer.Option(..., "--data", help="Measured record of the plant."),
        time_col: str = TIME_COL,
        input_col: str = INPUT_COL,
        output_col: str = OUTPUT_COL,
        time_unit: str = TIME_UNIT,
        input_unit: str = INPUT_UNIT,
        output_unit: str = OUTPUT_UNIT,
        window: Optional[str] = typer.Option(None, "--window", help="Use only T0:T1 (seconds)."),
        warmup: str = typer.Option("auto", "--warmup",
                                   help="Warm-up left out of the ratios: 'auto' (first input cycle) or seconds."),
        skip: Optional[int] = typer.Option(None, "--skip", help="Warm-up in samples instead of --warmup."),
        as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    ) -> None:
        """Residual hysteresis ratio of the plant with the model's inverse/compensator in series.

        With an exact inverse (PI, MPI) or the eq 16 compensator (Bouc-Wen) in series, the
        reference that makes the compensator output the recorded input u is r = model(u), so
        the compensated relation is r -> y and its h/H is the residual. For the seed 004
        direct-inverse model the compensator maps y to û and the residual is h/H of û -> u.
        The model runs over the whole (windowed) record; the warm-up is left out of both ratios.
        """
        from piezokit.hysteresis import metrics
        from piezokit.hysteresis.registry import OPERATORS, entry_of
        from piezokit.hysteresis.serialize import load_model

        mdl, offset = load_model(model_json)
        entry = entry_of(mdl)
        if entry.compensated is None:
            with_comp = [k for k, e in OPERATORS.items() if e.compensated is not None]
            fail(f"compensate: model kind {entry.kind!r} has no inverse or compensator "
                 f"(kinds with one: {', '.join(with_comp)})")
        d = R.load_record(data, time_col, input_col, output_col, time_unit, input_unit, output_unit)
        prep = R.prepare(d, window, warmup, skip, entry.uses_warmup)
        rec, k = prep.record, prep.warmup
        if entry.needs_time and rec.time is None:
            fail(f"{entry.kind}: the record needs a time column (--time-col)")
        dt = rec.dt if rec.time is not None else 1.0
        x, z = entry.compensated(mdl, offset, rec.input, rec.output, dt)
        before = 100.0 * metrics.hysteresis_ratio(rec.input[k:], rec.output[k:])
        after = 100.0 * metrics.hysteresis_ratio(x[k:], z[k:])
        result = {"model": entry.kind, "hysteresis_pct": before, "residual_hysteresis_pct": after,
                  "n_samples": int(rec.input.shape[0] - k), "window_s": list(prep.window) if prep.window else None,
                  "warmup": prep.warmup_dict(), "record_start": prep.start.to_dict()}
        if as_json:
            print_json(result)
            return
        typer.echo(f"{entry.kind}: hysteresis {before:.4g} % without compensation, {after:.4g} % with it in series")
        for line in prep.notes():
            typer.echo(line)

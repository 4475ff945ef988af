"""``piezokit validate``: predict a record with a saved model (fit on one record, validate on another)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from piezokit.cli import _record as R
from piezokit.cli._common import fail, one_line_errors, print_json
from piezokit.cli.fit import (INPUT_COL, INPUT_UNIT, OUTPUT_COL, OUTPUT_UNIT, TIME_COL,
                              TIME_UNIT)


def register(app: typer.Typer) -> None:
    """Add the ``validate`` command to ``app``."""

    @app.command("validate")
    @one_line_errors
    def validate(
        model_json: Path = typer.Argument(..., help="Model JSON written by 'piezokit fit'."),
        data: Path = typer.Option(..., "--data", help="CSV, HDF5 or TDMS record to predict."),
        time_col: str = TIME_COL,
        input_col: str = INPUT_COL,
        output_col: str = OUTPUT_COL,
        time_unit: str = TIME_UNIT,
        input_unit: str = INPUT_UNIT,
        output_unit: str = OUTPUT_UNIT,
        window: Optional[str] = typer.Option(None, "--window", help="Predict only T0:T1 (seconds)."),
        warmup: str = typer.Option("auto", "--warmup",
                                   help="Warm-up left out of the metrics: 'auto' (first input cycle) or seconds."),
        skip: Optional[int] = typer.Option(None, "--skip", help="Warm-up in samples instead of --warmup."),
        as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON."),
    ) -> None:
        """Predict a record with a saved model; print RMS and max error in % of the range, as fit does.

        The model runs from its initial memory over the whole (windowed) record; the warm-up
        is left out of the metrics. An inverse model (``rdpi_inverse``, ``mpi_inverse``, the
        Bouc-Wen compensator) predicts the record's input from its output.
        """
        import numpy as np

        from piezokit.hysteresis.metrics import error_metrics
        from piezokit.hysteresis.registry import entry_of
        from piezokit.hysteresis.serialize import load_model

        mdl, offset = load_model(model_json)
        entry = entry_of(mdl)
        d = R.load_record(data, time_col, input_col, output_col, time_unit, input_unit, output_unit)
        prep = R.prepare(d, window, warmup, skip, entry.uses_warmup)
        rec, k = prep.record, prep.warmup
        if entry.needs_time and rec.time is None:
            fail(f"{entry.kind}: the record needs a time column (--time-col)")
        x, target = entry.signals(rec.input, rec.output, rec.time)
        dt = rec.dt if rec.time is not None else 1.0
        pred = entry.predict(mdl, x, dt) + offset
        if target.shape[0] - k < 2:
            fail(f"--warmup: the warm-up leaves {target.shape[0] - k} samples to compare, at least 2 are needed")
        if not np.all(np.isfinite(pred)):
            fail(f"{model_json}: the model's prediction of this record is not finite (overflow); "
                 "check the record's units (--input-unit/--output-unit)")
        rms_pct, max_pct = error_metrics(target[k:], pred[k:])
        err = pred[k:] - target[k:]
        scale = float(np.max(np.abs(err))) or 1.0
        rms = scale * float(np.sqrt(np.mean((err / scale) ** 2)))
        result = {"model": entry.kind, "rms_pct": rms_pct, "max_pct": max_pct,
                  "rms": rms, "n_samples": int(target.shape[0] - k),
                  "predicts": "input" if entry.direction == "inverse" else "output",
                  "window_s": list(prep.window) if prep.window else None, "warmup": prep.warmup_dict(),
                  "record_start": prep.start.to_dict(), "model_file": str(model_json), "data": str(data)}
        if as_json:
            print_json(result)
            return
        typer.echo(f"{entry.kind} on {data}: RMS {rms_pct:.4g} %  max {max_pct:.4g} %  of "
                   f"{result['predicts']} p-p ({result['n_samples']} samples)")
        for line in prep.notes():
            typer.echo(line)

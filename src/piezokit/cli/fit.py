"""``piezokit fit`` and ``piezokit compensate``: hysteresis identification from measured data."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from piezokit.cli._common import fail, one_line_errors, print_json

MODELS = ("pi", "mpi", "bouc_wen", "preisach", "creep", "rdpi_inverse")

#: How a column is named on the command line (see piezokit.io.data).
COLUMN_HELP = ("A name (CSV header, HDF5 dataset, TDMS channel) or a 0-based index: 0 is the first column; "
               "a headerless CSV needs indices.")


def _load(data: Path, time_col, input_col, output_col, time_unit, input_unit, output_unit):
    from piezokit.io.data import load_data

    return load_data(data, time_col=time_col or None, input_col=input_col, output_col=output_col,
                     time_unit=time_unit, input_unit=input_unit, output_unit=output_unit)


def _figure(result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = result.input
    a.plot(x, result.measured, ".", ms=1.5, label="measured")
    a.plot(x, result.predicted, "-", lw=0.8, label="model")
    a.set_xlabel("input")
    a.set_ylabel("output")
    a.set_title(f"{result.kind}: RMS {result.rms_pct:.3g} %, max {result.max_pct:.3g} %")
    a.legend()
    b.plot(result.predicted - result.measured, lw=0.6)
    b.set_xlabel("sample")
    b.set_ylabel("model - measured")
    b.set_title("error")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def register(app: typer.Typer) -> None:
    """Add the ``fit`` and ``compensate`` commands to ``app``."""

    @app.command("fit")
    @one_line_errors
    def fit(
        model: str = typer.Argument(..., help=f"Model to fit: {', '.join(MODELS)}."),
        data: Path = typer.Option(..., "--data", help="CSV, HDF5 or TDMS record."),
        time_col: str = typer.Option("time", "--time-col", help=f"Time column ('' if none). {COLUMN_HELP}"),
        input_col: str = typer.Option("input", "--input-col", help=f"Input column. {COLUMN_HELP}"),
        output_col: str = typer.Option("output", "--output-col", help=f"Output column. {COLUMN_HELP}"),
        time_unit: str = typer.Option("s", help="Unit of the time column."),
        input_unit: str = typer.Option("V", help="Unit of the input column ('1' keeps numbers)."),
        output_unit: str = typer.Option("um", help="Unit of the output column ('1' keeps numbers)."),
        n: int = typer.Option(0, "--n", help="Operators (plays, Preisach levels, creep lags); 0 = model default."),
        skip: int = typer.Option(0, help="Leading samples simulated but left out of the cost."),
        as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON."),
        out: Path = typer.Option(Path("."), "--out", help="Directory for the model JSON and the figure."),
    ) -> None:
        """Fit MODEL to a measured record; print metrics, save the model JSON and a figure."""
        if model not in MODELS:
            fail(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
        d = _load(data, time_col, input_col, output_col, time_unit, input_unit, output_unit)
        from piezokit.hysteresis.serialize import save_model
        from piezokit.ident import hysteresis as H

        kw = {"skip": skip}
        if model == "pi":
            res = H.fit_pi(d.input, d.output, n=n or 15, **kw)
        elif model == "mpi":
            res = H.fit_mpi(d.input, d.output, n=n or 16, m=n or 16, **kw)
        elif model == "bouc_wen":
            res = H.fit_bouc_wen(d.input, d.output, **kw)
        elif model == "preisach":
            from piezokit.ident.preisach import fit_preisach

            res = fit_preisach(d.input, d.output, levels=n or 10, **kw)
        elif model == "creep":
            if d.time is None:
                fail("creep: the record needs a time column (--time-col)")
            res = H.fit_creep(d.time, d.input, d.output, n_tau=n or 6)
        else:
            from piezokit.ident.hyst_rdpi import fit_rdpi_inverse

            dt = d.dt
            res = fit_rdpi_inverse(d.input, d.output, dt, d.input, d.output, dt, n=n or 10, **kw)
        out.mkdir(parents=True, exist_ok=True)
        mpath = save_model(out / f"{model}.json", res.model, res.offset)
        fpath = out / f"{model}_fit.png"
        _figure(res, fpath)
        summary = res.to_dict()
        summary["model_file"] = str(mpath)
        summary["figure"] = str(fpath)
        if as_json:
            print_json(summary)
        else:
            typer.echo(f"{model}: RMS {res.rms_pct:.4g} %  max {res.max_pct:.4g} %  of output p-p; "
                       f"measured hysteresis {res.hysteresis_pct:.4g} %  ({res.elapsed:.2f} s)")
            typer.echo(f"model: {mpath}  figure: {fpath}")

    @app.command("compensate")
    @one_line_errors
    def compensate(
        model_json: Path = typer.Argument(..., help="Model JSON written by 'piezokit fit'."),
        data: Path = typer.Option(..., "--data", help="Measured record of the plant."),
        time_col: str = typer.Option("time", "--time-col", help=f"Time column ('' if none). {COLUMN_HELP}"),
        input_col: str = typer.Option("input", "--input-col", help=f"Input column. {COLUMN_HELP}"),
        output_col: str = typer.Option("output", "--output-col", help=f"Output column. {COLUMN_HELP}"),
        time_unit: str = typer.Option("s"),
        input_unit: str = typer.Option("V"),
        output_unit: str = typer.Option("um"),
        as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    ) -> None:
        """Residual hysteresis ratio of the plant with the model's inverse/compensator in series.

        With an exact inverse (PI, MPI) or the eq 16 compensator (Bouc-Wen) in series, the
        reference that makes the compensator output the recorded input u is r = model(u), so
        the compensated relation is r -> y and its h/H is the residual. For the seed 004
        direct-inverse model the compensator maps y to û and the residual is h/H of û -> u.
        """
        from piezokit.hysteresis import metrics
        from piezokit.hysteresis.serialize import load_model

        mdl, offset = load_model(model_json)
        d = _load(data, time_col, input_col, output_col, time_unit, input_unit, output_unit)
        kind = mdl.to_dict()["kind"]
        before = 100.0 * metrics.hysteresis_ratio(d.input, d.output)
        if kind == "rdpi_inverse":
            from piezokit.hysteresis.rate_dependent_pi import simulate

            uhat = simulate(mdl, d.output, d.dt).output
            after = 100.0 * metrics.hysteresis_ratio(uhat, d.input)
        else:
            ref = _model_output(kind, mdl, d) + offset
            after = 100.0 * metrics.hysteresis_ratio(ref, d.output)
        result = {"model": kind, "hysteresis_pct": before, "residual_hysteresis_pct": after,
                  "n_samples": int(d.input.shape[0])}
        if as_json:
            print_json(result)
        else:
            typer.echo(f"{kind}: hysteresis {before:.4g} % without compensation, {after:.4g} % with it in series")


def _model_output(kind, mdl, d):
    from piezokit import hysteresis as H

    if kind == "pi":
        return H.simulate_pi(mdl, d.input).output
    if kind in ("mpi",):
        return H.simulate_mpi(mdl, d.input).output
    if kind == "bouc_wen":
        return H.simulate_bouc_wen(mdl, d.input).output
    if kind == "bouc_wen_compensator":
        return H.simulate_bouc_wen(mdl.params, d.input).output
    fail(f"compensate: model kind {kind!r} has no inverse or compensator")

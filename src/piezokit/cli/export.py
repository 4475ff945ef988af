"""``piezokit export DESIGN.json``: a controller to verified C code, a JSON of coefficients, or a
PyRPL IIR configuration (see docs/export.md)."""

from __future__ import annotations

import re
from pathlib import Path

import typer

from piezokit.cli._common import one_line_errors


def _floats(text: str, what: str, sep: str) -> list[float]:
    from piezokit.errors import ParameterError

    try:
        vals = [float(v) for v in text.split(sep)]
    except ValueError:
        raise ParameterError(f"{what}: expected numbers separated by '{sep}', got {text!r}") from None
    return vals


def _saturation(text: str | None):
    from piezokit.errors import ParameterError

    if text is None:
        return None
    vals = _floats(text, "--saturation", ":")
    if len(vals) != 2 or not vals[0] < vals[1]:
        raise ParameterError(f"--saturation: expected lo:hi with lo < hi, got {text!r}")
    return tuple(vals)


def _plant(path: Path):
    """The continuous plant of a design TOML's [problem] (for the closed-loop report)."""
    import tomllib

    from piezokit.cli.design import build_problem
    from piezokit.errors import ParameterError

    try:
        cfg = tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"--plant {path}: invalid TOML ({exc})") from None
    problem = build_problem(cfg)
    if problem.plant is None:
        raise ParameterError(f"--plant {path}: this [problem] kind has no plant to close a loop with")
    return problem.plant


def _default_name(path: Path) -> str:
    name = re.sub(r"[^a-z0-9_]", "_", path.stem.lower())
    return name if name and not name[0].isdigit() else f"ctrl_{name}"


def register(app: typer.Typer) -> None:
    """Add the ``export`` command to ``app``."""

    @app.command("export")
    @one_line_errors
    def export_cmd(
        design: Path = typer.Argument(..., help="controller JSON of `piezokit design --out`"),
        out: Path = typer.Option(..., "--out", "-o", help="output folder"),
        target: str = typer.Option("c", "--target", help="c | json | pyrpl"),
        fmt: str = typer.Option("float64", "--format", help="float64 | float32 | q15 | q31"),
        rate: float = typer.Option(None, "--rate", help="sample rate, Hz (to discretize a continuous controller)"),
        realization: str = typer.Option("auto", "--realization", help="auto | ss | sos | balanced | modal"),
        input_range: str = typer.Option(None, "--input-range",
                                        help="largest |input|, one value or one per input (comma-separated)"),
        saturation: str = typer.Option(None, "--saturation", help="output limits lo:hi"),
        anti_windup: bool = typer.Option(False, "--anti-windup", help="back-calculation anti-windup (float)"),
        feedforward: bool = typer.Option(False, "--feedforward", help="add an ff input port to the output"),
        name: str = typer.Option(None, "--name", help="C prefix (default: the file name)"),
        no_compile: bool = typer.Option(False, "--no-compile", help="write the C without compiling it"),
        plant: Path = typer.Option(None, "--plant",
                                   help="design TOML whose [problem] plant closes a loop around the C"),
    ) -> None:
        """Export a controller; the C is compiled and checked against its reference."""
        import json

        from piezokit.export.controller import load_design
        from piezokit.export.targets import export

        ur = _floats(input_range, "--input-range", ",") if input_range is not None else None
        if ur is not None and len(ur) == 1:
            ur = ur[0]
        ctrl = load_design(design, rate=rate, name=name or _default_name(Path(design)))
        G = _plant(plant) if plant is not None else None
        res = export(ctrl, out, target=target, fmt=fmt, realization=realization, input_range=ur,
                     saturation=_saturation(saturation), anti_windup=anti_windup, feedforward=feedforward,
                     compile_check=not no_compile and target == "c", plant=G)
        rep = res.report
        if target == "pyrpl":
            typer.echo(f"PyRPL IIR configuration (untested on hardware): {len(rep['poles_hz'])} poles, "
                       f"{len(rep['zeros_hz'])} zeros; wrote {res.files[0]}")
            return
        line = (f"{rep['realization']} realization, order {rep['controller']['order']}, {fmt}: "
                f"{rep['operations_per_step']['multiplies']} multiplies/step")
        chk = rep.get("check")
        if chk is not None:
            verdict = {True: "passed", False: "FAILED", None: "not analysed"}[chk["passed"]]
            line += f"; compiled and checked against the reference: {verdict}"
            if "relative_error_vs_controller" in chk:
                line += f" (vs the controller's own matrices: {chk['relative_error_vs_controller']:.1e} relative)"
            if "time_per_step_s" in rep:
                line += f"; {1e9 * rep['time_per_step_s']:.0f} ns/step"
        cl = rep.get("closed_loop")
        if cl is not None:
            line += ("; closed loop " + ("stable" if cl["loop_stable"] else "UNSTABLE")
                     + " (step, RMS error): ideal " + ", ".join(f"{v:.4g}" for v in cl["ideal"])
                     + ", exported " + ", ".join(f"{v:.4g}" for v in cl["exported"]))
        typer.echo(line + f"; wrote {', '.join(str(f) for f in res.files)}")
        if chk is not None and chk["passed"] is False:
            typer.echo("error: the compiled code does not match its reference: " + json.dumps(chk), err=True)
            raise typer.Exit(1)

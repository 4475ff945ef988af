"""piezokit export: targets and formats from a design JSON; one-line errors, exit 2."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from piezokit.cli.main import app
from piezokit.export import build
from piezokit.export.controller import load_design

runner = CliRunner()
needs_cc = pytest.mark.skipif(build.find_compiler() is None, reason="no C compiler (cc) on PATH")
EX = Path(__file__).parents[2] / "examples" / "export"
KY = EX / "ky.json"


@needs_cc
@pytest.mark.parametrize("fmt,extra", [("float64", []), ("float32", []), ("q31", ["--input-range", "25"])])
def test_c_target(fmt, extra, tmp_path):
    res = runner.invoke(app, ["export", str(KY), "--target", "c", "--format", fmt, "--out", str(tmp_path), *extra])
    assert res.exit_code == 0, res.output
    assert "checked against the reference: passed" in res.output
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["check"]["passed"] is True and rep["format"] == fmt
    assert (tmp_path / "ky.c").exists() and (tmp_path / "ky.h").exists()


def test_json_and_pyrpl_targets(tmp_path):
    res = runner.invoke(app, ["export", str(KY), "--target", "json", "--format", "q31", "--input-range", "25",
                              "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "ky.json").read_text())
    assert doc["format"] == "q31" and doc["order"] == 2 and doc["fixed_point"]["word_bits"] == 32
    res = runner.invoke(app, ["export", str(KY), "--target", "pyrpl", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    cfg = json.loads((tmp_path / "ky_pyrpl.json").read_text())
    assert cfg["tested_on_hardware"] is False and len(cfg["poles_hz"]) == 2
    # the configuration describes the design's continuous controller: rebuild and compare DC gain
    import control

    k = load_design(KY)
    two_pi = 2 * np.pi
    z = [two_pi * complex(*v) for v in cfg["zeros_hz"]]
    p = [two_pi * complex(*v) for v in cfg["poles_hz"]]
    for s0 in (1e-3j, 1j, 30j, 1e3j, 3e4j):
        h = cfg["zpk_gain_rad_s"] * np.prod([s0 - zi for zi in z]) / np.prod([s0 - pi for pi in p])
        hc = complex(np.squeeze(control.evalfr(k.continuous, s0)))
        assert abs(h + cfg["parallel_proportional_gain"] - hc) <= 1e-6 * abs(hc)
    assert cfg["dc_gain"] + cfg["parallel_proportional_gain"] == pytest.approx(
        float(np.real(np.squeeze(control.dcgain(k.continuous)))), rel=1e-9)


@pytest.mark.parametrize("args,msg", [
    (["--format", "q15", "--input-range", "25"], "format q15: 16-bit words are not enough for this controller (needs"),
    (["--format", "q31"], "input_range: required"),
    (["--format", "int8"], "format: expected one of"),
    (["--target", "vhdl"], "target: expected one of"),
    (["--saturation", "3:1"], "--saturation: expected lo:hi"),
    (["--realization", "lattice"], "realization: expected auto or one of"),
    (["--input-range", "a,b", "--format", "q31"], "--input-range: expected numbers"),
])
def test_errors_exit_2_with_one_line(args, msg, tmp_path):
    res = runner.invoke(app, ["export", str(KY), "--out", str(tmp_path), "--no-compile", *args])
    assert res.exit_code == 2, res.output
    assert msg in res.output
    assert "Traceback" not in res.output


def test_unstable_and_malformed_designs(tmp_path):
    bad = tmp_path / "unstable.json"
    bad.write_text(json.dumps({"discrete": {"A": [[1.5]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]], "dt": 1e-4}}))
    res = runner.invoke(app, ["export", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "unstable (spectral radius 1.5" in res.output
    cont = tmp_path / "cont.json"
    cont.write_text(json.dumps({"continuous": {"A": [[-10.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}}))
    res = runner.invoke(app, ["export", str(cont), "--out", str(tmp_path / "o"), "--no-compile"])
    assert res.exit_code == 2 and "rate: required" in res.output
    res = runner.invoke(app, ["export", str(cont), "--out", str(tmp_path / "o"), "--rate", "1000"])
    assert res.exit_code == 0, res.output
    (tmp_path / "x.json").write_text("[1, 2]")
    res = runner.invoke(app, ["export", str(tmp_path / "x.json"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "expected a JSON object" in res.output


@needs_cc
def test_example_main_runs_the_record(tmp_path):
    """examples/export/main.c on the committed record, against the controller's recursion."""
    res = runner.invoke(app, ["export", str(KY), "--out", str(tmp_path / "ky"), "--format", "float64"])
    assert res.exit_code == 0, res.output
    exe = tmp_path / "ky_run"
    subprocess.run([build.find_compiler(), "-std=c99", "-O2", "-Wall", "-Werror", f"-I{tmp_path / 'ky'}",
                    str(EX / "main.c"), str(tmp_path / "ky" / "ky.c"), "-o", str(exe)], check=True)
    out = subprocess.run([str(exe), str(EX / "error_record.txt")], capture_output=True, text=True, check=True)
    y = np.array([float(v) for v in out.stdout.split()])
    e = np.loadtxt(EX / "error_record.txt")
    y0 = load_design(KY).simulate(e[:, None])[:, 0]
    assert y.size == e.size == 1200
    assert np.max(np.abs(y - y0)) <= 1e-12 * np.max(np.abs(y0))
    assert len((EX / "main.c").read_text().splitlines()) <= 30


def test_committed_record_is_what_the_script_makes(tmp_path):
    """The record is regenerated by examples/export/make_record.py (engine loop)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_record", EX / "make_record.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.HERE = tmp_path
    (tmp_path / "ky.json").write_text(KY.read_text())
    mod.main()
    assert np.allclose(np.loadtxt(tmp_path / "error_record.txt"), np.loadtxt(EX / "error_record.txt"),
                       rtol=1e-12, atol=1e-12)


def test_committed_design_is_the_example_design_file():
    """examples/export/ky.json = `piezokit design examples/design/cantilever-y.toml --out ...`
    (compared by frequency response: a state basis may differ)."""
    import tomllib

    from piezokit.cli.design import run_design

    import warnings

    cfg = tomllib.loads((EX.parent / "design" / "cantilever-y.toml").read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the design's reported regularization
        fresh = run_design(cfg).result
    d = fresh["discrete"]
    k = load_design(KY)
    for w in (1e-4, 1e-2, 0.3, 2.0):
        z = np.exp(1j * w)
        h0 = (k.c @ np.linalg.solve(z * np.eye(2) - k.a, k.b) + k.d)[0, 0]
        a, b, c, dd = (np.asarray(d[x]) for x in "ABCD")
        h1 = (c @ np.linalg.solve(z * np.eye(2) - a, b) + dd)[0, 0]
        assert abs(h1 - h0) <= 1e-6 * abs(h0)


@needs_cc
def test_plant_option_reports_the_closed_loop_cost(tmp_path):
    res = runner.invoke(app, ["export", str(KY), "--format", "q31", "--input-range", "25", "--out", str(tmp_path),
                              "--plant", str(EX.parent / "design" / "cantilever-y.toml")])
    assert res.exit_code == 0, res.output
    assert "closed loop stable" in res.output
    cl = json.loads((tmp_path / "report.json").read_text())["closed_loop"]
    assert cl["loop_stable"] and cl["loop_spectral_radius"] < 1
    assert 0 < cl["max_output_difference_rel"] < 1e-4
    assert cl["ideal"][0] > 0 and abs(cl["relative_degradation"][0]) < 1e-4
    res = runner.invoke(app, ["export", str(KY), "--out", str(tmp_path), "--plant", str(tmp_path / "no.toml")])
    assert res.exit_code == 2 and "file not found" in res.output

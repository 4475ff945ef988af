"""``piezokit run`` end to end, and the scenario loader's errors."""

import json
from importlib import resources

import pytest
from typer.testing import CliRunner

from piezokit import scenarios
from piezokit.cli.main import app
from piezokit.errors import ScenarioError

runner = CliRunner()


def test_run_single_axis_scenario_writes_the_run_folder(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", "single-axis-raster", "--out", str(out)])
    assert r.exit_code == 0, r.output
    for f in ("metrics.json", "signals.h5", "report.html", "tracking.png", "error.png", "hysteresis.png"):
        assert (out / f).exists(), f
    m = json.loads((out / "metrics.json").read_text())
    # the PI loop tracks the 1 um triangle: error well below the range, but not zero (the
    # ramp gives a steady error of slope / Kv, and hysteresis adds more at the turn)
    assert 0.1 < m["rms_error_pct"] < 5.0
    assert m["steps"] == 50001
    html = (out / "report.html").read_text()
    assert "tracking.png" in html and "rms_error_nm" in html


def test_run_default_scenario_is_stm_imaging_on_a_small_frame(tmp_path):
    # the default scenario itself takes ~25 s of CPU; a 2.5 nm, 32 px copy runs the same code
    assert scenarios.DEFAULT == "stm-imaging"
    text = (resources.files("piezokit.scenarios") / "stm-imaging.toml").read_text()
    text = text.replace("size = 10e-9", "size = 2.5e-9").replace("pixels = 128", "pixels = 32")
    text = text.replace("line_rate = 50.0", "line_rate = 100.0").replace("terrace_width = 4e-9", "terrace_width = 1.2e-9")
    p = tmp_path / "small.toml"
    p.write_text(text)
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(p), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for f in ("metrics.json", "signals.h5", "report.html", "images.png", "profile.png", "artefacts.png",
              "topography.gwy", "topography_II.gsf", "topography_III.gsf"):
        assert (out / f).exists(), f
    m = json.loads((out / "metrics.json").read_text())
    # the SISO loop's tip path does not depend on z, so its image is exact up to the loop's own errors
    assert m["II_path_mismatch_pm"] == 0.0
    assert abs(m["II_lattice_error_pct"]) < 1.0 and m["II_correlation_levelled"] > 0.9
    # the sensors' lag is inverted exactly (the model's sensors are noise-free)
    assert m["II_x_sensor_error_rms_pm"] < 1.0
    html = (out / "report.html").read_text()
    assert "SISO or MIMO (raster)" in html and "images.png" in html
    # every metric has a description and a unit in the case's table (the CLI prints the unit)
    from piezokit.cases.stm.imaging import METRICS
    assert set(m) <= set(METRICS), sorted(set(m) - set(METRICS))
    assert METRICS["II_rms_error_levelled_pm"][1] == "pm" and METRICS["frame_nm"][1] == "nm"


def test_unknown_scenario_lists_valid_names():
    r = runner.invoke(app, ["run", "nosuch"])
    assert r.exit_code == 2
    assert "unknown scenario 'nosuch'" in r.output and scenarios.DEFAULT in r.output


@pytest.mark.parametrize("body, match", [
    ('[sim]\ndt = -1e-6\n', r"sim\.dt: expected a positive number"),
    ('[sim]\nstep = 1e-6\n', r"sim: unknown key 'step'"),
    ('[sim]\nduration = "long"\n', r"sim\.duration: expected a number, got str"),
    ('[controller]\nkp = true\n', r"controller\.kp: expected a number, got bool"),
    ('colour = 3\n', r"unknown key 'colour'"),
])
def test_bad_scenario_files_get_one_line_errors(tmp_path, body, match):
    p = tmp_path / "s.toml"
    p.write_text('model = "single_axis"\n' + body)
    with pytest.raises(ScenarioError, match=match):
        scenarios.load(str(p))
    r = runner.invoke(app, ["run", str(p)])
    assert r.exit_code == 2
    assert r.output.startswith("error: ") and r.output.count("\n") == 1


def test_scenarios_lists_builtins():
    r = runner.invoke(app, ["scenarios"])
    assert r.exit_code == 0 and f"{scenarios.DEFAULT} (default)" in r.output

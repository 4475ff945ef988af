import json

import numpy as np
import typer
from typer.testing import CliRunner

from piezokit.cli import fit as fit_cli
from piezokit.hysteresis import PIParams, simulate_pi
from piezokit.ident.hysteresis import spread_thresholds


def make_app():
    app = typer.Typer()
    fit_cli.register(app)
    return app


def test_fit_and_compensate_pi(tmp_path):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 3, 3001)
    u = 40 * np.sin(2 * np.pi * t)
    y = simulate_pi(PIParams(spread_thresholds(u, 15), np.r_[0.45, np.full(14, 0.04)]), u).output
    y = y + 0.02 * rng.standard_normal(u.size)
    data = tmp_path / "rec.csv"
    np.savetxt(data, np.c_[t, u, y], delimiter=",", header="t,v,d", comments="")
    runner = CliRunner()
    app = make_app()
    res = runner.invoke(app, ["fit", "pi", "--data", str(data), "--time-col", "t", "--input-col", "v",
                              "--output-col", "d", "--json", "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for key in ("model", "rms_pct", "max_pct", "hysteresis_pct", "params"):
        assert key in out
    assert out["model"] == "pi" and out["rms_pct"] < 0.1 and 10 < out["hysteresis_pct"] < 25
    assert (tmp_path / "out" / "pi.json").exists() and (tmp_path / "out" / "pi_fit.png").exists()
    res = runner.invoke(app, ["compensate", str(tmp_path / "out" / "pi.json"), "--data", str(data),
                              "--time-col", "t", "--input-col", "v", "--output-col", "d", "--json"])
    assert res.exit_code == 0, res.output
    comp = json.loads(res.stdout)
    assert comp["residual_hysteresis_pct"] < 1.0 < comp["hysteresis_pct"]


def test_fit_errors_are_one_line(tmp_path):
    data = tmp_path / "rec.csv"
    data.write_text("t,v,d\n0,1,1\n1,1,2\n2,1,3\n")
    runner = CliRunner()
    res = runner.invoke(make_app(), ["fit", "pi", "--data", str(data), "--input-col", "x", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "missing column 'time'" in res.output and "Traceback" not in res.output
    res = runner.invoke(make_app(), ["fit", "nope", "--data", str(data)])
    assert res.exit_code == 2 and "unknown model" in res.output

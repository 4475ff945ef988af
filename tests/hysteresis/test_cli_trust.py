"""``fit`` / ``compensate`` / ``validate`` on records as they come: windows, warm-up, notes, files."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from piezokit.cli import _record as R
from piezokit.cli.fit import fit_figure
from piezokit.cli.main import app
from piezokit.hysteresis import PIParams, simulate_pi
from piezokit.hysteresis.serialize import load_model
from piezokit.ident.hysteresis import fit_pi, spread_thresholds

runner = CliRunner()


def _write(path, t, u, y, header="time,input,output"):
    np.savetxt(path, np.c_[t, u, y], delimiter=",", header=header, comments="")
    return path


def _pi_record(path, freq=5.0, phase=2.2, n=3000, dt=1e-3, seed=0, decay=0.0):
    """PI model driven by a sine cut mid-cycle (history cut off: unknown initial memory)."""
    k = np.arange(-int(round(1 / (freq * dt))), n)
    tt = k * dt
    u = 50 + 40 * np.exp(-decay * np.maximum(tt, 0)) * np.sin(2 * np.pi * freq * tt + phase)
    model = PIParams(spread_thresholds(u, 12), np.r_[0.45, np.full(11, 0.05)])
    y = simulate_pi(model, u).output + 2.0 + 0.02 * np.random.default_rng(seed).standard_normal(u.shape[0])
    m = k >= 0
    return _write(path, tt[m], u[m], y[m])


def _run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_fit_without_out_writes_nothing(tmp_path, monkeypatch):
    data = _pi_record(tmp_path / "rec.csv")
    monkeypatch.chdir(tmp_path)
    r = _run("fit", "pi", "--data", "rec.csv", "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["model_file"] is None and s["figure"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == [data.name]
    r = _run("fit", "pi", "--data", "rec.csv")
    assert r.exit_code == 0 and "no files written" in r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == [data.name]
    r = _run("fit", "pi", "--data", "rec.csv", "--out", "res")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == ["pi.json", "pi_fit.png"]


def test_out_that_is_a_file_is_refused_before_the_fit(tmp_path):
    data = _pi_record(tmp_path / "rec.csv")
    (tmp_path / "f").write_text("mine")
    r = _run("fit", "pi", "--data", data, "--out", tmp_path / "f")
    assert r.exit_code == 2 and "--out" in r.output and "is a file" in r.output
    assert "Traceback" not in r.output and (tmp_path / "f").read_text() == "mine"
    r = _run("fit", "pi", "--data", data, "--out", tmp_path / "f" / "sub")
    assert r.exit_code == 2 and "inside the file" in r.output
    # a bad record leaves no empty --out folder behind
    r = _run("fit", "pi", "--data", tmp_path / "missing.csv", "--out", tmp_path / "new")
    assert r.exit_code == 2 and not (tmp_path / "new").exists()


def test_default_warmup_matches_skip_on_a_trimmed_record(tmp_path):
    data = _pi_record(tmp_path / "rec.csv", decay=0.5)
    res = {}
    for name, extra in {"default": [], "off": ["--warmup", "0"], "skip": ["--skip", "200"]}.items():
        r = _run("fit", "pi", "--data", data, "--json", *extra)
        assert r.exit_code == 0, r.output
        res[name] = json.loads(r.stdout)
    assert res["off"]["warmup"] == {"samples": 0, "duration_s": 0.0, "source": "none"}
    assert res["skip"]["warmup"]["source"] == "--skip"
    assert res["default"]["warmup"]["source"] == "first input cycle"
    assert 0 < res["default"]["warmup"]["samples"] <= 200
    assert res["off"]["rms_pct"] > 3 * res["skip"]["rms_pct"]
    assert res["default"]["rms_pct"] < 1.2 * res["skip"]["rms_pct"]
    r = _run("fit", "pi", "--data", data, "--warmup", "0.05", "--json")
    assert json.loads(r.stdout)["warmup"]["samples"] == 50


def test_window_selects_and_bad_windows_are_one_line(tmp_path):
    data = _pi_record(tmp_path / "rec.csv")
    r = _run("fit", "pi", "--data", data, "--window", "1.0:2.5", "--warmup", "0", "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["window_s"] == pytest.approx([1.0, 2.5]) and s["n_samples"] == 1501
    r = _run("fit", "pi", "--data", data, "--window", "1.0:2.5")
    assert "window: 1 to 2.5 s (1501 samples)" in r.stdout
    for bad, msg in (("abc", "expected T0:T1"), ("2:1", "must be before"), ("0:9", "outside the record"),
                     ("1:2:3", "expected T0:T1"), ("nan:1", "finite")):
        r = _run("fit", "pi", "--data", data, "--window", bad)
        assert r.exit_code == 2 and msg in r.output and len(r.output.strip().splitlines()) == 1, (bad, r.output)
    r = _run("fit", "pi", "--data", data, "--window", "0:1", "--time-col", "")
    assert r.exit_code == 2 and "no time column" in r.output
    for bad in ("soon", "-1"):
        r = _run("fit", "pi", "--data", data, "--warmup", bad)
        assert r.exit_code == 2 and "--warmup" in r.output
    r = _run("fit", "pi", "--data", data, "--warmup", "0.1", "--skip", "3")
    assert r.exit_code == 2 and "give one of them" in r.output


def test_record_start_rest_and_step_are_reported(tmp_path):
    t = np.arange(2000) * 1e-3
    u = np.where(t < 0.3, 0.0, 50 + 40 * np.sin(2 * np.pi * 5 * t))
    y = simulate_pi(PIParams(spread_thresholds(u, 8), np.r_[0.5, np.full(7, 0.05)]), u).output
    data = _write(tmp_path / "rest.csv", t, u, y)
    r = _run("fit", "pi", "--data", data, "--n", "8", "--json")
    assert r.exit_code == 0, r.output
    st = json.loads(r.stdout)["record_start"]
    assert st["rest"]["samples"] == 300 and st["rest"]["duration_s"] == pytest.approx(0.3)
    assert st["step"]["at_s"] == pytest.approx(0.3) and st["step"]["size"] == pytest.approx(u[300], rel=1e-9)
    r = _run("fit", "pi", "--data", data, "--n", "8")
    assert "starts with a rest: constant input for 300 samples (0.3 s)" in r.stdout
    assert "the input steps by" in r.stdout
    plain = _pi_record(tmp_path / "plain.csv")
    r = _run("fit", "pi", "--data", plain, "--json")
    assert json.loads(r.stdout)["record_start"] == {"rest": None, "step": None}


def test_creep_json_with_no_loop_and_jittered_time(tmp_path):
    rng = np.random.default_rng(4)
    n = 3000
    t = np.arange(n) * 1e-4 + rng.uniform(-1e-8, 1e-8, n)     # real timestamps: 2e-8 s of jitter
    u = np.where(np.arange(n) >= 200, 10.0, 0.0)
    y = 0.8 * u + 0.2 * u * (1 - np.exp(-np.maximum(t - t[200], 0) / 0.03))
    data = _write(tmp_path / "creep.csv", t, u, y)
    r = _run("fit", "creep", "--data", data, "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["hysteresis_pct"] is None and s["rms_pct"] < 1.0
    assert s["warmup"]["samples"] == 0 and s["record_start"]["step"]["at_sample"] == 200
    r = _run("fit", "creep", "--data", data)
    assert r.exit_code == 0 and "measured hysteresis n/a %" in r.stdout


def test_validate_predicts_a_second_record(tmp_path):
    fit_data = _pi_record(tmp_path / "a.csv", freq=5.0, seed=1)
    other = _pi_record(tmp_path / "b.csv", freq=3.0, phase=0.4, seed=2)
    r = _run("fit", "pi", "--data", fit_data, "--out", tmp_path / "o")
    assert r.exit_code == 0, r.output
    mpath = tmp_path / "o" / "pi.json"
    r = _run("validate", mpath, "--data", other, "--json")
    assert r.exit_code == 0, r.output
    v = json.loads(r.stdout)
    # independent check: the saved model's prediction of b.csv after the same warm-up
    b = np.loadtxt(other, delimiter=",", skiprows=1)
    mdl, off = load_model(mpath)
    k = v["warmup"]["samples"]
    e = simulate_pi(mdl, b[:, 1]).output[k:] + off - b[k:, 2]
    assert v["rms_pct"] == pytest.approx(100 * np.sqrt(np.mean(e ** 2)) / np.ptp(b[k:, 2]), rel=1e-9)
    assert v["rms_pct"] < 0.2 and v["predicts"] == "output"
    r = _run("validate", mpath, "--data", other, "--window", "0.5:2.5")
    assert r.exit_code == 0 and "RMS" in r.stdout and "warm-up" in r.stdout
    r = _run("validate", tmp_path / "missing.json", "--data", other)
    assert r.exit_code == 2 and "Traceback" not in r.output


def test_compensate_window_and_skip(tmp_path):
    data = _pi_record(tmp_path / "rec.csv")
    assert _run("fit", "pi", "--data", data, "--out", tmp_path / "o").exit_code == 0
    r = _run("compensate", tmp_path / "o" / "pi.json", "--data", data, "--window", "0.5:2.5",
             "--skip", "100", "--json")
    assert r.exit_code == 0, r.output
    c = json.loads(r.stdout)
    assert c["n_samples"] == 2001 - 100 and c["warmup"]["source"] == "--skip"
    assert c["residual_hysteresis_pct"] < 1.0 < c["hysteresis_pct"]
    r = _run("compensate", tmp_path / "o" / "pi.json", "--data", data, "--skip", "999999")
    assert r.exit_code == 2 and "--skip" in r.output


def test_compensate_refuses_kinds_without_inverse(tmp_path):
    data = _pi_record(tmp_path / "rec.csv")
    assert _run("fit", "preisach", "--data", data, "--n", "5", "--out", tmp_path / "o").exit_code == 0
    r = _run("compensate", tmp_path / "o" / "preisach.json", "--data", data)
    assert r.exit_code == 2 and "has no inverse or compensator" in r.output


def test_progress_lines_on_large_records(tmp_path, monkeypatch):
    data = _pi_record(tmp_path / "rec.csv")
    monkeypatch.setattr(R, "PROGRESS_SAMPLES", 1000)
    r = _run("fit", "pi", "--data", data, "--json")
    assert r.exit_code == 0
    assert "fit pi: loaded 3,000 samples" in r.stderr and "fit pi: done" in r.stderr
    json.loads(r.stdout)                       # progress does not mix into the JSON
    monkeypatch.setattr(R, "PROGRESS_SAMPLES", 10_000)
    r = _run("fit", "pi", "--data", data, "--json")
    assert r.stderr == ""


def test_heartbeat_reports_a_stage_that_is_still_running(capsys, monkeypatch):
    """The 'still running' line comes while the body runs (no wall-clock assertion: the body
    waits until the line has been written, with a generous cap only against a hang)."""
    import time

    monkeypatch.setattr(R, "PROGRESS_SAMPLES", 1)
    st = R.Stages("fit pi", n_samples=10)
    seen = ""
    with st.heartbeat("fitting pi", every=0.01):
        cap = time.monotonic() + 60.0
        while "fit pi: fitting pi ..." not in seen and time.monotonic() < cap:
            time.sleep(0.01)
            seen += capsys.readouterr().err
    assert "fit pi: fitting pi ..." in seen
    monkeypatch.setattr(R, "PROGRESS_SAMPLES", 100)          # below the threshold: no lines at all
    quiet = R.Stages("fit pi", n_samples=10)
    with quiet.heartbeat("fitting pi", every=0.001):
        time.sleep(0.05)
    assert capsys.readouterr().err == ""


def test_figure_uses_the_command_line_units_and_words():
    k = np.arange(400)
    u = 0.05 * np.sin(2 * np.pi * k / 200)         # canonical V (the user gave mV)
    y = simulate_pi(PIParams(spread_thresholds(u, 4), np.r_[2.0, 0.1, 0.1, 0.1]), u).output   # µm
    res = fit_pi(u, y, n=4)
    fig = fit_figure(res, "forward", "mV", "nm", 1e-3)
    loop, err = fig.axes
    assert loop.get_xlabel() == "input (mV)" and loop.get_ylabel() == "output (nm)"
    assert [t.get_text() for t in loop.get_legend().get_texts()] == ["measured", "model"]
    assert err.get_ylabel() == "error (nm)" and "time" in err.get_xlabel()
    xdata = loop.get_lines()[0].get_xdata()
    assert np.max(np.abs(xdata)) == pytest.approx(1e3 * np.max(np.abs(res.input)))   # in mV
    inv = fit_figure(res, "inverse", "V", "um", None)
    assert inv.axes[0].get_xlabel() == "output (µm)" and inv.axes[1].get_xlabel() == "sample"


def test_unknown_model_lists_the_registry():
    r = _run("fit", "nope", "--data", "x.csv")
    assert r.exit_code == 2 and "unknown model 'nope'" in r.output
    for kind in ("pi", "mpi", "bouc_wen", "preisach", "creep", "rdpi_inverse"):
        assert kind in r.output


@pytest.mark.parametrize("kind", __import__("piezokit.hysteresis.registry", fromlist=["fittable"]).fittable())
def test_fit_then_validate_on_the_same_record_gives_the_fit_metrics(kind, tmp_path):
    # the saved model, reloaded by validate, predicts what the fit predicted (every fittable kind)
    if kind == "creep":
        t = np.arange(1500) * 1e-3
        u = np.where(t >= 0.1, 10.0, 0.0)
        y = 0.8 * u + 0.2 * u * (1 - np.exp(-np.maximum(t - 0.1, 0) / 0.05)) + 0.3 * np.sin(9 * t)
        data = _write(tmp_path / "rec.csv", t, u, y)
    else:
        data = _pi_record(tmp_path / "rec.csv", n=1500)
    size = {"pi": "6", "mpi": "4", "preisach": "5", "creep": "3", "rdpi_inverse": "3", "bouc_wen": "0"}[kind]
    r = _run("fit", kind, "--data", data, "--n", size, "--json", "--out", tmp_path / "o")
    assert r.exit_code == 0, r.output
    f = json.loads(r.stdout)
    r = _run("validate", f["model_file"], "--data", data, "--json")
    assert r.exit_code == 0, r.output
    v = json.loads(r.stdout)
    assert v["warmup"] == f["warmup"] and v["n_samples"] == f["n_samples"]
    assert v["rms_pct"] == pytest.approx(f["rms_pct"], rel=1e-9, abs=1e-12)
    assert v["max_pct"] == pytest.approx(f["max_pct"], rel=1e-9, abs=1e-12)


def test_fit_help_names_the_registry_kinds():
    from piezokit.cli.fit import FIT_KINDS_HELP
    from piezokit.hysteresis.registry import fittable

    assert sorted(FIT_KINDS_HELP.split(", ")) == sorted(fittable())

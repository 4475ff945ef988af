"""``piezokit run`` / ``reproduce`` and their folders: checks of --out before the run, atomic
writing, --overwrite, Ctrl-C, and byte-identical metrics.json."""

import errno
import json
import os
from importlib import resources

import pytest
from _fs import make_unwritable
from typer.testing import CliRunner

from piezokit.cli.main import app

runner = CliRunner()


def short_scenario(tmp_path, duration="0.004"):
    """The built-in single-axis scenario, shortened to a few thousand steps."""
    text = resources.files("piezokit.scenarios").joinpath("single-axis-raster.toml").read_text()
    assert "duration = 0.05 " in text
    p = tmp_path / "short.toml"
    p.write_text(text.replace("duration = 0.05 ", f"duration = {duration} "))
    return p


def _hidden(parent):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the case's simulation is started (the checks must come first)."""
    import piezokit.cases.single_axis as SA

    def run(*a, **k):
        raise AssertionError("the simulation started before --out was checked")

    monkeypatch.setattr(SA, "run", run)


def _one_line_error(r, *words):
    assert r.exit_code == 2, r.output
    assert r.stderr.startswith("error: --out: ") and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.output
    for w in words:
        assert w in r.stderr, r.stderr


def test_out_is_a_file(tmp_path, no_simulation):
    f = tmp_path / "f.txt"
    f.write_text("mine")
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(f)])
    _one_line_error(r, "is a file")
    assert f.read_text() == "mine"


def test_out_inside_a_file(tmp_path, no_simulation):
    f = tmp_path / "f.txt"
    f.write_text("mine")
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(f / "run")])
    _one_line_error(r, "inside a file")


def test_non_empty_out_refused_without_overwrite(tmp_path, no_simulation):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(out)])
    _one_line_error(r, "not empty", "--overwrite")
    assert os.listdir(out) == ["notes.txt"] and _hidden(tmp_path) == []


def test_full_file_system_refused_before_the_run(tmp_path, monkeypatch, no_simulation):
    from piezokit.cases import runfolder

    def full(folder):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(runfolder, "_probe", full)
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(tmp_path / "run")])
    _one_line_error(r, "file system is full")
    assert not (tmp_path / "run").exists() and _hidden(tmp_path) == []


def test_read_only_parent_refused_before_the_run(tmp_path, no_simulation):
    parent = tmp_path / "ro"
    parent.mkdir()
    sc = short_scenario(tmp_path)
    undo = make_unwritable(parent)
    if undo is None:
        pytest.skip("cannot make a folder unwritable here (root ignores chmod and chattr +i is unavailable)")
    try:
        r = runner.invoke(app, ["run", str(sc), "--out", str(parent / "run")])
    finally:
        undo()
    _one_line_error(r, "cannot write in")


def test_same_seed_gives_byte_identical_metrics_and_timing_apart(tmp_path):
    sc = short_scenario(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        r = runner.invoke(app, ["run", str(sc), "--out", str(out)])
        assert r.exit_code == 0, r.output
    assert (a / "metrics.json").read_bytes() == (b / "metrics.json").read_bytes()
    metrics = json.loads((a / "metrics.json").read_text())
    assert metrics["steps"] == 4001 and not any("wall" in k or k.endswith("_s") for k in metrics)
    timing = json.loads((a / "timing.json").read_text())
    assert timing["simulation_s"] > 0 and timing["total_s"] >= timing["simulation_s"]
    assert _hidden(tmp_path) == []


def test_overwrite_replaces_the_whole_folder(tmp_path):
    sc = short_scenario(tmp_path)
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "old_figure.png").write_text("stale")
    r = runner.invoke(app, ["run", str(sc), "--out", str(out), "--overwrite"])
    assert r.exit_code == 0, r.output
    names = set(os.listdir(out))
    assert {"metrics.json", "timing.json", "signals.h5", "report.html", "tracking.png"} <= names
    assert not names & {"notes.txt", "old_figure.png"}  # not mixed with the old content
    assert _hidden(tmp_path) == []


def test_interrupt_while_writing_figures_leaves_no_folder(tmp_path, monkeypatch):
    import piezokit.cases.single_axis as SA

    def interrupted(*a, **k):  # the third figure: two PNGs are already written
        raise KeyboardInterrupt

    monkeypatch.setattr(SA, "plot_xy", interrupted)
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(out)])
    assert r.exit_code == 130 and r.stderr == "interrupted\n", r.output
    assert not out.exists() and _hidden(tmp_path) == []


def test_failed_run_leaves_no_folder(tmp_path, monkeypatch):
    import piezokit.cases.single_axis as SA
    from piezokit.errors import SimulationError

    def diverged(*a, **k):
        raise SimulationError("simulation diverged: block piezo produced a non-finite output at t = 1 s")

    monkeypatch.setattr(SA, "plot_xy", diverged)
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(out)])
    assert r.exit_code == 2 and "diverged" in r.stderr
    assert not out.exists() and _hidden(tmp_path) == []


def _fake_reproduce(calls):
    def reproduce(out_dir, *, as_json=False):
        calls.append(out_dir)
        (out_dir / "report.html").write_text("<html></html>")
        (out_dir / "results.json").write_text("{}")
        return {"case": "stick-slip", "report": "report.html"}

    return reproduce


def test_reproduce_writes_atomically_and_names_the_final_report(tmp_path, monkeypatch):
    import piezokit.cases.stick_slip.reproduce as SS

    calls = []
    monkeypatch.setattr(SS, "reproduce", _fake_reproduce(calls))
    out = tmp_path / "rep"
    r = runner.invoke(app, ["reproduce", "stick-slip", "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert calls[0].parent == tmp_path and calls[0].name.startswith(".rep.tmp-")  # written beside, renamed
    assert json.loads(r.stdout)["report"] == str(out / "report.html")
    assert sorted(os.listdir(out)) == ["report.html", "results.json"] and _hidden(tmp_path) == []


def test_reproduce_refuses_non_empty_out_before_the_case_starts(tmp_path, monkeypatch):
    import piezokit.cases.stick_slip.reproduce as SS

    calls = []
    monkeypatch.setattr(SS, "reproduce", _fake_reproduce(calls))
    out = tmp_path / "rep"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    r = runner.invoke(app, ["reproduce", "stick-slip", "--out", str(out)])
    _one_line_error(r, "not empty")
    assert calls == [] and os.listdir(out) == ["notes.txt"]


@pytest.mark.slow
def test_stm_metrics_are_byte_identical_for_the_same_seed_only(tmp_path):
    """The STM scenario has seeded sensor noise: same seed, same bytes; another seed, other numbers."""
    text = resources.files("piezokit.scenarios").joinpath("stm-raster-mimo.toml").read_text()
    assert "duration = 0.0 " in text and "seed = 0\n" in text
    text = text.replace("duration = 0.0 ", "duration = 0.02 ")
    files = {}
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        p = tmp_path / f"{name}.toml"
        p.write_text(text.replace("seed = 0\n", f"seed = {seed}\n"))
        r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
        files[name] = (tmp_path / name / "metrics.json").read_bytes()
    assert files["a"] == files["b"]
    a, c = json.loads(files["a"]), json.loads(files["c"])
    assert a["sd_z_pA"] != c["sd_z_pA"]  # the seed reaches the noise, so equality above means something
    assert json.loads((tmp_path / "a" / "timing.json").read_text())["simulation_s"] > 0


def test_disk_full_while_writing_is_one_line_and_leaves_no_folder(tmp_path, monkeypatch):
    from piezokit.sim.result import SimulationResult

    def full(self, path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(SimulationResult, "save", full)
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(short_scenario(tmp_path)), "--out", str(out)])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1, r.output
    assert r.stderr.startswith("error: cannot write or read ") and "No space left on device" in r.stderr
    assert not out.exists() and _hidden(tmp_path) == []

"""Running sweeps: failure rows, backends giving the same rows, resume after a kill, the command."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from piezokit.sweep import spec as S
from piezokit.sweep.run import run_sweep
from piezokit.sweep.store import ResultStore, schema, to_columns

ROOT = Path(__file__).resolve().parents[2]

#: A tiny STM sweep: 0.5 ms settle + 1 ms of scan (1500 plant steps per sample).
TINY = """
scenario = "stm-raster-mimo"
samples = {samples}
seed = 11
metrics = ["mae_x_pct", "sd_z_pA", "in_band", "max_dev_pct"]
worst_by = "max_dev_pct"

[set]
"scenario.sim.settle" = 0.0005
"scenario.sim.duration" = 0.001

[variants]
II = {{ "scenario.case" = "II" }}
III = {{ "scenario.case" = "III" }}

[limits]
max_dev_pct = {{ max = 5.0 }}

[parameters]
"table1.xy_gain" = {{ dist = "uniform", low = 0.8, high = 1.2, relative = true }}
"table1.z_bw" = {{ dist = "normal", mean = 1.0, sd = 0.05, relative = true }}
"scenario.sim.seed" = {{ dist = "seed" }}
{extra}
"""


def _tiny(tmp_path: Path, samples: int = 3, extra: str = "") -> Path:
    p = tmp_path / "tiny.toml"
    p.write_text(TINY.format(samples=samples, extra=extra), encoding="utf-8")
    return p


def _rows(spec, out: Path) -> dict:
    return to_columns(ResultStore(out, schema(spec.param_paths(), spec.metrics)).read())


def test_a_rejected_sample_is_a_failure_row_with_its_reason(tmp_path):
    # a normal gain with a huge spread draws negative gains, which StmParams refuses
    sp = S.load(_tiny(tmp_path, samples=4, extra='"table1.z_gain" = { dist = "normal", mean = 1.2, sd = 3.0 }'))
    c = _rows(sp, run_sweep(sp, tmp_path / "out", progress=False).out_dir)
    assert len(c["sample"]) == 8
    neg = c["table1.z_gain"] <= 0
    assert neg.any() and (~neg).any()          # the draws of seed 11 give both kinds
    assert (c["status"][neg] == "failed").all()
    assert all("parameters.table1.z_gain: z_gain: expected a positive number" in r for r in c["reason"][neg])
    assert np.isnan(c["max_dev_pct"][neg]).all()
    assert (c["status"][~neg] == "ok").all() and np.isfinite(c["max_dev_pct"][~neg]).all()


class _Diverging:
    """An adapter whose simulation diverges for some samples (as the engine reports it)."""

    name = "test"
    metrics = {"y": ("value", "")}
    lower_is_worse = frozenset()

    def base(self, scenario):
        from piezokit.sweep.targets import StmTarget
        return StmTarget(scenario=scenario, table1=__import__("piezokit.design.plants",
                                                              fromlist=["x"]).StmParams())

    def check(self, t):
        pass

    def evaluate(self, t):
        from piezokit.errors import SimulationError
        if t.table1.xy_gain > 240:
            raise SimulationError("piezo_x: output is NaN at t = 1.2e-3 s (the loop diverged)")
        return {"y": t.table1.xy_gain if t.table1.xy_gain > 230 else float("inf")}


def test_diverging_and_non_finite_samples_are_recorded_not_dropped(tmp_path):
    data = {"scenario": "stm-raster-mimo", "samples": 40, "seed": 3, "metrics": ["y"],
            "parameters": {"table1.xy_gain": {"dist": "uniform", "low": 225.0, "high": 245.0}}}
    sp = S.from_dict(data)
    c = _rows(sp, run_sweep(sp, tmp_path / "o", progress=False, adapter=_Diverging()).out_dir)
    g = c["table1.xy_gain"]
    assert list(c["sample"]) == list(range(40))
    div, inf = g > 240, g <= 230
    assert div.any() and inf.any()
    assert all("SimulationError: piezo_x: output is NaN" in r for r in c["reason"][div])
    assert all(r == "non-finite metric y = inf" for r in c["reason"][inf])
    ok = ~(div | inf)
    assert (c["status"][ok] == "ok").all() and np.array_equal(c["y"][ok], g[ok])


@pytest.mark.slow
def test_local_cluster_rows_equal_the_local_backend_sample_by_sample(tmp_path):
    pytest.importorskip("distributed")
    sp = S.load(_tiny(tmp_path, samples=3))
    local = _rows(sp, run_sweep(sp, tmp_path / "loky", progress=False).out_dir)
    dask = _rows(sp, run_sweep(sp, tmp_path / "dask", backend="dask", workers=2, progress=False).out_dir)
    assert list(local["sample"]) == list(dask["sample"]) == [0, 0, 1, 1, 2, 2]
    assert list(local["variant"]) == list(dask["variant"])
    assert (local["status"] == "ok").all()
    for col in sp.param_paths() + sp.metrics:
        assert np.array_equal(local[col], dask[col]), col    # same bits: one BLAS thread everywhere
    # and the parameters are the documented draws, applied as factors (the rows hold the factors)
    ref = S.sample_values(sp)
    assert np.array_equal(local["table1.xy_gain"][::2], [v["table1.xy_gain"] for v in ref])


# ------------------------------------------------------------------------------------------
# resume after a kill: a child process runs a sweep whose samples >= STALL wait for a file,
# the test waits until the rows before them are written, kills it, then resumes.

CHILD = textwrap.dedent("""
    import os, sys, time
    from dataclasses import dataclass
    from piezokit.sweep import spec as S
    from piezokit.sweep.run import run_sweep
    from piezokit._interrupt import catch_interrupts, interrupted

    GO, STALL = sys.argv[2], int(sys.argv[3])

    @dataclass(frozen=True)
    class T:
        x: float = 0.0
        gain: float = 1.0

    class Stalling:
        name = "test"
        metrics = {"y": ("x times gain", ""), "z": ("x squared", "")}
        lower_is_worse = frozenset()
        def base(self, scenario):
            return T()
        def check(self, t):
            pass
        def evaluate(self, t):
            while t.x >= STALL and not os.path.exists(GO):
                if interrupted():   # a SIGINT a finalizer swallowed (the CLI's catch_interrupts)
                    raise KeyboardInterrupt
                time.sleep(0.02)
            return {"y": t.x * t.gain, "z": t.x ** 2}

    if __name__ == "__main__":
        data = {"scenario": "stm-raster-mimo", "samples": 12, "seed": 5, "metrics": ["y", "z"],
                "variants": {"a": {}, "b": {}},
                "parameters": {"x": {"dist": "grid", "values": list(range(12))},
                               "gain": {"dist": "lognormal", "median": 1.0, "sigma": 0.2}}}
        sp = S.from_dict(data)
        try:
            with catch_interrupts():   # as the CLI runs it
                run_sweep(sp, sys.argv[1], workers=int(sys.argv[4]), resume=sys.argv[5] == "resume",
                          progress=False, flush_rows=1, adapter=Stalling())
        except KeyboardInterrupt:
            sys.exit(130)
""")


def _child(tmp_path, out, go, workers, mode):
    script = tmp_path / "child.py"
    script.write_text(CHILD, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    return subprocess.Popen([sys.executable, str(script), str(out), str(go), "4", str(workers), mode],
                            env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_rows(out: Path, n: int, proc, cap: float = 600.0) -> None:
    """Poll until ``n`` rows are stored (a generous cap only guards against a hang)."""
    import pyarrow.parquet as pq

    t0 = time.monotonic()
    while True:
        parts = sorted((out / "results").glob("part-*.parquet")) if (out / "results").is_dir() else []
        if sum(pq.read_metadata(p).num_rows for p in parts) >= n:
            return
        if proc.poll() is not None:
            raise AssertionError(f"child exited early ({proc.returncode}): {proc.stderr.read().decode()[-2000:]}")
        if time.monotonic() - t0 > cap:
            proc.kill()
            raise AssertionError("child wrote no rows: hang")
        time.sleep(0.05)


def _check_complete(out: Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.concat_tables([pq.read_table(p) for p in sorted((out / "results").glob("part-*.parquet"))])
    keys = list(zip(t.column("sample").to_pylist(), t.column("variant").to_pylist()))
    assert len(keys) == len(set(keys)) == 24                         # no duplicate
    assert set(keys) == {(i, v) for i in range(12) for v in "ab"}      # no missing sample
    sp = S.from_dict({"scenario": "stm-raster-mimo", "samples": 12, "seed": 5, "metrics": ["y", "z"],
                      "parameters": {"x": {"dist": "grid", "values": list(range(12))},
                                     "gain": {"dist": "lognormal", "median": 1.0, "sigma": 0.2}}})
    ref = S.sample_values(sp)
    for r in t.to_pylist():
        v = ref[r["sample"]]
        assert r["status"] == "ok" and r["x"] == v["x"] and r["gain"] == v["gain"]
        assert r["y"] == v["x"] * v["gain"] and r["z"] == v["x"] ** 2


@pytest.mark.parametrize("sig, workers", [(signal.SIGKILL, 2), (signal.SIGINT, 1)])
def test_resume_after_a_kill_has_no_duplicate_and_no_missing_sample(tmp_path, sig, workers):
    out, go = tmp_path / "sweep", tmp_path / "go"
    p = _child(tmp_path, out, go, workers, "new")
    _wait_rows(out, 8, p)             # samples 0-3 under both variants are written; 4+ wait
    os.killpg(p.pid, sig)
    rc = p.wait(timeout=600)
    assert rc == (130 if sig == signal.SIGINT else -signal.SIGKILL)
    go.write_text("go")
    p2 = _child(tmp_path, out, go, workers, "resume")
    out2, err2 = p2.communicate(timeout=600)
    assert p2.returncode == 0, err2.decode()[-2000:]
    _check_complete(out)


def test_resume_refuses_a_different_sweep(tmp_path):
    from piezokit.errors import ParameterError

    sp = S.from_dict({"scenario": "stm-raster-mimo", "samples": 2, "seed": 5, "metrics": ["max_dev_pct"],
                      "parameters": {"delay": {"dist": "uniform", "low": 0.0, "high": 1e-6}}})
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "sweep.json").write_text(json.dumps({"fingerprint": {"seed": 4}}))
    with pytest.raises(ParameterError, match=r"--resume: the sweep file differs .* \(key scenario\)"):
        run_sweep(sp, tmp_path / "o", resume=True, progress=False)
    with pytest.raises(ParameterError, match="exists and is not empty"):
        run_sweep(sp, tmp_path / "o", progress=False)


@pytest.mark.slow
def test_command_writes_rows_report_and_the_worst_sample(tmp_path):
    from typer.testing import CliRunner

    from piezokit.cli.main import app

    f = _tiny(tmp_path, samples=2)
    out = tmp_path / "sw"
    r = CliRunner().invoke(app, ["sweep", str(f), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    sp = S.load(f)
    c = _rows(sp, out)
    frac = {v: float(np.mean(c["max_dev_pct"][c["variant"] == v] <= 5.0)) for v in ("II", "III")}
    for v, fr in frac.items():
        assert f"{v}: {fr * 100:.1f} % of the samples with max_dev_pct <= 5" in r.output
    html = (out / "report.html").read_text()
    assert "Paired: III against II" in html and (out / "histograms.png").stat().st_size > 1000
    worst = json.loads((out / "worst" / "metrics.json").read_text())
    k = int(np.nanargmax(c["max_dev_pct"]))
    assert worst["max_dev_pct"] == c["max_dev_pct"][k] and worst["case"] == c["variant"][k]
    # resuming a complete sweep runs nothing and keeps every row
    r2 = CliRunner().invoke(app, ["sweep", str(f), "--out", str(out), "--resume", "--no-progress", "--no-report"])
    assert r2.exit_code == 0 and "4 rows (0 new, 0 failed)" in r2.output
    bad = CliRunner().invoke(app, ["sweep", str(f), "--out", str(out), "--backend", "mpi"])
    assert bad.exit_code == 2 and "--backend: expected one of loky, dask" in bad.output

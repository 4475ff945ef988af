"""Seed 004 case study (AFM tube scanner): the procedure on the virtual bench, end to end."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

from piezokit import sim
from piezokit.cases.afm import procedure as P
from piezokit.cases.afm.plant import Bench, make_bench
from piezokit.cases.afm.reproduce import reproduce
from piezokit.errors import DiagramError
from piezokit.hysteresis import hysteresis_ratio
from piezokit.io.gwy import load_gwy

from _schema import check_case_document

SRC = Path(P.__file__).parent


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("afm")
    result = reproduce(out, as_json=True)
    return out, result, {q["name"]: q for q in result["quantities"]}


# -- the procedure sees only measured records ------------------------------------------------

def test_procedure_does_not_import_the_plant():
    for name in ("procedure.py", "report.py"):
        tree = ast.parse((SRC / name).read_text(encoding="utf-8"))
        mods = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not any(m and m.endswith("afm.plant") for m in mods), name


@pytest.mark.slow
def test_bench_exposes_only_specifications():
    b = make_bench(1)
    public = {a for a in Bench.__slots__ if not a.startswith("_")}
    assert public == {"dt", "voltage_limit", "lever", "sample", "experiments"}
    with pytest.raises(AttributeError):
        b.params = 1                                       # no room to smuggle anything in
    m = b.measure(np.zeros(10))
    assert set(vars(m)) == {"time", "u_x", "u_y", "x", "y"}


def test_loop_wiring_refuses_plant_internals():
    b = make_bench(1)

    def attach(w):
        blk = w._d._blocks["p_dx"]                         # what a cheating controller would need
        with pytest.raises(DiagramError):
            w.connect(blk.output, w.actuator[0])
        with pytest.raises(DiagramError):
            w.probe(blk.output, "spy")
        with pytest.raises(DiagramError):
            w.add(sim.LTI(P._pid_system(1e-4), "slow"))      # not at the 50 µs controller period
        zero = w.add(sim.Source(np.zeros(2), "zero", width=2))
        w.connect(zero.output, w.actuator)

    res = b.run_loop(attach, 0.01)
    assert not any(k.startswith("p_") for k in res.signals)
    assert {"X", "Y", "U", "Z"} <= set(res.signals)


def test_virtual_scanner_measures_like_the_paper():
    """5 Hz sine of 150 V p-p: ~2.5 µm p-p (Table 1's model), ±160 V: ±2.36 µm (k_factor)."""
    b = make_bench(2)
    t = np.arange(60000) * b.dt
    k = slice(20000, None)
    m = b.measure(75 * np.sin(2 * np.pi * 5 * t))
    assert 2.2 < np.ptp(m.x[k]) < 2.6
    assert 0.17 < hysteresis_ratio(m.u_x[k], m.x[k]) < 0.24
    m = b.measure(160 * np.sin(2 * np.pi * 5 * t))
    assert abs(0.5 * np.ptp(m.x[k]) - 2.36) < 0.08


# -- the case end to end ---------------------------------------------------------------------

@pytest.mark.slow
def test_identified_model_comes_from_the_records(run):
    _, result, q = run
    assert q["model verification RMS error (Fig. 5)"]["ours"] < 2.0          # % of the input range
    c_ours = [q[f"c{i}"]["ours"] for i in range(1, 6)]
    c_paper = [q[f"c{i}"]["paper"] for i in range(1, 6)]
    assert not np.allclose(c_ours, c_paper, atol=1e-3)                       # not copied from Table 1
    assert result["model"]["kind"] == "rdpi_inverse"
    assert q["step III RMS residual (eq 8)"]["ours"] <= q["step II RMS residual (eq 7)"]["ours"] + 1e-9


@pytest.mark.slow
def test_feedforward_reduces_tracking_error(run):
    """The identified direct inverse cuts the RMS tracking error at least 4x vs open loop (6-8x
    measured), on eq 10, eq 11 and beyond the band; PIINV + PID is better still."""
    _, _, q = run
    for label, _ in P.TRACKING:
        assert q[f"tracking {label}: open-loop / PIINV RMS ratio"]["ours"] > 4.0
        ff = q[f"tracking {label} PIINV: RMS e"]["ours"]
        assert q[f"tracking {label} PIINV + PID: RMS e"]["ours"] < ff
        assert q[f"tracking {label} PID: RMS e"]["ours"] > ff
    assert q["tracking eq10 PIINV: 95th pct |e|"]["ours"] < 2.0               # the paper's bound


@pytest.mark.slow
def test_image_correlates_with_the_grating(run):
    out, _, q = run
    corr = {s: q[f"image {P.LABELS[s]}: correlation with grating"]["ours"] for s in P.STRATEGIES}
    assert corr["piinv_pid"] > 0.4 and corr["piinv"] > 0.4
    assert corr["piinv_pid"] > corr["open_loop"] + 0.2
    assert corr["piinv_pid"] > corr["pid"] + 0.2
    imgs = load_gwy(out / "images.gwy")
    assert len(imgs) == 5
    for s in P.STRATEGIES:
        assert (out / f"image_{s}.png").stat().st_size > 1000
    assert (out / "fig09_images.png").exists() and (out / "report.html").exists()


@pytest.mark.slow
def test_json_has_every_reported_quantity(run):
    out, result, q = run
    assert json.loads((out / "results.json").read_text(encoding="utf-8"))["quantities"] == result["quantities"]
    names = [x["name"] for x in result["quantities"]]
    assert len(names) == len(set(names))
    check_case_document(result)
    for x in result["quantities"]:
        assert x["ours"] is not None
    kinds = {x["name"]: x["kind"] for x in result["quantities"]}
    assert kinds["5 Hz 150 V p-p record: sensor p-p (Table 1's model: 2.52)"] == "calibrated"
    assert kinds["raster of 400 lines at 10 Hz"] == "design-fixed"
    expected = (["c1", "c5", "g1", "g3", "g1·b1", "g1·b10", "g1·k1", "g1·k10", "spiral scan duration",
                 "raster of 400 lines at 10 Hz", "model verification RMS error (Fig. 5)"]
                + [f"tracking {lbl} {P.LABELS[s]}: 95th pct |e|" for lbl, _ in P.TRACKING for s in P.STRATEGIES]
                + [f"image {P.LABELS[s]}: correlation with grating" for s in P.STRATEGIES])
    for name in expected:
        assert name in q, name
    assert q["c1"]["paper"] == 0.9577 and q["spiral scan duration"]["paper"] == 23.0


# -- PIINV + PID vs PIINV on the spiral (issue 11) ---------------------------------------------

@pytest.mark.slow
def test_paper_pid_amplifies_the_inner_turns_and_removes_the_offset(run):
    """With the paper's gains the PI removes PIINV's loop offset and helps on the outer turns
    (< 73 Hz) but amplifies the error on the inner turns (> 290 Hz), its sensitivity peak near
    the tube's mode; twice the paper's I_G diverges."""
    _, _, q = run
    ff, fb = "PIINV", "PIINV + PID"
    assert abs(q[f"spiral {ff}: mean x error"]["ours"]) > 0.1
    assert abs(q[f"spiral {fb}: mean x error"]["ours"]) < 0.03
    inner = "RMS error, inner turns r < 2 µm"
    outer = "RMS error, outer turns r > 8 µm"
    assert q[f"spiral {fb}: {inner}"]["ours"] > 1.2 * q[f"spiral {ff}: {inner}"]["ours"]
    assert q[f"spiral {fb}: {outer}"]["ours"] < q[f"spiral {ff}: {outer}"]["ours"]
    double = q["spiral PIINV + PID at 2 × the paper's I_G: RMS position error"]["ours"]
    assert double > 10 * q[f"spiral {fb}: RMS position error"]["ours"]


@pytest.mark.slow
def test_bench_tuned_integral_gain_makes_piinv_pid_the_best_image(run):
    _, _, q = run
    best = q["PID I_G for the spiral, tuned on the bench"]["ours"]
    assert best < P.I_G and best in P.I_CANDIDATES
    tuned = "PIINV + PID (tuned I_G)"
    assert q[f"spiral {tuned}: RMS position error"]["ours"] < q["spiral PIINV: RMS position error"]["ours"]
    assert q[f"image {tuned}: correlation with grating"]["ours"] > q["image PIINV: correlation with grating"]["ours"]
    inner = "RMS error, inner turns r < 2 µm"
    assert q[f"spiral {tuned}: {inner}"]["ours"] < q[f"spiral PIINV + PID: {inner}"]["ours"]


def test_gain_tuning_raises_when_no_candidate_beats_the_feedforward():
    from types import SimpleNamespace

    from piezokit.errors import SynthesisError
    from piezokit.hysteresis import RDPIInverseParams

    ident = P.Identification({}, SimpleNamespace(model=RDPIInverseParams.seed004(y_max=2.4)), {})
    with pytest.raises(SynthesisError, match="none of 1 candidates beats PIINV alone"):
        P.tune_integral_gain(make_bench(3), ident, candidates=(4 * P.I_G,))

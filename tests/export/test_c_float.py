"""Generated C in float64/float32: compiled with cc, loaded with ctypes, checked against
python-control and piezokit's own discrete controller; saturation against the engine."""

import re
from pathlib import Path

import control
import numpy as np
import pytest

from piezokit import sim
from piezokit.errors import ExportError, ParameterError
from piezokit.export import build, c_codegen, reference
from piezokit.export import realization as R
from piezokit.export.controller import from_system, load_design
from piezokit.export.targets import export

needs_cc = pytest.mark.skipif(build.find_compiler() is None, reason="no C compiler (cc) on PATH")
KY = Path(__file__).parents[2] / "examples" / "export" / "ky.json"


def _compile(r, fmt, tmp_path, opts=c_codegen.COptions(), aw=None, name="k"):
    hdr, src = c_codegen.generate_float(r, fmt, name, opts, aw)
    return build.compile_controller(hdr, src, name, "double" if fmt == "float64" else "float",
                                    r.ninputs, r.noutputs, feedforward=opts.feedforward, directory=tmp_path)


@needs_cc
def test_float64_ss_matches_python_control_to_1e12(tmp_path):
    k = load_design(KY)
    cc = _compile(R.realize(k, "ss"), "float64", tmp_path)
    u = np.random.default_rng(0).uniform(-20, 20, size=(5000, 1))
    y, _ = cc.run(u)
    t = np.arange(5000) * k.dt
    yref = control.forced_response(k.to_statespace(), t, u[:, 0]).outputs
    assert np.max(np.abs(y[:, 0] - yref)) <= 1e-12 * np.max(np.abs(yref))


@needs_cc
@pytest.mark.parametrize("kind", ["sos", "balanced", "modal"])
def test_float64_other_realizations_match_their_recursion(kind, tmp_path):
    k = load_design(KY)
    r = R.realize(k, kind)
    cc = _compile(r, "float64", tmp_path)
    u = np.random.default_rng(1).uniform(-20, 20, size=(3000, 1))
    y, _ = cc.run(u)
    y0 = r.simulate(u)
    assert np.max(np.abs(y - y0)) <= 1e-12 * np.max(np.abs(y0))


@needs_cc
def test_float64_stm_mimo_matches_the_engine_controller(tmp_path):
    """The 22-state MIMO controller of seed 000 at 25 kHz, against the engine's sampled LTI."""
    from piezokit.cases.stm.designs import designs

    k = from_system(designs().mimo.K, rate=25_000, name="stm")
    assert (k.order, k.ninputs, k.noutputs) == (22, 3, 3)
    n = 2000
    u = np.random.default_rng(2).uniform(-1, 1, size=(n, 3))
    d = sim.Diagram(k.dt)
    s = d.add(sim.Source(u, "e", width=3))
    kb = d.add(sim.LTI(k.to_statespace(), "K"))
    d.connect(s.output, kb.input)
    d.probe(kb.output, "u")
    eng = np.asarray(d.build().simulate((n - 1) * k.dt, progress=False)["u"]).reshape(n, 3)
    for kind in ("ss", "modal"):
        r = R.realize(k, kind)
        cc = _compile(r, "float64", tmp_path / kind, name="stm")
        y, _ = cc.run(u)
        assert np.max(np.abs(y - eng)) <= 1e-12 * np.max(np.abs(eng)), kind


@needs_cc
@pytest.mark.parametrize("kind", ["ss", "modal", "sos"])
def test_float32_stays_within_its_analysed_bound(kind, tmp_path):
    k = load_design(KY)
    r = R.realize(k, kind)
    cc = _compile(r, "float32", tmp_path)
    rng = np.random.default_rng(3)
    u = np.concatenate([rng.uniform(-20, 20, size=(20000, 1)), np.full((3000, 1), 20.0)])
    u = u.astype(np.float32).astype(float)
    y, _ = cc.run(u)
    err = np.max(np.abs(y.astype(float) - r.simulate(u)))
    bound = reference.float32_error_bound(r, 20.0)[0]
    assert err <= bound
    assert err > 0  # really float32 arithmetic


@needs_cc
def test_saturation_matches_the_engine_saturation_block(tmp_path):
    k = load_design(KY)
    lim = (-8.0, 8.0)
    r = R.realize(k, "ss")
    cc = _compile(r, "float64", tmp_path, c_codegen.COptions(saturation=lim))
    n = 3000
    u = np.random.default_rng(4).uniform(-20, 20, size=(n, 1)) + 10.0
    d = sim.Diagram(k.dt)
    s = d.add(sim.Source(u[:, 0], "e"))
    kb = d.add(sim.LTI(k.to_statespace(), "K"))
    sat = d.add(sim.Saturation(*lim, "sat"))
    d.connect(s.output, kb.input)
    d.connect(kb.output, sat.input)
    d.probe(sat.output, "u")
    eng = np.asarray(d.build().simulate((n - 1) * k.dt, progress=False)["u"]).reshape(n, 1)
    y, nsat = cc.run(u)
    assert np.max(np.abs(y - eng)) <= 1e-12 * 8.0
    assert nsat == int(np.sum(np.abs(eng) >= 8.0)) > 0


@needs_cc
def test_anti_windup_and_feedforward_match_their_reference(tmp_path):
    k = load_design(KY)
    r = R.realize(k, "modal")
    lim = (-8.0, 8.0)
    aw = reference.anti_windup_gain(r)
    s = r.sections[0]
    assert np.max(np.abs(np.linalg.eigvals(s.a - aw @ s.c))) < 1.0
    cc = _compile(r, "float64", tmp_path, c_codegen.COptions(lim, True, True), aw)
    rng = np.random.default_rng(5)
    u = rng.uniform(-20, 20, size=(3000, 1)) + 5.0
    ff = rng.normal(size=(3000, 1))
    y, _ = cc.run(u, ff)
    y0 = reference.simulate_float(r, u, ff=ff, saturation=lim, aw_gain=aw)
    assert np.max(np.abs(y - y0)) <= 1e-12 * 8.0
    # unsaturated, anti-windup changes nothing: the step is the controller plus ff
    y_lin = reference.simulate_float(r, u * 1e-3, ff=ff * 1e-3)
    y2, n2 = cc.run(u * 1e-3, ff * 1e-3)
    assert n2 == 0 and np.max(np.abs(y2 - y_lin)) <= 1e-12 * np.max(np.abs(y_lin))


def test_step_has_no_allocation_and_no_library_call():
    k = load_design(KY)
    for fmt, gen in (("float64", None), ("q31", None)):
        res_r = R.realize(k, "ss")
        if fmt == "q31":
            from piezokit.export import fixed_point as F

            hdr, src = c_codegen.generate_fixed(F.plan(res_r, "q31", 25.0), "k")
        else:
            hdr, src = c_codegen.generate_float(res_r, fmt, "k")
        body = src[src.index("void k_step("):]
        calls = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", body)) - {"k_step", "k_store", "if"}
        assert calls == set(), calls
        assert "#include <math.h>" not in src + hdr and "malloc" not in src
        assert "#include <stdlib.h>" not in src + hdr


def test_refusals_are_one_line_errors():
    with pytest.raises(ExportError, match="unstable"):
        from_system(control.ss([[1.2]], [[1.0]], [[1.0]], [[0.0]], 1e-3))
    with pytest.raises(ExportError, match="non-causal"):
        from_system(control.tf([1.0, 0.0, 0.0], [1.0, 2.0], 1e-3))
    with pytest.raises(ExportError, match="order 70 is beyond"):
        from_system(control.ss(0.5 * np.eye(70), np.ones((70, 1)), np.ones((1, 70)), [[0.0]], 1e-3))
    with pytest.raises(ParameterError, match="rate: required"):
        from_system(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ExportError, match="anti_windup: needs a one-section"):
        k3 = from_system(control.tf([1.0, 0.5], [1.0, 0.2, 0.1, 0.05], 1e-3))
        c_codegen.generate_float(R.realize(k3, "sos"), "float64", "k",
                                 c_codegen.COptions((-1.0, 1.0), True), np.zeros((2, 1)))


@needs_cc
def test_export_writes_a_checked_c_target(tmp_path):
    k = load_design(KY, name="ky")
    res = export(k, tmp_path, fmt="float64", timing_steps=20_000)
    assert {f.name for f in res.files} == {"ky.h", "ky.c", "report.json"}
    assert res.report["check"]["passed"] is True
    assert res.report["time_per_step_s"] > 0
    kinds = {c["kind"] for c in res.report["candidates"]}
    assert kinds == {"ss", "sos", "balanced", "modal"}

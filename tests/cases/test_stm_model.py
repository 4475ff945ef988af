"""Seed 000 STM model: the nonlinear diagram against the design's linear plant, designs, readings."""

import dataclasses as dc

import control
import numpy as np
import pytest

from piezokit.cases.stm import designs as D
from piezokit.cases.stm import model as M
from piezokit.cases.stm import scenario as S
from piezokit.errors import ParameterError, ScenarioError
from piezokit import scenarios


@pytest.fixture(scope="module")
def ds():
    return D.designs()


def test_designs_have_the_papers_orders_and_are_stable(ds):
    rows = {r["design"]: r for r in ds.summary()}
    assert rows["SISO x"]["order"] == 6 and rows["SISO z"]["order"] == 6 and rows["MIMO"]["order"] == 22
    for r in rows.values():
        assert r["stable"]
        assert 0.5 * r["paper_gamma"] < r["gamma"] < 1.5 * r["paper_gamma"]
    K = ds.controller("siso")
    assert K.nstates == 18 and np.allclose(np.asarray(K.D)[0, 2], 0.0)


def test_small_signal_engine_matches_the_design_plant(ds):
    """Case I loop of the nonlinear model (Bouc-Wen + eq 16 compensator, exact eq 12), settled at
    the operating point, under small steps of the x and current references equals the per-axis
    linear design loop (eq 13): same z response after the first 20 µs (the engine samples the
    tunneling block once per step) and the same final values (no sign or unit error in eq 11,
    13, 15). x carries the hysteresis-compensation mismatch, so only its final value is exact."""
    from piezokit.design.plants import stm_siso_problem

    mdl = M.StmModel(coupling="none", noise_asd=0.0)
    dt, ts, dur = 1e-6, 5e-3, 1.5e-3
    dx, di = 1e-9, 0.01 * mdl.i_p
    cm = M.build_diagram(mdl, ds.controller("siso"), dt,
                         pos_ref=lambda t: np.column_stack([dx * (t >= ts), 0 * t]),
                         current_ref=lambda t: mdl.i_p + di * (t >= ts)).build()
    hold = {"pos_ref": np.zeros(2), "i_ref": mdl.i_p}
    pre = cm.simulate(ts - dt, log_every=1, inputs=hold)
    base = cm.simulate(dur, log_every=1, state=pre.final_state, inputs=hold)
    res = cm.simulate(dur, log_every=1, state=pre.final_state)
    t = res.time - res.time[0]
    for ax, sig, step in (("x", "v_x", mdl.sensor_gain * dx), ("z", "v_z", mdl.current_gain * di)):
        G = stm_siso_problem(ax).plant
        cl = control.feedback(control.series(ds.siso[ax].K, G), 1, sign=-1)
        y = np.asarray(control.forced_response(cl, t, step * np.ones(t.size)).outputs).reshape(-1)
        v = (res[sig] - base[sig]) / step
        y = y / step
        assert abs(v[-1] - y[-1]) < 0.03, ax
        if ax == "z":
            late = t > 20e-6
            assert np.abs(v[late] - y[late]).max() < 0.02


def test_tunneling_current_is_zero_beyond_one_nanometre(ds):
    """The exact law of eq 12: a current reference the tip cannot reach inside 1 nm retracts it
    and the current drops to exactly zero (the linearization would go negative)."""
    mdl = M.StmModel(coupling="none", noise_asd=0.0)
    d = M.build_diagram(mdl, ds.controller("siso"), 1e-6, current_ref=lambda t: np.where(t > 1e-4, -1e-9, mdl.i_p))
    res = d.build().simulate(3e-3, log_every=10)
    assert res["d"][-1] > 1e-9 and res["i_t"][-1] == 0.0
    assert res["i_t"].min() >= 0.0


def test_operating_point_and_units():
    m = M.StmModel()
    assert m.i0 * np.exp(-m.k * m.gap) == pytest.approx(0.5e-9)
    assert m.k == pytest.approx(1.65e10) and m.sensor_gain == pytest.approx(2e5)
    hp = m.cross_coupling()
    assert abs(control.dcgain(hp)) < 1e-12
    assert control.dcgain(dc.replace(m, coupling="eq5").cross_coupling()) == pytest.approx(0.06)


@pytest.mark.parametrize("kw, match", [({"coupling": "x"}, "coupling"), ({"compensator": "inverse"}, "compensator"),
                                       ({"gap": 2e-9}, "gap"), ({"noise_asd": -1.0}, "noise_asd")])
def test_bad_model_settings(kw, match):
    with pytest.raises(ParameterError, match=match):
        M.StmModel(**kw)


def test_builtin_scenarios_load_strictly(tmp_path):
    names = [n for n in scenarios.builtin_names() if scenarios._read(n)[1]["model"] == "stm"]
    assert len(names) == 9   # the paper's nine cases (the imaging scenarios have their own model)
    for n in names:
        _, sc = scenarios.load(n)
        assert isinstance(sc, S.Scenario)
    p = tmp_path / "bad.toml"
    p.write_text('model = "stm"\ncase = "IV"\n')
    with pytest.raises(ScenarioError, match="case"):
        scenarios.load(str(p))
    p.write_text('model = "stm"\n[plant]\ncoupling = "none"\n')
    with pytest.raises(ScenarioError, match="coupling"):
        scenarios.load(str(p))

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
    13, 15). x carries the hysteresis compensation, see the eq 16 test below."""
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
    for ax, sig, step in (("z", "v_z", mdl.current_gain * di),):
        G = stm_siso_problem(ax).plant
        cl = control.feedback(control.series(ds.siso[ax].K, G), 1, sign=-1)
        # the current reference passes through the unit-gain current-sensor copy
        cl = control.series(control.tf([1.0], [1.0 / mdl.w(mdl.table1.current_bw), 1.0]), cl)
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
    assert m.coupling == "eq5"  # the printed eq 5-8 (and eq 15) are the default reading
    assert control.dcgain(m.cross_coupling()) == pytest.approx(0.06)
    hp = dc.replace(m, coupling="high_pass").cross_coupling()
    assert abs(control.dcgain(hp)) < 1e-12


@pytest.mark.parametrize("kw, match", [({"coupling": "x"}, "coupling"), ({"compensator": "inverse"}, "compensator"),
                                       ({"gap": 2e-9}, "gap"), ({"noise_asd": -1.0}, "noise_asd"),
                                       ({"reference_filter": "lead"}, "reference_filter"),
                                       ({"compensator_lead": 0.5}, "compensator_lead")])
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


def _x_step(ds, compensator, dx, lead=10.0):
    """Engine (case I, settled at the origin) against the SISO design loop for an x step dx (m)."""
    from piezokit.design.plants import stm_siso_problem

    mdl = M.StmModel(coupling="none", noise_asd=0.0, compensator=compensator, compensator_lead=lead)
    dt, ts, dur = 1e-6, 5e-3, 4e-4
    cm = M.build_diagram(mdl, ds.controller("siso"), dt,
                         pos_ref=lambda t: np.column_stack([dx * (t >= ts), 0 * t])).build()
    hold = {"pos_ref": np.zeros(2), "i_ref": mdl.i_p}
    pre = cm.simulate(ts - dt, log_every=1, inputs=hold)
    base = cm.simulate(dur, log_every=1, state=pre.final_state, inputs=hold)
    res = cm.simulate(dur, log_every=1, state=pre.final_state)
    t = res.time - res.time[0]
    step = mdl.sensor_gain * dx
    v = (res["v_x"] - base["v_x"]) / step
    lin = control.feedback(control.series(ds.siso["x"].K, stm_siso_problem("x").plant), 1, sign=-1)
    y = np.asarray(control.forced_response(lin, t, step * np.ones(t.size)).outputs).reshape(-1) / step
    # the compensated plant of the amplifier-copy reading, linearized at the virgin state
    # (x_h ≈ Γ v): D_v (G_h − Γ)(s + b) / (G_h s + (G_h − Γ) b), b the amplifier bandwidth a
    # times the compensator lead b/a (b = a without the lead)
    h = mdl.hysteresis
    a = mdl.w(mdl.table1.amp_bw) * (mdl.compensator_lead or 1.0)
    lag_lead = control.tf([h.gain - h.gamma, (h.gain - h.gamma) * a], [h.gain, (h.gain - h.gamma) * a])
    lin2 = control.feedback(control.series(ds.siso["x"].K, lag_lead, stm_siso_problem("x").plant), 1, sign=-1)
    y2 = np.asarray(control.forced_response(lin2, t, step * np.ones(t.size)).outputs).reshape(-1) / step
    k = np.argmin(np.abs(t - 1e-4))
    return v, y, y2, k


def test_eq16_model_behind_an_amplifier_copy_follows_its_linearization(ds):
    """The eq 16 compensator whose Bouc-Wen model is driven through a copy of the amplifier
    sees exactly the plant's hysteresis input. For a 0.01 nm x step (Bouc-Wen in its linear
    range, x_h ≈ Γ v) the engine follows the linear loop of the compensated plant: the design
    plant times the lag-lead that compensating behind the amplifier lag leaves (pole 1.5 kHz,
    zero 4 kHz without the lead; 15 / 40 kHz with it). Without the lead that lag-lead sits at
    the x crossover and the engine departs from the design loop; with it, engine and design
    loop agree. The round-2 reading (model on the unfiltered command) departs from both."""
    v, y, y2, k = _x_step(ds, "amplifier", 1e-11, lead=0.0)
    assert np.abs(v - y2).max() < 0.05
    assert np.abs(v - y).max() > 0.1        # the design loop ignores the lag-lead
    v, y, y2, k = _x_step(ds, "amplifier", 1e-11)
    assert np.abs(v - y2).max() < 0.05
    assert np.abs(v - y).max() < 0.05       # with the lead: engine = design loop
    v1, y1, _, k1 = _x_step(ds, "amplifier", 1e-9)
    assert abs(v1[k1] - y1[k1]) < 0.1 and abs(v1[-1] - 1.0) < 0.1
    vu, yu, _, ku = _x_step(ds, "unfiltered", 1e-9)
    assert yu[ku] - vu[ku] > 0.3             # round 2: 19 % against 56 % at 0.1 ms


def test_current_step_true_current_is_safe(ds):
    """Case III current step 0.25 → 0.5 nA in the nonlinear engine: with the reference through
    the current-sensor copy the TRUE current overshoots < 5 % and settles ≤ 0.5 ms (paper
    0.2 ms); without it the tip is over-driven (the linear design loop's own true current
    overshoots by > 100 %: nothing in eq 24 weights i_t in volts)."""
    from piezokit.cases.stm import metrics as MT

    t0, dur = 1e-3, 1.8e-3
    out = {}
    for rf in ("sensor", "none"):
        m = M.StmModel(noise_asd=0.0, reference_filter=rf)
        ip = m.i_p
        d = M.build_diagram(m, ds.controller("mimo"), 1e-6, current_ref=lambda t: np.where(t >= t0, ip, ip / 2))
        res = d.build().simulate(dur, log_every=1)
        out[rf] = MT.step_figures(res.time, res["i_t"], t0, ip / 2, ip)
    assert out["sensor"]["overshoot_pct"] < 5.0 and out["sensor"]["settling_ms"] <= 0.5
    assert out["none"]["overshoot_pct"] > 100.0
    # the linear design loop agrees: the true current i_t = -k i_p d overshoots without the filter
    mdl = M.StmModel()
    Kz = ds.siso["z"].K
    gi = control.series(mdl.amplifier(), mdl.z_piezo(), control.ss([], [], [], [[mdl.k * mdl.i_p]]))
    gv = control.series(gi, mdl.current_sensor())
    ti = control.series(control.feedback(Kz, gv, sign=-1), gi)
    tf = np.linspace(0, 5e-4, 20001)
    yi = control.step_response(ti, tf).outputs.reshape(-1)
    assert yi.max() / yi[-1] > 2.0
    rf = control.tf([1.0], [1.0 / mdl.w(mdl.table1.current_bw), 1.0])
    yf = control.step_response(control.series(rf, ti), tf).outputs.reshape(-1)
    assert yf.max() / yf[-1] < 1.05


def test_mimo_synthesis_is_the_same_whatever_the_blas_thread_count():
    """The γ bisection amplifies a different summation order: unpinned, one and two OpenBLAS
    threads give different MIMO controllers (γ 1.0789 against 1.0831 here). ``designs`` pins
    the pool to one thread, so the controller is bit-identical under any outer limit."""
    from threadpoolctl import threadpool_limits

    from piezokit.design.plants import stm_mimo_problem

    prob = stm_mimo_problem(coupling="eq5")
    out = {}
    for n in (1, 2):
        with threadpool_limits(limits=n):
            d = D._synth(prob)
        out[n] = (d.gamma, np.asarray(d.K.A), np.asarray(d.K.B), np.asarray(d.K.C), np.asarray(d.K.D))
    assert out[1][0] == out[2][0]
    for a, b in zip(out[1][1:], out[2][1:]):
        assert np.array_equal(a, b)

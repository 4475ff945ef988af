"""Seed 001 case study: the virtual piezocantilever and the procedure run on it.

One module-scoped run of steps 1–6 (shortened creep record and sweeps) feeds most tests; the
creep test runs its own 600 s records.
"""

import ast
import json
from pathlib import Path

import control
import numpy as np
import pytest

from piezokit import sim
from piezokit.cases.cantilever import characterize as C
from piezokit.cases.cantilever import procedure as P
from piezokit.cases.cantilever import reproduce as R
from piezokit.cases.cantilever import synthesis as SY
from piezokit.cases.cantilever.plant import Bench, make_bench
from piezokit.errors import DiagramError

from _schema import check_case_document

PKG = Path(__file__).resolve().parents[2] / "src" / "piezokit" / "cases" / "cantilever"


@pytest.fixture(scope="module")
def run():
    steps, quantities = R.run(creep_duration=30.0, sweep_points=6, harmonic_points=4)
    return steps, {q.name: q for q in quantities}


def q(run, prefix):
    names = [n for n in run[1] if n.startswith(prefix)]
    assert len(names) == 1, f"{prefix!r} matches {names}"
    return run[1][names[0]].ours


# ------------------------------------------------------------------ the bench hides the plant

@pytest.mark.parametrize("module", ["procedure", "characterize", "synthesis", "closed_loop", "report",
                                    "../results"])   # results.py moved to the shared piezokit.cases.results
def test_procedure_modules_do_not_import_the_plant(module):
    tree = ast.parse((PKG / f"{module}.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert not (node.module or "").endswith("plant"), f"{module} imports {node.module}"
            assert "plant" not in [a.name for a in node.names] or node.module != "piezokit.cases.cantilever"
        if isinstance(node, ast.Import):
            assert not any(a.name.endswith("cantilever.plant") for a in node.names)


def test_bench_exposes_only_the_setup_specification():
    b = make_bench()
    assert isinstance(b, Bench)
    assert not hasattr(b, "__dict__")          # slots only: no hidden attribute to read
    public = {a for a in dir(b) if not a.startswith("_")}
    assert public == {"sample_rate", "resolution", "voltage_limit", "experiments", "dt", "measure", "run_loop"}
    assert (b.sample_rate, b.resolution, b.voltage_limit) == (5000.0, 0.01, 100.0)


def test_loop_wiring_rejects_continuous_controllers_and_plant_access():
    b = make_bench()

    def continuous(w):
        w.add(sim.LTI(control.tf([1.0], [1.0, 1.0]), "K"))

    with pytest.raises(DiagramError, match="discrete at 5000 Hz"):
        b.run_loop(continuous, 0.01)

    def sneaky(w):
        w.probe(w.actuator.block.outputs[0], "sat")   # the range block is public: allowed
        src = w.add(sim.Source(0.0, "r"))
        w.connect(src.output, w.actuator[0])
        w.connect(src.output, w.actuator[1])
        w.add(sim.Gain(1.0, "p_hy"))                  # plant names are reserved

    with pytest.raises(DiagramError, match="reserved"):
        b.run_loop(sneaky, 0.01)


def test_measurements_are_quantized_and_noisy():
    b = make_bench()
    m1 = b.measure(np.full(2000, 10.0))
    m2 = b.measure(np.full(2000, 10.0))
    assert np.allclose(np.round(m1.y / 0.01) * 0.01, m1.y, atol=1e-9)
    assert not np.array_equal(m1.y, m2.y)      # fresh noise per experiment
    assert m1.time[1] == pytest.approx(2e-4)


# ------------------------------------------------------------------ the plant matches the paper

@pytest.mark.slow
def test_plant_characterization_matches_the_paper(run):
    assert q(run, "V_Y→Y hysteresis") == pytest.approx(17.0, abs=1.5)
    assert q(run, "V_Z→Z hysteresis") == pytest.approx(16.67, abs=1.5)
    assert q(run, "V_Y→Y output peak-to-peak") == pytest.approx(42.0, rel=0.08)
    assert q(run, "V_Z→Z output peak-to-peak") == pytest.approx(120.0, rel=0.08)
    assert q(run, "Y_RH step 20 µm: overshoot") == pytest.approx(77.0, abs=6.0)
    assert 5400 <= q(run, "Y_RH step: ringing") <= 6101
    assert q(run, "Z_RH step 60 µm: overshoot") == pytest.approx(4.8, abs=1.5)
    assert q(run, "∂Y/∂Z_RV") == pytest.approx(0.2, abs=0.02)
    assert abs(q(run, "∂Z/∂Y_RV")) < 0.03
    assert q(run, "Z_RV step 60 µm → Y final") == pytest.approx(4.0, abs=1.0)
    assert q(run, "compliance c_Y") == pytest.approx(0.625, rel=0.05)
    assert q(run, "compliance c_Z") == pytest.approx(5.0, rel=0.05)


@pytest.mark.slow
def test_creep_over_600_s():
    b = make_bench(seed=7)
    ff = P.Feedforward(_identity_inverse(1 / 0.5), _identity_inverse(1 / 1.5))
    t = np.arange(int(600 * 5000) + 1) / 5000
    step = np.where(t >= 0.02, 1.0, 0.0)
    mz = P._apply(b, ff, 0 * step, 60.0 * step)
    assert C.creep_drift(t, mz.z, 0.02) == pytest.approx(15.0, rel=0.2)


def _identity_inverse(gain):
    from piezokit.hysteresis import PIParams
    return PIParams(np.array([0.0]), np.array([gain]))


# ------------------------------------------------------------------ the procedure's results

@pytest.mark.slow
def test_pi_models_recover_the_measured_loops(run):
    fits = run[0]["2"].data["fits"]
    assert fits["z"].rms_pct < 1.0          # Z is symmetric: the PI model fits it
    assert fits["y"].rms_pct > fits["z"].rms_pct   # Y is asymmetric: it cannot, fully
    assert fits["y"].model.n == fits["z"].model.n == 15


@pytest.mark.slow
def test_inverse_removes_z_hysteresis_and_halves_y(run):
    z = q(run, "Z_RH→Z residual hysteresis")
    y = q(run, "Y_RH→Y residual hysteresis")
    assert z < 1.5
    assert y < 0.5 * q(run, "V_Y→Y hysteresis")
    assert y > 2 * z                        # the asymmetry survives a symmetric model


@pytest.mark.slow
def test_second_order_identification_and_shaper(run):
    s3 = run[0]["3"]
    fit = s3.data["fit2"]
    assert fit.omega_n == pytest.approx(q(run, "Y_RH step: ringing"), rel=0.05)
    assert 0.01 < fit.zeta < 0.05
    assert q(run, "Y step without shaper") > 60.0
    assert q(run, "Y step with the 4-impulse shaper") < 5.0
    f, m0, m4 = s3.data["harmonic"]
    assert m0.max() > 3.0 and m4.max() < 1.3


@pytest.mark.slow
def test_identified_model_predicts_new_measurements(run):
    """G_Y = α·D_YY predicts a repeated 20 µm step on a fresh bench closely, and a 12 µm step
    (another point of the residual hysteresis) within the identified uncertainty W_Ye."""
    steps = run[0]
    G = steps["4"].data["G"]["y"]
    w_e = steps["4"].data["quad"]["y"].w_e
    ff = steps["3"].data["ff"]
    b = make_bench(seed=11)
    for height, tol in ((20.0, 0.03), (12.0, None)):
        t, r, m = P._step_record(b, ff, "y", height, 0.2)
        tt = t[t >= 0.02] - 0.02
        pred = np.asarray(control.step_response(height * G, tt).outputs).ravel()
        meas = m.y[t >= 0.02]
        if tol is not None:
            assert np.sqrt(np.mean((pred - meas) ** 2)) < tol * height
        else:
            ratio = np.mean(meas[-200:]) / np.mean(pred[-200:])
            assert abs(ratio - 1) <= w_e
            shape = meas / np.mean(meas[-200:]) - pred / np.mean(pred[-200:])
            assert np.sqrt(np.mean(shape**2)) < 0.05


@pytest.mark.slow
def test_quadrilateral_encloses_the_loops(run):
    s4 = run[0]["4"]
    qy = s4.data["quad"]["y"]
    assert qy.alpha_min < qy.alpha < qy.alpha_max
    assert q(run, "α_Y nominal") == pytest.approx(1.01, abs=0.05)
    assert q(run, "α_Z nominal") == pytest.approx(0.99, abs=0.05)
    assert 0 < s4.data["quad"]["z"].w_e < qy.w_e


@pytest.mark.slow
def test_reduced_discrete_controllers_are_stable(run):
    s5 = run[0]["5"]
    for axis, order in (("y", 2), ("z", 4)):
        r = s5.data[axis]
        assert r["full"].stable and np.isfinite(r["full"].gamma)
        assert r["reduced"].order == order and r["reduced"].stable
        assert r["reduced"].gamma < 1.2 * r["full"].gamma
        assert r["check"].stable and r["check"].spectral_radius < 1
        assert r["Kd"].dt == pytest.approx(2e-4)


@pytest.mark.slow
def test_closed_loop_on_the_bench(run):
    assert q(run, "Y_R steps ±20 µm: max overshoot") < 2.0
    assert q(run, "Z_R steps ±60 µm: max overshoot") < 2.0
    # integral action (W1 pole at −1e-3 rad/s): the static error tends to zero as in Fig. 26
    assert q(run, "Y_R steps: max static error") < 0.2
    assert q(run, "Z_R steps: max static error") < 0.2
    # the slow closed-loop mode is still there 0.25–0.3 s after a Y step (see the next tests)
    assert q(run, "Y_R steps: max error 0.25–0.3 s after the step") > 0.2
    # settling read with the 5 % band the weights encode (see the next test): Z within 20 % of the
    # paper's 70 ms, Y within 20 % of its 40 ms; the 2 % reading is longer (Y: the slow tail)
    assert 56.0 <= q(run, "Z_R steps: max 5 % settling time") <= 84.0
    assert 32.0 <= q(run, "Y_R steps: max 5 % settling time") <= 48.0
    assert q(run, "Y_R steps: max 2 % settling time") > q(run, "Y_R steps: max 5 % settling time")
    assert q(run, "Z_R steps: max 2 % settling time") > q(run, "Z_R steps: max 5 % settling time")
    assert q(run, "max |Z/Y_R|") < -30.0
    assert q(run, "max |Y/Z_R|") < -20.0
    assert q(run, "max |Y/Y_R|") < 0.5


@pytest.mark.slow
def test_feedback_is_what_rejects_the_forces(run):
    """Same references without the feedback controllers: the force stays in the output."""
    steps = run[0]
    from piezokit.cases.cantilever import closed_loop as CL
    ff = steps["3"].data["ff"]
    b = make_bench(seed=3)
    res = b.run_loop(CL.make_attach(ff, None, None, 0.0, 0.0, 5000.0, feedback=False), 0.3,
                     f_y=lambda t: 20.0 * (t >= 0.05))
    assert np.mean(res["Y"][-200:]) == pytest.approx(12.5, rel=0.1)
    fo = steps["6"].data["force_readings"]
    assert abs(fo["y"]["final"]) < 1.0


@pytest.mark.slow
def test_report_and_json(run, tmp_path, monkeypatch):
    monkeypatch.setattr(R, "run", lambda **kw: (run[0], list(run[1].values())))
    out = R.reproduce(tmp_path, as_json=True)
    check_case_document(out)
    json.dumps(out)
    assert (tmp_path / "report.html").exists()
    assert len(list(tmp_path.glob("fig*.png"))) >= 11


# ------------------------------------------------------------------ what the weights fix

def _paper_plant(axis):
    from piezokit.design.plants import cantilever_plant
    return cantilever_plant(axis)


@pytest.mark.parametrize("axis, w_e", [("y", 0.33), ("z", 0.024)])
def test_gamma_is_design_fixed(axis, w_e):
    """γ_Y, γ_Z are set by W1·W2 whatever the plant: the paper's model, 0.5× and 2× of it and a
    first-order lag give the same γ (so the rows are marked design-fixed); moving W1's pole from
    −0.75 to the near-integrator −1e-3 does not change it either."""
    from piezokit.cases.cantilever import synthesis as SY

    G = _paper_plant(axis)
    s = control.tf("s")
    gammas = [SY.full_order_design(g, w_e, axis).gamma for g in (G, 0.5 * G, 2.0 * G, 1 / (s / 300 + 1))]
    assert max(gammas) / min(gammas) < 1.02
    assert SY.full_order_design(G, w_e, axis, SY.PRINTED_W1_POLE).gamma == pytest.approx(gammas[0], rel=0.01)
    # the claim can fail: an uncertainty weight 10× larger does change γ
    assert SY.full_order_design(G, 10 * w_e + 2.0, axis).gamma > 1.1 * gammas[0]


def _step_error(G, K, t):
    T = control.feedback(control.ss(G) * K, 1)
    tt = np.linspace(0.0, max(t), 20001)
    y = control.step_response(T, tt).outputs.ravel()
    return [abs(1.0 - np.interp(ti, tt, y)) for ti in t]


def test_paper_controllers_leave_a_static_error_on_the_paper_models():
    """Why W1 gets an integrator: eq 25–26 on eq 16 leave > 1 % at 0.3 s and 1.5 s (the printed
    W1 bounds |S(0)| by γ/100), not the zero of Fig. 26."""
    s = control.tf("s")
    k_y = 0.245 * (s + 531) * (s + 2.84) / ((s + 6) * (s + 0.75))
    k_z = (539 * (s + 327) * (s + 0.0059) * (s**2 - 8488 * s + 4.1e6)
           / ((s + 1.4e6) * (s + 1.2e4) * (s + 0.75) * (s + 0.0055)))
    for axis, K in (("y", k_y), ("z", k_z)):
        assert min(_step_error(_paper_plant(axis), K, (0.3, 1.5))) > 0.01


def test_settling_band_is_the_one_the_weights_encode():
    """W1's corner 75 rad/s and W_Y1·W_Y2's 150 rad/s are 3/t_s for the 40 ms and 20 ms
    specifications: the first-order templates settle in t_s within 5 %, not within 2 %."""
    from piezokit.design import step_metrics

    s = control.tf("s")
    ws = SY.weights("y", SY.PRINTED_W1_POLE)
    w1w2 = control.minreal(ws["W1"] * ws["W2"], verbose=False)
    assert float(np.squeeze(control.dcgain(w1w2))) == pytest.approx(150 / 6, rel=1e-6)
    for corner, spec in ((75.0, 0.040), (150.0, 0.020)):
        tmpl = corner / (s + corner)
        ts5 = step_metrics(tmpl, t_final=10 * spec, band=C.SETTLING_BAND).settling_time
        assert ts5 == pytest.approx(spec, rel=0.01)
        assert step_metrics(tmpl, t_final=10 * spec, band=0.02).settling_time > 1.25 * spec


def test_paper_controllers_settle_as_the_paper_reports_with_the_5_percent_band():
    """The paper's K_Z (eq 26) on its D_ZZ (eq 16) settles within 5 % of its final value in about
    the 70 ms of Fig. 26, and in about 90 ms within 2 %; its K_Y on D_YY inside the 40 ms."""
    s = control.tf("s")
    k_y = 0.245 * (s + 531) * (s + 2.84) / ((s + 6) * (s + 0.75))
    k_z = (539 * (s + 327) * (s + 0.0059) * (s**2 - 8488 * s + 4.1e6)
           / ((s + 1.4e6) * (s + 1.2e4) * (s + 0.75) * (s + 0.0055)))
    t = np.linspace(0.0, 1.0, 20001)
    ts = {}
    for axis, K in (("y", k_y), ("z", k_z)):
        y = control.step_response(control.feedback(control.ss(_paper_plant(axis)) * K, 1), t).outputs.ravel()
        rd = {band: C.read_step(t, y, 0.0, 1.0, band=band, baseline=0.0).settling_time for band in (0.05, 0.02)}
        ts[axis] = rd
    assert ts["z"][0.05] == pytest.approx(0.070, rel=0.1)
    assert ts["z"][0.02] > 1.2 * 0.070
    # Y: 31 ms, inside the 40 ms specification the paper says is met ("unchanged")
    assert 0.025 < ts["y"][0.05] < 0.040


def test_near_integrator_w1_removes_the_static_error_on_the_paper_models():
    from piezokit.cases.cantilever import synthesis as SY

    for axis, w_e, order in (("y", 0.2, 2), ("z", 0.002, 4)):
        G = _paper_plant(axis)
        full = SY.full_order_design(G, w_e, axis)
        printed = SY.full_order_design(G, w_e, axis, SY.PRINTED_W1_POLE)
        e_int = _step_error(G, full.K, (0.3, 1.5))
        e_printed = _step_error(G, printed.K, (0.3, 1.5))
        assert e_int[1] < 0.002 < e_printed[1]
        if axis == "z":
            assert e_int[0] < 0.002
        else:        # Y: the slow mode near −3 rad/s is still 1 % at 0.3 s
            assert e_int[0] > 0.005

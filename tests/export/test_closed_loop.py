"""The compiled C as the controller of the paper scenarios, plant simulated by piezokit."""

from pathlib import Path

import control
import numpy as np
import pytest

from piezokit.design.discretize import check_discrete_loop
from piezokit.design.plants import cantilever_plant
from piezokit.export import build
from piezokit.export import realization as R
from piezokit.export import verify as V
from piezokit.export.controller import from_system, load_design
from piezokit.export.targets import export

needs_cc = pytest.mark.skipif(build.find_compiler() is None, reason="no C compiler (cc) on PATH")
KY = Path(__file__).parents[2] / "examples" / "export" / "ky.json"


def _steps(n, amp=20.0, at=50):
    r = np.zeros((n, 1))
    r[at:] = amp
    return r


@needs_cc
@pytest.mark.parametrize("fmt", ["float64", "float32", "q31"])
def test_cantilever_ky_at_5khz_compiled_c_in_the_loop(fmt, tmp_path):
    k = load_design(KY, name="ky")
    G = cantilever_plant("y")
    r = _steps(1500)
    eng = V.engine_loop(G, k.to_statespace(), r, k.sample_rate)
    ideal = V.sampled_loop(G, V.FloatStepper(R.direct(k)).step, r, k.sample_rate)
    # the Python loop is the engine's loop
    assert np.max(np.abs(ideal.y - eng.y)) <= 1e-12 * 20.0
    res = export(k, tmp_path, fmt=fmt, input_range=25.0, timing_steps=0)
    st = res.compiled.stepper()
    step = st.step if res.plan is None else V.FixedStepper(st.step, res.plan).step
    ex = V.sampled_loop(G, step, r, k.sample_rate)
    cost = V.closed_loop_cost(ideal, ex)
    if fmt == "float64":
        assert cost["max_output_difference_rel"] <= 1e-12
    else:
        assert 0 < cost["max_output_difference_rel"] <= 1e-4
    assert abs(ideal.y[-1, 0] - 20.0) < 1.0  # the loop tracks the 20 µm step
    assert np.max(np.abs(ex.e)) <= 25.0  # the error stayed within the stated input range


@needs_cc
def test_saturated_loop_matches_the_engine_and_anti_windup_helps(tmp_path):
    """A 30 µm demand the ±25 actuator cannot reach (u would need ~35), then back to 10 µm:
    plain saturation winds the near-integrator up; back-calculation recovers faster."""
    k = load_design(KY, name="ky")
    G = cantilever_plant("y")
    lim = (-25.0, 25.0)
    r = np.zeros((3000, 1))
    r[50:], r[1000:] = 30.0, 10.0
    eng = V.engine_loop(G, k.to_statespace(), r, k.sample_rate, actuator=lim)
    plain = export(k, tmp_path / "plain", fmt="float64", realization="ss", saturation=lim, timing_steps=0)
    ex = V.sampled_loop(G, plain.compiled.stepper().step, r, k.sample_rate)
    assert np.max(np.abs(ex.y - eng.y)) <= 1e-12 * 30.0
    assert np.max(np.abs(ex.u)) == pytest.approx(25.0)  # it did saturate
    aw = export(k, tmp_path / "aw", fmt="float64", realization="ss", saturation=lim, anti_windup=True,
                timing_steps=0)
    ex_aw = V.sampled_loop(G, aw.compiled.stepper().step, r, k.sample_rate)
    ref = V.sampled_loop(G, V.FloatStepper(R.direct(k), saturation=lim, aw_gain=aw.aw_gain).step, r,
                         k.sample_rate)
    assert np.max(np.abs(ex_aw.y - ref.y)) <= 1e-12 * 30.0
    assert np.mean(np.abs(ex_aw.e[1000:])) < 0.5 * np.mean(np.abs(ex.e[1000:]))


@pytest.fixture(scope="module")
def stm():
    from piezokit.cases.stm.designs import designs, loop_plant

    return designs().mimo.K, loop_plant()


def test_stm_mimo_sampled_loop_is_unstable_at_25khz(stm):
    """Why the STM loop is verified at 1 MHz: the 22-state controller (poles up to 4.5e6 rad/s)
    and the amplifier-filtered plant do not close at 25 kHz."""
    K, G = stm
    assert check_discrete_loop(G, K, 25e3).spectral_radius > 1.0
    assert check_discrete_loop(G, K, 1e6).stable


@needs_cc
def test_stm_mimo_compiled_c_in_the_loop_at_1mhz(stm, tmp_path):
    K, G = stm
    k = from_system(K, rate=1e6, name="stm")
    n = 4000
    r = np.zeros((n, 3))
    r[100:, 0], r[1500:, 1], r[2500:, 2] = 0.1, 0.05, 0.02
    eng = V.engine_loop(G, k.to_statespace(), r, k.sample_rate)
    res = export(k, tmp_path, fmt="float64", realization="ss", timing_steps=0)
    ex = V.sampled_loop(G, res.compiled.stepper().step, r, k.sample_rate)
    assert np.all(np.isfinite(ex.y))
    assert np.max(np.abs(ex.y - eng.y)) <= 1e-9 * 0.1
    assert np.max(np.abs(ex.e[-200:, 0])) < 0.1  # tracking, not just finite


@needs_cc
def test_q31_closed_loop_is_bit_exact_against_the_reference_model_in_the_loop(tmp_path):
    """The integer model stepped with the same plant gives the same commands, bit for bit."""
    from piezokit.export.fixed_point import FixedModelStepper

    k = load_design(KY, name="ky")
    G = cantilever_plant("y")
    r = _steps(800)
    res = export(k, tmp_path, fmt="q31", input_range=25.0, timing_steps=0)
    c_loop = V.sampled_loop(G, V.FixedStepper(res.compiled.stepper().step, res.plan).step, r, k.sample_rate)
    model = FixedModelStepper(res.plan)
    m_loop = V.sampled_loop(G, V.FixedStepper(model.step, res.plan).step, r, k.sample_rate)
    assert np.array_equal(c_loop.u, m_loop.u)
    assert model.saturations == 0

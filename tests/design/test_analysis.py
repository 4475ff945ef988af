"""Weights, plants, robustness, margins, reduction, discretization, PID, shaping."""

import math
import warnings

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from piezokit.design import (PID, RegularizationWarning, balanced_reduction, binomial_shaper,
                             cantilever_problem, check_discrete_loop, discretize, error_weight,
                             hinf_synthesis, loop_margins, makeweight, multiplicative_uncertainty_weight,
                             output_weight, reduce_design, residual_vibration, robust_stability,
                             sensitivity_curve, simulate_loop, step_metrics, stick_slip_problem,
                             stm_mimo_problem, uncertainty_coverage, zv_shaper, zvd_shaper)
from piezokit.errors import ParameterError


def mag(sys, w):
    return np.abs(np.asarray(control.frequency_response(sys, np.atleast_1d(w)).frdata)).reshape(-1)


# ---------------------------------------------------------------- weights

def test_error_weight_eq18_transfer_function():
    w = error_weight(-75, 1000, 6)
    eps, n, om = 10 ** (-75 / 20), 10 ** (6 / 20), 2 * np.pi * 1000
    ref = control.tf([1 / n, om], [1, om * eps])
    f = np.logspace(-3, 7, 30)
    np.testing.assert_allclose(mag(w, f), mag(ref, f), rtol=1e-9)
    assert 1 / mag(w, 1e-6)[0] == pytest.approx(eps, rel=1e-6)
    assert 1 / mag(w, 1e12)[0] == pytest.approx(n, rel=1e-6)


def test_output_weight_eq21_transfer_function():
    w = output_weight(3.5, 2000, -45, frequency_unit="rad/s")
    eps, n, om = 10 ** (-45 / 20), 10 ** (3.5 / 20), 2000.0
    ref = control.tf([1, om / n], [eps, om])
    f = np.logspace(-2, 8, 30)
    np.testing.assert_allclose(mag(w, f), mag(ref, f), rtol=1e-9)


def test_weight_shape_errors():
    with pytest.raises(ParameterError, match="low-frequency"):
        error_weight(6, 1000, -75)
    with pytest.raises(ParameterError, match="low-frequency"):
        output_weight(-45, 2000, 3.5)
    with pytest.raises(ParameterError, match="one gain above 1"):
        makeweight(2.0, 10.0, 3.0)
    with pytest.raises(ParameterError, match="frequency_unit"):
        error_weight(-75, 1000, 6, frequency_unit="kHz")


@given(st.floats(1.5, 1e4), st.floats(1e-2, 1e5), st.floats(1e-4, 0.9))
def test_makeweight_gains(g0, wc, gi):
    w = makeweight(g0, wc, gi)
    assert mag(w, 1e-9 * wc)[0] == pytest.approx(g0, rel=1e-6)
    assert mag(w, wc)[0] == pytest.approx(1.0, rel=1e-9)
    assert mag(w, 1e12 * wc)[0] == pytest.approx(gi, rel=1e-3)


# ---------------------------------------------------------------- plants

def test_stm_mimo_signals_and_order():
    prob = stm_mimo_problem()
    assert prob.P.nstates == 22
    assert prob.P.input_labels == ["v_xr", "v_yr", "v_zr", "z_S", "n", "u_x", "u_y", "u_z"]
    assert prob.P.output_labels == ["y_x1", "y_x2", "y_y1", "y_y2", "y_z1", "y_z2",
                                    "v_xe", "v_ye", "v_ze"]
    D = np.asarray(prob.P.D)
    assert D[8, 4] == -1.0 and D[6, 0] == 1.0  # P95 = -1, P71 = 1 (eq 24)


def test_stick_slip_eq1_matrix():
    s = control.tf("s")
    G = 2.0 / (s + 3)
    w1, w2, wd, wt = 4 / (s + 1), 0.5, 0.3, (s + 2) / (s + 20)
    prob = stick_slip_problem(G, w1, w2, wd, wt)
    K = control.tf([5.0, 2.0], [1.0, 0.0001])
    cl = prob.P.lft(control.ss(K), ny=1, nu=1)
    w = 1.7
    S = 1 / (1 + G * K)
    T = G * K * S
    expected = [[w1 * S, -w1 * S * G * wd, -w1 * S],
                [w2 * K * S, -w2 * T * wd, -w2 * K * S],
                [wt * T, wt * S * G * wd, -wt * T]]
    H = np.asarray(control.frequency_response(cl, [w]).frdata)[:, :, 0]
    for i in range(3):
        for j in range(3):
            e = expected[i][j]
            val = complex(control.frequency_response(e, [w]).frdata.reshape(-1)[0]) if not isinstance(e, float) else e
            assert H[i, j] == pytest.approx(val, rel=1e-6, abs=1e-12)


# ---------------------------------------------------------------- robustness

def test_uncertainty_weight_covers_gain_and_delay():
    w, kbar = multiplicative_uncertainty_weight(0.02, 0.03, 1e-4)
    assert kbar == pytest.approx(0.025)
    assert uncertainty_coverage(w, 0.02, 0.03, 1e-4) >= 0.999
    assert mag(w, 1e-6)[0] == pytest.approx(0.2, rel=1e-6)  # r_k = 0.01/0.05
    w0, _ = multiplicative_uncertainty_weight(0.02, 0.03, 1e-4, corrected=False)
    assert uncertainty_coverage(w0, 0.02, 0.03, 1e-4) < 1.0


def test_robust_stability_small_gain():
    G = control.tf([1.0], [1.0, 1.0])
    K = control.tf([2.0], [1.0])
    T = G * K / (1 + G * K)  # 2/(s+3), peak 2/3
    assert robust_stability(G, K, 1.4).robust
    r = robust_stability(G, K, 1.6)
    assert not r.robust and r.peak == pytest.approx(1.6 * 2 / 3, rel=1e-6)
    del T


def test_margins_analytic_third_order():
    k = 2.0
    L = control.tf([k], [1, 3, 2, 0])  # k/(s(s+1)(s+2)): GM = 6/k at sqrt(2)
    m = loop_margins(L)
    assert m.gain_margin == pytest.approx(6 / k, rel=1e-9)
    assert m.phase_crossover == pytest.approx(math.sqrt(2), rel=1e-9)
    assert m.stable


def test_margins_lightly_damped_discrete_loop_vs_brute_force():
    wn, z = 2 * np.pi * 2061, 0.005
    G = control.tf([wn**2], [1, 2 * z * wn, wn**2]) * control.tf([300.0], [1, 300.0])
    Kd = discretize(control.tf([0.8, 200.0], [1.0, 0.0]) * 0.5, 25000.0, "tustin")
    L = discretize(G, 25000.0, "zoh") * Kd
    m = loop_margins(L)
    w = np.linspace(1.0, np.pi * 25000, 2_000_000)
    Ltf = control.tf(L)
    zz = np.exp(1j * w / 25000.0)
    h = np.polyval(Ltf.num[0][0], zz) / np.polyval(Ltf.den[0][0], zz)  # brute force, 2e6 points
    assert m.sensitivity_peak == pytest.approx(np.max(np.abs(1 / (1 + h))), rel=1e-3)
    idx = np.nonzero(np.sign(h.imag[:-1]) != np.sign(h.imag[1:]))[0]
    neg = [-1 / h.real[i] for i in idx if h.real[i] < 0]
    assert m.gain_margin == pytest.approx(min(neg, key=lambda g: abs(math.log(g))), rel=1e-3)


def test_step_metrics_second_order():
    z, wn = 0.2, 10.0
    sys = control.tf([wn**2], [1, 2 * z * wn, wn**2])
    sm = step_metrics(sys, t_final=5.0, n=20000)
    assert sm.overshoot == pytest.approx(100 * math.exp(-z * math.pi / math.sqrt(1 - z * z)), rel=1e-3)
    assert sm.static_error == pytest.approx(0.0, abs=1e-12)
    assert sm.settling_time == pytest.approx(4 / (z * wn), rel=0.25)


# ---------------------------------------------------------------- reduction

@pytest.fixture(scope="module")
def cantilever_designs():
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegularizationWarning)
        for ax in ("y", "z"):
            p = cantilever_problem(ax)
            out[ax] = hinf_synthesis(p.P, 1, 1, regularize=True)
    return out


@pytest.mark.parametrize("axis,order", [("y", 2), ("z", 4)])
def test_seed001_reduction_loops_stay_stable(cantilever_designs, axis, order):
    rd = reduce_design(cantilever_designs[axis], order)
    assert rd.order == order and rd.stable and np.isfinite(rd.gamma)


def test_balanced_truncation_error_bound_and_unstable_part():
    rng = np.random.default_rng(3)
    sys = control.rss(8, 1, 1, strictly_proper=True)
    stable = control.ss(np.asarray(sys.A) - (np.max(np.linalg.eigvals(sys.A).real) + 0.5) * np.eye(8),
                        sys.B, sys.C, sys.D)
    unstable = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    full = control.parallel(stable, unstable)
    r = balanced_reduction(full, 4)
    assert r.n_kept_unstable == 1 and r.order == 4
    assert np.any(np.isclose(np.linalg.eigvals(r.system.A), 0.5))
    err = control.minreal(control.ss(full) - r.system, verbose=False)
    # unstable parts cancel: compare on a frequency grid
    w = np.logspace(-3, 4, 4000)
    e = np.abs(np.asarray(control.frequency_response(full, w).frdata).reshape(-1)
               - np.asarray(control.frequency_response(r.system, w).frdata).reshape(-1))
    assert e.max() <= r.error_bound * (1 + 1e-6) + 1e-9
    del err, rng


# ---------------------------------------------------------------- discretization

def test_zoh_is_step_invariant():
    G = control.tf([100.0], [1, 4, 100.0])
    Gd = discretize(G, 200.0, "zoh")
    t = np.arange(0, 1, 1 / 200.0)
    yc = np.asarray(control.step_response(G, t).outputs).reshape(-1)
    yd = np.asarray(control.step_response(Gd, t).outputs).reshape(-1)
    np.testing.assert_allclose(yd, yc, atol=1e-9)


def test_tustin_prewarp_exact_at_prewarp_frequency():
    G = control.tf([1.0], [1e-3, 1.0])
    wp = 2000.0
    Gd = discretize(G, 1000.0, "tustin", prewarp=wp)
    hc = complex(np.asarray(control.frequency_response(G, [wp]).frdata).reshape(-1)[0])
    hd = complex(np.asarray(control.frequency_response(Gd, [wp]).frdata).reshape(-1)[0])
    assert hd == pytest.approx(hc, rel=1e-9)
    with pytest.raises(ParameterError, match="Nyquist"):
        discretize(G, 1000.0, "tustin", prewarp=4000.0)


def test_discrete_loop_check_detects_too_slow_sampling():
    G = control.tf([1.0], [1e-3, 1.0])
    K = control.tf([20.0], [1.0])
    assert check_discrete_loop(G, K, 100000.0).stable
    assert not check_discrete_loop(G, K, 500.0).stable


# ---------------------------------------------------------------- PID

def test_pid_transfer_function():
    p = PID(kp=2.0, ki=3.0, kd=0.5, tf=0.01)
    s = 1j * 7.0
    ref = 2.0 + 3.0 / s + 0.5 * s / (0.01 * s + 1)
    val = complex(np.asarray(control.frequency_response(p.to_ss(), [7.0]).frdata).reshape(-1)[0])
    assert val == pytest.approx(ref, rel=1e-9)
    with pytest.raises(ParameterError, match="tf"):
        PID(kp=1, kd=1.0)


def test_anti_windup_reduces_overshoot_under_saturation():
    G = control.tf([1.0], [0.1, 1.0])
    r = np.ones(3000)
    base = dict(kp=1.0, ki=40.0, u_min=-1.5, u_max=1.5)
    y0 = simulate_loop(G, PID(**base), r, 1e-3).output
    y1 = simulate_loop(G, PID(**base, kaw=50.0), r, 1e-3).output
    assert y1.max() < y0.max() - 0.02
    assert abs(y1[-1] - 1) < 1e-3


def test_feedforward_plus_feedback():
    G = control.tf([2.0], [0.01, 1.0])
    r = np.linspace(0, 1, 2000)
    fb = simulate_loop(G, PID(kp=0.5, ki=20.0), r, 1e-3)
    ff = simulate_loop(G, PID(kp=0.5, ki=20.0), r, 1e-3, feedforward=0.5)
    assert np.abs(ff.output - r)[500:].max() < np.abs(fb.output - r)[500:].max()


# ---------------------------------------------------------------- shaping

def test_zv_zvd_amplitudes():
    z = 0.02
    beta = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    zv = zv_shaper(6101, z)
    np.testing.assert_allclose(zv.amplitudes, [1 / (1 + beta), beta / (1 + beta)])
    zvd = zvd_shaper(6101, z)
    np.testing.assert_allclose(zvd.amplitudes, np.array([1, 2 * beta, beta**2]) / (1 + beta) ** 2)
    assert zvd.times[1] == pytest.approx(math.pi / (6101 * math.sqrt(1 - z * z)))


@given(st.floats(10.0, 1e5), st.floats(0.0, 0.5), st.integers(2, 6))
def test_binomial_shaper_cancels_nominal_mode(wn, z, m):
    s = binomial_shaper(wn, z, m)
    assert s.amplitudes.sum() == pytest.approx(1.0)
    assert residual_vibration(s, wn, z) < 1e-9


def test_more_impulses_are_more_robust():
    r = np.array([0.8, 1.2])
    v = [sensitivity_curve(binomial_shaper(6101, 0.02, m), 6101, 0.02, r)[1].max() for m in (2, 3, 4)]
    assert v[0] > v[1] > v[2]


def test_shaper_on_grid_and_apply():
    s = binomial_shaper(6101, 0.02, 4)
    g = s.on_grid(2e-4)
    assert np.allclose(g.times / 2e-4, np.round(g.times / 2e-4))
    assert g.amplitudes.sum() == pytest.approx(1.0)
    out = s.apply(np.ones(100), 2e-4)
    assert out[-1] == pytest.approx(1.0)

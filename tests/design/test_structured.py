"""Fixed-structure H∞ tuning (design.structured)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from piezokit.design import structured as S
from piezokit.design.damping import tracking_problem
from piezokit.design.plants import mixed_sensitivity
from piezokit.design.verify import check_loop
from piezokit.design.weights import makeweight
from piezokit.errors import ParameterError, SynthesisError


def _plant():
    s = control.tf("s")
    wn = 2 * math.pi * 800.0
    return control.ss(0.02 * wn**2 / (s**2 + 2 * 0.05 * wn * s + wn**2))


def _problem():
    g = _plant()
    return mixed_sensitivity(g, makeweight(100.0, 2 * math.pi * 50.0, 0.5), 0.004)


def test_pid_structure_matches_textbook_formula():
    st = S.PIDFilter()
    theta = (0.3, 200.0, 1e-3, 1e-4)
    s = control.tf("s")
    ref = 0.3 + 200.0 / s + 1e-3 * s / (1e-4 * s + 1)
    w = np.logspace(0, 5, 30)
    a = control.frequency_response(st.to_ss(theta), w).frdata.ravel()
    b = control.frequency_response(ref, w).frdata.ravel()
    assert np.allclose(a, b, rtol=1e-10)


def test_irc_controller_equations():
    # u = -k x, x' = rd - y - d k x, rd = st (kt xt + kpt e), xt' = e
    k = S.irc_controller(0.05, 2e3, 300.0, 0.1, -1.0)
    a, b, c = (np.asarray(m) for m in (k.A, k.B, k.C))
    assert np.allclose(a, [[-0.05 * 2e3, -300.0], [0.0, 0.0]])
    assert np.allclose(b, [[-0.1, -1.0], [1.0, 0.0]])
    assert np.allclose(c, [[-2e3, 0.0]])


def test_box_map_round_trip_and_bounds():
    st = S.PIDFilter(lower=(0.0, 1.0, 0.0, 1e-6), upper=(5.0, 1e5, 1e-2, 1e-2), initial=(1.0, 300.0, 1e-3, 1e-4))
    box = S._Box.of(st)
    assert list(box.log) == [False, True, False, True]
    th = np.array(st.initial)
    assert np.allclose(box.theta(box.x(th)), th, rtol=1e-9)
    rng = np.random.default_rng(0)
    for _ in range(50):
        t = box.theta(rng.normal(scale=10, size=4))
        assert np.all(t >= np.array(st.lower) * (1 - 1e-12)) and np.all(t <= np.array(st.upper) * (1 + 1e-12))


def test_structure_validation():
    with pytest.raises(ParameterError, match="initial"):
        S.PIDFilter(initial=(100.0, 1.0, 0.0, 1e-4))
    with pytest.raises(ParameterError, match="tf"):
        S.PIDFilter(lower=(0.0, 1.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="function"):
        S.ParameterizedSS(function=None, names=("a",), lower=(0,), upper=(1,), initial=(0.5,))


def test_pid_tuning_verified_and_above_full_order():
    prob = _problem()
    des = S.hinf_structured(prob, S.PIDFilter(lower=(0.0, 1.0, 0.0, 1e-6), upper=(20.0, 1e5, 1e-2, 1e-2),
                                              initial=(0.1, 100.0, 0.0, 1e-4)),
                            starts=2, seed=3, max_evaluations=400)
    chk = check_loop(prob.P, des.K, 1, 1)
    assert chk.stable and des.stable
    assert des.gamma == pytest.approx(chk.gamma, rel=1e-9)
    assert des.gamma_full is not None
    # a fixed structure cannot beat the full-order optimum (up to the bisection tolerance)
    assert des.gamma >= des.gamma_full * (1 - 2e-3)
    # the tuning improves on its own first start
    first = des.starts[0]
    assert des.gamma <= first.gamma
    k0 = S.PIDFilter(lower=(0.0, 1.0, 0.0, 1e-6), upper=(20.0, 1e5, 1e-2, 1e-2),
                     initial=(0.1, 100.0, 0.0, 1e-4)).to_ss((0.1, 100.0, 0.0, 1e-4))
    g0 = check_loop(prob.P, k0, 1, 1).gamma
    assert des.gamma < g0
    assert len(des.starts) == 2


def test_seeded_starts_are_reproducible():
    prob = _problem()
    st = S.PIDFilter(lower=(0.0, 1.0, 0.0, 1e-6), upper=(20.0, 1e5, 1e-2, 1e-2), initial=(0.1, 100.0, 0.0, 1e-4))
    a = S.hinf_structured(prob, st, starts=2, seed=5, max_evaluations=100, full_order=False)
    b = S.hinf_structured(prob, st, starts=2, seed=5, max_evaluations=100, full_order=False)
    assert np.array_equal(a.starts[1].initial, b.starts[1].initial)
    assert a.gamma == b.gamma


def test_no_stabilizing_start_raises():
    # a negative-gain integrator only: every candidate destabilizes the loop
    prob = _problem()
    st = S.ParameterizedSS(function=lambda th: control.ss([[0.0]], [[1.0]], [[-th[0]]], [[0.0]]),
                           names=("ki",), lower=(1e3,), upper=(1e5,), initial=(1e4,))
    with pytest.raises(SynthesisError, match="stabilizes"):
        S.hinf_structured(prob, st, starts=2, max_evaluations=60, full_order=False)


def test_size_mismatch_is_named():
    prob = tracking_problem(_plant(), makeweight(100.0, 2 * math.pi * 50.0, 0.5), 0.004)
    with pytest.raises(ParameterError, match="nmeas=2"):
        S.hinf_structured(prob, S.PIDFilter(), starts=1, full_order=False)


def test_irc_structure_tunes_on_tracking_problem():
    g = _plant()
    g0 = 0.02
    prob = tracking_problem(g, makeweight(100.0, 2 * math.pi * 50.0, 0.5), 0.004, noise=1e-3)
    st = S.IRC(lower=(1.05 * g0, 10.0, 0.0, 0.0), upper=(50 * g0, 1e6, 1e5, 5.0), initial=(3 * g0, 1e4, 500.0, 0.0))
    des = S.hinf_structured(prob, st, starts=2, seed=0, max_evaluations=400)
    assert des.stable and check_loop(prob.P, des.K, 2, 1).stable
    assert des.gamma_full is not None and des.gamma >= des.gamma_full * (1 - 2e-3)


def test_norm_cross_check_catches_ab13dd_local_peak():
    # a PID the optimizer once reached on _problem(): AB13DD alone reports 0.505, sigma_max is 0.682
    from piezokit.design import _ss
    prob = _problem()
    k = S.PIDFilter().to_ss((1.4513445242558765, 29290.60242926745, 0.0019108374773735715,
                             0.00011360050261746895))
    cl = _ss.lft_lower(_ss.abcd(prob.P), _ss.abcd(k), 1, 1)
    g, w, g_ab = S.closed_loop_norm(*cl)
    grid = np.logspace(-3, 8, 100000)
    dense = float(np.max(S._sigma_max(*cl, grid)))
    assert g >= dense * (1 - 1e-9)
    assert g == pytest.approx(0.68153, rel=1e-4)


def test_tracking_problem_reduces_to_mixed_sensitivity_for_one_dof():
    # K_y = 0 and no noise: F_l of the [e, y] problem equals the S/KS problem's
    from piezokit.design import _ss
    g = _plant()
    w1, w2 = makeweight(100.0, 2 * math.pi * 50.0, 0.5), 0.004
    ms = mixed_sensitivity(g, w1, w2)
    tp = tracking_problem(g, w1, w2)
    st1 = S.PIDFilter()
    st2 = S.PIDFilter(measurements=2)
    th = (0.2, 150.0, 1e-4, 1e-4)
    a = _ss.lft_lower(_ss.abcd(ms.P), _ss.abcd(st1.to_ss(th)), 1, 1)
    b = _ss.lft_lower(_ss.abcd(tp.P), _ss.abcd(st2.to_ss(th)), 2, 1)
    w = np.logspace(0, 5, 50)
    assert np.allclose(_ss.freqresp_abcd(*a, w), _ss.freqresp_abcd(*b, w), rtol=1e-8, atol=1e-12)


def test_parameterized_structure_lead_lag():
    # a generic θ -> StateSpace structure (integrator + lead) tunes and stays in its box
    def lead(th):
        ki, z, p = th
        return control.ss(control.tf([ki, ki * z], [1.0, p, 0.0]))

    st = S.ParameterizedSS(function=lead, names=("ki", "z", "p"), lower=(10.0, 10.0, 1e3),
                           upper=(1e5, 1e4, 1e6), initial=(100.0, 1e3, 1e4))
    des = S.hinf_structured(_problem(), st, starts=2, seed=2, max_evaluations=300, full_order=False)
    assert des.stable and math.isfinite(des.gamma)
    assert all(lo <= v <= hi for v, lo, hi in zip(des.theta, st.lower, st.upper))
    assert des.gamma <= des.starts[0].gamma * (1 + 1e-12)


def test_package_norm_is_cross_checked_where_ab13dd_alone_misses_the_peak():
    # the same stored loop through the function every verified gamma of the package uses
    from piezokit.design import _ss
    prob = _problem()
    k = S.PIDFilter().to_ss((1.4513445242558765, 29290.60242926745, 0.0019108374773735715,
                             0.00011360050261746895))
    cl = _ss.lft_lower(_ss.abcd(prob.P), _ss.abcd(k), 1, 1)
    g_ab = _ss.ab13dd_norm(*cl)[0]
    g, w = _ss.hinf_norm_abcd(*cl)
    assert g_ab == pytest.approx(0.505, abs=5e-3)  # AB13DD's local peak (if SLICOT is fixed, drop this line)
    assert g == pytest.approx(0.68153, rel=1e-4)
    sv = S._sigma_max(*cl, np.array([w]))[0]
    assert sv == pytest.approx(g, rel=1e-9)  # the returned peak frequency reaches the returned norm


def test_discrete_norm_cross_check_agrees_with_a_dense_grid():
    from piezokit.design import _ss
    rng = np.random.default_rng(3)
    for _ in range(5):
        a = rng.standard_normal((6, 6))
        a *= 0.97 / max(abs(np.linalg.eigvals(a)))  # stable, spectral radius 0.97
        b, c, d = rng.standard_normal((6, 2)), rng.standard_normal((2, 6)), rng.standard_normal((2, 2))
        g, _w = _ss.hinf_norm_abcd(a, b, c, d, 1e-3)
        w = np.linspace(0, np.pi / 1e-3, 200001)
        dense = float(np.max(_ss._sigma_max(a, b, c, d, w, 1e-3)))
        assert g >= dense * (1 - 1e-6)
        assert g <= dense * (1 + 1e-3)

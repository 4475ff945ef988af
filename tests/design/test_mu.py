"""μ analysis and D-K iteration (piezokit.design.mu): known answers, seeds, Monte Carlo."""

import math

import control
import numpy as np
import pytest

from piezokit.design import hinf_norm
from piezokit.design.mu import (BlockStructure, UncertaintyBlock, ball_perturbations,
                                cantilever_uncertain_problem, dk_iteration, fit_scaling,
                                gain_delay_plants, input_multiplicative_problem, lower_bound,
                                mu_analysis, mu_bounds, pade_cascade, perturbation_stability,
                                plant_samples_stability, robust_performance_margin,
                                robust_stability_margin, scaled_plant, upper_bound,
                                worst_case_perturbation)
from piezokit.design.plants import cantilever_plant
from piezokit.design.robust import multiplicative_uncertainty_weight, robust_stability
from piezokit.errors import ParameterError, SynthesisError


def _cm(rng, p, m):
    return rng.standard_normal((p, m)) + 1j * rng.standard_normal((p, m))


# ---------------------------------------------------------------- structure


def test_structure_validates_and_sizes():
    s = BlockStructure.of(("scalar", 2, 2), ("full", 3, 1, "performance"))
    assert (s.n_in, s.n_out) == (5, 3)
    with pytest.raises(ParameterError, match="kind"):
        UncertaintyBlock("real", 1, 1)
    with pytest.raises(ParameterError, match="cols"):
        UncertaintyBlock("scalar", 2, 1)
    with pytest.raises(ParameterError, match="rows"):
        UncertaintyBlock("full", 0, 1)
    with pytest.raises(ParameterError, match="M"):
        mu_bounds(np.eye(3), s)


# ---------------------------------------------------------------- one matrix, known answers


def test_single_blocks_are_exact():
    rng = np.random.default_rng(3)
    m = _cm(rng, 3, 3)
    full = mu_bounds(m, BlockStructure.of(("full", 3, 3)))
    assert full.upper == pytest.approx(np.linalg.norm(m, 2), rel=1e-12)
    assert full.lower == pytest.approx(np.linalg.norm(m, 2), rel=1e-6)
    rho = max(abs(np.linalg.eigvals(m)))
    sc = BlockStructure.of(("scalar", 3, 3))
    assert lower_bound(m, sc)[0] == pytest.approx(rho, rel=1e-9)
    assert upper_bound(m, sc, method="lmi")[0] == pytest.approx(rho, rel=2e-3)
    # the scalar-d Osborne bound is σ̄ here (one block): valid, not tight
    assert upper_bound(m, sc)[0] >= rho


def test_diagonal_matrix_mu_is_the_largest_entry():
    m = np.diag([1 + 2j, -3.0, 0.5j, 2.9])
    s = BlockStructure.of(*[("scalar", 1, 1)] * 4)
    p = mu_bounds(m, s)
    assert p.upper == pytest.approx(3.0, rel=1e-9)
    assert p.lower == pytest.approx(3.0, rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_rank_one_bounds_meet_at_the_analytic_value(seed):
    rng = np.random.default_rng(seed)
    a, b = _cm(rng, 5, 1)[:, 0], _cm(rng, 6, 1)[:, 0]
    s = BlockStructure.of(("scalar", 1, 1), ("full", 3, 2), ("full", 2, 1))
    # M is n_out × n_in = (1 + 2 + 1) … sizes: cols = 1, 2, 1 → n_out 4; rows = 1, 3, 2 → n_in 6
    a = a[:4]
    m = np.outer(a, b.conj())
    exact = sum(np.linalg.norm(a[c]) * np.linalg.norm(b[r]) for r, c in zip(s.row_slices(), s.col_slices()))
    p = mu_bounds(m, s)
    assert p.upper == pytest.approx(exact, rel=1e-6)
    assert p.lower == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_three_full_blocks_upper_bound_is_mu(seed):
    """2Δ + F ≤ 3: the optimal-D bound equals μ; the power iteration reaches it."""
    rng = np.random.default_rng(10 + seed)
    m = _cm(rng, 4, 4)
    s = BlockStructure.of(("full", 1, 1), ("full", 2, 2), ("full", 1, 1))
    p = mu_bounds(m, s)
    lmi = upper_bound(m, s, method="lmi")[0]
    assert p.lower <= lmi * (1 + 1e-6) and lmi <= p.upper * (1 + 1e-6)
    assert (p.upper - p.lower) / p.upper < 1e-3


def test_lmi_bound_of_repeated_scalars_brackets_mu_below_the_scalar_d_bound():
    rng = np.random.default_rng(7)
    m = _cm(rng, 4, 4)
    s = BlockStructure.of(("scalar", 2, 2), ("full", 2, 2))
    osb = upper_bound(m, s)[0]
    lmi = upper_bound(m, s, method="lmi")[0]
    lo = lower_bound(m, s, starts=8)[0]
    assert lo <= lmi * (1 + 1e-6) <= osb * (1 + 1e-6)


def test_lower_bound_delta_makes_the_loop_singular():
    rng = np.random.default_rng(1)
    m = _cm(rng, 3, 4)
    s = BlockStructure.of(("scalar", 1, 1), ("full", 3, 2))
    lo, delta = lower_bound(m, s)
    assert abs(np.linalg.det(np.eye(3) - m @ delta / lo)) < 1e-8 * max(1.0, lo)
    for r, c in zip(s.row_slices(), s.col_slices()):
        assert np.linalg.norm(delta[r, c], 2) == pytest.approx(1.0, rel=1e-9)


# ---------------------------------------------------------------- frequency sweep


def test_scalar_uncertainty_mu_equals_the_small_gain_norm():
    """One scalar block: μ(N11(jω)) = |N11(jω)|, so peak μ = ‖W_I T‖∞ (AB13DD) within 1 %."""
    s = control.tf("s")
    G = 50.0 / ((s + 1) * (s / 40 + 1))
    K = control.tf([0.4, 2.0], [1.0, 0.0]) * control.tf([1.0], [1 / 500.0, 1.0])
    w_i, _ = multiplicative_uncertainty_weight(0.6, 1.4, 0.01)
    prob = input_multiplicative_problem(G, w_i)
    N = prob.closed_loop(control.ss(K))
    rs = robust_stability_margin(N, prob.structure)
    exact = hinf_norm(N)
    assert rs.peak_mu == pytest.approx(exact, rel=0.01)
    assert rs.peak_mu_lower == pytest.approx(exact, rel=0.01)
    assert rs.margin == pytest.approx(1 / exact, rel=0.01)
    assert rs.peak_mu == pytest.approx(robust_stability(G, K, w_i).peak, rel=0.01)
    assert rs.robust == (exact < 1)


def test_unstable_nominal_loop_is_never_robust():
    s = control.tf("s")
    G = 1.0 / (s - 1.0)
    prob = input_multiplicative_problem(G, 0.01)
    rs = robust_stability_margin(prob.closed_loop(control.ss([], [], [], [[0.5]])), prob.structure)
    assert not rs.nominal_stable and not rs.robust


def test_pole_at_the_origin_is_not_evaluated_and_not_robust():
    N = control.ss(control.tf([1.0], [1.0, 0.0]))
    an = mu_analysis(N, BlockStructure.of(("scalar", 1, 1)))
    assert an.omega.min() > 0 and not an.nominal_stable
    with pytest.raises(ParameterError, match="omega"):
        mu_analysis(N, BlockStructure.of(("scalar", 1, 1)), omega=np.array([-1.0, 1.0]))


def test_mimo_independent_blocks_against_full_block():
    """Two independent input uncertainties give μ ≤ the full 2x2 block's σ̄ (a subset of Δ)."""
    s = control.tf("s")
    G = control.ss(control.tf([[[2.0], [0.8]], [[0.6], [1.5]]], [[[1, 1], [1, 2]], [[1, 3], [1, 1]]]))
    K = control.ss(control.tf([[[3.0, 3.0], [0.0]], [[0.0], [2.0, 2.0]]], [[[1.0, 0.0], [1.0]], [[1.0], [1.0, 0.0]]]))
    w = (s + 1) / (s / 10 + 4)
    full = input_multiplicative_problem(G, w)
    indep = input_multiplicative_problem(G, w, independent=True)
    r_full = robust_stability_margin(full.closed_loop(K), full.structure)
    r_ind = robust_stability_margin(indep.closed_loop(K), indep.structure)
    assert r_ind.nominal_stable
    assert r_ind.peak_mu <= r_full.peak_mu * (1 + 1e-6)
    assert r_ind.peak_mu_lower <= r_ind.peak_mu * (1 + 1e-6)
    assert r_full.peak_mu == pytest.approx(hinf_norm(control.ss(full.closed_loop(K))), rel=0.01)
    # worst-case directions realized as real-rational Δ(s): stable before 1/μ, unstable past 1/μ_lower
    for prob, r in ((full, r_full), (indep, r_ind)):
        N, an = prob.closed_loop(K), r.analysis
        wc = [worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, f)
              for f in (0.98 / r.peak_mu, 1.02 / r.peak_mu_lower)]
        assert np.allclose(control.evalfr(wc[1], 1j * an.peak_frequency), an.worst_delta * 1.02 / r.peak_mu_lower)
        assert list(perturbation_stability(N, wc).abscissa >= 0) == [False, True]


# ---------------------------------------------------------------- seed 001


def _cantilever_K(axis):
    from piezokit.cases.cantilever import synthesis as SY
    we = {"y": 0.2, "z": 0.002}[axis]
    return SY.full_order_design(cantilever_plant(axis), we, axis).K, we


@pytest.mark.parametrize("axis", ["y", "z"])
def test_seed001_mu_agrees_with_monte_carlo(axis):
    K, we = _cantilever_K(axis)
    prob = cantilever_uncertain_problem(axis, performance=False)
    N = prob.closed_loop(K)
    rs = robust_stability_margin(N, prob.structure)
    assert rs.nominal_stable and rs.robust
    assert rs.peak_mu == pytest.approx(robust_stability(cantilever_plant(axis), K, we).peak, rel=0.01)
    plants, ks, _ = gain_delay_plants(cantilever_plant(axis), 1 - we, 1 + we, n=1000, seed=5, nominal_gain=1.0)
    assert ks.min() >= 1 - we and ks.max() <= 1 + we
    assert plant_samples_stability(plants, K).n_unstable == 0
    assert perturbation_stability(N, ball_perturbations(1000, seed=6)).n_unstable == 0
    # the bound is tight for complex Δ: the worst-case direction destabilizes just past 1/μ
    an = rs.analysis
    inside = worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, 0.98 / rs.peak_mu)
    past = worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, 1.02 / rs.peak_mu_lower)
    assert perturbation_stability(N, [inside]).n_unstable == 0
    assert perturbation_stability(N, [past]).n_unstable == 1


def test_monte_carlo_finds_instability_when_the_set_is_too_large():
    """The sampler can fail: a gain spread past the gain margin gives unstable samples."""
    K, _ = _cantilever_K("y")
    G = cantilever_plant("y")
    from piezokit.design.robust import loop_margins
    gm = loop_margins(control.ss(G) * K).gain_margin
    plants, _, _ = gain_delay_plants(G, 0.5, 2 * gm, n=300, seed=2, nominal_gain=1.0)
    assert plant_samples_stability(plants, K).n_unstable > 0


def test_seed001_robust_performance_includes_nominal_performance():
    K, _ = _cantilever_K("y")
    prob = cantilever_uncertain_problem("y")
    rp = robust_performance_margin(prob.closed_loop(K), prob.structure)
    assert rp.stability.robust
    assert rp.peak_mu >= rp.nominal_performance * (1 - 1e-3)
    assert rp.peak_mu >= rp.stability.peak_mu * (1 - 1e-3)
    assert rp.robust == (rp.peak_mu < 1)
    assert rp.analysis.structure.blocks[-1].rows == 2 and rp.analysis.structure.blocks[-1].cols == 1


# ---------------------------------------------------------------- samplers, scalings


def test_pade_cascade_phase_and_identity():
    w = np.array([1e2, 1e3, 2.5e4])
    h = control.frequency_response(pade_cascade(8e-5, 10), w).complex.ravel()
    assert np.allclose(np.abs(h), 1.0)
    assert np.allclose(np.angle(h), -w * 8e-5, rtol=4e-3)
    assert control.ss(pade_cascade(0.0)).nstates == 0


def test_samplers_are_seeded():
    a = [float(control.ss(d).D[0, 0]) for d in ball_perturbations(20, seed=4)]
    b = [float(control.ss(d).D[0, 0]) for d in ball_perturbations(20, seed=4)]
    c = [float(control.ss(d).D[0, 0]) for d in ball_perturbations(20, seed=5)]
    assert a == b and a != c


def test_fit_scaling_recovers_a_rational_scaling():
    s = control.tf("s")
    true = 3.0 * (s + 10) / (s + 200)
    w = np.logspace(-1, 4, 200)
    d = np.abs(control.frequency_response(true, w).complex.ravel())
    fit = fit_scaling(w, d, order=2)
    got = np.abs(control.frequency_response(fit.system, w).complex.ravel())
    assert np.max(np.abs(np.log10(got / d))) < 0.01
    assert np.all(np.real(control.poles(fit.system)) < 0) and np.all(np.real(control.zeros(fit.system)) < 0)


def test_scaled_plant_is_d_n_dinv():
    s = control.tf("s")
    prob = cantilever_uncertain_problem("y")
    K, _ = _cantilever_K("y")
    dsys = 2.0 * (s + 5) / (s + 50)
    pd = scaled_plant(prob, [dsys])
    n = prob.closed_loop(K)
    nd = control.ss(pd.A, pd.B, pd.C, pd.D)
    from piezokit.design.mu.analysis import closed_loop
    ncl = closed_loop(nd, K, 1, 1)
    for w0 in (0.3, 30.0, 3000.0):
        a = control.evalfr(n, 1j * w0)
        b = control.evalfr(ncl, 1j * w0)
        dv = complex(control.evalfr(dsys, 1j * w0))
        assert b[0, 1] == pytest.approx(dv * a[0, 1], rel=1e-6)
        assert b[1, 0] == pytest.approx(a[1, 0] / dv, rel=1e-6)
        assert b[1, 1] == pytest.approx(a[1, 1], rel=1e-6)


# ---------------------------------------------------------------- D-K


@pytest.mark.slow
def test_dk_iteration_does_not_increase_mu_and_reports_recomputed_values():
    prob = cantilever_uncertain_problem("y")
    r = dk_iteration(prob, max_iter=3)
    assert r.final.peak_mu <= r.initial.peak_mu * (1 + 1e-6)
    assert r.final.peak_mu == pytest.approx(r.steps[r.best].peak_mu, rel=0.01)
    for st in r.steps[1:]:
        assert st.gamma >= st.peak_mu * (1 - 1e-3)  # the scaled H∞ norm bounds μ from above
    assert r.final.peak_mu < 0.99 * r.initial.peak_mu


def test_dk_refuses_an_unstable_start():
    prob = cantilever_uncertain_problem("y")
    with pytest.raises(SynthesisError, match="unstable"):
        dk_iteration(prob, initial=control.ss([], [], [], [[-5.0]]))


# ---------------------------------------------------------------- seed 002 (bench identification, ≈ 25 s)


@pytest.fixture(scope="module")
def stick_slip_design():
    from piezokit.cases.stick_slip import procedure as P
    from piezokit.cases.stick_slip.plant import make_bench

    b = make_bench()
    ident = P.identify_presliding(b)
    hyst = P.identify_hysteresis(b)
    des = P.design_scanning(b, ident, hyst)
    return des.data, hyst.data


@pytest.mark.slow
def test_seed002_mu_agrees_with_monte_carlo(stick_slip_design):
    from piezokit.design.mu import stick_slip_uncertain_problem

    d, h = stick_slip_design
    prob = stick_slip_uncertain_problem(d["g_n"], d["w_i"])
    K = d["design"].K
    N = prob.closed_loop(K)
    rs = robust_stability_margin(N, prob.structure)
    assert rs.nominal_stable and rs.robust
    # one scalar block: μ is the small-gain value ‖W_I T‖∞ of the case's own check
    assert rs.peak_mu == pytest.approx(d["rs"].peak, rel=0.01)
    plants, ks, ths = gain_delay_plants(d["g_n"], h["a_m"], h["a_M"], d["t_r"], n=1000, seed=31,
                                        nominal_gain=d["kbar"])
    assert ths.max() <= d["t_r"] and ths.max() > 0.9 * d["t_r"]
    assert plant_samples_stability(plants, K).n_unstable == 0
    assert perturbation_stability(N, ball_perturbations(1000, seed=32)).n_unstable == 0
    an = rs.analysis
    past = worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, 1.02 / rs.peak_mu_lower)
    assert perturbation_stability(N, [past]).n_unstable == 1


@pytest.mark.slow
def test_seed002_dk_iteration_lowers_robust_performance_mu(stick_slip_design):
    from piezokit.design.mu import stick_slip_uncertain_problem

    d, _ = stick_slip_design
    w1, w2, wd, _ = d["weights"]
    prob = stick_slip_uncertain_problem(d["g_n"], d["w_i"], w1, w2, wd)
    r = dk_iteration(prob, max_iter=3)
    assert r.final.peak_mu < 0.95 * r.initial.peak_mu
    assert r.final.stability.nominal_stable
    assert r.steps[r.best].peak_mu == pytest.approx(r.final.peak_mu, rel=0.01)


def test_discrete_loop_and_lmi_peak():
    """A sampled loop: grid up to Nyquist, μ = ‖N_11‖∞ of the discrete system; LMI at the peak agrees."""
    s = control.tf("s")
    G = 50.0 / ((s + 1) * (s / 40 + 1))
    K = control.tf([0.4, 2.0], [1.0, 0.0])
    w_i, _ = multiplicative_uncertainty_weight(0.6, 1.4, 0.01)
    prob = input_multiplicative_problem(G, w_i)
    N = control.c2d(control.ss(prob.closed_loop(control.ss(K))), 1e-3, "zoh")
    an = mu_analysis(N, prob.structure)
    assert an.omega.max() <= math.pi / 1e-3 * (1 + 1e-12)
    assert an.peak == pytest.approx(hinf_norm(N), rel=0.01)
    lmi = mu_analysis(N, prob.structure, method="lmi")
    assert lmi.peak == pytest.approx(an.peak, rel=2e-3)
    assert lmi.peak_lower <= lmi.peak * (1 + 1e-6)


def test_cantilever_uncertainty_channel_is_the_plant_reading_of_eq20():
    """N_11 = −W_e T: the δ_R → o2 entry of cantilever_problem(uncertainty_output="plant") with a sign."""
    from piezokit.design.mu.analysis import closed_loop
    from piezokit.design.plants import cantilever_problem

    K, _ = _cantilever_K("z")
    unc = cantilever_uncertain_problem("z", performance=False)
    n11 = unc.closed_loop(K)
    ref = cantilever_problem("z", uncertainty_output="plant")
    cl = closed_loop(ref.P, K, 1, 1)
    for w0 in (0.1, 100.0, 2670.0, 1e5):
        assert complex(control.evalfr(n11, 1j * w0)) == pytest.approx(-control.evalfr(cl, 1j * w0)[1, 0], rel=1e-6)

"""LMI H∞ synthesis: agreement with the Riccati route, singular problems, errors, discrete time."""

import importlib.util
import warnings
from pathlib import Path

import control
import numpy as np
import pytest

from _ref_design import hinf_norm_ref, lft_ref
from piezokit.design import hinf_synthesis, makeweight, mixed_sensitivity
from piezokit.design.hinf_lmi import LmiOptions
from piezokit.errors import ParameterError, SynthesisError

_spec = importlib.util.spec_from_file_location("_hinf_random_cases",
                                               Path(__file__).with_name("test_hinf_random.py"))
_gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_gen)
cases, random_plant = _gen.cases, _gen.random_plant  # the existing generator of test_hinf_random


def _ref_gamma(P, K, nmeas, ncon):
    """Closed-loop norm recomputed independently (python-control LFT, Hamiltonian bisection)."""
    cl = lft_ref(P, K, nmeas, ncon)
    return hinf_norm_ref(*(np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D)))


def _random_problem(i, gain, bw, mimo, seed):
    rng = np.random.default_rng(seed)
    n = 2 if mimo else 1
    G = random_plant(rng, gain, bw, n, n)
    w1 = makeweight(100.0, bw / 20, 0.5)
    w2 = (0.05 / gain) * control.tf([1 / (10 * bw), 1], [1 / (1000 * bw), 1])
    return mixed_sensitivity(G, w1=w1, w2=w2)


@pytest.mark.parametrize("i,gain,bw,mimo,seed", cases())  # the 56 problems of test_hinf_random
def test_lmi_gamma_matches_riccati(i, gain, bw, mimo, seed):
    prob = _random_problem(i, gain, bw, mimo, seed)
    ric = hinf_synthesis(prob.P, prob.nmeas, prob.ncon)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no accuracy warning expected on a well-posed problem
        lmi = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi")
    assert lmi.method == "lmi" and lmi.stable and lmi.converged
    assert lmi.gamma == pytest.approx(ric.gamma, rel=1e-2)
    # the reported γ is the closed-loop norm of the returned controller
    assert lmi.gamma == pytest.approx(_ref_gamma(prob.P, lmi.K, prob.nmeas, prob.ncon), rel=1e-3)
    assert lmi.gamma <= lmi.level * (1 + 1e-6)
    assert lmi.lmi.gamma_lmi <= lmi.level


def singular_problem(k):
    """Random 3-4 state plant with D12 = 0 (k even) or D21 = 0 (k odd); one control, one
    measurement, two exogenous inputs, two performance outputs."""
    rng = np.random.default_rng(1000 + k)
    n = 3 + k % 2
    a = rng.normal(size=(n, n))
    a -= (np.max(np.linalg.eigvals(a).real) + rng.uniform(-0.5, 1.0)) * np.eye(n)  # some unstable
    b1 = rng.normal(size=(n, 2))
    b2 = rng.normal(size=(n, 1))
    c1 = rng.normal(size=(2, n))
    c2 = rng.normal(size=(1, n))
    d11 = 0.1 * rng.normal(size=(2, 2))
    d12 = np.zeros((2, 1)) if k % 2 == 0 else rng.normal(size=(2, 1))
    d21 = np.zeros((1, 2)) if k % 2 == 1 else rng.normal(size=(1, 2))
    d22 = np.zeros((1, 1)) if k % 3 else 0.3 * rng.normal(size=(1, 1))
    P = control.ss(a, np.hstack([b1, b2]), np.vstack([c1, c2]),
                   np.block([[d11, d12], [d21, d22]]))
    return P


@pytest.mark.parametrize("k", range(20))
def test_singular_problem_verified_controller(k):
    P = singular_problem(k)
    with pytest.raises(SynthesisError, match="A2"):
        hinf_synthesis(P, 1, 1)
    d = hinf_synthesis(P, 1, 1, method="auto")
    assert d.method == "lmi" and "A2" in d.note
    assert d.stable and np.isfinite(d.gamma)
    assert d.gamma == pytest.approx(_ref_gamma(P, d.K, 1, 1), rel=1e-3)
    # with D12 = 0 or D21 = 0 the closed-loop feedthrough is D11: a lower bound on γ
    assert d.gamma >= np.linalg.norm(np.asarray(P.D)[:2, :2], 2) * (1 - 1e-9)


def test_lmi_matches_regularized_limit_on_d12_zero():
    """D12 = 0: the Riccati γ with a vanishing control penalty approaches the LMI γ from above
    (within the LMI's bound), the LMI γ is not worse than the ρ = 1e-2 design."""
    P = singular_problem(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reg = hinf_synthesis(P, 1, 1, regularize=(1e-2, 0.0))
    lmi = hinf_synthesis(P, 1, 1, method="lmi")
    assert lmi.gamma <= reg.gamma * 1.01


def test_discrete_lmi_matches_riccati():
    prob = _random_problem(*cases()[3])
    Pd = control.c2d(prob.P, 2 * np.pi / (50 * np.max(np.abs(prob.P.poles()))), "tustin")
    ric = hinf_synthesis(Pd, prob.nmeas, prob.ncon)
    lmi = hinf_synthesis(Pd, prob.nmeas, prob.ncon, method="lmi")
    assert lmi.dt == Pd.dt and lmi.stable
    assert lmi.gamma == pytest.approx(ric.gamma, rel=1e-2)


def test_bad_method_and_options():
    P = singular_problem(0)
    with pytest.raises(ParameterError, match="method"):
        hinf_synthesis(P, 1, 1, method="simplex")
    with pytest.raises(ParameterError, match="regularize"):
        hinf_synthesis(P, 1, 1, method="lmi", regularize=True)
    with pytest.raises(ParameterError, match="lmi_options"):
        hinf_synthesis(P, 1, 1, method="lmi", lmi_options={"bound": 1.0})
    with pytest.raises(ParameterError, match="bound"):
        LmiOptions(bound=-1.0)


def test_infeasible_lmi_names_the_stage():
    # R, S <= 1e-3 I contradicts [[R, I], [I, S]] >= 0: stage 1 is infeasible
    P = singular_problem(0)
    with pytest.raises(SynthesisError, match="LMI stage 1"):
        hinf_synthesis(P, 1, 1, method="lmi", lmi_options=LmiOptions(bound=1e-3))


def test_unstabilizable_plant_is_a1_for_lmi_and_auto():
    a = np.diag([1.0, -1.0])
    b = np.array([[0.0, 0.0], [1.0, 1.0]])  # the unstable mode is reached by neither input
    c = np.array([[1.0, 1.0], [1.0, 0.0]])
    d = np.zeros((2, 2))
    P = control.ss(a, b, c, d)
    for method in ("lmi", "auto"):
        with pytest.raises(SynthesisError, match="A1"):
            hinf_synthesis(P, 1, 1, method=method)


# --------------------------------------------------------------------------------------------
# γ continuation with re-balanced coordinates (LmiOptions(continuation=True))


def _projected_numpy(R, S, g, a, b, c, d, nmeas, ncon):
    """The two projected inequalities of Gahinet-Apkarian evaluated in numpy (continuous
    time), written out again here rather than taken from hinf_lmi."""
    n = a.shape[0]
    m1, p1 = b.shape[1] - ncon, c.shape[0] - nmeas
    b1, b2, c1, c2 = b[:, :m1], b[:, m1:], c[:p1], c[p1:]
    d11, d12, d21 = d[:p1, :m1], d[:p1, m1:], d[p1:, :m1]

    def null(m):
        u, s, vt = np.linalg.svd(m)
        r = int(np.sum(s > 1e-10 * max(s[0], 1e-300)))
        return vt[r:].T

    nr = null(np.hstack([b2.T, d12.T]))
    ns = null(np.hstack([c2, d21]))
    mr = np.block([[a @ R + R @ a.T, R @ c1.T, b1], [c1 @ R, -g * np.eye(p1), d11],
                   [b1.T, d11.T, -g * np.eye(m1)]])
    ms = np.block([[a.T @ S + S @ a, S @ b1, c1.T], [b1.T @ S, -g * np.eye(m1), d11.T],
                   [c1, d11, -g * np.eye(p1)]])
    wr = np.block([[nr, np.zeros((n + p1, m1))], [np.zeros((m1, nr.shape[1])), np.eye(m1)]])
    ws = np.block([[ns, np.zeros((n + m1, p1))], [np.zeros((p1, ns.shape[1])), np.eye(p1)]])
    return wr.T @ mr @ wr, ws.T @ ms @ ws


@pytest.mark.parametrize("k", [0, 2, 4])
def test_certificate_is_checked_on_the_numbers(k):
    import cvxpy as cp

    from piezokit.design import hinf_lmi as L

    P = singular_problem(k)
    a, b, c, d = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C, P.D))
    d = d.copy()
    d[2:, 2:] = 0.0  # the certificate does not involve D22
    opts = LmiOptions(continuation=True)
    lmi = hinf_synthesis(P, 1, 1, method="lmi")
    cert, why = L._certificate(cp, 2.0 * lmi.gamma, a, b, c, d, 1, 1, 0.0, opts, 1e6)
    assert cert is not None, why
    R, S = cert
    lr, ls = _projected_numpy(R, S, 2.0 * lmi.gamma, a, b, c, d, 1, 1)
    assert np.linalg.eigvalsh((lr + lr.T) / 2).max() < 0
    assert np.linalg.eigvalsh((ls + ls.T) / 2).max() < 0
    assert np.linalg.eigvalsh(np.block([[R, np.eye(3)], [np.eye(3), S]])).min() > -1e-9
    # below σ̄(D11) no certificate can exist: the check refuses whatever the solver returns
    low = 0.5 * np.linalg.norm(d[:2, :2], 2)
    assert L._certificate(cp, low, a, b, c, d, 1, 1, 0.0, opts, 1e6)[0] is None


@pytest.mark.parametrize("k", [0, 2, 4])
def test_certificate_margin_of_the_rebalanced_point(k):
    """Stage 2a is skipped only when (Σ, Σ) of the re-balanced coordinates is strictly feasible
    at the level: the margin used equals half the independent numpy evaluation, and a point
    that is not a certificate (Σ < 1, or a level below the certificate's) gives None."""
    import cvxpy as cp

    from piezokit.design import hinf_lmi as L

    P = singular_problem(k)
    a, b, c, d = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C, P.D))
    d = d.copy()
    d[2:, 2:] = 0.0
    opts = LmiOptions(continuation=True)
    level = 2.0 * hinf_synthesis(P, 1, 1, method="lmi").gamma
    cert, why = L._certificate(cp, level, a, b, c, d, 1, 1, 0.0, opts, 1e6)
    assert cert is not None, why
    at, bt, ct, _, sigma = L._rebalance(*cert, a, b, c, 1e6)
    parts = (at, bt[:, :2], bt[:, 2:], ct[:2], ct[2:], d[:2, :2], d[:2, 2:], d[2:, :2])
    margin = L._certificate_margin(cp, 1.01 * level, parts, 0.0, sigma)
    sig = np.diag(sigma)
    lr, ls = _projected_numpy(sig, sig, 1.01 * level, at, bt, ct, d, 1, 1)
    worst = max(np.linalg.eigvalsh((lr + lr.T) / 2).max(), np.linalg.eigvalsh((ls + ls.T) / 2).max())
    assert worst < 0 and margin == pytest.approx(-0.5 * worst, rel=1e-9)
    assert L._certificate_margin(cp, 1.01 * level, parts, 0.0, 0.5 * np.ones_like(sigma)) is None
    low = 0.5 * np.linalg.norm(d[:2, :2], 2)
    assert L._certificate_margin(cp, low, parts, 0.0, sigma) is None


@pytest.mark.parametrize("k", range(0, 20, 3))
def test_continuation_on_singular_problems(k):
    P = singular_problem(k)
    direct = hinf_synthesis(P, 1, 1, method="lmi")
    d = hinf_synthesis(P, 1, 1, method="lmi", lmi_options=LmiOptions(continuation=True))
    assert d.stable and d.lmi.path
    assert d.gamma == pytest.approx(_ref_gamma(P, d.K, 1, 1), rel=1e-3)
    # the continuation starts at 1.01 × the stage-1 optimum and only goes down from there
    assert d.lmi.gamma_certified <= 1.01 * d.lmi.gamma_lmi * (1 + 1e-12)
    assert d.gamma <= d.level * (1 + 1e-6)
    assert d.gamma >= np.linalg.norm(np.asarray(P.D)[:2, :2], 2) * (1 - 1e-9)
    # never above the direct route's stage-1 optimum + 1 % (its stage 1 runs in other
    # coordinates, hence the 1e-4 slack)
    assert d.lmi.gamma_certified <= 1.01 * direct.lmi.gamma_lmi * (1 + 1e-4)


@pytest.mark.slow
def test_continuation_improves_seed000_x():
    """Seed 000 x (D12 = 0): the continuation certifies a lower level than stage 1 alone
    and returns a verified controller better than the direct route's (1.98 at b = 1e6)."""
    from piezokit.design import stm_siso_problem

    prob = stm_siso_problem("x")
    d = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi",
                       lmi_options=LmiOptions(continuation=True))
    direct = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi")
    assert d.stable and direct.stable
    assert d.lmi.gamma_certified < 0.5 * d.lmi.gamma_lmi
    assert d.gamma < 0.8 * direct.gamma
    assert d.gamma == pytest.approx(_ref_gamma(prob.P, d.K, prob.nmeas, prob.ncon), rel=1e-3)
    assert np.max(np.abs(d.K.poles())) <= 1000.0 * np.max(np.abs(prob.P.poles()))


def test_continuation_options_are_validated():
    with pytest.raises(ParameterError, match="continuation"):
        LmiOptions(continuation=1)
    with pytest.raises(ParameterError, match="continuation_tol"):
        LmiOptions(continuation_tol=0.7)
    with pytest.raises(ParameterError, match="margin"):
        LmiOptions(margin=0.0)
    with pytest.raises(ParameterError, match="max_programs"):
        LmiOptions(max_programs=0)
    with pytest.raises(ParameterError, match="pole_factor"):
        LmiOptions(pole_factor=-1.0)
    with pytest.raises(ParameterError, match="continuation_step"):
        LmiOptions(continuation_step=1.0)
    with pytest.raises(ParameterError, match="certificate_iterations"):
        LmiOptions(certificate_iterations=0)
    with pytest.raises(ParameterError, match="stage2_iterations"):
        LmiOptions(stage2_iterations=2.5)
    with pytest.raises(ParameterError, match="kkt_solver"):
        LmiOptions(kkt_solver="mkl")


def test_continuation_bounds_the_controller_poles():
    P = singular_problem(6)
    d = hinf_synthesis(P, 1, 1, method="lmi", lmi_options=LmiOptions(continuation=True))
    fastest_plant = max(np.max(np.abs(P.poles())), 1.0)
    assert np.max(np.abs(d.K.poles())) <= 1000.0 * fastest_plant
    # a bound no controller can meet is an error naming it, not the least bad controller
    with pytest.raises(SynthesisError, match="controller pole"):
        hinf_synthesis(P, 1, 1, method="lmi",
                       lmi_options=LmiOptions(continuation=True, pole_factor=1e-6))

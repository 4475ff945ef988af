"""The fit machinery against dense references: Gram + bounded LS, chunking, exact Jacobians, LM."""

import numpy as np
import pytest
from scipy.optimize import least_squares, lsq_linear

from piezokit.hysteresis import (BoucWenParams, MPIParams, RDPIInverseParams, simulate_bouc_wen,
                                 simulate_mpi, simulate_rdpi)
from piezokit.hysteresis.prandtl_ishlinskii import play_outputs
from piezokit.ident import _fit_kernel as fk
from piezokit.ident.hyst_common import bounded_quadratic, levenberg_marquardt, play_gram
from piezokit.ident.hysteresis import fit_pi, spread_thresholds


def _record(n=1500, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 3, n)
    u = 30 * np.sin(2 * np.pi * t) * np.minimum(1.0, t) + 4 * np.sin(2 * np.pi * 4.7 * t) + 12.0
    return u, rng


def test_pi_fit_equals_dense_bounded_least_squares():
    u, rng = _record()
    r = spread_thresholds(u, 6)
    # weights chosen so that the bounds are active (w_3 = w_5 = 0 at the optimum)
    y = play_outputs(r, u) @ np.array([0.6, 0.2, -0.05, 0.1, -0.08, 0.05]) + 2.0 + 0.01 * rng.standard_normal(u.size)
    for skip in (0, 137):
        fit = fit_pi(u, y, n=6, skip=skip)
        a = np.hstack([play_outputs(r, u), np.ones((u.size, 1))])[skip:]
        lb = np.r_[1e-9, np.zeros(5), -np.inf]
        ref = lsq_linear(a, y[skip:], bounds=(lb, np.inf), method="bvls", lsmr_tol=None)
        assert (ref.active_mask[:6] != 0).any()            # the bounds matter here
        np.testing.assert_allclose(fit.model.weights, ref.x[:-1], rtol=0, atol=1e-10)
        assert fit.offset == pytest.approx(ref.x[-1], abs=1e-10)
        assert fit.info["cost"] == pytest.approx(ref.cost, rel=1e-10)
    free = fit_pi(u, y, n=6, invertible=False)
    ref = np.linalg.lstsq(np.hstack([play_outputs(r, u), np.ones((u.size, 1))]), y, rcond=None)[0]
    np.testing.assert_allclose(free.model.weights, ref[:-1], atol=1e-10)


def test_chunked_play_gram_equals_one_shot():
    u, rng = _record(2000)
    y = rng.standard_normal(u.size) + 5.0
    r = spread_thresholds(u, 7)
    one = play_gram(r, u, y, skip=150, chunk=10 ** 6)
    for chunk in (1, 97, 150, 1999):
        ch = play_gram(r, u, y, skip=150, chunk=chunk)
        np.testing.assert_allclose(ch.gram, one.gram, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ch.cross, one.cross, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ch.mean_a, one.mean_a, rtol=1e-13)
    # and both equal the dense computation from the stored regressor
    p = play_outputs(r, u)[150:]
    pc = p - p.mean(axis=0)
    assert one.count == p.shape[0]
    np.testing.assert_allclose(one.gram, pc.T @ pc, rtol=1e-11, atol=1e-8)
    np.testing.assert_allclose(one.cross, pc.T @ (y[150:] - y[150:].mean()), rtol=1e-11, atol=1e-8)


def test_bounded_quadratic_on_a_singular_gram():
    # a play that never moves gives a zero column: the solution is still the dense one
    rng = np.random.default_rng(3)
    a = rng.standard_normal((200, 4))
    a[:, 2] = 0.0
    y = a @ np.array([1.0, -0.5, 0.0, 0.3]) + 0.01 * rng.standard_normal(200)
    lb, ub = np.array([0.0, 0.0, 0.0, 0.0]), np.full(4, np.inf)
    x, _ = bounded_quadratic(a.T @ a, a.T @ y, lb, ub)
    ref = lsq_linear(a, y, bounds=(lb, ub), method="bvls")
    np.testing.assert_allclose(x, ref.x, atol=1e-10)


def _fd_check(fun, x, h_rel=1e-6, rtol=1e-5):
    """Compare JᵀJ and Jᵀr from a Gram kernel with a central-difference Jacobian."""
    res, (cost, h, g) = fun(x)
    jac = np.empty((res.shape[0], x.shape[0]))
    for j in range(x.shape[0]):
        dx = h_rel * max(abs(x[j]), 1e-3)
        xp, xm = x.copy(), x.copy()
        xp[j] += dx
        xm[j] -= dx
        jac[:, j] = (fun(xp)[0] - fun(xm)[0]) / (2 * dx)
    assert cost == pytest.approx(0.5 * res @ res, rel=1e-12)
    np.testing.assert_allclose(g, jac.T @ res, rtol=rtol, atol=rtol * np.abs(jac.T @ res).max())
    np.testing.assert_allclose(h, jac.T @ jac, rtol=rtol, atol=rtol * np.abs(h).max())


def test_mpi_jacobian_matches_finite_differences():
    u, rng = _record(1200)
    r = spread_thresholds(u, 5)
    s = np.array([-8.0, 0.0, 6.0, 15.0, 25.0])
    true = MPIParams(r, np.array([0.5, 0.1, 0.05, 0.05, 0.02]), s, np.array([0.3, 1.0, 0.2, -0.3, 0.1]))
    y = simulate_mpi(true, u).output + 0.01 * rng.standard_normal(u.size)
    x = np.r_[0.45, 0.12, 0.04, 0.06, 0.03, 1.1, 0.9, 1.05, 1.2, 0.3]

    def fun(x):
        h, g, res = np.zeros((10, 10)), np.zeros(10), np.empty(u.size)
        cost = fk.mpi_gram(r, x[:5], s, 1, x[5:9], x[9], u, y, 40, h, g, res)
        return res[40:], (cost, h, g)

    _fd_check(fun, x)
    # the residual is the model's own output (same kernel step) minus the data
    w_dz = np.r_[x[8] - 1.0, 1.0, x[5] - 1.0, x[6] - x[5], x[7] - x[6]]
    res = fun(x)[0]
    model = simulate_mpi(MPIParams(r, x[:5], s, w_dz), u).output + x[9]
    np.testing.assert_allclose(res, (model - y)[40:], atol=1e-12)


def test_bouc_wen_jacobian_matches_finite_differences():
    v, rng = _record(1500)
    y = simulate_bouc_wen(BoucWenParams.seed000(), v).output + 0.01 * rng.standard_normal(v.size)
    theta = np.array([0.5, 1.6 / np.ptp(v) * 30, 1.2 / np.ptp(v) * 30, 1.1, 0.2])

    def fun(th):
        h, g, res = np.zeros((5, 5)), np.zeros(5), np.empty(v.size)
        cost = fk.bouc_wen_gram(th, v, y, 25, h, g, res)
        return res[25:], (cost, h, g)

    _fd_check(fun, theta)
    p = BoucWenParams(gamma=theta[0], phi=0.5 * (theta[1] + theta[2]), psi=0.5 * (theta[1] - theta[2]),
                      gain=theta[3])
    np.testing.assert_array_equal(fun(theta)[0], (simulate_bouc_wen(p, v).output + theta[4] - y)[25:])


def test_rdpi_inverse_jacobian_matches_finite_differences():
    dt = 5e-5
    t = np.arange(1500) * dt
    yv = (np.sin(8 * np.pi * t) + np.sin(46 * np.pi * t) + np.sin(70 * np.pi * t)) / 3 * 1.1
    true = RDPIInverseParams.seed004(y_max=1.2)
    u = simulate_rdpi(true, yv, dt).output + 0.1 * np.random.default_rng(2).standard_normal(t.size)
    r = true.thresholds
    x = np.concatenate([true.slopes * 1.3, true.offsets * 0.9, true.saturation * 1.05,
                        true.polynomial * [1.0, 2.0, 0.5]])
    cols = np.arange(x.size)

    def fun(x):
        p = x.size
        h, g, res = np.zeros((p, p)), np.zeros(p), np.empty(t.size)
        cost = fk.rdpi_inverse_gram(r, x[:10], x[10:20], x[20:25], x[25:], yv, dt, u, 10, cols, h, g, res)
        return res[10:], (cost, h, g)

    _fd_check(fun, x)
    model = RDPIInverseParams(r, x[:10], x[10:20], x[20:25], x[25:])
    np.testing.assert_array_equal(fun(x)[0], (simulate_rdpi(model, yv, dt).output - u)[10:])


def test_levenberg_marquardt_reaches_the_dense_solvers_optimum():
    # exponential decay fit with a bound active at the optimum, against scipy's TRF
    rng = np.random.default_rng(7)
    t = np.linspace(0, 4, 300)
    y = 2.0 * np.exp(-1.3 * t) + 0.3 + 0.01 * rng.standard_normal(t.size)

    def resid(x):
        return x[0] * np.exp(-x[1] * t) + x[2] - y

    def jac(x):
        e = np.exp(-x[1] * t)
        return np.stack([e, -x[0] * t * e, np.ones_like(t)], axis=1)

    def evaluate(x):
        r, j = resid(x), jac(x)
        return 0.5 * r @ r, j.T @ j, j.T @ r

    lb, ub = np.array([0.0, 0.0, -np.inf]), np.array([np.inf, np.inf, 0.25])
    sol = levenberg_marquardt(evaluate, np.array([1.0, 0.5, 0.0]), lb, ub)
    ref = least_squares(resid, np.array([1.0, 0.5, 0.0]), jac=jac, bounds=(lb, ub), method="trf",
                        ftol=1e-14, xtol=1e-14, gtol=1e-14)
    assert sol.x[2] == 0.25                                # the bound is active
    np.testing.assert_allclose(sol.x, ref.x, rtol=1e-7)
    assert sol.cost <= ref.cost * (1 + 1e-12)

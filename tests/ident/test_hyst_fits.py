import numpy as np
import pytest

from piezokit.errors import DataError
from piezokit.hysteresis import (BoucWenParams, CreepParams, MPIParams, PIParams, PreisachParams,
                                 RDPIInverseParams, preisach_grid, simulate_bouc_wen, simulate_creep,
                                 simulate_mpi, simulate_pi, simulate_preisach, simulate_rdpi)
from piezokit.hysteresis.prandtl_ishlinskii import play_outputs
from piezokit.ident.hyst_rdpi import fit_rdpi_inverse
from piezokit.ident.hysteresis import fit_bouc_wen, fit_creep, fit_log_creep, fit_mpi, fit_pi, spread_thresholds
from piezokit.ident.preisach import fit_preisach

RNG = np.random.default_rng(20)


def decaying_sine(n=6001, amp=40.0):
    t = np.linspace(0, 3, n)
    return amp * np.sin(2 * np.pi * t) * np.minimum(1.0, t)


def test_pi_fit_recovers_weights():
    u = decaying_sine()
    r = spread_thresholds(u, 15)
    w = np.r_[0.5, RNG.uniform(0, 0.1, 14)]
    sigma = 0.05
    y = simulate_pi(PIParams(r, w), u).output + 3.0
    fit = fit_pi(u, y + sigma * RNG.standard_normal(u.size), n=15)
    assert fit.rms <= 1.2 * sigma
    np.testing.assert_allclose(fit.model.weights, w, atol=0.01)
    assert fit.offset == pytest.approx(3.0, abs=0.02)
    fit.model.inverse()  # constrained fit is invertible


def test_mpi_fit_recovers_model_with_known_thresholds_and_default_grid():
    u = decaying_sine()
    r = spread_thresholds(u, 8)
    true = MPIParams(r, np.r_[0.5, RNG.uniform(0, 0.1, 7)], [-10, -5, 0, 5, 10, 15.0],
                     [0.2, 0.1, 1, 0.2, 0.3, -0.4])
    sigma = 0.05
    y = simulate_mpi(true, u).output + sigma * RNG.standard_normal(u.size)
    fit = fit_mpi(u, y, n=8, dz_thresholds=true.dz_thresholds)
    assert fit.rms <= 1.2 * sigma
    np.testing.assert_allclose(fit.model.weights, true.weights, atol=0.01)
    np.testing.assert_allclose(fit.model.dz_weights, true.dz_weights, atol=0.01)
    # with the default threshold grid the piecewise-linear S is only approximated
    fit16 = fit_mpi(u, y, n=8, m=24)
    assert fit16.rms <= 1.2 * sigma
    fit16.model.inverse()


def test_bouc_wen_fit_recovers_seed000_set():
    p = BoucWenParams.seed000()
    t = np.linspace(0, 0.3, 3001)
    v = 40 * np.sin(2 * np.pi * 10 * t)       # seed 000: 40 V, 10 Hz
    sigma = 0.01
    y = simulate_bouc_wen(p, v).output + sigma * RNG.standard_normal(v.size)
    fit = fit_bouc_wen(v, y)
    assert fit.rms <= 1.2 * sigma
    assert fit.model.gain == pytest.approx(1.143, rel=1e-3)
    assert fit.model.bound() == pytest.approx(p.bound(), rel=0.02)
    assert fit.model.gamma == pytest.approx(0.7091, rel=0.1)
    assert fit.model.phi + fit.model.psi == pytest.approx(2.2425, rel=0.1)


def test_preisach_fit_by_nnls():
    u = decaying_sine(4001, 5.0)
    a, b = preisach_grid(8, u.min() - 1e-9 * np.ptp(u), u.max() + 1e-9 * np.ptp(u))
    true = PreisachParams(a, b, RNG.uniform(0, 1, a.size), 2.0)
    sigma = 0.05
    y = simulate_preisach(true, u).output + sigma * RNG.standard_normal(u.size)
    fit = fit_preisach(u, y, levels=8)
    assert fit.rms <= 1.2 * sigma
    assert (fit.model.weights >= 0).all()


def test_creep_fits_from_step_and_hold():
    dt = 0.05
    t = np.arange(12000) * dt
    u = np.where(t >= 1.0, 20.0, 0.0)
    true = CreepParams(0.9, np.geomspace(3 * dt, t[-1], 6), [0.0, 0.02, 0.01, 0.03, 0.02, 0.01])
    sigma = 0.02
    y = simulate_creep(true, u, dt).output + sigma * RNG.standard_normal(t.size)
    fit = fit_creep(t, u, y)
    assert fit.rms <= 1.2 * sigma
    assert fit.model.gain == pytest.approx(0.9, abs=0.01)
    # log law on the same record, after the step
    y_log = 18.0 * (1 + 0.05 * np.log10(np.maximum(t - 1.0, 1e-3) / 1.0))
    flog = fit_log_creep(t, y_log + sigma * RNG.standard_normal(t.size), t_step=1.0, t0=1.0)
    assert flog.model.gamma == pytest.approx(0.05, rel=0.02)
    assert flog.rms <= 1.2 * sigma


def _seed004_records(true, rng, sigma, dt=5e-5, n=10000):
    # seed 004 §4.1: a 5 Hz sine for step I, the 4 + 23 + 35 Hz sum of eq 9 for steps II-III
    t = np.arange(n) * dt
    y1 = np.sin(2 * np.pi * 5 * t)
    y2 = (np.sin(8 * np.pi * t) + np.sin(46 * np.pi * t) + np.sin(70 * np.pi * t)) / 3 * 1.1
    u1 = simulate_rdpi(true, y1, dt).output + sigma * rng.standard_normal(n)
    u2 = simulate_rdpi(true, y2, dt).output + sigma * rng.standard_normal(n)
    return u1, y1, u2, y2, dt


def _gauge_free(p):
    # (k, b, g) -> (a k, a b, g_l / a^l) leaves the model unchanged: compare the invariants
    g = p.polynomial
    return g[0] * p.slopes, g[0] * p.offsets, g[1] / g[0] ** 2, g[2] / g[0] ** 3


def test_seed004_fit_recovers_table1_model_with_its_cubic_g():
    # Table 1 with its real G. With thresholds r_i = (i-1)·1.2/10 the paper's three steps end
    # at about 3 sigma (steps I-II have no G and put G's asymmetry into c_2; step III keeps
    # the wrong S/G split); the refinement's restarts along that split reach the noise floor.
    sigma = 0.1
    true = RDPIInverseParams.seed004(y_max=1.2)
    u1, y1, u2, y2, dt = _seed004_records(true, np.random.default_rng(4), sigma)
    fit = fit_rdpi_inverse(u1, y1, dt, u2, y2, dt, thresholds=true.thresholds)
    assert fit.rms <= 1.2 * sigma
    assert fit.info["step_rms"]["refine"] == pytest.approx(fit.rms)
    assert fit.info["steps"][3] <= fit.info["steps"][2]
    k, b, a2, a3 = _gauge_free(fit.model)
    k0, b0, a20, a30 = _gauge_free(true)
    np.testing.assert_allclose(fit.model.saturation, true.saturation, atol=3e-3)
    assert a2 == pytest.approx(a20, rel=0.05)
    assert a3 == pytest.approx(a30, rel=0.1)
    # plays 1-8 move over most of S's range; play 9 (r = 0.96) only at the peaks
    # (max S(y) = 1.03); play 10 (r = 1.08) never moves, so its k, b are not determined
    np.testing.assert_allclose(b[:8], b0[:8], atol=0.15)
    assert b[8] == pytest.approx(b0[8], abs=0.5)
    # the rate term sum g1 k_i y' F_i is ~0.012 V RMS, far below sigma: single k_i are not
    # determined, the rate-dependent signal as a whole is
    s = fit.model.saturation_of(y2)
    yd = np.r_[0.0, np.diff(y2) / dt][:, None]
    rate, rate0 = ((yd * play_outputs(true.thresholds, s)) @ k,
                   (yd * play_outputs(true.thresholds, true.saturation_of(y2))) @ k0)
    assert np.sqrt(np.mean((rate - rate0) ** 2)) <= 0.5 * np.sqrt(np.mean(rate0 ** 2))

    # the paper's plain three steps: the same steps I-III, stalled in the wrong split
    paper = fit_rdpi_inverse(u1, y1, dt, u2, y2, dt, thresholds=true.thresholds, refine=False)
    assert paper.info["chosen"] == "III" and "refine" not in paper.info["step_rms"]
    assert paper.rms == pytest.approx(fit.info["step_rms"]["III"], rel=1e-9)
    assert 2.0 * sigma < paper.rms < 4.0 * sigma
    assert abs(paper.model.saturation[1] - true.saturation[1]) > 0.05


def test_seed004_refinement_keeps_a_three_step_result_that_is_already_right():
    # thresholds spread up to 0.9 (all plays move): the three steps already reach the noise
    # floor and the refinement must not lose it
    sigma = 0.1
    true = RDPIInverseParams.seed004(y_max=1.0)
    u1, y1, u2, y2, dt = _seed004_records(true, np.random.default_rng(5), sigma, n=6000)
    fit = fit_rdpi_inverse(u1, y1, dt, u2, y2, dt, thresholds=true.thresholds)
    assert fit.info["step_rms"]["III"] <= 1.2 * sigma
    assert fit.rms <= fit.info["step_rms"]["III"] * (1 + 1e-12)


@pytest.mark.parametrize("u,y,match", [
    (np.r_[1.0, np.nan, 2.0] * np.ones(1), np.ones(3), "NaN or inf"),
    (np.arange(10.0), np.arange(9.0), "mismatched lengths"),
    (np.ones(100), np.arange(100.0), "input is constant"),
    (np.arange(10.0), np.arange(10.0), "too few"),
])
def test_bad_data_is_named(u, y, match):
    with pytest.raises(DataError, match=match):
        fit_pi(u, y, n=15)
    with pytest.raises(DataError, match=match):
        fit_bouc_wen(u, y) if len(u) > 10 or "too" not in match else fit_mpi(u, y)


def test_bad_time_is_named():
    with pytest.raises(DataError, match="strictly increasing"):
        fit_creep([0.0, 1.0, 1.0, 2.0], [0, 1, 1, 1.0], [0, 1, 1, 1.0])
    with pytest.raises(DataError, match="inf"):
        fit_pi(np.r_[np.arange(20.0), np.inf], np.arange(21.0))


@pytest.mark.slow
def test_mpi_fit_on_closed_loops_only_keeps_dead_zone_weights_bounded():
    """A record of closed loops (virgin curve skipped) leaves some dead-zone slopes free: the
    smoothness penalty keeps them near their neighbours instead of running to ±1e3."""
    from piezokit import hysteresis as H
    from piezokit.ident.hysteresis import fit_mpi

    t = np.linspace(0, 3, 2400)
    v = 100 * 0.5 * (1 - np.cos(2 * np.pi * t))
    true = H.MPIParams(thresholds=np.linspace(0, 90, 8),
                       weights=np.array([0.5, 0.1, 0.08, 0.05, 0.03, 0.02, 0.01, 0.01]),
                       dz_thresholds=np.array([-10.0, 0.0, 10.0, 30.0]),
                       dz_weights=np.array([0.9, 1.0, 0.2, -0.3]))
    y = H.simulate_mpi(true, v).output + 0.01 * np.random.default_rng(1).standard_normal(t.size)
    free = fit_mpi(v, y, n=16, m=16, skip=800, smoothing=0.0)
    fit = fit_mpi(v, y, n=16, m=16, skip=800)
    assert free.info["max_dz_weight"] > 100          # what the penalty prevents
    assert fit.info["max_dz_weight"] < 10
    assert fit.rms <= 1.05 * free.rms                # at no cost in fit quality

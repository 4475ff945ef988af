import numpy as np

from piezokit.hysteresis import (BoucWenCompensator, BoucWenParams, PIParams, compensate_bouc_wen,
                                 hysteresis_ratio, simulate_bouc_wen, simulate_pi)
from piezokit.ident.hysteresis import fit_bouc_wen, fit_pi, spread_thresholds


def test_pi_inverse_in_series_leaves_under_one_percent():
    rng = np.random.default_rng(11)
    t = np.linspace(0, 3, 6001)
    u = 40 * np.sin(2 * np.pi * t)
    r = spread_thresholds(u, 15)
    plant = PIParams(r, np.r_[0.45, 0.08 * np.exp(-np.arange(14) / 6)])
    y = simulate_pi(plant, u).output
    h_plant = hysteresis_ratio(u, y)
    assert 0.15 <= h_plant <= 0.20
    fit = fit_pi(u, y + 0.02 * rng.standard_normal(u.size), n=15)
    inv = fit.model.inverse()
    ref = 0.9 * np.max(np.abs(y)) * np.sin(2 * np.pi * t)
    y_comp = simulate_pi(plant, simulate_pi(inv, ref - fit.offset).output).output
    residual = hysteresis_ratio(ref, y_comp)
    assert residual < 0.01, (h_plant, residual)


def test_bouc_wen_eq16_compensator_on_seed000_plant():
    rng = np.random.default_rng(12)
    plant = BoucWenParams.seed000()
    t = np.linspace(0, 0.3, 3001)
    v = 40 * np.sin(2 * np.pi * 10 * t)
    y = simulate_bouc_wen(plant, v).output
    h_plant = hysteresis_ratio(v, y)
    fit = fit_bouc_wen(v, y + 0.01 * rng.standard_normal(v.size))
    comp = BoucWenCompensator(fit.model)
    ub = plant.gain * v
    vc = compensate_bouc_wen(comp, ub - fit.offset).output
    y_comp = simulate_bouc_wen(plant, vc).output
    residual = hysteresis_ratio(ub, y_comp)
    assert residual < 0.02
    # and it removes most of what there was: the seed-000 loop is narrow (0.70 %); with the
    # parameters fitted from noisy data the residual measured 0.16 %
    assert residual < 0.5 * h_plant, (h_plant, residual)


def test_eq16_compensator_with_exact_model_is_exact():
    p = BoucWenParams.seed000()
    ub = 45 * np.sin(np.linspace(0, 6 * np.pi, 1500)) * np.linspace(0.2, 1, 1500)
    comp = BoucWenCompensator(p)
    v = compensate_bouc_wen(comp, ub).output
    np.testing.assert_allclose(simulate_bouc_wen(p, v).output, ub, atol=1e-9)
    # the engine contract: step over engine_spec reproduces compensate
    from piezokit.hysteresis import _bouc_wen_kernel as k
    fp, ip, state = comp.engine_spec(ub[0])
    out = np.array([k.compensator_step(fp, ip, state, x, 1e-4) for x in ub[:50]])
    np.testing.assert_allclose(out, v[:50], atol=1e-12)

"""Seed 004: does the three-step fit give Table 1 back on data made with Table 1? (issue 11)"""

from __future__ import annotations

import numpy as np
import pytest

from piezokit.cases.afm import identifiability as I
from piezokit.cases.afm import procedure as P
from piezokit.errors import ParameterError
from piezokit.hysteresis import RDPIInverseParams, simulate_rdpi
from piezokit.ident.hyst_rdpi import fit_rdpi_inverse
from piezokit.ident.preprocess import centre, median_filter


@pytest.fixture(scope="module")
def truth():
    return I.table1_model()


@pytest.fixture(scope="module")
def records(truth):
    u = I._voltages()
    return u, {k: I.table1_outputs(truth, u[k]) for k in ("step1", "step2")}


def test_generated_records_are_exactly_table1(truth, records):
    u, y = records
    for k in ("step1", "step2"):
        np.testing.assert_allclose(simulate_rdpi(truth, y[k], I.DT).output, u[k], atol=1e-9)
    # the thresholds are at the fixed point r_i = (i-1) max|y| / 10 of the records they produce
    y_max = max(np.abs(y["step1"]).max(), np.abs(y["step2"]).max())
    np.testing.assert_allclose(truth.thresholds, np.arange(10) * y_max / 10, rtol=1e-9)
    assert 2.3 < y_max < 2.5


def test_unreachable_voltage_is_refused(truth):
    with pytest.raises(ParameterError, match="out of the model's reach"):
        I.table1_outputs(truth, np.r_[0.0, 1e4])


@pytest.mark.slow
def test_fit_gives_table1_back_on_exact_data(truth, records):
    # no noise, no preprocessing: the case's fit (same starts, kept window scored, memory from
    # the start of the record) must converge to Table 1 itself
    u, y = records
    fit = fit_rdpi_inverse(u["step1"], y["step1"], I.DT, u["step2"], y["step2"], I.DT, n=10, m=5, q=3,
                           skip=P.N_DISCARD)
    np.testing.assert_allclose(fit.model.thresholds, truth.thresholds, rtol=1e-12)
    np.testing.assert_allclose(I.invariants(fit.model), I.invariants(truth), rtol=1e-4)
    assert fit.rms < 1e-6


@pytest.mark.slow
def test_zero_memory_at_the_kept_window_was_the_bias(truth, records):
    # the case's old preprocessing (window cut out, model from zero memory at its first sample)
    # on the same exact data: c2 and g2/g1^2 come back far off, so the old case bias was ours
    u, y = records
    k = slice(P.N_DISCARD, P.N_RECORD)
    y1, y2 = (centre(median_filter(y[s], P.MEDIAN_WIDTH)[k]) for s in ("step1", "step2"))
    old = fit_rdpi_inverse(u["step1"][k], y1, I.DT, u["step2"][k], y2, I.DT, n=10, m=5, q=3)
    e = np.abs(I.invariants(old.model) / I.invariants(truth) - 1)
    assert e[I.INVARIANTS.index("c2")] > 0.3 and e[I.INVARIANTS.index("g2/g1²")] > 0.3


def test_gauge_direction_changes_the_parameters_not_the_output(truth, records):
    _, y = records
    a = 1.1
    g = truth.polynomial / a ** np.arange(1, 4)
    moved = RDPIInverseParams(truth.thresholds, a * truth.slopes, a * truth.offsets, truth.saturation, g)
    assert I.output_rms_difference(moved, truth, y["step2"]) < 1e-9
    assert np.min(np.abs(moved.offsets / truth.offsets - 1)) > 0.05


def _floor(truth, y2, u2, seed=1):
    rng = np.random.default_rng(seed)
    yn = P.preprocess(y2 + 5e-3 * rng.standard_normal(y2.shape[0]))
    e = (simulate_rdpi(truth, yn, I.DT).output - u2)[P.N_DISCARD:]
    return float(np.sqrt(np.mean(e**2)))


def test_near_null_directions_hide_large_moves_below_the_noise(truth, records):
    u, y = records
    sens = I.sensitivity(truth, y["step2"], skip=P.N_DISCARD)
    floor = _floor(truth, y["step2"], u["step2"])
    assert 0.2 < floor < 1.0                      # V: 5 nm through the model's slope and rate term
    assert sens.output_rms[0] < 1e-4 * sens.output_rms[-1]            # the exact gauge
    # the next directions are rate weights k_i: moved by 50 % (largest relative change), the
    # model output changes by far less than the noise alone leaves
    for i in (1, 2, 3):
        names = [n for n, _ in sens.top(i, 2)]
        assert all(n.startswith("k") for n in names), names
        moved = I._from_raw(sens.step(i, 0.5), truth.thresholds)
        d = I.output_rms_difference(moved, truth, y["step2"], skip=P.N_DISCARD)
        assert d < 0.1 * floor
        assert np.max(np.abs(I._raw(moved) / I._raw(truth) - 1)) >= 0.5 - 1e-9
    # the strongest direction is seen: 5 % there changes û by far more than the noise
    moved = I._from_raw(sens.step(27, 0.05), truth.thresholds)
    assert I.output_rms_difference(moved, truth, y["step2"], skip=P.N_DISCARD) > 3 * floor


@pytest.mark.slow
def test_with_sensor_noise_outputs_come_back_not_the_rate_weights():
    s = I.study(noise_rms=5e-3, seed=1)
    ok = dict(zip(I.INVARIANTS, s.recovered))
    for name in ("c1", "c2", "g2/g1²", "g1·b1", "g1·b2", "g1·b3", "g1·b4"):
        assert ok[name], name
    assert sum(ok[f"g1·k{i}"] for i in range(1, 11)) <= 2          # rate weights: lost in the noise
    assert s.rate_term_rms < s.residual_floor                       # the whole rate term is below it
    assert s.unidentifiable >= 10
    # what a feedforward uses, the model output on held-out inputs, comes back within the noise
    for name, v in s.held_out.items():
        assert v < 0.5 * s.residual_floor, name
        assert v / s.held_out_range[name] < 2e-3, name

"""Warm-up detection, record-start notes, windows, and the trimmed-record PI fit."""

import numpy as np
import pytest

from piezokit.errors import DataError
from piezokit.hysteresis import PIParams, simulate_pi
from piezokit.ident.hysteresis import fit_creep, fit_pi, spread_thresholds
from piezokit.ident.preprocess import record_start, warmup_samples, window_slice


def _sine(phase, n=2000, periods=4.0, noise=0.0, seed=0):
    k = np.arange(n)
    u = 3.0 + 2.0 * np.sin(2 * np.pi * periods * k / n + phase)
    return u + noise * np.random.default_rng(seed).standard_normal(n)


@pytest.mark.parametrize("phase", [0.0, 0.7, np.pi / 2, 2.2, np.pi, 4.0, 3 * np.pi / 2, 5.5])
def test_warmup_ends_after_a_full_sweep(phase):
    u = _sine(phase, noise=0.01)
    k = warmup_samples(u)
    period = 500
    assert 0 < k <= period + 5
    head = u[:k]
    # by the end of the warm-up the input has swept between both extremes of the record
    # (to within the noise): one near the top, one near the bottom, the later one at its end
    assert head.max() > u.max() - 0.1 and head.min() < u.min() + 0.1
    assert min(abs(u[k - 1] - u.max()), abs(u[k - 1] - u.min())) < 0.1


def test_noise_does_not_make_crossings():
    u = _sine(2.2, noise=0.3, seed=3)       # noise of 7 % of the range
    k = warmup_samples(u)
    assert 100 < k < 600                    # one sweep, not a noise wiggle


def test_no_cycle_no_warmup_and_seconds():
    assert warmup_samples(np.r_[np.zeros(50), np.ones(50)]) == 0    # a step
    assert warmup_samples(np.linspace(0, 1, 100)) == 0              # a ramp
    t = np.arange(100) * 0.01
    assert warmup_samples(_sine(0.0, 100), t, seconds=0.25) == 25
    assert warmup_samples(_sine(0.0, 100), t, seconds=0.0) == 0
    with pytest.raises(DataError, match="longer than the record"):
        warmup_samples(_sine(0.0, 100), t, seconds=2.0)
    with pytest.raises(DataError, match="needs a time column"):
        warmup_samples(_sine(0.0, 100), None, seconds=0.1)


def test_record_start_rest_and_step():
    t = np.arange(300) * 1e-3
    u = np.r_[np.full(100, 1.0), _sine(0.0, 200) + 5.0]      # rest, then a jump from 1 to 8
    s = record_start(u, t)
    assert s.rest_samples == 100 and s.rest_s == pytest.approx(0.1)
    assert s.step == pytest.approx(7.0) and s.step_at == 100 and s.step_at_s == pytest.approx(0.1)
    assert "rest" in s.describe()[0] and "steps by 7" in s.describe()[1]
    d = s.to_dict()
    assert d["rest"]["duration_s"] == pytest.approx(0.1) and d["step"]["at_sample"] == 100
    plain = record_start(_sine(0.3, 300), t)
    assert plain.rest_samples == 0 and plain.step is None and plain.describe() == []
    assert plain.to_dict() == {"rest": None, "step": None}
    ramp_from_rest = record_start(np.r_[np.zeros(40), np.linspace(0, 1, 61)[1:]])
    assert ramp_from_rest.rest_samples == 40 and ramp_from_rest.step is None and ramp_from_rest.rest_s is None


def test_window_slice():
    t = np.arange(11) * 0.1
    sl = window_slice(t, 0.2, 0.5)
    np.testing.assert_allclose(t[sl], [0.2, 0.3, 0.4, 0.5])
    assert t[window_slice(t, None, 0.3)][-1] == pytest.approx(0.3)
    with pytest.raises(DataError, match="outside the record"):
        window_slice(t, 0.5, 2.0)
    with pytest.raises(DataError, match="before end"):
        window_slice(t, 0.5, 0.5)
    with pytest.raises(DataError, match="no time column"):
        window_slice(None, 0.0, 0.5)
    with pytest.raises(DataError, match="holds 0 samples"):
        window_slice(t, 0.21, 0.29)
    with pytest.raises(DataError, match="holds 1 samples"):
        window_slice(t, 0.25, 0.35)


def _trimmed_record():
    """A PI model driven by a decaying sine; the record is cut mid-cycle while the input falls,
    so the memory it starts with (built by the cut-off history) is not the virgin one."""
    n = 6000
    k = np.arange(n)
    u = 50.0 + 40.0 * np.exp(-k / 6000.0) * np.sin(2 * np.pi * k / 1000.0)
    model = PIParams(spread_thresholds(u, 12), np.r_[0.45, np.full(11, 0.05)])
    y = simulate_pi(model, u).output + 1.0 + 0.02 * np.random.default_rng(7).standard_normal(n)
    cut = 1000 + 380              # past a maximum (at 1250 - 1000 = 250 + 1000), falling towards 1750
    return u[cut:], y[cut:]


def test_default_warmup_recovers_the_skip_result():
    u, y = _trimmed_record()
    no_warmup = fit_pi(u, y, n=12, skip=0)
    with_skip = fit_pi(u, y, n=12, skip=1000)      # a whole input period left out, by hand
    k = warmup_samples(u)
    assert 0 < k < 1000
    default = fit_pi(u, y, n=12, skip=k)
    assert no_warmup.rms_pct > 3 * with_skip.rms_pct          # the unknown memory spoils the fit
    assert default.rms_pct < 1.2 * with_skip.rms_pct
    # and the models agree: same prediction on the steady part
    y_skip = simulate_pi(with_skip.model, u).output + with_skip.offset
    y_def = simulate_pi(default.model, u).output + default.offset
    assert np.max(np.abs(y_skip - y_def)[1000:]) < 0.005 * np.ptp(y)


def test_creep_accepts_timestamp_jitter():
    rng = np.random.default_rng(2)
    n = 2000
    t = np.arange(n) * 1e-4 + rng.uniform(-1e-8, 1e-8, n)      # 2e-8 s peak-to-peak jitter
    u = np.where(np.arange(n) > 100, 10.0, 0.0)
    y = 0.8 * u + 0.2 * u * (1 - np.exp(-np.maximum(t - t[100], 0) / 0.02))
    res = fit_creep(t, u, y, n_tau=4)
    assert res.rms_pct < 1.0 and np.isnan(res.hysteresis_pct)
    assert res.to_dict()["hysteresis_pct"] is None
    t_bad = np.arange(n) * 1e-4
    t_bad[n // 2:] += 0.5e-4                                  # one period 1.5x the others
    with pytest.raises(DataError, match="uniformly sampled time; the sample period varies"):
        fit_creep(t_bad, u, y, n_tau=4)

"""Linear identification: step fit (seed 001), PRBS, ARX/ARMAX, FRF + rational fit (seed 002)."""

import control
import numpy as np
import pytest
import scipy.signal as sig

from piezokit.design.plants import stick_slip_x_model
from piezokit.errors import DataError, IdentificationError, ParameterError
from piezokit.ident.frequency import estimate_frf, fit_rational
from piezokit.ident.linear import (fit_armax, fit_arx, fit_percent, fit_step_second_order, prbs,
                                   residual_whiteness, select_armax)


@pytest.mark.parametrize("noise", [0.0, 0.01, 0.03])
def test_step_fit_recovers_seed001(noise):
    K, wn, z = 0.93, 6101.0, 0.02
    g = control.tf([K * wn**2], [1, 2 * z * wn, wn**2])
    t = np.linspace(0, 0.03, 3000)
    rng = np.random.default_rng(1)
    step = 20.0  # µm, as in seed 001 Fig. 12
    y = step * np.asarray(control.step_response(g, t).outputs).reshape(-1)
    y = y + noise * step * rng.standard_normal(t.size)
    f = fit_step_second_order(t, y, step=step)
    assert f.gain == pytest.approx(K, rel=5e-3)
    assert f.omega_n == pytest.approx(wn, rel=2e-3)
    assert f.zeta == pytest.approx(z, rel=0.05)
    assert f.fit_percent > (99 if noise == 0 else 80)


def test_step_fit_errors():
    t = np.linspace(0, 1, 100)
    with pytest.raises(IdentificationError, match="flat"):
        fit_step_second_order(t, np.zeros(100))
    with pytest.raises(DataError):
        fit_step_second_order(t[::-1], np.ones(100))


def test_prbs_is_maximum_length():
    n = 7
    x = prbs(2 * (2**n - 1), order=n, amplitude=2.0)
    assert set(np.unique(x)) == {-2.0, 2.0}
    period = 2**n - 1
    np.testing.assert_array_equal(x[:period], x[period:])
    assert np.sum(x[:period] > 0) == 2 ** (n - 1)  # one more "1" than "0"
    # autocorrelation of a maximum-length sequence is two-valued
    s = x[:period] / 2
    ac = [np.dot(s, np.roll(s, k)) for k in range(1, period)]
    assert np.allclose(ac, -1)
    with pytest.raises(ParameterError, match="order"):
        prbs(10, order=20)


def _arx_data(rng, n=4000, colored=False):
    a = [1.0, -1.5, 0.7]
    b = [0.0, 1.0, 0.5]
    u = prbs(n, order=11)
    e = 0.05 * rng.standard_normal(n)
    if colored:
        v = sig.lfilter([1.0, 0.8], a, e)
    else:
        v = sig.lfilter([1.0], a, e)
    y = sig.lfilter(b, a, u) + v
    return u, y, a, b


def test_arx_recovers_parameters_with_white_residuals():
    u, y, a, b = _arx_data(np.random.default_rng(2))
    m = fit_arx(u, y, na=2, nb=2, nk=1)
    np.testing.assert_allclose(m.a, a, atol=0.01)
    np.testing.assert_allclose(m.b, b[1:], atol=0.01)
    assert m.whiteness.white
    assert m.fit_percent > 90


def test_armax_beats_arx_on_colored_noise():
    u, y, a, b = _arx_data(np.random.default_rng(3), colored=True)
    arx = fit_arx(u, y, na=2, nb=2, nk=1)
    armax = fit_armax(u, y, na=2, nb=2, nc=1, nk=1)
    assert not arx.whiteness.white
    assert armax.whiteness.white
    np.testing.assert_allclose(armax.a, a, atol=0.02)
    np.testing.assert_allclose(armax.c, [1.0, 0.8], atol=0.05)
    assert fit_percent(y, armax.simulate(u)) > 90
    assert isinstance(armax.to_tf(), control.TransferFunction)


def test_whiteness_detects_correlation():
    rng = np.random.default_rng(4)
    e = rng.standard_normal(5000)
    assert residual_whiteness(e).white
    assert not residual_whiteness(sig.lfilter([1.0], [1.0, -0.5], e)).white


def test_frf_and_rational_fit_find_seed002_resonances():
    fs = 200_000.0
    G = stick_slip_x_model()
    rng = np.random.default_rng(5)
    u = prbs(2**17, order=15, amplitude=50.0)
    Gd = control.c2d(G, 1 / fs, "zoh")
    y = np.asarray(control.forced_response(Gd, np.arange(u.size) / fs, u).outputs).reshape(-1)
    y = y + 0.02 * np.std(y) * rng.standard_normal(y.size)
    fr = estimate_frf(u, y, fs, nperseg=8192)
    band = (fr.frequency > 300) & (fr.frequency < 12000)
    # ZOH + sampling add a half-sample delay: correct it before a continuous fit
    h = fr.response[band] * np.exp(1j * np.pi * fr.frequency[band] / fs)
    fit = fit_rational(fr.frequency[band], h, 6, 0, weight=fr.coherence[band])
    np.testing.assert_allclose(fit.resonances_hz, [2061, 3652, 6761], rtol=0.01)
    assert fit.fit_percent > 90
    assert np.all(fr.coherence[band] <= 1 + 1e-12)


def test_rational_fit_exact_data():
    G = control.tf([3.0, 1e4], [1, 200, 4e6])
    f = np.logspace(1, 4, 300)
    h = np.asarray(control.frequency_response(G, 2 * np.pi * f).frdata).reshape(-1)
    fit = fit_rational(f, h, 2, 1)
    assert fit.fit_percent > 99.99
    np.testing.assert_allclose(np.sort(np.abs(fit.poles)), [2000, 2000], rtol=1e-6)


def _two_mode_data(seed, n=2**13 - 1, noise=0.05):
    """PRBS through a known two-mode model (2061 and 3652 Hz, antiresonance below the second, as
    on the stick-slip axis), ZOH at 25 kHz, one sample of delay, coloured output noise."""
    fs = 25_000.0
    s = control.tf("s")
    w1, w2, wz = 2 * np.pi * 2061.0, 2 * np.pi * 3652.0, 0.85 * 2 * np.pi * 3652.0
    g = (1 / (s**2 / w1**2 + 2 * 0.04 * s / w1 + 1)
         * (s**2 / wz**2 + 2 * 0.03 * s / wz + 1) / (s**2 / w2**2 + 2 * 0.03 * s / w2 + 1))
    gd = control.c2d(control.ss(g), 1 / fs, "zoh")
    u = prbs(n, order=13, amplitude=1.0)
    y = np.asarray(control.forced_response(gd, np.arange(n) / fs, u).outputs).reshape(-1)
    y = np.r_[0.0, y[:-1]]   # one sample of transport delay
    rng = np.random.default_rng(seed)
    v = sig.lfilter([1.0, 0.5], [1.0, -0.9], rng.standard_normal(n))
    return u, y + noise * np.std(y) / np.std(v) * v, fs


@pytest.mark.parametrize("seed", [11, 12])
def test_select_armax_recovers_both_resonances(seed):
    u, y, fs = _two_mode_data(seed)
    sel = select_armax(u, y, [(n, n, 2) for n in (2, 4, 6, 8)], nk=(1, 2), dt=1 / fs)
    res = sel.model.resonances_hz()
    for f0 in (2061.0, 3652.0):
        assert np.min(np.abs(res - f0)) / f0 < 0.05
    # a model with one pole pair cannot hold two resonances: the held-out fit rejects it
    low = [q for q in sel.candidates if q.na == 2]
    assert max(q.validation_fit for q in low) < sel.chosen.validation_fit - 5
    assert sel.chosen.na >= 4
    assert sel.model.effective_delay() in (1, 2)
    assert len(sel.candidates) == 8


def test_select_armax_errors():
    u, y, _ = _two_mode_data(1, n=500)
    with pytest.raises(ParameterError, match="orders"):
        select_armax(u, y, [])
    with pytest.raises(ParameterError, match="holdout"):
        select_armax(u, y, [(2, 2, 1)], holdout=0.95)
    with pytest.raises(ParameterError, match="nk"):
        select_armax(u, y, [(2, 2, 1)], nk=())

"""Realizations: same transfer, honest sensitivity and noise-gain figures, clear refusals."""

from pathlib import Path

import control
import numpy as np
import pytest

from piezokit.errors import ExportError
from piezokit.export import realization as R
from piezokit.export.controller import from_system, load_design

KY = Path(__file__).parents[2] / "examples" / "export" / "ky.json"


def _mimo():
    """A 5-state, 2x2 stable discrete controller with complex poles."""
    rng = np.random.default_rng(3)
    a = np.diag([0.99, 0.95, 0.5, 0.0, 0.0])
    a[3:5, 3:5] = [[0.9, 0.3], [-0.3, 0.9]]
    t = rng.normal(size=(5, 5))
    a = t @ a @ np.linalg.inv(t)
    return from_system(control.ss(a, rng.normal(size=(5, 2)), rng.normal(size=(2, 5)),
                                  rng.normal(size=(2, 2)), 1e-4))


def _freq(r, w):
    f = r.flat()
    c, d = f.cs[f.out_rows], f.ds[f.out_rows]
    z = np.exp(1j * w)
    return c @ np.linalg.solve(z * np.eye(f.a.shape[0]) - f.a, f.b) + d


@pytest.mark.parametrize("kind", ["ss", "sos", "balanced", "modal"])
def test_siso_realizations_have_the_controllers_response(kind):
    k = load_design(KY)
    r = R.realize(k, kind)
    u = np.random.default_rng(0).normal(size=(500, 1))
    y0 = k.simulate(u)
    assert np.max(np.abs(r.simulate(u) - y0)) <= 1e-9 * np.max(np.abs(y0))
    assert r.order == k.order


@pytest.mark.parametrize("kind", ["ss", "balanced", "modal"])
def test_mimo_realizations_have_the_controllers_response(kind):
    k = _mimo()
    r = R.realize(k, kind)
    for w in (1e-3, 0.3, 2.0):
        z = np.exp(1j * w)
        h0 = k.c @ np.linalg.solve(z * np.eye(5) - k.a, k.b) + k.d
        assert np.allclose(_freq(r, w), h0, rtol=1e-9, atol=1e-12)


def test_modal_is_block_diagonal_with_normal_blocks():
    r = R.realize(_mimo(), "modal")
    a = r.sections[0].a
    lam = np.sort_complex(np.linalg.eigvals(a))
    assert np.allclose(lam, np.sort_complex([0.99, 0.95, 0.5, 0.9 + 0.3j, 0.9 - 0.3j]))
    assert np.count_nonzero(np.abs(a) > 1e-12) == 3 + 4  # three 1x1 and one 2x2 block


def test_sos_refuses_mimo_and_balanced_refuses_non_minimal():
    with pytest.raises(ExportError, match="sos: needs a SISO"):
        R.realize(_mimo(), "sos")
    k = from_system(control.ss(np.diag([0.5, 0.6]), [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]], 1e-3))
    with pytest.raises(ExportError, match="not minimal"):
        R.realize(k, "balanced")
    _, table = R.choose(k)  # auto skips the failed candidate and says why
    assert any(a.kind == "balanced" and "not minimal" in a.error for a in table)


def test_pole_sensitivity_bounds_the_pole_shift_of_coefficient_perturbations():
    k = _mimo()
    r = R.realize(k, "ss")
    smax, _ = R.pole_sensitivity(r)
    a = r.sections[0].a
    lam0 = np.linalg.eigvals(a)
    eps = 1e-7
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(50):
        pa = a * (1 + eps * rng.choice([-1.0, 1.0], size=a.shape))
        lam = np.linalg.eigvals(pa)
        shift = max(np.min(np.abs(lam - l0)) for l0 in lam0)
        worst = max(worst, shift / eps)
    assert worst <= 1.01 * smax
    assert worst >= 0.05 * smax  # the figure is not vacuous


def test_noise_gain_matches_a_monte_carlo_injection():
    k = load_design(KY)
    r = R.realize(k, "ss")
    peaks, g = R.l2_peaks_and_noise_gain(r)
    f = r.flat()
    rng = np.random.default_rng(2)
    n_w = f.bw.shape[1]
    w = rng.normal(size=(400_000, n_w)) * peaks  # variance peak_j^2 at each rounding point
    x = np.zeros(f.a.shape[0])
    ys = np.empty(w.shape[0])
    row = f.out_rows[0]
    for i in range(w.shape[0]):
        ys[i] = f.cs[row] @ x + f.dws[row] @ w[i]
        x = f.a @ x + f.bw @ w[i]
    measured = np.var(ys[20_000:]) / peaks[row] ** 2
    assert measured == pytest.approx(g, rel=0.1)
    assert g >= 1.0


def test_auto_prefers_low_noise_among_the_robust_enough():
    k = load_design(KY)
    r, table = R.choose(k, "auto", coefficient_bits=52)
    ok = [a for a in table if a.error is None]
    assert r.kind == min(ok, key=lambda a: a.noise_gain).kind
    # with 20 coefficient bits sos (needs ~24) is not eligible
    sos = next(a for a in table if a.kind == "sos")
    assert sos.stability_bits > 20
    r20, _ = R.choose(k, "auto", coefficient_bits=20)
    assert r20.kind != "sos"

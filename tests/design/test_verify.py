"""design.verify: loop verdicts against closed-form poles of a first-order loop."""

import math

import control
import numpy as np
import pytest

from piezokit.design import mixed_sensitivity
from piezokit.design.verify import check_loop, check_sampled, plant_loop_stable
from piezokit.errors import ParameterError

G = control.tf([1.0], [1.0, 1.0])  # x' = −x + u, y = x


def _problem():
    # constant weights: P has exactly the plant's one state
    return mixed_sensitivity(G, w1=1.0, w2=1.0)


@pytest.mark.parametrize("k,stable", [(2.0, True), (-0.5, True), (-10.0, False)])
def test_continuous_loop_pole(k, stable):
    # u = k e, e = w − x: closed-loop pole −1 − k
    prob = _problem()
    chk = check_loop(prob.P, control.ss([], [], [], [[k]]), 1, 1)
    assert chk.stable is stable
    assert chk.stability_measure == pytest.approx(-1.0 - k, rel=1e-12)
    assert math.isfinite(chk.gamma) is stable
    assert plant_loop_stable(G, control.ss([], [], [], [[k]])) is stable


@pytest.mark.parametrize("k,fs", [(1.0, 1.0), (5.0, 1.0), (5.0, 100.0), (0.5, 0.01)])
def test_sampled_loop_pole(k, fs):
    # ZOH: x+ = a x + (1 − a) u, a = exp(−T); u = k(w − x): pole a − k(1 − a)
    a = math.exp(-1.0 / fs)
    pole = a - k * (1.0 - a)
    prob = _problem()
    chk = check_sampled(prob.P, control.ss([], [], [], [[k]]), 1, 1, fs, plant=G)
    assert chk.loop.stability_measure == pytest.approx(abs(pole), rel=1e-9)
    assert chk.stable is (abs(pole) < 1.0)
    assert chk.plant_loop.stable is (abs(pole) < 1.0)
    assert chk.plant_loop.spectral_radius == pytest.approx(abs(pole), rel=1e-9)


def test_sampled_check_refuses_a_discrete_plant():
    prob = _problem()
    pd = control.c2d(prob.P, 0.1)
    with pytest.raises(ParameterError, match="already discrete"):
        check_sampled(pd, control.ss([], [], [], [[1.0]]), 1, 1, 10.0)


def test_zero_plant_is_an_error():
    with pytest.raises(ParameterError, match="G: the plant is zero"):
        mixed_sensitivity(control.tf([0.0], [1.0, 1.0]), w1=1.0, w2=1.0)
    with pytest.raises(ParameterError, match="G: the plant is zero"):
        mixed_sensitivity(control.ss([[-1.0]], [[1.0]], [[0.0]], [[0.0]]), w1=1.0, w2=1.0)
    # a tiny but nonzero plant is not zero
    prob = mixed_sensitivity(control.tf([1e-9], [1.0, 1.0]), w1=1.0, w2=1.0)
    assert np.asarray(prob.P.A).shape == (1, 1)

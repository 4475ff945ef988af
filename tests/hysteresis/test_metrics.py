"""hysteresis_ratio's compiled pass against the numpy digitize/bincount formulation."""

import numpy as np
import pytest
from _ref_hysteresis import hysteresis_ratio_ref

from piezokit.errors import DataError
from piezokit.hysteresis import PIParams, hysteresis_ratio, simulate_pi


@pytest.mark.parametrize("bins", [4, 40, 50])
def test_ratio_equals_the_numpy_formulation(bins):
    rng = np.random.default_rng(7)
    t = np.linspace(0, 4, 4000)
    u = 40 * np.sin(2 * np.pi * t) + rng.standard_normal(t.size)
    y = simulate_pi(PIParams(np.arange(8) * 5.0, np.r_[0.5, np.full(7, 0.05)]), u).output
    assert hysteresis_ratio(u, y, bins) == hysteresis_ratio_ref(u, y, bins)
    assert hysteresis_ratio(u, y, bins) > 0.01  # a real loop, so the bins were filled


def test_ratio_equals_the_numpy_formulation_on_edges_and_ties():
    # inputs on a coarse grid land exactly on bin edges and repeat (du = 0)
    rng = np.random.default_rng(8)
    for _ in range(100):
        n = int(rng.integers(4, 200))
        u = np.round(rng.standard_normal(n) * 3) / 2
        y = rng.standard_normal(n)
        if np.ptp(u) == 0.0:
            continue
        for bins in (4, 7, 50):
            assert hysteresis_ratio(u, y, bins) == hysteresis_ratio_ref(u, y, bins)


def test_constant_input_is_refused():
    with pytest.raises(DataError, match="u: input is constant"):
        hysteresis_ratio(np.ones(10), np.arange(10.0))

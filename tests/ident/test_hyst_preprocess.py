import numpy as np
import pytest

from piezokit.errors import DataError
from piezokit.ident.preprocess import centre, first_loop_end, median_filter, preprocess


def test_median_filter_removes_spikes_keeps_ends():
    y = np.linspace(0, 1, 101)
    y[50] = 10.0
    f = median_filter(y, 5)
    assert abs(f[50] - 0.5) < 0.02
    assert f[0] == pytest.approx(0.01) and f[-1] == pytest.approx(0.99)
    with pytest.raises(DataError, match="odd"):
        median_filter(y, 4)


def test_first_loop_and_centring():
    t = np.linspace(0, 3, 3001)
    u = np.sin(2 * np.pi * t)
    k = first_loop_end(u)
    assert 700 < k < 800           # after the maximum (250) and the minimum (750)
    p = preprocess(u, 5 + 2 * u, t=t, median_width=3)
    assert p.start == k and p.input.shape == p.output.shape == p.time.shape
    assert p.output.max() == pytest.approx(-p.output.min())
    assert p.shift == pytest.approx(5.0, abs=1e-3)
    np.testing.assert_allclose(centre([1.0, 3.0]), [-1.0, 1.0])
    with pytest.raises(DataError, match="reversal"):
        first_loop_end(np.arange(10.0))

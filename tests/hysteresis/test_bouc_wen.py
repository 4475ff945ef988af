import numpy as np
import pytest
from hypothesis import given, strategies as st

from piezokit.errors import ParameterError
from piezokit.hysteresis import BoucWenParams, simulate_bouc_wen


def test_seed000_loop_is_bounded_and_rate_independent():
    p = BoucWenParams.seed000()
    t = np.linspace(0, 0.2, 4001)
    v = 40 * np.sin(2 * np.pi * 10 * t)
    r1 = simulate_bouc_wen(p, v)
    # rate independence: the same path sampled twice as finely gives the same output at shared samples
    t2 = np.linspace(0, 0.2, 8001)
    r2 = simulate_bouc_wen(p, 40 * np.sin(2 * np.pi * 10 * t2))
    np.testing.assert_allclose(r2.output[::2], r1.output, atol=1e-6)
    hx = p.gain * v - r1.output
    assert np.abs(hx).max() <= p.bound() + 1e-9
    # the loop has a real width: descending and ascending branches differ at v = 0
    assert np.ptp(hx[2000:]) > 0.1 * p.bound()


@given(
    gamma=st.floats(0.01, 5), phi=st.floats(0.01, 5), psi=st.floats(-0.9, 5),
    amp=st.floats(0.1, 100), seed=st.integers(0, 2**16),
)
def test_bouc_wen_state_stays_within_bound(gamma, phi, psi, amp, seed):
    if phi + psi <= 0.01:
        psi = -phi + 0.01
    p = BoucWenParams(gamma=gamma, phi=phi, psi=psi, gain=1.0)
    v = amp * np.cumsum(np.random.default_rng(seed).standard_normal(2000)) / 10
    r = simulate_bouc_wen(p, v)
    assert np.all(np.isfinite(r.output))
    assert np.abs(v - r.output).max() <= p.bound() * (1 + 1e-6) + 1e-9


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="gain"):
        BoucWenParams(gain=-1.0)
    with pytest.raises(ParameterError, match="phi"):
        BoucWenParams(phi=-1.0, psi=0.5)

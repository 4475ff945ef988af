import numpy as np
import pytest
from hypothesis import given, strategies as st

import _ref_hysteresis as ref
from piezokit.errors import ParameterError
from piezokit.hysteresis import (CreepParams, MPIParams, PIParams, PreisachParams, RDPIInverseParams,
                                 RDPIParams, preisach_grid, simulate_creep, simulate_mpi, simulate_pi,
                                 simulate_preisach, simulate_rdpi)
from piezokit.hysteresis import _play_kernel as pk
from piezokit.hysteresis import _preisach_kernel as prk


def random_walk(seed, n=600, scale=1.0):
    return scale * np.cumsum(np.random.default_rng(seed).standard_normal(n)) / 5


@st.composite
def pi_params(draw):
    n = draw(st.integers(1, 12))
    gaps = draw(st.lists(st.floats(0.01, 2.0), min_size=n - 1, max_size=n - 1))
    r = np.concatenate([[0.0], np.cumsum(gaps)])
    w1 = draw(st.floats(0.05, 3.0))
    rest = draw(st.lists(st.floats(-0.3, 1.0), min_size=n - 1, max_size=n - 1))
    w = np.concatenate([[w1], rest])
    cum = np.cumsum(w)
    if (cum <= 0.02).any():   # keep the cumulative weights clearly positive (invertible)
        w = np.abs(w)
    return PIParams(r, w)


@st.composite
def mpi_params(draw):
    pi = draw(pi_params())
    npos = draw(st.integers(0, 4))
    nneg = draw(st.integers(0, 4))
    pos = np.cumsum(draw(st.lists(st.floats(0.1, 3), min_size=npos, max_size=npos)))
    neg = -np.cumsum(draw(st.lists(st.floats(0.1, 3), min_size=nneg, max_size=nneg)))[::-1]
    s = np.concatenate([neg, [0.0], pos])
    slopes_up = draw(st.lists(st.floats(0.1, 3), min_size=npos + 1, max_size=npos + 1))
    slopes_dn = draw(st.lists(st.floats(0.1, 3), min_size=nneg, max_size=nneg))
    w = np.empty(s.shape[0])
    w[nneg:] = np.diff(np.concatenate([[0.0], slopes_up]))
    down = np.concatenate([[slopes_up[0]], slopes_dn])
    w[:nneg] = np.diff(down)[::-1]
    return MPIParams(pi.thresholds, pi.weights, s, w)


@given(p=pi_params(), seed=st.integers(0, 2**16), scale=st.floats(0.1, 20))
def test_pi_inverse_is_exact_both_ways(p, seed, scale):
    u = random_walk(seed, scale=scale)
    inv = p.inverse()
    y = simulate_pi(p, u).output
    tol = 1e-9 * max(1.0, np.abs(u).max())
    np.testing.assert_allclose(simulate_pi(inv, y).output, u, rtol=0, atol=tol)
    np.testing.assert_allclose(simulate_pi(p, simulate_pi(inv, u).output).output, u, rtol=0, atol=tol)


@given(p=mpi_params(), seed=st.integers(0, 2**16), scale=st.floats(0.1, 20))
def test_mpi_inverse_is_exact_both_ways(p, seed, scale):
    u = random_walk(seed, scale=scale)
    inv = p.inverse()
    tol = 1e-9 * max(1.0, np.abs(u).max())
    np.testing.assert_allclose(simulate_mpi(inv, simulate_mpi(p, u).output).output, u, rtol=0, atol=tol)
    np.testing.assert_allclose(simulate_mpi(p, simulate_mpi(inv, u).output).output, u, rtol=0, atol=tol)


@given(p=pi_params(), seed=st.integers(0, 2**16), factor=st.integers(2, 5))
def test_pi_is_rate_independent(p, seed, factor):
    # Time rescaling: the same path traversed `factor` times slower (linear interpolation
    # between the samples) gives the same output at the original samples.
    u = random_walk(seed, n=200)
    s = np.linspace(0, len(u) - 1, factor * (len(u) - 1) + 1)
    slow = np.interp(s, np.arange(len(u)), u)
    np.testing.assert_allclose(simulate_pi(p, slow).output[::factor], simulate_pi(p, u).output, atol=1e-12)


@given(p=pi_params(), seed=st.integers(0, 2**16))
def test_pi_wiping_out(p, seed):
    # After a global maximum M then a global minimum m, the output depends only on (M, m) and
    # what follows: histories inside [m, M] are wiped out.
    rng = np.random.default_rng(seed)
    inner = lambda: rng.uniform(-1, 1, 50)
    tail = np.linspace(-1.0, 0.3, 30)
    h1 = np.concatenate([inner(), [2.0, -2.0], tail])
    h2 = np.concatenate([inner() * 0.5, [2.0, -2.0], tail])
    y1 = simulate_pi(p, h1).output[-30:]
    y2 = simulate_pi(p, h2).output[-30:]
    np.testing.assert_allclose(y1, y2, atol=1e-12)


def test_kernels_match_references():
    rng = np.random.default_rng(3)
    u = random_walk(1, 400, scale=5)
    p = PIParams(np.arange(6) * 0.7, rng.uniform(0.1, 1, 6))
    np.testing.assert_allclose(simulate_pi(p, u).output, ref.pi_ref(p.thresholds, p.weights, u), atol=1e-12)
    m = MPIParams(p.thresholds, p.weights, [-2.0, 0.0, 1.0, 3.0], [0.2, 1.0, -0.3, 0.5])
    np.testing.assert_allclose(simulate_mpi(m, u).output,
                               ref.mpi_ref(m.thresholds, m.weights, m.dz_thresholds, m.dz_weights, u), atol=1e-11)
    d = RDPIInverseParams.seed004()
    y = 1.2 * np.sin(np.linspace(0, 12, 500))
    np.testing.assert_allclose(simulate_rdpi(d, y, 5e-5).output,
                               ref.rdpi_inverse_ref(d.thresholds, d.slopes, d.offsets, d.saturation,
                                                    d.polynomial, y, 5e-5), rtol=1e-12, atol=1e-9)
    a, b = preisach_grid(6, -8, 8)
    pr = PreisachParams(a, b, rng.uniform(0, 1, a.size), 0.3)
    np.testing.assert_allclose(simulate_preisach(pr, u).output, ref.preisach_ref(a, b, pr.weights, 0.3, u))
    c = CreepParams(0.8, [0.5, 5.0], [0.1, 0.2])
    np.testing.assert_allclose(simulate_creep(c, u, 0.1).output, ref.creep_ref(0.8, c.time_constants, c.weights, u, 0.1))


def test_engine_specs_drive_step_and_match_simulate():
    u = random_walk(5, 300, scale=4)
    dt = 1e-3
    cases = [
        (PIParams(np.arange(4) * 0.5, [1.0, 0.2, 0.3, 0.1]), pk.pi_step, lambda p: simulate_pi(p, u, p.engine_spec(u[0])[2])),
        (MPIParams(np.arange(3) * 0.5, [1.0, 0.2, 0.3], [0.0, 1.0], [1.0, 0.5]), pk.mpi_step,
         lambda p: simulate_mpi(p, u, p.engine_spec(u[0])[2])),
        (RDPIParams(np.arange(3) * 0.5, [1e-3, 0, 2e-3], [1.0, 0.2, 0.1]), pk.rdpi_step,
         lambda p: simulate_rdpi(p, u, dt, p.engine_spec(u[0])[2])),
        (CreepParams(1.0, [0.01, 0.1], [0.1, 0.1]), prk.creep_step, lambda p: simulate_creep(p, u, dt)),
    ]
    mi = cases[1][0].inverse()
    cases.append((mi, pk.mpi_inverse_step, lambda p: simulate_mpi(p, u, p.engine_spec(u[0])[2])))
    for params, step, sim in cases:
        fp, ip, state = params.engine_spec(u[0])
        assert fp.dtype == np.float64 and ip.dtype == np.int64 and state.dtype == np.float64
        out = np.array([step(fp, ip, state, x, dt) for x in u])
        np.testing.assert_allclose(out, sim(params).output, atol=1e-12)


def test_initial_loading_curve_and_inverse_state():
    p = PIParams([0.0, 1.0, 2.0], [1.0, 0.5, 0.25])
    u = np.linspace(0, 3, 31)
    np.testing.assert_allclose(simulate_pi(p, u).output, p.initial_loading(u), atol=1e-12)
    # the inverse's initial loading curve is the inverse function
    np.testing.assert_allclose(p.inverse().initial_loading(p.initial_loading(u)), u, atol=1e-12)
    # continuing from an arbitrary history with the consistent inverse memory
    v = random_walk(7, 400, scale=3)
    first = simulate_pi(p, v[:200])
    rest = simulate_pi(p, v[200:], first.state)
    back = simulate_pi(p.inverse(), rest.output, p.inverse_state(first.state)).output
    np.testing.assert_allclose(back, v[200:], atol=1e-12)


def test_invertibility_conditions_are_checked():
    with pytest.raises(ParameterError, match="first weight"):
        PIParams([0.0, 1.0], [-0.1, 1.0]).inverse()
    with pytest.raises(ParameterError, match="cumulative weight"):
        PIParams([0.0, 1.0, 2.0], [1.0, -0.6, -0.5]).inverse()
    with pytest.raises(ParameterError, match="first threshold"):
        PIParams([0.5, 1.0], [1.0, 1.0]).inverse()
    with pytest.raises(ParameterError, match="cumulative dead-zone"):
        MPIParams([0.0], [1.0], [0.0, 1.0], [1.0, -1.5]).inverse()
    with pytest.raises(ParameterError, match="strictly increasing"):
        PIParams([0.0, 2.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(ParameterError, match="mismatched parameter sizes"):
        PIParams([0.0, 1.0], [1.0])
    with pytest.raises(ParameterError, match="NaN"):
        PIParams([0.0, np.nan], [1.0, 1.0])
    with pytest.raises(ParameterError, match="exactly one"):
        MPIParams([0.0], [1.0], [0.5, 1.0], [1.0, 1.0])


def test_seed004_example_shapes_and_loop():
    d = RDPIInverseParams.seed004()
    assert d.n == 10 and d.saturation.size == 5 and d.polynomial.size == 3
    np.testing.assert_allclose(d.thresholds, np.arange(10) * 0.4)
    assert d.slopes[0] == pytest.approx(1.8278e-4)
    dt = 5e-5
    t = np.arange(8000) * dt
    u = simulate_rdpi(d, 1.0 * np.sin(2 * np.pi * 5 * t), dt).output
    # roughly the 150 V p-p of the seed's 5 Hz identification sine, for a ±1 µm output
    assert 100 < np.ptp(u) < 200


def test_creep_step_response_and_log_law():
    c = CreepParams(1.0, [1.0, 10.0, 100.0], [0.05, 0.05, 0.05])
    dt = 0.05
    u = np.r_[0.0, np.ones(4000)]
    y = simulate_creep(c, u, dt).output
    t = np.arange(4000) * dt
    np.testing.assert_allclose(y[1:], c.step_response(t), atol=1e-12)
    assert y[-1] > y[1] > 0.99

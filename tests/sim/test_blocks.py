"""Nonlinear blocks, sources and noise, each against a numpy reference."""

import numpy as np
import pytest

from piezokit import sim
from piezokit.hysteresis import BoucWenParams, simulate_bouc_wen

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def _through(block, values, dt=1e-3):
    d = sim.Diagram(dt)
    n = len(values)
    s = d.add(sim.Source(np.asarray(values, float), "s"))
    d.add(block)
    d.connect(s.output, block.input)
    d.probe(block.output, "y")
    return d.build().simulate((n - 1) * dt)["y"]


U = np.linspace(-3, 3, 61)


def test_saturation_dead_zone_quantizer():
    np.testing.assert_allclose(_through(sim.Saturation(-1, 2, "b"), U), np.clip(U, -1, 2))
    np.testing.assert_allclose(_through(sim.DeadZone(-1, 2, "b"), U), U - np.clip(U, -1, 2))
    np.testing.assert_allclose(_through(sim.Quantizer(0.25, "b"), U), 0.25 * np.floor(U / 0.25 + 0.5))


def test_tunneling_law_seed000_eq12():
    d = np.linspace(-0.2e-9, 1.5e-9, 101)
    i0, k = 2.0e-9, 1.65e10
    y = _through(sim.Tunneling(i0, k, "t"), d)
    ref = np.where(d > 1e-9, 0.0, i0 * np.exp(-k * np.maximum(d, 0.0)))
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=0)


def test_delay_shifts_by_whole_steps():
    u = np.random.default_rng(1).standard_normal(50)
    y = _through(sim.Delay(3e-3, "dl"), u)
    np.testing.assert_allclose(y[3:], u[:-3])
    np.testing.assert_allclose(y[:3], 0.0)


def test_bouc_wen_block_equals_open_loop_model():
    t = np.linspace(0, 0.1, 2001)
    v = 40 * np.sin(2 * np.pi * 10 * t)
    p = BoucWenParams.seed000()
    y = _through(sim.BoucWen(p, "bw"), v, dt=t[1] - t[0])
    np.testing.assert_allclose(y, simulate_bouc_wen(p, v).output, rtol=0, atol=1e-12)


def _noise(seed, asd=10e-3, dt=1e-5, duration=0.5):
    d = sim.Diagram(dt)
    n = d.add(sim.WhiteNoise(asd, "n", width=2))
    d.probe(n.output, "n")
    return d.build().simulate(duration, seed=seed)["n"]


def test_noise_is_seeded_and_has_its_psd():
    from scipy.signal import welch

    a, b, c = _noise(3), _noise(3), _noise(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.02  # independent channels
    f, pxx = welch(a[:, 0], fs=1e5, nperseg=4096)
    band = (f > 100) & (f < 2e4)
    assert np.mean(pxx[band]) == pytest.approx(10e-3 ** 2, rel=0.05)


def test_sine_step_and_table_sources():
    dt = 1e-4
    d = sim.Diagram(dt)
    s1 = d.add(sim.Sine(2.0, 50.0, "s1", phase=0.3, offset=1.0))
    s2 = d.add(sim.Step(1.5, "s2", t0=2e-3))
    s3 = d.add(sim.Source(([0.0, 0.01], [0.0, 5.0]), "s3"))
    s4 = d.add(sim.Source(lambda t: np.column_stack([t, -t]), "s4", width=2))
    for s in (s1, s2, s3, s4):
        d.probe(s.output)
    r = d.build().simulate(0.02)
    t = r.time
    np.testing.assert_allclose(r["s1"], 1 + 2 * np.sin(2 * np.pi * 50 * t + 0.3))
    np.testing.assert_allclose(r["s2"], 1.5 * (t >= 2e-3 - 1e-15))
    np.testing.assert_allclose(r["s3"], np.interp(t, [0, 0.01], [0, 5]))
    np.testing.assert_allclose(r["s4"], np.column_stack([t, -t]))


def test_scan_trajectory_as_source():
    from piezokit.scan import Raster

    tr = Raster.seed000()
    dt = 1e-4
    d = sim.Diagram(dt)
    s = d.add(sim.Source(tr, "ref", unit="m"))
    d.probe(s.output, "xy")
    r = d.build().simulate(0.05)
    x, y = tr.reference(r.time)
    np.testing.assert_allclose(r["xy"], np.column_stack([x, y]))

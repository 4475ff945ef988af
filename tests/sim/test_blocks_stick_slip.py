"""Product, Switch, Sawtooth and the LuGre stick-slip slider as engine blocks."""

import numpy as np
import pytest

from piezokit import sim
from piezokit.dynamics import LuGreParams, simulate_slider
from piezokit.errors import DiagramError, ParameterError

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def _run(blocks_inputs, block, dt=1e-5, n=400):
    d = sim.Diagram(dt)
    d.add(block)
    for i, values in enumerate(blocks_inputs):
        s = d.add(sim.Source(np.asarray(values, float), f"s{i}"))
        d.connect(s.output, block.inputs[i])
    d.probe(block.output, "y")
    return d.build().simulate((n - 1) * dt)["y"]


RNG = np.random.default_rng(7)
A, B, S = RNG.standard_normal((3, 400))


def test_product_and_switch():
    np.testing.assert_allclose(_run([A, B], sim.Product("p")), A * B)
    np.testing.assert_allclose(_run([S, A, B], sim.Switch("w", threshold=0.2)), np.where(S > 0.2, A, B))


def _saw_ref(amp, freq, direction, dt, ramp):
    ph, out = 0.0, []
    for a, f, dr in zip(amp, freq, direction):
        a = min(max(a, 0.0), 5.0)
        f = min(max(f, 0.0), 20e3)
        v = a * ph / ramp if ph < ramp else a * (1 - ph) / (1 - ramp)
        out.append(v if dr >= 0 else a - v)
        ph += f * dt
        ph -= 1.0 if ph >= 1.0 else 0.0
    return np.array(out)


def test_sawtooth_generator_matches_reference():
    n, dt = 400, 1e-5
    amp = np.linspace(0.5, 6.0, n)          # crosses the 5 V clip
    freq = np.r_[np.full(200, 1e3), np.full(200, 3e3)]
    direction = np.r_[np.ones(300), -np.ones(100)]
    y = _run([amp, freq, direction], sim.Sawtooth("saw", ramp=0.8), dt=dt, n=n)
    np.testing.assert_allclose(y, _saw_ref(amp, freq, direction, dt, 0.8), atol=1e-12)
    assert y.max() <= 5.0 + 1e-12


def test_sawtooth_needs_a_fine_enough_step():
    d = sim.Diagram(1e-4)
    saw = d.add(sim.Sawtooth("saw", max_frequency=20e3))
    for i in range(3):
        s = d.add(sim.Step(1.0, f"s{i}"))
        d.connect(s.output, saw.inputs[i])
    with pytest.raises(DiagramError, match="max_frequency"):
        d.build()


def test_stick_slip_block_equals_open_loop_slider_and_steps_forward():
    p = LuGreParams()
    dt = 1e-6
    t = np.arange(0, 0.02, dt)
    ph = np.mod(t * 200.0, 1.0)                      # 4 periods: 4.75 ms ramp, 0.25 ms return
    tip = 1.5e-6 * np.where(ph < 0.95, ph / 0.95, (1 - ph) / 0.05)
    d = sim.Diagram(dt)
    s = d.add(sim.Source(tip, "tip", unit="m"))
    ss = d.add(sim.StickSlip(p, "slider", substeps=2))
    d.connect(s.output, ss.input)
    d.probe(ss.output, "x_s")
    y = d.build().simulate(t[-1])["x_s"]
    ref = simulate_slider(p, tip, dt, substeps=2).slider
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-15)
    # slip on the fast return keeps most of each ramp: the slider steps forward
    per_period = y[-1] / 4
    assert 0.5 * 1.5e-6 < per_period < 1.5e-6
    # in the stick phase (late ramp, after the slip transient) slider and tip move together
    k = np.flatnonzero((ph > 0.5) & (ph < 0.9))
    rel = np.abs(np.gradient(y, dt)[k] - np.gradient(tip, dt)[k]) / np.abs(np.gradient(tip, dt)[k])
    assert np.median(rel) < 0.03
    # a slow return does not slip: the slider comes back with the tip
    slow = 1.5e-6 * np.where(ph < 0.5, ph / 0.5, (1 - ph) / 0.5)
    back = simulate_slider(p, slow, dt).slider
    assert abs(back[-1]) < 0.05 * 1.5e-6


def test_lugre_parameters_are_checked():
    with pytest.raises(ParameterError, match="static"):
        LuGreParams(coulomb=0.2, static=0.1)
    with pytest.raises(ParameterError, match="mass"):
        LuGreParams(mass=0.0)

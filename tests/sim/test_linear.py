"""Linear parts of the engine against python-control."""

import control
import numpy as np
import pytest

from piezokit import dynamics as dyn
from piezokit import sim

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def _open_loop(sys, dt, duration, amplitude=1.0):
    d = sim.Diagram(dt)
    u = d.add(sim.Step(amplitude, "u"))
    g = d.add(sim.LTI(sys, "g"))
    d.connect(u.output, g.input)
    d.probe(g.output, "y")
    return d.build().simulate(duration)


@pytest.mark.parametrize("sys", [
    dyn.second_order(235e-9, dyn.hz(630), 0.7),
    dyn.first_order_lag(15.0, dyn.hz(4000)),
    control.tf([1, 2e4], [1, 30, 4e6]) * control.tf([5e3], [1, 5e3]),
])
def test_zoh_is_step_invariant(sys):
    dt = 2e-6
    res = _open_loop(sys, dt, 5e-3)
    ref = control.step_response(sys, res.time)
    scale = np.abs(ref.outputs).max()
    np.testing.assert_allclose(res["y"], ref.outputs, rtol=0, atol=1e-10 * scale)


def test_linear_loop_matches_forced_response():
    """A feedback loop of continuous blocks (merged and discretized exactly) vs the closed loop."""
    amp = dyn.first_order_lag(15.0, dyn.hz(4000))
    pz = dyn.second_order(235e-9, dyn.hz(630), 0.7)
    sen = dyn.first_order_lag(2e5, dyn.hz(8500))
    pi = control.tf([0.3, 3000.0], [1.0, 0.0])
    dt = 1e-6
    d = sim.Diagram(dt)
    r = d.add(sim.Step(0.2, "r"))
    e = d.add(sim.Sum("+-", "e"))
    k = d.add(sim.LTI(pi, "k"))
    blocks = [d.add(sim.LTI(s, n)) for s, n in ((amp, "amp"), (pz, "pz"), (sen, "sen"))]
    d.connect(r.output, e.inputs[0])
    d.connect(blocks[2].output, e.inputs[1])
    d.connect(e.output, k.input)
    d.connect(k.output, blocks[0].input)
    d.connect(blocks[0].output, blocks[1].input)
    d.connect(blocks[1].output, blocks[2].input)
    d.probe(blocks[2].output, "v")
    d.probe(blocks[1].output, "z")
    res = d.build().simulate(0.01)
    cl = control.feedback(pi * amp * pz * sen, 1)
    ref = control.forced_response(cl, res.time, 0.2 * np.ones_like(res.time))
    rel = np.abs(res["v"] - ref.outputs).max() / np.abs(ref.outputs).max()
    assert rel < 1e-9
    clz = control.feedback(pi * amp * pz, sen)
    refz = control.forced_response(clz, res.time, 0.2 * np.ones_like(res.time))
    assert np.abs(res["z"] - refz.outputs).max() / np.abs(refz.outputs).max() < 1e-9


def test_mimo_ports_can_be_sliced():
    """A 2x2 plant split by port slices behaves as the 2x2 system."""
    g = control.ss(control.tf([[[1.0], [0.2]], [[0.1], [2.0]]],
                              [[[1e-3, 1], [1e-3, 1]], [[1e-3, 1], [1e-4, 1]]]))
    dt = 1e-5
    d = sim.Diagram(dt)
    a = d.add(sim.Step(1.0, "a"))
    b = d.add(sim.Step(-0.5, "b", t0=1e-3))
    p = d.add(sim.LTI(g, "p"))
    d.connect(a.output, p.input[0])
    d.connect(b.output, p.input[1])
    d.probe(p.output[1], "y1")
    d.probe(p.output, "y")
    res = d.build().simulate(5e-3)
    u = np.vstack([np.ones_like(res.time), -0.5 * (res.time >= 1e-3 - 1e-15)])
    # a step at a sample instant: forced_response interpolates linearly between samples,
    # our ZOH holds; compare only where the input is constant on both sides.
    ref = control.forced_response(control.c2d(g, dt, "zoh"), res.time, u)
    np.testing.assert_allclose(res["y"].T, ref.outputs, atol=1e-10)
    np.testing.assert_allclose(res["y1"], ref.outputs[1], atol=1e-10)


def test_sampled_controller_updates_only_at_its_samples():
    """A discrete controller at 25 kHz inside a 1 MHz plant: output changes only every 40 steps,
    and the loop equals the discrete closed loop of python-control at the samples."""
    dt, ts = 1e-6, 40e-6
    plant = dyn.second_order(1.0, dyn.hz(630), 0.7) * dyn.first_order_lag(1.0, dyn.hz(4000))
    kd = control.ss(control.c2d(control.tf([0.3, 3000.0], [1.0, 0.0]), ts, "tustin"))
    d = sim.Diagram(dt)
    r = d.add(sim.Step(1.0, "r"))
    e = d.add(sim.Sum("+-", "e"))
    k = d.add(sim.LTI(kd, "k"))
    p = d.add(sim.LTI(plant, "p"))
    d.connect(r.output, e.inputs[0])
    d.connect(p.output, e.inputs[1])
    d.connect(e.output, k.input)
    d.connect(k.output, p.input)
    d.probe(k.output, "u")
    d.probe(p.output, "y")
    res = d.build().simulate(0.01)
    du = np.flatnonzero(np.diff(res["u"]) != 0) + 1
    assert len(du) > 100
    assert np.all(du % 40 == 0)
    cl = control.feedback(control.c2d(plant, ts, "zoh") * kd, 1)
    ref = control.forced_response(cl, res.time[::40], np.ones(len(res.time[::40])))
    np.testing.assert_allclose(res["y"][::40], ref.outputs, rtol=0, atol=1e-9)


def test_linear_algebraic_loop_is_solved_exactly():
    """Static linear loops are solved at build time: y = u/(1+k)."""
    d = sim.Diagram(1e-3)
    u = d.add(sim.Step(3.0, "u"))
    s = d.add(sim.Sum("+-", "s"))
    g = d.add(sim.Gain(2.0, "g"))
    d.connect(u.output, s.inputs[0])
    d.connect(g.output, s.inputs[1])
    d.connect(s.output, g.input)
    d.probe(s.output, "e")
    res = d.build().simulate(0.01)
    np.testing.assert_allclose(res["e"], 1.0)

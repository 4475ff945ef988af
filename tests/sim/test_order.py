"""Order of accuracy of the coupled loop, and the hold rule of linear groups' inputs."""

import dataclasses as dc

import control
import numpy as np
import pytest

from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.cases import single_axis


def _default_loop_z(dt, duration=5e-3):
    sc = single_axis.Scenario()
    sc = dc.replace(sc, sim=dc.replace(sc.sim, dt=dt))
    return single_axis.build(sc).build().simulate(duration)["z_p"]


def test_default_loop_is_second_order_in_dt():
    """ZOH groups + Bouc-Wen would be first order (ratio 2); the first-order hold of nonlinear
    outputs and smooth sources makes the error ratio 4 when dt halves."""
    ref = _default_loop_z(1e-6 / 16)
    rng = np.ptp(ref)
    e2 = np.abs(_default_loop_z(2e-6) - ref[::32]).max() / rng
    e1 = np.abs(_default_loop_z(1e-6) - ref[::16]).max() / rng
    assert 3.5 < e2 / e1 < 4.5
    assert e1 < 2e-6


def _open_loop(source, sys, dt):
    d = sim.Diagram(dt)
    u = d.add(source)
    g = d.add(sim.LTI(sys, "g"))
    d.connect(u.output, g.input)
    d.probe(g.output, "y")
    d.probe(u.output, "u")
    return d.build()


SYS = control.tf([1, 2e4], [1, 30, 4e6]) * control.tf([5e3], [1, 5e3])


def test_smooth_source_is_interpolated_like_forced_response():
    """A function source is seen as a ramp between samples: the group is then exact for the
    piecewise-linear input that control.forced_response integrates."""
    dt = 2e-6
    src = sim.Source(lambda t: np.sin(2 * np.pi * 3e3 * t), "u", hold="linear")
    res = _open_loop(src, SYS, dt).simulate(2e-3)
    ref = control.forced_response(SYS, res.time, res["u"])
    assert np.abs(res["y"] - ref.outputs).max() < 1e-11 * np.abs(ref.outputs).max()


@pytest.mark.parametrize("make", [
    lambda v: sim.Source(v, "u"),                       # an array of samples: held like a DAC's
    lambda v: sim.Source(lambda t: v[np.rint(t / 2e-6).astype(int)], "u"),  # functions: held by default
])
def test_held_inputs_stay_zoh(make):
    dt = 2e-6
    v = np.random.default_rng(3).standard_normal(1002)
    res = _open_loop(make(v), SYS, dt).simulate(2e-3)
    ref = control.forced_response(control.c2d(control.ss(SYS), dt, "zoh"), res.time, v[:len(res.time)])
    assert np.abs(res["y"] - ref.outputs).max() < 1e-11 * np.abs(ref.outputs).max()


def test_sampled_controller_output_is_held_in_a_nonlinear_chain():
    """A DAC (sampled LTI) through a saturation stays held: the hold rule propagates."""
    from piezokit.sim.diagram import _held_outputs

    d = sim.Diagram(1e-6)
    r = d.add(sim.Sine(1.0, 100.0, "r"))
    k = d.add(sim.LTI(control.ss([], [], [], [[2.0]], dt=4e-5), "k"))
    s = d.add(sim.Saturation(-1, 1, "s"))
    p = d.add(sim.LTI(dyn.first_order_lag(1.0, 1e3), "p"))
    h = d.add(sim.Saturation(-1, 1, "h"))
    d.connect(r.output, k.input)
    d.connect(k.output, s.input)
    d.connect(s.output, p.input)
    d.connect(r.output, h.input)
    blocks = list(d.blocks)
    held = _held_outputs(blocks, d._wires, lambda b: isinstance(b, sim.LTI) and not b.is_sampled,
                         lambda n: n)
    assert held == {"k", "s"}

"""Damping and tracking controllers (design.damping): measurement of the real loop, IRC, PPF,
PI search, engine blocks; the seed 004 showcase claims."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from piezokit import sim
from piezokit.design import _ss
from piezokit.design import damping as D
from piezokit.design.structured import irc_controller, ppf_controller
from piezokit.errors import ParameterError, SynthesisError


def _mode(zeta=0.04, f=850.0, g=0.016):
    s = control.tf("s")
    wn = 2 * math.pi * f
    return control.ss(g * wn**2 / (s**2 + 2 * zeta * wn * s + wn**2))


def test_analyze_tracking_first_order_loop_analytic():
    # G = a/(s+a), K = kp (s+a)/s  ->  T = c/(s+c), c = kp a; 2 % settling ln(50)/c
    a, kp = 200.0, 5.0
    s = control.tf("s")
    G = control.ss(a / (s + a))
    K = control.ss(kp * (s + a) / s)
    la = D.analyze_tracking(G, K, D.LoopSpec(step_duration=0.05))
    c = kp * a
    assert la.stable
    # |T| = 10^(-3/20) exactly (not 1/sqrt 2): w = c sqrt(10^0.3 - 1)
    assert la.bandwidth_hz == pytest.approx(c * math.sqrt(10 ** 0.3 - 1) / (2 * math.pi), rel=1e-6)
    assert la.settling_time == pytest.approx(math.log(50.0) / c, rel=2e-3)
    assert -1e-4 < la.peak_db <= 1e-9  # grid starts at 1 rad/s, |T| decreasing
    assert la.margins.phase_margin == pytest.approx(90.0, abs=1e-3)


def test_one_and_two_input_forms_agree():
    G = _mode()
    s = control.tf("s")
    k1 = control.ss(2e4 / s)
    k2 = control.ss(np.asarray(k1.A), np.hstack([np.asarray(k1.B), [[0.0]]]), np.asarray(k1.C), [[0.0, 0.0]])
    a = D.analyze_tracking(G, k1, D.LoopSpec(sample_time=50e-6))
    b = D.analyze_tracking(G, k2, D.LoopSpec(sample_time=50e-6))
    assert a.bandwidth_hz == pytest.approx(b.bandwidth_hz, rel=1e-12)
    assert a.margins.gain_margin_db == pytest.approx(b.margins.gain_margin_db, rel=1e-9)


@pytest.mark.parametrize("k", [10.0, 1e3, 1e5, 1e7])
def test_irc_damping_loop_stable_for_any_gain_on_a_collocated_mode(k):
    # second-order mode + feedthrough d > G(0): the IRC loop is stable for every k > 0
    G = _mode()
    inner = D.irc_damping_loop(G, 2 * 0.016, k)
    assert _ss.is_stable(np.asarray(inner.A, float))


def test_irc_adds_damping_with_an_optimal_gain():
    # root locus of IRC: damping of the mode rises from ζ = 0.04, peaks at k ≈ ω_n/(d − G(0)), falls
    G = _mode()
    wn = 2 * math.pi * 850.0
    zs = [D._min_damping(np.asarray(D.irc_damping_loop(G, 2 * 0.016, kap * wn / 0.016).A, float), 0.0)
          for kap in (0.1, 1.0, 10.0)]
    assert min(zs) > 0.04
    assert zs[1] > 0.2 and zs[1] > zs[0] and zs[1] > zs[2]


def test_ppf_controller_equation():
    k = ppf_controller(0.5, 1000.0, 0.3, 20.0)
    w = np.array([10.0, 700.0])
    h = control.frequency_response(k, w).frdata  # (outputs, inputs, freq)
    s = 1j * w
    assert np.allclose(h[0, 0], 20.0 / s)
    assert np.allclose(h[0, 1], 0.5 * 1e6 / (s**2 + 600.0 * s + 1e6))


def test_impossible_spec_raises():
    with pytest.raises(SynthesisError, match="meets the spec"):
        D.pi_design(_mode(), D.LoopSpec(gain_margin_db=80.0), crossover_grid=np.logspace(1, 4, 8),
                    ratio_grid=[0.0], refine=0)


def test_spec_validation():
    with pytest.raises(ParameterError, match="phase_margin_deg"):
        D.LoopSpec(phase_margin_deg=120.0)
    with pytest.raises(ParameterError, match="feedthrough_ratios"):
        D.irc_design(_mode(), feedthrough_ratios=(0.5,))


def test_engine_step_matches_sampled_loop():
    # the controller built from sim blocks runs the loop analyze_tracking measures
    h = 50e-6
    G = _mode()
    K = irc_controller(0.05, 2e4, 2000.0, 0.0, -1.0)
    la = D.analyze_tracking(G, K, D.LoopSpec(sample_time=h, step_duration=0.01))
    d = sim.Diagram(h)
    r = d.add(sim.Step(1.0, "r"))
    plant = d.add(sim.LTI(G, "plant"))
    D.add_tracking_controller(d, K, r.output, plant.output, plant.input, "ctl", sample_time=h)
    d.probe(plant.output, "y")
    res = d.build().simulate(0.01, seed=0, progress=False)
    y = np.asarray(res["y"]).reshape(-1)
    t = np.arange(y.size) * h
    ref = control.step_response(la.T, t)
    yr = np.asarray(ref.outputs).reshape(-1)
    assert np.max(np.abs(y - yr)) < 1e-9 * max(1.0, np.max(np.abs(yr)))


@pytest.mark.slow
def test_seed004_irc_triples_pi_bandwidth():
    """Showcase claim: on the seed 004 tube-scanner model, sampled at 50 µs, IRC + tracking
    integrator reaches >= 3x the bandwidth of the best PI under the same spec."""
    from piezokit.cases.afm.plant import SAMPLE_PERIOD, linear_axis_model

    G = linear_axis_model("x")
    spec = D.LoopSpec(sample_time=SAMPLE_PERIOD)
    pi = D.pi_design(G, spec)
    irc = D.irc_design(G, spec)
    assert pi.loop.meets and irc.loop.meets
    assert irc.loop.bandwidth_hz >= 3.0 * pi.loop.bandwidth_hz
    assert irc.loop.settling_time < pi.loop.settling_time
    # the PI is held at its margin: a PI of 1.3x its gain misses the spec
    s = control.tf("s")
    k = pi.params["kp"] + pi.params["ki"] / s
    assert not D.analyze_tracking(G, control.ss(1.3 * k), spec).meets

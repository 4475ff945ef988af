"""Seed 000 controllers as digital controllers and under loop delay (cases/stm/sampling.py)."""

import dataclasses as dc
import math

import control
import numpy as np
import pytest

from piezokit import scenarios
from piezokit.cases.stm import designs as D
from piezokit.cases.stm import sampling as SM
from piezokit.cases.stm import scenario as S
from piezokit.design.plants import stm_mimo_problem, stm_siso_problem
from piezokit.design.robust import loop_margins
from piezokit.design.verify import check_sampled
from piezokit.errors import ParameterError


@pytest.fixture(scope="module")
def ds():
    return D.designs()


def test_unit_delays_shift_by_whole_samples():
    d = SM.unit_delays(2, 3, 1e-6)
    u = np.zeros((2, 8))
    u[0, 0], u[1, 1] = 1.0, 2.0
    y = control.forced_response(d, np.arange(8) * 1e-6, u).outputs
    assert y[0, 3] == 1.0 and y[1, 4] == 2.0 and np.count_nonzero(y) == 2
    with pytest.raises(ParameterError, match="steps"):
        SM.unit_delays(2, 0, 1e-6)


def test_sampled_loop_without_delay_is_check_sampled(ds):
    pb = stm_siso_problem("z")
    for fs in (100e3, 1e6):
        a = SM.sampled_loop(pb.P, ds.siso["z"].K, 1, 1, fs)
        b = check_sampled(pb.P, ds.siso["z"].K, 1, 1, fs).loop
        assert a.stable == b.stable and a.stability_measure == pytest.approx(b.stability_measure, rel=1e-12)


def test_z_loops_need_a_megahertz_rate_but_tolerate_a_sample_of_delay(ds):
    """The z crossover is at 60 kHz: as Tustin digital controllers the SISO z and MIMO designs are
    unstable at 25 and 100 kHz and stable from 1 MHz, also with one sample of computation delay."""
    for pb, d in ((stm_siso_problem("z"), ds.siso["z"]), (stm_mimo_problem(coupling="eq5"), ds.mimo)):
        for fs in (25e3, 100e3):
            assert not SM.sampled_loop(pb.P, d.K, pb.nmeas, pb.ncon, fs).stable
        for n in (0, 1):
            assert SM.sampled_loop(pb.P, d.K, pb.nmeas, pb.ncon, 1e6, delay_steps=n).stable
    s = SM.sampled_stability("SISO z", stm_siso_problem("z").P, ds.siso["z"].K, 1, 1, rates=(1e5, 1e6, 2e6))
    assert s.lowest_stable_rate == 1e6 and s.stable == (False, True, True)


def test_delay_margin_matches_the_exact_siso_value_and_exceeds_a_microsecond(ds):
    pz = stm_siso_problem("z")
    exact = loop_margins(control.series(ds.siso["z"].K, pz.plant)).delay_margin
    assert SM.delay_margin(pz.plant, ds.siso["z"].K) == pytest.approx(exact, rel=1e-3)
    tau = SM.delay_margin(D.loop_plant("eq5"), ds.mimo.K)
    assert 1e-6 < tau < 10e-6                       # MIMO: 4.4 µs
    assert math.isinf(SM.delay_margin(pz.plant, ds.siso["z"].K, tau_max=1e-6))


def test_engine_keeps_the_delayed_loop_at_the_one_microsecond_step():
    """A 2 µs loop delay (below the 4.4 µs margin) keeps case III in band at dt = 1 µs as at
    0.2 µs. Before the delay was moved to the controller group's inputs (sim.diagram.
    _shadow_delays) the plant saw the controller output only through its 1 µs samples, which
    alias (|K| ≈ 300 above 1 MHz), and the loop left the band (max deviation 114 %)."""
    _, sc = scenarios.load("stm-raster-mimo")
    sc = dc.replace(sc, plant=dc.replace(sc.plant, noise_asd=0.0), sim=dc.replace(sc.sim, settle=5e-3))
    out = {}
    for dt in (1e-6, 0.2e-6):
        s = dc.replace(sc, sim=dc.replace(sc.sim, dt=dt, log_every=int(round(1e-5 / dt))))
        out[dt] = S.simulate(s, duration=5e-3, delay=2e-6).metrics
    for dt in out:
        assert out[dt]["in_band"] == 1.0 and out[dt]["max_dev_pct"] < 2.0


def test_discrete_synthesis_with_the_printed_weights_at_100_khz():
    """The variant: the z problem sampled at 100 kHz with one sample of computation delay gives
    a verified stable loop, but γ ≈ 4.8 (the printed weights ask for a 60 kHz crossover); the
    deployed controller (K_d then the delay) closes the delay-free sampled plant to the same γ."""
    from piezokit.design.discretize import discretize
    from piezokit.design.verify import check_loop

    pb = stm_siso_problem("z")
    dd = SM.digital_design(pb, 100e3, 1)
    assert dd.design.stable and dd.design.gamma > 2.0 and dd.controller.dt == pytest.approx(1e-5)
    c = check_loop(discretize(pb.P, 100e3, "zoh"), dd.controller, 1, 1)
    assert c.stable and c.gamma == pytest.approx(dd.design.gamma, rel=1e-6)
    assert SM.digital_design(pb, 1e6, 1).design.gamma < 0.5 * dd.design.gamma
    with pytest.raises(ParameterError, match="Pd"):
        SM.delayed_controls(pb.P, 1, 1)

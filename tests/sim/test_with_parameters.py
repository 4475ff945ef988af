"""CompiledDiagram.with_parameters: the same run as a build of the modified diagram, bit for bit.

Every comparison is exact (``np.array_equal``): re-packing goes through the build's own code
(the same member matrices stacked in the same order, the same algebraic-loop solve and
matrix exponential for a merged group, the same ``pack(dt)`` for other blocks), so no sum is
taken in another order and there is no tolerance to explain.
"""

from __future__ import annotations

import dataclasses as dc

import control
import numpy as np
import pytest

from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.cases import single_axis
from piezokit.errors import ParameterError

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def _same_run(a, b, duration, seed=3):
    ra, rb = a.simulate(duration, seed=seed), b.simulate(duration, seed=seed)
    assert ra.signals.keys() == rb.signals.keys()
    for k in ra.signals:
        assert np.array_equal(ra[k], rb[k]), k
    assert np.array_equal(ra.final_state.x, rb.final_state.x)
    assert np.array_equal(ra.final_state.sig, rb.final_state.sig)
    return ra


def _arrays(cd):
    return {f.name: getattr(cd, f.name).copy() for f in dc.fields(cd)
            if isinstance(getattr(cd, f.name), np.ndarray)}


def _single_axis(sc):
    return single_axis.build(sc).build()


# ---------------------------------------------------------------- single axis (Bouc-Wen)
def test_single_axis_plant_and_bouc_wen_match_a_rebuild_and_leave_the_original_alone():
    sc = single_axis.Scenario()
    cd = _single_axis(sc)
    before = _arrays(cd)
    blocks_before = dict(cd.recipe.blocks)
    plain = cd.simulate(3e-3)
    pz = dc.replace(sc.piezo, gain=sc.piezo.gain * 1.13, natural_frequency_hz=sc.piezo.natural_frequency_hz * 0.9)
    amp = dc.replace(sc.amplifier, gain=sc.amplifier.gain * 0.85)
    hy = dc.replace(sc.hysteresis, gamma=0.6, psi=0.25)
    ref = _single_axis(dc.replace(sc, piezo=pz, amplifier=amp, hysteresis=hy))
    new = cd.with_parameters({
        "piezo": dyn.second_order(pz.gain, dyn.hz(pz.natural_frequency_hz), pz.damping),
        "amp": dyn.first_order_lag(amp.gain, dyn.hz(amp.bandwidth_hz)),
        "hyst": hy.params()})
    r = _same_run(ref, new, 3e-3)
    assert not np.array_equal(r["z_p"], plain["z_p"])       # the parameters did change the run
    after = _arrays(cd)
    assert all(np.array_equal(before[k], after[k]) for k in before)
    assert cd.recipe.blocks == blocks_before
    assert np.array_equal(cd.simulate(3e-3)["z_p"], plain["z_p"])
    # the new diagram's own recipe holds the new blocks: a second override composes
    hy2 = dc.replace(hy, phi=2.5)
    again = new.with_parameters({"hyst": hy2.params()})
    ref2 = _single_axis(dc.replace(sc, piezo=pz, amplifier=amp, hysteresis=hy2))
    _same_run(ref2, again, 3e-3)


def test_a_block_of_the_same_kind_is_accepted_and_no_override_changes_nothing():
    sc = single_axis.Scenario()
    cd = _single_axis(sc)
    sc2 = dc.replace(sc, sensor=dc.replace(sc.sensor, bandwidth_hz=sc.sensor.bandwidth_hz * 1.5))
    d2 = single_axis.build(sc2)
    sen = next(b for b in d2.blocks if b.name == "sensor")
    _same_run(d2.build(), cd.with_parameters({"sensor": sen}), 2e-3)
    _same_run(cd, cd.with_parameters({}), 2e-3)


# ---------------------------------------------------------------- the 3-axis STM
def test_stm_three_axis_plant_blocks_match_a_rebuild():
    from piezokit.cases.stm.designs import designs
    from piezokit.cases.stm.model import StmModel, build_diagram

    nominal = StmModel()
    t1 = dc.replace(nominal.table1, xy_gain=nominal.table1.xy_gain * 1.1, z_bw=nominal.table1.z_bw * 0.95,
                    k_tunnel=nominal.table1.k_tunnel * 1.02)
    true = dc.replace(nominal, table1=t1, hysteresis=dc.replace(nominal.hysteresis, psi=0.21), noise_asd=2e-6)
    K = designs(nominal.coupling, nominal.frequency_unit).controller("mimo")
    dt = 1e-6
    ref = build_diagram(true, K, dt, controller_model=nominal).build()
    cd = build_diagram(nominal, K, dt, controller_model=nominal).build()
    new = cd.with_parameters({"piezo_x": true.xy_piezo(), "piezo_y": true.xy_piezo(), "piezo_z": true.z_piezo(),
                              "bw_x": true.hysteresis, "bw_y": true.hysteresis,
                              "tunneling": sim.Tunneling(true.i0, true.k, "tunneling", d_max=true.d_max),
                              "noise": true.noise_asd})
    r = _same_run(ref, new, 1.5e-3)
    assert not np.array_equal(r["i_t"], cd.simulate(1.5e-3, seed=3)["i_t"])


# ---------------------------------------------------------------- a sampled controller
def _sampled_loop(kp, plant, ts=5e-6, dt=1e-6):
    d = sim.Diagram(dt)
    r = d.add(sim.Step(1.0, "r"))
    e = d.add(sim.Sum("+-", "e"))
    k = d.add(sim.LTI(control.ss([[1.0]], [[ts]], [[kp * 0.2]], [[kp]], ts), "K"))   # a PI at ts
    g = d.add(sim.LTI(plant, "G"))
    d.connect(r.output, e.inputs[0])
    d.connect(e.output, k.input)
    d.connect(k.output, g.input)
    d.connect(g.output, e.inputs[1])
    d.probe(g.output, "y")
    d.probe(k.output, "u")
    return d.build()


def test_sampled_controller_and_continuous_plant_match_a_rebuild():
    g0 = dyn.second_order(1.0, 2 * np.pi * 2e3, 0.3)
    g1 = dyn.second_order(1.2, 2 * np.pi * 2.5e3, 0.25)
    cd = _sampled_loop(0.5, g0)
    ts = 5e-6
    new = cd.with_parameters({"K": control.ss([[1.0]], [[ts]], [[0.8 * 0.2]], [[0.8]], ts), "G": g1})
    _same_run(_sampled_loop(0.8, g1), new, 2e-3)
    with pytest.raises(ParameterError, match=r"K: the new system has sample period 1e-05 s, the block 5e-06 s"):
        cd.with_parameters({"K": control.ss([[1.0]], [[1e-5]], [[0.1]], [[0.5]], 1e-5)})
    with pytest.raises(ParameterError, match=r"K: the new system has sample period 0.0 s"):
        cd.with_parameters({"K": control.ss([[-1.0]], [[1.0]], [[0.1]], [[0.5]])})


# ---------------------------------------------------------------- delays
def _delayed(time, max_time=None, dt=1e-6):
    d = sim.Diagram(dt)
    r = d.add(sim.Sine(1.0, 3e3, "r"))
    lag = d.add(sim.Delay(time, "lag", max_time=max_time))
    g = d.add(sim.LTI(dyn.first_order_lag(1.0, 2 * np.pi * 5e3), "g"))
    d.connect(r.output, lag.input)
    d.connect(lag.output, g.input)
    d.probe(g.output, "y")
    d.probe(lag.output, "u")
    return d.build()


def test_a_delay_varies_within_its_preallocated_buffer():
    cd = _delayed(2e-6, max_time=6e-6)
    for t in (1e-6, 4e-6, 6e-6):
        new = cd.with_parameters({"lag": t})
        _same_run(_delayed(t, max_time=6e-6), new, 3e-4)
        # the larger buffer changes nothing but the unused rows: same signals as a plain delay
        a, b = new.simulate(3e-4), _delayed(t).simulate(3e-4)
        assert np.array_equal(a["y"], b["y"]) and np.array_equal(a["u"], b["u"])
    with pytest.raises(ParameterError, match=r"lag: max_time: expected at least the delay 7e-06 s"):
        cd.with_parameters({"lag": 7e-6})
    with pytest.raises(ParameterError, match=r"lag: the new parameters change the state size of unit lag: "
                                             r"3 -> 4.*max_time="):
        _delayed(2e-6).with_parameters({"lag": 3e-6})
    with pytest.raises(ParameterError, match=r"lag: delay 2.5e-06 s is not a whole number"):
        cd.with_parameters({"lag": 2.5e-6})


# ---------------------------------------------------------------- refusals
def test_bad_overrides_are_refused_with_one_line_naming_the_block():
    cd = _single_axis(single_axis.Scenario())
    cases = [
        ({"piezzo": 1.0}, r"overrides: no block named 'piezzo'; the blocks are ref, z_ref, err, pi, amp, hyst, piezo, sensor"),
        ({"piezo": control.ss(np.diag([-1.0, -2.0]), np.ones((2, 1)), np.eye(2), np.zeros((2, 1)))},
         r"piezo: the new value has input widths \[1\] and output widths \[2\], the block \[1\] and \[1\]"),
        ({"piezo": control.tf([1.0], [1.0, 2.0, 3.0, 4.0])}, r"piezo: the new system has 3 states, the block 2"),
        ({"piezo": single_axis.Scenario().hysteresis.params()},
         r"piezo: expected a python-control StateSpace or TransferFunction, or an LTI block, got BoucWenParams"),
        ({"hyst": dyn.first_order_lag(1.0, 10.0)}, r"hyst: expected BoucWenParams or a BoucWen block, got StateSpace"),
        ({"piezo": sim.LTI(dyn.first_order_lag(1.0, 10.0), "other")}, r"piezo: the new block is named 'other'"),
        ({"piezo": control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]])}, r"piezo: piezo: matrix A contains NaN or inf"),
        ({"piezo": control.ss([[0.0, 1.0], [-1e12, 0.0]], [[0.0], [1e300]], [[1.0, 0.0]], [[0.0]])},
         r"piezo: the new parameters pack to NaN or inf"),
        ([("piezo", 1.0)], r"overrides: expected a mapping of block name -> new value, got list"),
    ]
    for bad, msg in cases:
        with pytest.raises(ParameterError, match=msg) as exc, np.errstate(over="ignore", invalid="ignore"):
            cd.with_parameters(bad)
        assert "\n" not in str(exc.value)


def test_a_value_that_changes_the_schedule_is_refused():
    d = sim.Diagram(1e-6)
    r = d.add(sim.Step(1.0, "r"))
    k = d.add(sim.Gain(2.0, "k"))
    sat = d.add(sim.Saturation(-1.0, 1.0, "sat"))
    d.connect(r.output, k.input)
    d.connect(k.output, sat.input)
    cd = d.build()
    assert np.array_equal(cd.with_parameters({"k": 0.5}).simulate(1e-5)["sat"], np.full(11, 0.5))
    with pytest.raises(ParameterError, match=r"k: the new parameters change which outputs of the linear group"):
        cd.with_parameters({"k": 0.0})      # a zero gain has no feedthrough: its view unit would go
    with pytest.raises(ParameterError, match=r"k: gain: expected a finite number, got inf"):
        cd.with_parameters({"k": np.inf})


# ---------------------------------------------------------------- a hysteresis operator
def _pi_loop(weights):
    from piezokit.hysteresis.prandtl_ishlinskii import PIParams

    d = sim.Diagram(1e-6)
    r = d.add(sim.Sine(2.0, 1e3, "r"))
    h = d.add(sim.Hysteresis(PIParams(np.linspace(0.0, 1.5, len(weights)), np.asarray(weights)), "h"))
    g = d.add(sim.LTI(dyn.first_order_lag(1.0, 2 * np.pi * 3e3), "g"))
    d.connect(r.output, h.input)
    d.connect(h.output, g.input)
    d.probe(g.output, "y")
    return d.build()


def test_a_hysteresis_operator_takes_new_weights_but_keeps_its_memory_size():
    from piezokit.hysteresis.prandtl_ishlinskii import PIParams

    cd = _pi_loop([1.0, 0.3, 0.2, 0.1])
    w = [0.9, 0.4, 0.1, 0.25]
    _same_run(_pi_loop(w), cd.with_parameters({"h": PIParams(np.linspace(0.0, 1.5, 4), np.asarray(w))}), 2e-3)
    with pytest.raises(ParameterError, match=r"h: the new parameters change the state size of unit h: 4 -> 5"):
        cd.with_parameters({"h": PIParams(np.linspace(0.0, 1.5, 5), np.ones(5))})


def _delayed_between_groups(k_gain, time, max_time=6e-6, dt=1e-6):
    # Sine -> g1 -> lag -> g2: the build moves the delay to g1's input (a shadow of g1 merges with
    # g2, diagram._shadow_delays); with_parameters must carry a new g1 or a new delay into the copy
    d = sim.Diagram(dt)
    r = d.add(sim.Sine(1.0, 3e3, "r"))
    g1 = d.add(sim.LTI(dyn.first_order_lag(k_gain, 2 * np.pi * 20e3), "g1"))
    lag = d.add(sim.Delay(time, "lag", max_time=max_time))
    g2 = d.add(sim.LTI(dyn.first_order_lag(1.0, 2 * np.pi * 5e3), "g2"))
    d.connect(r.output, g1.input)
    d.connect(g1.output, lag.input)
    d.connect(lag.output, g2.input)
    d.probe(g2.output, "y")
    return d.build()


def test_a_shadowed_delay_and_its_producer_follow_with_parameters():
    cd = _delayed_between_groups(1.0, 2e-6)
    assert any("__" in u.name for u in cd.recipe.units)  # the shadow copy exists
    new = cd.with_parameters({"g1": dyn.first_order_lag(2.5, 2 * np.pi * 20e3)})
    _same_run(_delayed_between_groups(2.5, 2e-6), new, 3e-4)
    new = cd.with_parameters({"lag": 5e-6})
    _same_run(_delayed_between_groups(1.0, 5e-6), new, 3e-4)
    with pytest.raises(ParameterError, match=r"no block named 'lag__in0'"):
        cd.with_parameters({"lag__in0": 3e-6})

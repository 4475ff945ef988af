"""A delay fed by a continuous linear group: the engine moves it to the group's inputs.

The seed-000 STM z loop lost the current with a 1 µs delay at dt = 1 µs although its delay
margin is 4.03 µs (docs/sweep.md, docs/architecture.md "Delays"): the delay split the
controller from the plant's group, which then saw the controller output only through its
samples, and this controller (|K| ≈ 300 above 1 MHz, poles up to 1.2e9 rad/s) aliases there.
The loop here is that z loop with the tunnelling linearized at the set-point as a product with
a constant (so the loop is linear and has an exact continuous reference, a Padé delay of
order 12, and the engine still samples the current as it does for the exponential law).
"""

import control
import numpy as np
import pytest

from piezokit import sim
from piezokit.cases.stm import designs as D
from piezokit.design.plants import StmParams, _stm_blocks
from piezokit.sim import diagram as DG


@pytest.fixture(scope="module")
def parts():
    blk = _stm_blocks(StmParams(), "Hz", "nm", "eq5")
    gb = control.ss(control.series(blk["Dzv"], blk["Dzp"]))          # u_z -> z_zp (nm)
    kt = float(-np.asarray(control.ss(blk["Dzt"]).D).item())         # z_zp -> i_t
    return control.ss(D.designs().siso["z"].K), gb, kt, control.ss(blk["Dzc"])


def _loop(parts, dt, delay, *, shadow=True, duration=0.5e-3):
    K, gb_sys, kt, ga_sys = parts
    d = sim.Diagram(dt)
    r = d.add(sim.Step(0.01, "r"))
    e = d.add(sim.Sum("+-", "e"))
    kb = d.add(sim.LTI(K, "K"))
    gb = d.add(sim.LTI(gb_sys, "Gb"))
    ks = d.add(sim.Source(kt, "kt"))
    tun = d.add(sim.Product("tun"))
    ga = d.add(sim.LTI(ga_sys, "Ga"))
    d.connect(r.output, e.inputs[0])
    d.connect(ga.output, e.inputs[1])
    d.connect(e.output, kb.input)
    if delay:
        dl = d.add(sim.Delay(delay, "dl"))
        d.connect(kb.output, dl.input)
        d.connect(dl.output, gb.input)
        d.probe(dl.output, "u_delayed")
    else:
        d.connect(kb.output, gb.input)
    d.connect(gb.output, tun.inputs[0])
    d.connect(ks.output, tun.inputs[1])
    d.connect(tun.output, ga.input)
    d.probe(ga.output, "v")
    d.probe(kb.output, "u")
    if shadow:
        return d.build().simulate(duration)
    keep = DG._shadow_delays
    DG._shadow_delays = lambda blocks, wires, merged: (blocks, wires)
    try:
        return d.build().simulate(duration)
    finally:
        DG._shadow_delays = keep


def _continuous(parts, delay, t):
    K, gb, kt, ga = parts
    loop = control.series(K, gb, kt * ga)
    if delay:
        num, den = control.pade(delay, 12)
        loop = control.series(control.ss(control.tf(num, den)), loop)
    out = control.forced_response(control.feedback(loop, 1), t, 0.01 * np.ones_like(t)).outputs
    return np.asarray(out).ravel()


def _error(parts, dt, delay):
    res = _loop(parts, dt, delay)
    return np.abs(np.asarray(res["v"]).ravel() - _continuous(parts, delay, res.time)).max() / 0.01, res


@pytest.mark.parametrize("delay", [1e-6, 3e-6])
def test_delayed_loop_is_as_accurate_as_the_delay_free_loop_at_one_microsecond(parts, delay):
    """Against the continuous loop (delay: Padé 12), the engine at dt = 1 µs with a 1 or 3 µs
    delay (below the 4.03 µs margin) is as close as without delay: the delay adds no error of
    its own; what remains is the first-order hold of the sampled current."""
    e0, _ = _error(parts, 1e-6, 0.0)
    ed, res = _error(parts, 1e-6, delay)
    assert ed < 1.2 * e0 and e0 < 0.5
    u, ud = np.asarray(res["u"]).ravel(), np.asarray(res["u_delayed"]).ravel()
    n = round(delay / 1e-6)
    np.testing.assert_array_equal(ud[n:], u[:-n])     # the delay block still logs its samples


def test_the_old_construction_diverges(parts):
    """The delay splitting the groups (the plant sees the controller output's samples): the same
    loop diverges at dt = 1 µs, with any delay the continuous loop tolerates."""
    res = _loop(parts, 1e-6, 1e-6, shadow=False)
    assert np.abs(np.asarray(res["v"]).ravel()).max() > 1e6 * 0.01    # grows without bound
    e, _ = _error(parts, 1e-6, 1e-6)
    assert e < 0.5


def test_error_is_second_order_in_the_step(parts):
    e1, _ = _error(parts, 1e-6, 2e-6)
    e2, _ = _error(parts, 0.5e-6, 2e-6)
    assert 3.0 < e1 / e2 < 6.0


def test_a_delay_inside_one_linear_loop_is_kept():
    """With no nonlinear block in the loop the delay closes a loop inside one linear cone
    (a delay-differential equation): it stays a sampled delay (and the loop runs)."""
    d = sim.Diagram(1e-6)
    r = d.add(sim.Step(1.0, "r"))
    e = d.add(sim.Sum("+-", "e"))
    g = d.add(sim.LTI(control.ss(control.tf([1e4], [1, 0])), "g"))
    dl = d.add(sim.Delay(2e-6, "dl"))
    d.connect(r.output, e.inputs[0])
    d.connect(dl.output, e.inputs[1])
    d.connect(e.output, g.input)
    d.connect(g.output, dl.input)
    d.probe(g.output, "y")
    model = d.build()
    assert not any("__" in n for n in model.unit_names)
    y = np.asarray(model.simulate(2e-3)["y"]).ravel()
    assert abs(y[-1] - 1.0) < 1e-3


def _chain(delay, *, probe_delay=False, nonlinear_reader=False):
    """Held samples -> fast lead-lag G1 -> [delay] -> resonant G2: open loop, all linear."""
    v = np.random.default_rng(2).standard_normal(400)
    g1 = control.ss(control.tf([1 / 2e4, 1], [1 / 5e7, 1]))
    g2 = control.ss(control.tf([4e10], [1, 4e4, 4e10]))
    d = sim.Diagram(1e-6)
    s = d.add(sim.Source(v, "s"))
    b1 = d.add(sim.LTI(g1, "G1"))
    b2 = d.add(sim.LTI(g2, "G2"))
    d.connect(s.output, b1.input)
    if delay:
        dl = d.add(sim.Delay(delay, "dl"))
        d.connect(b1.output, dl.input)
        d.connect(dl.output, b2.input)
        if probe_delay:
            d.probe(dl.output, "u_delayed")
        if nonlinear_reader:
            sat = d.add(sim.Saturation(-1e9, 1e9, "sat"))
            d.connect(dl.output, sat.input)
            d.probe(sat.output, "sat")
    else:
        d.connect(b1.output, b2.input)
    d.probe(b2.output, "y")
    d.probe(b1.output, "u")
    return d.build()


def test_delayed_linear_chain_is_the_undelayed_chain_shifted():
    """Held input: the merged chain is exact (ZOH), and with the delay moved to the input the
    delayed chain is that exact output shifted by N steps, to round-off."""
    ref = np.asarray(_chain(0.0).simulate(399e-6)["y"]).ravel()
    model = _chain(3e-6, probe_delay=True, nonlinear_reader=True)
    res = model.simulate(399e-6)
    y = np.asarray(res["y"]).ravel()
    np.testing.assert_allclose(y[3:], ref[:-3], rtol=0, atol=1e-12 * np.abs(ref).max())
    assert np.all(y[:3] == 0.0)
    u = np.asarray(res["u"]).ravel()
    np.testing.assert_array_equal(np.asarray(res["u_delayed"]).ravel()[3:], u[:-3])
    np.testing.assert_array_equal(np.asarray(res["sat"]).ravel()[3:], u[:-3])   # nonlinear reader: samples


def test_delay_read_only_by_a_nonlinear_block_is_not_rewritten():
    d = sim.Diagram(1e-6)
    s = d.add(sim.Source(np.arange(10.0), "s"))
    g = d.add(sim.LTI(control.ss(control.tf([1.0], [1e-5, 1])), "g"))
    dl = d.add(sim.Delay(2e-6, "dl"))
    q = d.add(sim.Quantizer(0.01, "q"))
    d.connect(s.output, g.input)
    d.connect(g.output, dl.input)
    d.connect(dl.output, q.input)
    d.probe(q.output, "q")
    assert not any("__" in n for n in d.build().unit_names)


def _mimo_chain(delay):
    """Two held inputs and a nonlinear one -> a 2x2 coupled G1 and a Sum on element views ->
    [a width-2 delay] -> per-element G2 blocks, crossed."""
    rng = np.random.default_rng(4)
    v = rng.standard_normal((400, 2))
    g1 = control.ss([[-3e4, 1e4], [0.0, -5e5]], [[1.0, 0.5], [0.0, 2.0]], [[1.0, 0.0], [0.3, 1.0]],
                    [[0.0, 0.1], [1.0, 0.0]])
    d = sim.Diagram(1e-6)
    s = d.add(sim.Source(v, "s", width=2))
    lag = d.add(sim.LTI(control.ss(control.tf([1.0], [1e-5, 1])), "lag"))
    sat = d.add(sim.Saturation(-0.2, 0.2, "sat"))
    b1 = d.add(sim.LTI(g1, "G1"))
    mix = d.add(sim.Sum("++", "mix", width=1))
    d.connect(s.output[0], lag.input)
    d.connect(lag.output, sat.input)
    d.connect(s.output, b1.input)
    d.connect(b1.output[1], mix.inputs[0])
    d.connect(sat.output, mix.inputs[1])
    g2a = d.add(sim.LTI(control.ss(control.tf([4e10], [1, 4e4, 4e10])), "G2a"))
    g2b = d.add(sim.LTI(control.ss(control.tf([1.0], [2e-6, 1])), "G2b"))
    if delay:
        dl = d.add(sim.Delay(delay, "dl", width=2))
        d.connect(b1.output[0], dl.input[0])
        d.connect(mix.output, dl.input[1])
        d.connect(dl.output[1], g2a.input)
        d.connect(dl.output[0], g2b.input)
    else:
        d.connect(mix.output, g2a.input)
        d.connect(b1.output[0], g2b.input)
    d.probe(g2a.output, "a")
    d.probe(g2b.output, "b")
    return d.build().simulate(399e-6)


def test_width_two_delay_on_element_views_is_the_undelayed_shifted():
    ref, res = _mimo_chain(0.0), _mimo_chain(2e-6)
    for name in ("a", "b"):
        r, y = np.asarray(ref[name]).ravel(), np.asarray(res[name]).ravel()
        np.testing.assert_allclose(y[2:], r[:-2], rtol=0, atol=1e-12 * np.abs(r).max(), err_msg=name)


def _offset_chain(delay):
    """Held samples -> lag -> saturation from 0.5 (a predicted input, 0.5 at rest) -> G1 ->
    [delay] -> G2."""
    v = np.random.default_rng(5).standard_normal(300)
    d = sim.Diagram(1e-6)
    s = d.add(sim.Source(v, "s"))
    lag = d.add(sim.LTI(control.ss(control.tf([1.0], [1e-5, 1])), "lag"))
    sat = d.add(sim.Saturation(0.5, 2.0, "sat"))
    g1 = d.add(sim.LTI(control.ss(control.tf([1 / 2e4, 1], [1 / 5e7, 1])), "G1"))
    g2 = d.add(sim.LTI(control.ss(control.tf([4e10], [1, 4e4, 4e10])), "G2"))
    d.connect(s.output, lag.input)
    d.connect(lag.output, sat.input)
    d.connect(sat.output, g1.input)
    if delay:
        dl = d.add(sim.Delay(delay, "dl"))
        d.connect(g1.output, dl.input)
        d.connect(dl.output, g2.input)
    else:
        d.connect(g1.output, g2.input)
    d.probe(g2.output, "y")
    return np.asarray(d.build().simulate(299e-6)["y"]).ravel()


def test_a_predicted_input_nonzero_at_rest_is_delayed_exactly_from_the_start():
    """The saturation's output is 0.5 from step 0 and reaches G1 as a predicted ramp, flat on
    step 0. Its delayed copy, 0 for the first 3 steps, must be flat on its first sample too
    (a ramp 0.5 -> 1.0 there was an O(dt) error that the loop of the STM case kept)."""
    ref, y = _offset_chain(0.0), _offset_chain(3e-6)
    assert np.all(y[:3] == 0.0)
    np.testing.assert_allclose(y[3:], ref[:-3], rtol=0, atol=1e-12 * np.abs(ref).max())


def _lag(bw_hz, gain=1.0):
    w = 2 * np.pi * bw_hz
    return control.ss(control.tf([gain * w], [1.0, w]))


def _stm_like_loop(dt, delay=2e-6, bw=None, kernel="auto"):
    """One STM axis in normalized units: a PI on the sensed tunnelling current (1 at rest, not
    zero), the command u = (lead(x̂) + u_b)/G_h with x̂ = G_h v̂ − BW(v̂) and v̂ the amplifier
    model of u (the eq 16 feedforward of piezokit.cases.stm.model), then [delay] -> amplifier
    -> Bouc-Wen -> piezo -> gap -> tunnelling -> current sensor. Reference: 1, then 1.2 at
    300 µs."""
    from piezokit.hysteresis.bouc_wen import BoucWenParams

    bw = bw or BoucWenParams()
    gh, a = bw.gain, 2 * np.pi * 4e3
    d = sim.Diagram(dt)
    r = d.add(sim.Source(lambda t: np.where(t >= 300e-6, 1.2, 1.0), "r"))
    err = d.add(sim.Sum("+-", "err"))
    k = d.add(sim.LTI(control.tf([0.3, 2 * np.pi * 800 / 0.5], [1.0, 0.0]), "K"))
    s = d.add(sim.Sum("++", "s"))
    cmd = d.add(sim.Gain(1 / gh, "cmd"))
    amp_m = d.add(sim.LTI(_lag(4e3), "amp_m"))
    bw_m = d.add(sim.BoucWen(bw, "bw_m"))
    ghv = d.add(sim.Gain(gh, "ghv"))
    xh = d.add(sim.Sum("+-", "xh"))
    lead = d.add(sim.LTI(control.tf([1 / a, 1], [1 / (10 * a), 1]), "lead"))
    amp = d.add(sim.LTI(_lag(4e3), "amp"))
    bwp = d.add(sim.BoucWen(BoucWenParams(), "bw"))
    pz = d.add(sim.LTI(_lag(10e3, 0.5), "piezo"))
    d0 = d.add(sim.Source(1.0, "d0"))
    dist = d.add(sim.Sum("+-", "dist"))
    tun = d.add(sim.Tunneling(np.e, 1.0, "tun", d_max=10.0))
    cs = d.add(sim.LTI(_lag(13e3), "sensor"))
    for src, dst in ((r.output, err.inputs[0]), (cs.output, err.inputs[1]), (err.output, k.input),
                     (k.output, s.inputs[1]), (lead.output, s.inputs[0]), (s.output, cmd.input),
                     (cmd.output, amp_m.input), (amp_m.output, bw_m.input), (amp_m.output, ghv.input),
                     (ghv.output, xh.inputs[0]), (bw_m.output, xh.inputs[1]), (xh.output, lead.input),
                     (amp.output, bwp.input), (bwp.output, pz.input), (d0.output, dist.inputs[0]),
                     (pz.output, dist.inputs[1]), (dist.output, tun.input), (tun.output, cs.input)):
        d.connect(src, dst)
    if delay:
        dl = d.add(sim.Delay(delay, "dl"))
        d.connect(cmd.output, dl.input)
        d.connect(dl.output, amp.input)
    else:
        d.connect(cmd.output, amp.input)
    d.probe(tun.output, "i")
    return d.build(kernel=kernel)


def _current(dt, delay=2e-6, duration=1e-3):
    res = _stm_like_loop(dt, delay).simulate(duration, log_every=round(1e-6 / dt))
    return np.asarray(res["i"]).ravel()


def test_a_delayed_loop_through_a_nonlinear_feedforward_is_second_order():
    """The case-III first-order term (docs/architecture.md, "Delays fed by a linear group"),
    on one axis: against dt = 1/32 µs, the largest current error falls by ~4 when dt halves
    (it fell by ~2: the shadow's first delayed sample of the current was a ramp from 0, an
    O(dt) error kept by the PI's integrator and by the feedforward loop's pole at s = 0)."""
    ref = _current(1e-6 / 32)
    e = [np.abs(_current(h * 1e-6) - ref).max() for h in (1.0, 0.5, 0.25)]
    assert 3.5 < e[0] / e[1] < 5.0 and 3.5 < e[1] / e[2] < 5.0, e
    assert e[0] < 1e-3 * np.abs(ref - 1.0).max()


def test_the_specialised_kernel_keeps_the_delayed_start_up_rule():
    """The kernel specialised to the diagram emits its own first-order-hold code
    (kinds/_specialize_linear.py): it must hold a delayed predicted input flat for its first
    N + 1 steps as the generic kernel does (bit for bit)."""
    runs = [np.asarray(_stm_like_loop(1e-6, kernel=kn).simulate(4e-4)["i"]).ravel()
            for kn in ("generic", "specialized")]
    np.testing.assert_array_equal(runs[0], runs[1])


def test_the_shadow_copies_the_feedforward_bouc_wen_model_and_follows_its_parameters():
    """The Bouc-Wen model is driven by the cone and drives it: the shadow gets its own copy
    (its loop closed as the original's), which follows a new parameter set like a rebuild."""
    from piezokit.hysteresis.bouc_wen import BoucWenParams

    cd = _stm_like_loop(1e-6)
    assert "dl__bw_m" in cd.unit_names and "dl__bw" not in cd.unit_names
    new = BoucWenParams(gamma=0.6, phi=1.5, psi=0.3, gain=1.143)
    a = cd.with_parameters({"bw_m": new}).simulate(4e-4)
    b = _stm_like_loop(1e-6, bw=new).simulate(4e-4)
    assert np.array_equal(a["i"], b["i"])
    assert not np.array_equal(a["i"], cd.simulate(4e-4)["i"])

"""Engine benchmark: piezokit's compiled loop against python-control in the same run.

1. The default single-axis loop (amplifier -> Bouc-Wen -> piezo -> sensor under analog PI,
   50 ms at a 1 us step) simulated by piezokit and by ``control.input_output_response`` of the
   same loop (default solver settings, and a tight-tolerance run as the accuracy reference).
2. A 40-state linear-plus-hysteresis loop (3-axis plant of 18 states, 22-state controller),
   analog (merged and discretized exactly) and digital at 25 kHz: real-time factor at 1 us.

Run: ``.venv/bin/python bench/engine.py`` (prints the figures recorded in docs/benchmarks.md).
"""

from __future__ import annotations

import time

import control
import numpy as np

from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.cases import single_axis
from piezokit.sim import kinds as sim_kinds


def python_control_loop(sc: single_axis.Scenario) -> control.InterconnectedSystem:
    """The default loop in python-control: amplifier+Bouc-Wen as one nonlinear system (v̇ is
    needed by eq 2), the rest linear."""
    wa = dyn.hz(sc.amplifier.bandwidth_hz)
    ga = sc.amplifier.gain
    h = sc.hysteresis

    def upd(t, x, u, params):
        xa, xh = x
        vdot = -wa * xa + ga * wa * u[0]
        return [vdot, h.gamma * vdot - h.phi * abs(vdot) * xh - h.psi * vdot * abs(xh)]

    def out(t, x, u, params):
        return [h.gain * x[0] - x[1]]

    ampbw = control.nlsys(upd, out, states=2, inputs=["u"], outputs=["vp"], name="ampbw")
    pz = dyn.second_order(sc.piezo.gain, dyn.hz(sc.piezo.natural_frequency_hz), sc.piezo.damping,
                          name="pz", input="vp", output="z")
    sen = dyn.first_order_lag(sc.sensor.gain, dyn.hz(sc.sensor.bandwidth_hz), name="sen", input="z", output="v")
    pi = control.ss(control.tf([sc.controller.kp, sc.controller.ki], [1, 0]))
    pi = control.ss(pi.A, pi.B, pi.C, pi.D, inputs=["e"], outputs=["u"], name="pi")
    err = control.summing_junction(["r", "-v"], "e", name="err")
    return control.interconnect([ampbw, pz, sen, pi, err], inputs=["r"], outputs=["v", "z"])


def bench_default(sc: single_axis.Scenario) -> dict:
    model = single_axis.build(sc).build()
    model.simulate(1e-3)  # load the compiled kernel (cached on disk after the first run)
    t_ours = np.inf
    for _ in range(5):  # best of 5: the run is short, the machine is shared
        t0 = time.perf_counter()
        ours = model.simulate(sc.sim.duration, log_every=1)
        t_ours = min(t_ours, time.perf_counter() - t0)
    sysc = python_control_loop(sc)
    t = ours.time
    r = sc.sensor.gain * sc.reference.range * single_axis.triangle(t, sc.reference.line_rate)
    t0 = time.perf_counter()
    pc = control.input_output_response(sysc, t, r)
    t_pc = time.perf_counter() - t0
    t0 = time.perf_counter()
    medium = control.input_output_response(sysc, t, r, solve_ivp_kwargs=dict(rtol=1e-6, atol=1e-9))
    t_medium = time.perf_counter() - t0
    t0 = time.perf_counter()
    tight = control.input_output_response(sysc, t, r, solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-12, max_step=2e-6))
    t_tight = time.perf_counter() - t0
    rng = np.ptp(ours["z_ref"])
    return dict(
        steps=len(t), t_ours=t_ours, t_pc=t_pc, t_tight=t_tight, t_medium=t_medium,
        err_vs_medium=float(np.abs(ours["z_p"] - medium.outputs[1]).max() / rng),
        err_vs_default=float(np.abs(ours["z_p"] - pc.outputs[1]).max() / rng),
        err_vs_tight=float(np.abs(ours["z_p"] - tight.outputs[1]).max() / rng),
        default_vs_tight=float(np.abs(pc.outputs[1] - tight.outputs[1]).max() / rng),
    )


def forty_state_loop(sample_rate: float) -> sim.CompiledDiagram:
    """3-axis plant (18 states: amplifiers, Bouc-Wen x/y, piezo modes, sensors, 4 couplings)
    with a 22-state controller (per axis a PI and a 6th-order Butterworth roll-off; z: 8)."""
    from scipy.signal import butter

    d = sim.Diagram(1e-6)
    bw = single_axis.HysteresisSettings().params()
    refs, outs, ctrls = [], [], []
    for ax, fz in (("x", 630.0), ("y", 630.0), ("z", 120e3)):
        gain = 235e-9 if ax != "z" else 1.2e-9
        amp = d.add(sim.LTI(dyn.first_order_lag(15.0, dyn.hz(4000)), f"amp_{ax}"))
        pz = d.add(sim.LTI(dyn.second_order(gain, dyn.hz(fz), 0.7), f"piezo_{ax}"))
        if ax != "z":
            h = d.add(sim.BoucWen(bw, f"hyst_{ax}"))
            d.connect(amp.output, h.input)
            d.connect(h.output, pz.input)
        else:
            d.connect(amp.output, pz.input)
        sen = d.add(sim.LTI(dyn.first_order_lag(2e5 if ax != "z" else 2e8, dyn.hz(8500)), f"sensor_{ax}"))
        order = 6 if ax != "z" else 7
        b, a = butter(order, 2 * np.pi * 5e3, analog=True)
        k = control.ss(control.tf([0.3, 3000.0], [1, 0]) * control.tf(b, a))
        if sample_rate:
            k = control.c2d(k, 1.0 / sample_rate, "tustin")
        kb = d.add(sim.LTI(k, f"k_{ax}"))
        e = d.add(sim.Sum("+-" if ax != "z" else "+--", f"e_{ax}"))
        r = d.add(sim.Sine(0.1, 10.0, f"r_{ax}"))
        d.connect(r.output, e.inputs[0])
        d.connect(e.output, kb.input)
        d.connect(kb.output, amp.input)
        refs.append(e)
        outs.append((pz, sen))
        ctrls.append(kb)
    # cross-couplings x<->y and x,y -> z (seed 000 eq 5-8, 3 %, 10 Hz)
    for name, src, dst in (("cxy", 1, 0), ("cyx", 0, 1), ("czx", 0, 2), ("czy", 1, 2)):
        c = d.add(sim.LTI(dyn.high_pass(0.03, dyn.hz(10.0)), name))
        d.connect(outs[src][0].output, c.input)
        if dst < 2:
            s = d.add(sim.Sum("++", f"sum_{name}"))
            d.connect(outs[dst][0].output, s.inputs[0])
            d.connect(c.output, s.inputs[1])
            d.connect(s.output, outs[dst][1].input)
        else:
            pass
    sz = d.add(sim.Sum("+++", "sum_z"))
    d.connect(outs[2][0].output, sz.inputs[0])
    d.connect(d._blocks["czx"].output, sz.inputs[1])
    d.connect(d._blocks["czy"].output, sz.inputs[2])
    d.connect(sz.output, outs[2][1].input)
    for i, (e, (pz, sen)) in enumerate(zip(refs, outs)):
        d.connect(sen.output, e.inputs[1])
        d.probe(pz.output, f"z{i}")
    zero = d.add(sim.Step(0.0, "zero"))
    d.connect(zero.output, refs[2].inputs[2])
    return d.build()


def bench_forty(sample_rate: float, duration: float = 0.2) -> dict:
    m = forty_state_loop(sample_rate)
    m.simulate(1e-3)
    wall = np.inf
    for _ in range(3):  # best of 3
        t0 = time.perf_counter()
        m.simulate(duration, log_every=100)
        wall = min(wall, time.perf_counter() - t0)
    n_bw = int(np.count_nonzero(m.kind == sim_kinds.BOUC_WEN))
    return dict(states=m.n_linear_states + n_bw, wall=wall, rt_factor=duration / wall, steps_per_s=duration / 1e-6 / wall)


def main() -> None:
    sc = single_axis.Scenario()
    r = bench_default(sc)
    print("== default single-axis loop: 50 ms at 1 us (%d steps)" % r["steps"])
    print(f"piezokit                     {r['t_ours'] * 1e3:9.1f} ms")
    print(f"input_output_response        {r['t_pc'] * 1e3:9.1f} ms   (default solve_ivp settings)")
    print(f"input_output_response medium {r['t_medium'] * 1e3:9.1f} ms   (rtol 1e-6, atol 1e-9)")
    print(f"input_output_response tight  {r['t_tight'] * 1e3:9.1f} ms   (rtol 1e-9, max_step 2 us)")
    print(f"speed-up vs default          {r['t_pc'] / r['t_ours']:9.0f} x")
    print(f"speed-up vs medium           {r['t_medium'] / r['t_ours']:9.0f} x")
    print(f"speed-up vs tight            {r['t_tight'] / r['t_ours']:9.0f} x")
    print(f"max |z_ours - z_default| / range = {r['err_vs_default']:.2e}")
    print(f"max |z_ours - z_medium|  / range = {r['err_vs_medium']:.2e}")
    print(f"max |z_ours - z_tight|   / range = {r['err_vs_tight']:.2e}")
    print(f"max |z_default - z_tight| / range = {r['default_vs_tight']:.2e}")
    for fs, label in ((0.0, "analog controller (one merged 40-state system)"),
                      (25e3, "digital controller at 25 kHz")):
        f = bench_forty(fs)
        print(f"== {f['states']}-state loop, {label}")
        print(f"  0.2 s simulated in {f['wall']:.3f} s: {f['rt_factor']:.2f}x real time, "
              f"{f['steps_per_s'] / 1e6:.2f} M steps/s")


if __name__ == "__main__":
    main()

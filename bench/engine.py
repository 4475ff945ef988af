"""Engine benchmark: piezokit's compiled loop beside its peers, time and accuracy side by side.

1. The default single-axis loop (ref -> PI -> amplifier -> Bouc-Wen -> piezo -> sensor, 50 ms
   at a 1 us step), against a tight reference (solve_ivp DOP853 at rtol 1e-11, integrated
   piece by piece between the triangle's corners), timed in 5 interleaved rounds (medians):
   - piezokit (merged exact linear group, hold rule: FOH of the reference and predicted FOH
     of the Bouc-Wen output, closed-form Bouc-Wen);
   - a hand-specialised numba loop of the same algorithm doing the same work: both triangle
     sources sampled per chunk, seven probes logged at every step (and its ZOH-only variant:
     the first-order algorithm of the previous engine);
   - scipy solve_ivp LSODA with a plain Python right-hand side;
   - python-control input_output_response (501 output points).
2. Duration scaling: 0.01, 0.1, 1 and 10 s of the default loop with its seven full-rate
   probes, each size in its own subprocess (CPU ns per step, peak RSS), in memory and
   streamed to HDF5.
3. The 40-state loop (3-axis plant of 18 states, 22-state controller), analog and with a
   25 kHz digital controller: CPU-time real-time factor at 1 us (median of 5).

Run: ``PYTHONPATH=src .venv/bin/python bench/engine.py`` (``--skip-durations`` to leave out
part 2, ``--rounds N``). Figures are recorded in docs/benchmarks.md, with instruction counts
from callgrind (load-independent; the command is there).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import control
import numpy as np
import scipy.linalg
from numba import njit
from scipy.integrate import solve_ivp

from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.cases import single_axis
from piezokit.hysteresis import _bouc_wen_kernel as _bw

DURATION = 0.05
DT = 1e-6


# --------------------------------------------------------------------------- the loop, by hand

def _loop_params(sc: single_axis.Scenario) -> dict:
    h = sc.hysteresis
    return dict(wa=dyn.hz(sc.amplifier.bandwidth_hz), ga=sc.amplifier.gain, gam=h.gamma, phi=h.phi, psi=h.psi,
                gh=h.gain, gp=sc.piezo.gain, wn=dyn.hz(sc.piezo.natural_frequency_hz), zeta=sc.piezo.damping,
                gs=sc.sensor.gain, ws=dyn.hz(sc.sensor.bandwidth_hz), kp=sc.controller.kp, ki=sc.controller.ki,
                r_amp=sc.sensor.gain * sc.reference.range, rate=sc.reference.line_rate,
                z_amp=sc.reference.range)


def _reference(t, p):
    return p["r_amp"] * single_axis.triangle(np.asarray(t), p["rate"])


def rhs_python(t, s, p, r):
    """Plain Python right-hand side: states [PI integral, amplifier, x_h, z, ż, sensor]."""
    xi, xa, xh, z, zd, xs = s
    e = r(t) - xs
    u = p["kp"] * e + p["ki"] * xi
    vdot = -p["wa"] * xa + p["ga"] * p["wa"] * u
    xhd = p["gam"] * vdot - p["phi"] * abs(vdot) * xh - p["psi"] * vdot * abs(xh)
    vp = p["gh"] * xa - xh
    zdd = -p["wn"] ** 2 * z - 2 * p["zeta"] * p["wn"] * zd + p["gp"] * p["wn"] ** 2 * vp
    return [e, vdot, xhd, zd, zdd, -p["ws"] * xs + p["gs"] * p["ws"] * z]


def _corners(p, duration):
    half = 0.5 / p["rate"]
    return [0.0] + [k * half for k in range(1, int(duration / half) + 1) if k * half < duration] + [duration]


def solve_reference(p, t_eval, *, method="DOP853", rtol=1e-11, atol=1e-16):
    """Integrate piece by piece between the reference's corners (its slope jumps there)."""
    r = lambda t: p["r_amp"] * single_axis.triangle(np.array([t]), p["rate"])[0]  # noqa: E731
    edges = _corners(p, t_eval[-1])
    s0 = np.zeros(6)
    z = np.empty(len(t_eval))
    for a, b in zip(edges[:-1], edges[1:]):
        k = (t_eval >= a) & ((t_eval < b) | (b == edges[-1]))
        sol = solve_ivp(rhs_python, (a, b), s0, method=method, rtol=rtol, atol=atol, dense_output=True,
                        args=(p, r))
        z[k] = sol.sol(t_eval[k])[3]
        s0 = sol.y[:, -1]
    return z


def hand_matrices(sc: single_axis.Scenario, dt: float, hold: str):
    """The linear part as one system from [r, v_p] to [v_amp, z] (python-control, not
    piezokit's merge), discretized by hand: ZOH, plus the ramp term G for FOH."""
    pi = control.ss(control.tf([sc.controller.kp, sc.controller.ki], [1, 0]))
    pi = control.ss(pi.A, pi.B, pi.C, pi.D, inputs=["e"], outputs=["u"], name="pi")
    amp = dyn.first_order_lag(sc.amplifier.gain, dyn.hz(sc.amplifier.bandwidth_hz), name="amp", input="u",
                              output="vamp")
    pz = dyn.second_order(sc.piezo.gain, dyn.hz(sc.piezo.natural_frequency_hz), sc.piezo.damping, name="pz",
                          input="vp", output="z")
    sen = dyn.first_order_lag(sc.sensor.gain, dyn.hz(sc.sensor.bandwidth_hz), name="sen", input="z", output="v")
    err = control.summing_junction(["r", "-v"], "e", name="err")
    g = control.interconnect([pi, amp, pz, sen, err], inputs=["r", "vp"], outputs=["vamp", "z", "v", "u"])
    a, b, c = (np.asarray(m, float) for m in (g.A, g.B, g.C))
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n:n + m], big[n:n + m, n + m:] = a * dt, b * dt, np.eye(m)
    e = scipy.linalg.expm(big)
    gd = e[:n, n + m:] if hold == "foh" else np.zeros((n, m))
    return e[:n, :n].copy(), e[:n, n:n + m].copy(), gd.copy(), c.copy(), float(g.D[3, 0])


@njit(cache=True)
def hand_loop(ad, bd, gd, c, d_u, fp, r, zr, st, log):
    """Same algorithm and the same work as the engine, specialised: x⁺ = Ad x + Bd [r, v_p] +
    G [δr, δv_p], δr read ahead, δv_p predicted; Bouc-Wen in closed form (the engine's
    kernel); the seven probes logged every step. One chunk: ``r``, ``zr`` hold its samples
    (one more, read ahead), ``st`` = [x_h, v_prev, v_p prev, started, x...] carries over."""
    n = ad.shape[0]
    x = st[4:]
    xn = np.zeros(n)
    xh = st[0]
    v_prev = st[1]
    vp_prev = st[2]
    started = st[3] != 0.0
    for k in range(log.shape[0]):
        v = 0.0
        z = 0.0
        vx = 0.0
        u = d_u * r[k]
        for j in range(n):
            v += c[0, j] * x[j]
            z += c[1, j] * x[j]
            vx += c[2, j] * x[j]
            u += c[3, j] * x[j]
        xh = _bw.advance(fp, 0, xh, v_prev, v)
        v_prev = v
        vp = _bw.output(fp, 0, xh, v)
        log[k, 0] = r[k]
        log[k, 1] = vx
        log[k, 2] = u
        log[k, 3] = v
        log[k, 4] = vp
        log[k, 5] = z
        log[k, 6] = zr[k]
        dr = r[k + 1] - r[k]
        dv = vp - vp_prev if started else 0.0
        started = True
        vp_prev = vp
        for i in range(n):
            s = bd[i, 0] * r[k] + bd[i, 1] * vp + gd[i, 0] * dr + gd[i, 1] * dv
            for j in range(n):
                s += ad[i, j] * x[j]
            xn[i] = s
        for i in range(n):
            x[i] = xn[i]
    st[0] = xh
    st[1] = v_prev
    st[2] = vp_prev
    st[3] = 1.0 if started else 0.0


def run_hand(mats, fp, p, duration, dt=DT, chunk=1 << 16):
    """The hand loop over a run, with the engine's own source work: both triangle sources
    (reference in V, z_ref in m) sampled chunk by chunk, one sample read ahead, and the
    seven probes logged in memory. Returns the log (steps × 7)."""
    nsteps = int(round(duration / dt)) + 1
    log = np.zeros((nsteps, 7))
    st = np.zeros(4 + mats[0].shape[0])
    for k in range(0, nsteps, chunk):
        k1 = min(k + chunk, nsteps)
        t = np.arange(k, k1 + 1) * dt
        r = p["r_amp"] * single_axis.triangle(t, p["rate"])
        zr = p["z_amp"] * single_axis.triangle(t, p["rate"])
        hand_loop(*mats, fp, r, zr, st, log[k:k1])
    return log


# --------------------------------------------------------------------------- part 1

def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def bench_default(rounds: int) -> dict:
    sc = single_axis.Scenario()
    p = _loop_params(sc)
    model = single_axis.build(sc).build(kernel="generic")
    spec = single_axis.build(sc).build(kernel="specialized")
    t = np.arange(int(round(DURATION / DT)) + 1) * DT
    z_ref = solve_reference(p, t)
    rng = np.ptp(z_ref)
    t501 = np.linspace(0.0, DURATION, 501)
    z_ref501 = z_ref[np.rint(t501 / DT).astype(int)]
    fp = sc.hysteresis.params().pack()
    mats = {h: hand_matrices(sc, DT, h) for h in ("foh", "zoh")}
    pc_sys = _python_control_loop(sc)
    r_fun = lambda tt: p["r_amp"] * single_axis.triangle(np.array([tt]), p["rate"])[0]  # noqa: E731
    # warm-up (compile or load from cache)
    model.simulate(1e-3)
    spec.simulate(1e-3)
    for h in mats:
        run_hand(mats[h], fp, p, 1e-3)

    def lsoda():
        return solve_ivp(rhs_python, (0.0, DURATION), np.zeros(6), method="LSODA", rtol=1e-9, atol=1e-12,
                         t_eval=t501, args=(p, r_fun), max_step=1e-4).y[3]

    def pycontrol():
        res = control.input_output_response(pc_sys, t501, _reference(t501, p),
                                            solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-12, max_step=1e-4))
        return res.outputs[1]

    runs = {
        "piezokit": lambda: model.simulate(DURATION)["z_p"],
        "piezokit, kernel specialised to the diagram": lambda: spec.simulate(DURATION)["z_p"],
        "hand numba loop (same algorithm, same sources and logging)": lambda: run_hand(mats["foh"], fp, p,
                                                                                        DURATION)[:, 5],
        "hand numba loop, ZOH only (first order)": lambda: run_hand(mats["zoh"], fp, p, DURATION)[:, 5],
        "solve_ivp LSODA, Python RHS (rtol 1e-9, 501 points)": lsoda,
        "python-control input_output_response (rtol 1e-9, 501 points)": pycontrol,
    }
    times = {k: [] for k in runs}
    errs = {}
    for _ in range(rounds):  # interleaved rounds
        for name, fn in runs.items():
            dt_wall, z = _timed(fn)
            times[name].append(dt_wall)
            zz = np.asarray(z)
            ref = z_ref if len(zz) == len(t) else z_ref501
            errs[name] = float(np.abs(zz - ref).max() / rng)
    med = {k: float(np.median(v)) for k, v in times.items()}
    hand = "hand numba loop (same algorithm, same sources and logging)"
    return dict(steps=len(t), rounds=rounds, median_s=med, err=errs, ratio={k: med[k] / med["piezokit"] for k in med},
                vs_hand={k: med[k] / med[hand] for k in ("piezokit", "piezokit, kernel specialised to the diagram")})


def _python_control_loop(sc: single_axis.Scenario) -> control.InterconnectedSystem:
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


# --------------------------------------------------------------------------- part 2

def _duration_child(duration: float, stream: bool) -> None:
    sc = single_axis.Scenario()
    m = single_axis.build(sc).build(kernel="specialized")
    m.simulate(1e-3)  # loads (or compiles) the kernel outside the timing
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.process_time()
        if stream:
            m.simulate(duration, stream_to=os.path.join(tmp, "signals.h5"))
        else:
            m.simulate(duration)
        cpu = time.process_time() - t0
    n = int(round(duration / DT)) + 1
    print(json.dumps(dict(ns_per_step=cpu / n * 1e9, peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))


def bench_durations(durations=(0.01, 0.1, 1.0, 10.0)) -> list[dict]:
    rows = []
    for d in durations:
        row = dict(duration=d)
        for stream in (False, True):
            out = subprocess.run([sys.executable, __file__, "--duration-child", str(d), "--stream", str(int(stream))],
                                 capture_output=True, text=True, check=True)
            row["stream" if stream else "memory"] = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- part 3

def forty_state_loop(sample_rate: float, kernel: str = "auto") -> sim.CompiledDiagram:
    """3-axis plant (18 states: amplifiers, Bouc-Wen x/y, piezo modes, sensors, 4 couplings)
    with a 22-state controller (per axis a PI and a 6th-order Butterworth roll-off; z: 8)."""
    from scipy.signal import butter

    d = sim.Diagram(1e-6)
    bw = single_axis.HysteresisSettings().params()
    refs, outs = [], []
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
    couplings = {}
    for name, src, dst in (("cxy", 1, 0), ("cyx", 0, 1), ("czx", 0, 2), ("czy", 1, 2)):
        c = couplings[name] = d.add(sim.LTI(dyn.high_pass(0.03, dyn.hz(10.0)), name))
        d.connect(outs[src][0].output, c.input)
        if dst < 2:
            s = d.add(sim.Sum("++", f"sum_{name}"))
            d.connect(outs[dst][0].output, s.inputs[0])
            d.connect(c.output, s.inputs[1])
            d.connect(s.output, outs[dst][1].input)
    sz = d.add(sim.Sum("+++", "sum_z"))
    d.connect(outs[2][0].output, sz.inputs[0])
    d.connect(couplings["czx"].output, sz.inputs[1])
    d.connect(couplings["czy"].output, sz.inputs[2])
    d.connect(sz.output, outs[2][1].input)
    for i, (e, (pz, sen)) in enumerate(zip(refs, outs)):
        d.connect(sen.output, e.inputs[1])
        d.probe(pz.output, f"z{i}")
    zero = d.add(sim.Step(0.0, "zero"))
    d.connect(zero.output, refs[2].inputs[2])
    return d.build(kernel=kernel)


def bench_forty(rounds: int, duration: float = 0.05) -> dict:
    models = {(fs, kn): forty_state_loop(fs, kn) for fs in (0.0, 25e3) for kn in ("generic", "specialized")}
    cpu = {fs: [] for fs in models}
    for m in models.values():
        m.simulate(1e-3)
    for _ in range(rounds):
        for fs, m in models.items():
            t0 = time.process_time()
            m.simulate(duration, log_every=100)
            cpu[fs].append(time.process_time() - t0)
    m0 = models[(0.0, "generic")]
    n_states = m0.n_linear_states + int(np.count_nonzero(m0.kind == sim.kinds.BOUC_WEN))
    return {fs: dict(states=n_states, cpu_s=float(np.median(v)), rt_factor=duration / float(np.median(v)),
                     ns_per_step=float(np.median(v)) / (duration / 1e-6) * 1e9) for fs, v in cpu.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--skip-durations", action="store_true")
    ap.add_argument("--duration-child", type=float)
    ap.add_argument("--stream", type=int, default=0)
    args = ap.parse_args()
    if args.duration_child:
        _duration_child(args.duration_child, bool(args.stream))
        return
    r = bench_default(args.rounds)
    print(f"== default single-axis loop: {DURATION * 1e3:.0f} ms at 1 us ({r['steps']} steps), "
          f"medians of {r['rounds']} interleaved rounds; error = max |z - z_ref| / range")
    print(f"{'run':64s} {'wall':>10s} {'vs piezokit':>12s} {'error':>9s}")
    for k, v in r["median_s"].items():
        print(f"{k:64s} {v * 1e3:8.1f} ms {r['ratio'][k]:11.2f}x {r['err'][k]:9.1e}")
    for k, v in r["vs_hand"].items():
        print(f"{k} / hand numba loop: {v:.2f}x")
    if not args.skip_durations:
        print("== duration scaling (default loop, 7 full-rate probes; CPU ns/step, peak RSS; one subprocess each)")
        print(f"{'duration':>9s} {'memory ns/step':>15s} {'peak MB':>8s} {'stream ns/step':>15s} {'peak MB':>8s}")
        for row in bench_durations():
            m, s = row["memory"], row["stream"]
            print(f"{row['duration']:8.2f}s {m['ns_per_step']:15.0f} {m['peak_rss_mb']:8.0f} "
                  f"{s['ns_per_step']:15.0f} {s['peak_rss_mb']:8.0f}")
    f = bench_forty(args.rounds)
    for (fs, kn), x in f.items():
        label = "analog controller (one merged linear group + 2 Bouc-Wen)" if fs == 0.0 else \
            "digital controller at 25 kHz"
        print(f"== {x['states']}-state loop, {label}, {kn} kernel: {x['rt_factor']:.2f}x real time (CPU), "
              f"{x['ns_per_step']:.0f} ns/step")


if __name__ == "__main__":
    main()

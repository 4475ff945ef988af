"""Damping controllers on the seed 004 tube scanner: PI vs PID (fixed-structure H∞) vs IRC.

Plant: ``piezokit.cases.afm.plant.linear_axis_model("x")`` (amplifier 1.2 kHz, first bending
mode 850 Hz with ζ = 0.04, creep; 0.016 µm/V). Every loop is measured as it runs: plant
ZOH-sampled at the 50 µs board period, controller Tustin-discretized
(``piezokit.design.damping.analyze_tracking``), and held to the same spec: gain margin ≥ 6 dB
and phase margin ≥ 45° at the plant input, |T| peak ≤ 1 dB, command |u/r| ≤ 20 dB above the
static inverse 1/G(0).

(a) PI searched for the widest bandwidth (``pi_design``);
(b) PID with derivative filter tuned by ``hinf_structured`` on a weighted tracking problem
    (W1 = makeweight(1e3, 2π·100 Hz, 0.5) on e, W2 = G(0)/5 on u, sensor noise 1e-3, an
    input disturbance d/G(0) at the plant input with W_i = G(0)/2 on u — the channel that
    bounds the loop broken at the actuator, |T_i| — and the plant with a first-order Padé of
    one sample for the ZOH + Tustin lag), γ beside the full-order γ of ``hinf_synthesis`` on
    the same problem;
(c) IRC + tracking integrator searched for the widest bandwidth (``irc_design``), and IRC
    tuned by ``hinf_structured`` on the same weighted problem as (b);
(d) PPF + tracking integrator (``ppf_design``).
The IRC step is also run in the simulation engine (``add_tracking_controller``) as a check of
the linear figures, and the PI and IRC controllers are closed around the virtual seed 004
scanner itself (hysteresis, creep, coupling, sensor noise; ``cases.afm.plant.make_bench``).

Usage: ``PYTHONPATH=src python bench/damping.py [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import control
import numpy as np

from piezokit import sim
from piezokit.cases.afm.plant import SAMPLE_PERIOD, linear_axis_model
from piezokit.design import damping as D
from piezokit.design import structured as S
from piezokit.design.weights import makeweight


def weighted_problem(G, h: float):
    """The weighted tracking problem of (b) and (c): returns (problem, G(0))."""
    g0 = float(control.dcgain(G))
    num, den = control.pade(h, 1)
    gd = control.ss(G * control.tf(num, den))
    w1 = makeweight(1e3, 2 * math.pi * 100.0, 0.5)
    return D.tracking_problem(gd, w1, g0 / 5.0, noise=1e-3, input_weight=0.5 * g0,
                              input_scale=1.0 / g0), g0


def engine_step(G, K, h: float, duration: float = 0.05):
    """Unit step through the engine: continuous plant, controller sampled at h."""
    d = sim.Diagram(h)
    r = d.add(sim.Step(1.0, "r"))
    plant = d.add(sim.LTI(G, "plant"))
    D.add_tracking_controller(d, K, r.output, plant.output, plant.input, "ctl", sample_time=h)
    d.probe(plant.output, "y")
    res = d.build().simulate(duration, seed=0, progress=False)
    t, y = np.asarray(res.time), np.asarray(res["y"]).reshape(-1)
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    ts = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else (
        math.inf if outside.size else 0.0)
    return ts, float(np.max(y) - 1.0) * 100.0


def scanner_step(K, h: float, amplitude: float = 0.5, duration: float = 0.04) -> dict:
    """A step of ``amplitude`` µm (at the sensor) on X of the virtual seed 004 scanner
    (hysteresis, creep, coupling, 5 nm sensor noise, ±160 V), controller ``K`` on the board.

    Rise time 10–90 % on a 5-sample moving average; error statistics after 10 ms."""
    from piezokit.cases.afm.plant import make_bench

    bench = make_bench(seed=1)
    n = int(round(duration / h)) + 2
    k0 = int(round(0.005 / h))
    ref = np.zeros((n, 2))
    ref[k0:, 0] = amplitude

    def attach(w):
        r = w.add(sim.Source(ref, "ref", width=2, unit="um"))
        D.add_tracking_controller(w, K, r.output[0], w.sensor[0], w.actuator[0], "cx", sample_time=h)
        z = w.add(sim.Source(0.0, "zy", unit="V"))
        w.connect(z.output, w.actuator[1])

    res = bench.run_loop(attach, duration)
    t, x = np.asarray(res.time)[k0:], np.asarray(res["X"])[k0:]
    t = t - t[0]
    xa = np.convolve(x, np.ones(5) / 5, mode="same")
    i10, i90 = int(np.argmax(xa >= 0.1 * amplitude)), int(np.argmax(xa >= 0.9 * amplitude))
    late = t > 0.01
    return {"rise_ms": 1e3 * float(t[i90] - t[i10]),
            "overshoot_pct": 100.0 * (float(np.max(xa)) / amplitude - 1.0),
            "rms_error_after_10ms_nm": 1e3 * float(np.sqrt(np.mean((x[late] - amplitude) ** 2))),
            "mean_error_after_10ms_nm": 1e3 * float(np.mean(x[late] - amplitude))}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, help="write the figures to this file")
    ap.add_argument("--starts", type=int, default=4)
    args = ap.parse_args()
    h = SAMPLE_PERIOD
    G = linear_axis_model("x")
    spec = D.LoopSpec(sample_time=h)
    out = {"spec": {"gain_margin_db": spec.gain_margin_db, "phase_margin_deg": spec.phase_margin_deg,
                    "max_peak_db": spec.max_peak_db, "sample_time_s": h}}
    t0 = time.process_time()
    pi = D.pi_design(G, spec)
    irc = D.irc_design(G, spec)
    irc_pi = D.irc_design(G, spec, proportional_grid=(0.0, 0.1, 0.3, 1.0))
    ppf = D.ppf_design(G, spec)
    prob, g0 = weighted_problem(G, h)
    pid_s = S.hinf_structured(prob, S.PIDFilter(lower=(0.0, 1.0, 0.0, 1e-6), upper=(50.0, 1e6, 0.1, 1e-2),
                                                initial=(0.1, 2e4, 0.0, 1e-4), measurements=2),
                              starts=args.starts, seed=1)
    irc_s = S.hinf_structured(prob, S.IRC(lower=(1.01 * g0, 10.0, 0.0, 0.0), upper=(100 * g0, 1e6, 1e6, 10.0),
                                          initial=tuple(min(max(v, lo), hi) for v, lo, hi in zip(
                                              (irc.params["d"], irc.params["k"], irc.params["kt"], 0.0),
                                              (1.01 * g0, 10.0, 0.0, 0.0), (100 * g0, 1e6, 1e6, 10.0)))),
                              starts=args.starts, seed=1, full_order=False)
    pid_loop = D.analyze_tracking(G, pid_s.K, spec)
    irc_s_loop = D.analyze_tracking(G, irc_s.K, spec)
    rows = [("PI (search)", pi.loop, pi.params, None),
            ("PID+filter (hinf_structured)", pid_loop, pid_s.params, pid_s.gamma),
            ("IRC + integrator (search)", irc.loop, irc.params, None),
            ("IRC + PI tracking (search)", irc_pi.loop, irc_pi.params, None),
            ("IRC (hinf_structured)", irc_s_loop, irc_s.params, irc_s.gamma),
            ("PPF + integrator (search)", ppf.loop, ppf.params, None)]
    out["loops"] = []
    for name, la, params, gamma in rows:
        row = {"name": name, "params": params, "gamma": gamma, **la.summary(),
               "bandwidth_vs_pi": la.bandwidth_hz / pi.loop.bandwidth_hz if la.stable else None,
               "settling_vs_pi": la.settling_time / pi.loop.settling_time if la.stable else None}
        out["loops"].append(row)
    out["gamma"] = {"pid_structured": pid_s.gamma, "irc_structured": irc_s.gamma,
                    "full_order": pid_s.gamma_full, "full_order_states": pid_s.full_order,
                    "full_order_note": pid_s.full_order_note,
                    "pid_per_start": [s.gamma for s in pid_s.starts],
                    "irc_per_start": [s.gamma for s in irc_s.starts]}
    out["irc_search"] = {"candidates": len(irc.candidates),
                         "meeting_spec": sum(c.meets for c in irc.candidates),
                         "damping_ratio_inner": irc.damping_ratio}
    ts_e, os_e = engine_step(G, irc.controller, h)
    ts_p, os_p = engine_step(G, pi.controller, h)
    out["engine_step"] = {"irc": {"settling_time_s": ts_e, "overshoot_pct": os_e},
                          "pi": {"settling_time_s": ts_p, "overshoot_pct": os_p}}
    out["scanner_step"] = {"pi": scanner_step(pi.controller, h), "irc": scanner_step(irc.controller, h),
                           "irc_pi": scanner_step(irc_pi.controller, h)}
    out["cpu_s"] = time.process_time() - t0
    print(f"{'loop':32s} {'BW Hz':>8s} {'xPI':>6s} {'ts ms':>7s} {'OS %':>6s} {'GM dB':>6s} "
          f"{'PM deg':>7s} {'peak dB':>7s} {'u/r dB':>7s} {'gamma':>8s} meets")
    for r in out["loops"]:
        g = "" if r["gamma"] is None else f"{r['gamma']:.4f}"
        bx = "" if r["bandwidth_vs_pi"] is None else f"{r['bandwidth_vs_pi']:.2f}"
        print(f"{r['name']:32s} {r['bandwidth_hz']:8.1f} {bx:>6s} {1e3 * r['settling_time_s']:7.2f} "
              f"{r['overshoot_pct']:6.1f} {r['gain_margin_db']:6.2f} {r['phase_margin_deg']:7.1f} "
              f"{r['peak_db']:7.2f} {r['effort_db']:7.1f} {g:>8s} {r['meets']}")
    gm = out["gamma"]
    print(f"full-order gamma {gm['full_order']:.4f} ({gm['full_order_states']} states, "
          f"{gm['full_order_note']}); PID/full = {gm['pid_structured'] / gm['full_order']:.4f}; "
          f"IRC/full = {gm['irc_structured'] / gm['full_order']:.4f}")
    print(f"engine step: IRC ts = {1e3 * ts_e:.2f} ms (OS {os_e:.1f} %), PI ts = {1e3 * ts_p:.2f} ms "
          f"(OS {os_p:.1f} %); cpu {out['cpu_s']:.1f} s")
    for k, v in out["scanner_step"].items():
        print(f"virtual scanner, 0.5 um step on X, {k}: rise {v['rise_ms']:.2f} ms, overshoot "
              f"{v['overshoot_pct']:.1f} %, error after 10 ms: rms {v['rms_error_after_10ms_nm']:.1f} nm, "
              f"mean {v['mean_error_after_10ms_nm']:.1f} nm")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1, default=float)
    return out


if __name__ == "__main__":
    main()

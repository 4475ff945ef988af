"""Seed 002 §4: f/u proportional stepping control (Fig 19–20).

The sawtooth generator has three inputs: amplitude u (0–5 V), frequency f (up to 20 kHz) and
direction d; its output is amplified ×20 onto the piezo. The f/u law (ref. [29] of the paper) on
the measured error e = x_r − x_s, evaluated at the 25 kHz board rate:

.. math:: u = \\min(K_u |e|, 5\\,V), \\quad f = \\min(K_f |e|, 20\\,kHz), \\quad d = \\mathrm{sign}(e)

is a static map built from engine blocks: |e| = Switch(e > 0; e, −e), then gains and
saturations; d = Switch(e > 0; +1, −1). The generator clips amplitude and frequency itself.

The paper sets K_u, K_f "by trial and error" on a 1 mm reference; :func:`tune_gains` does the
same on the bench (a small grid, 1 mm step, keep the fastest response without overshoot and
with the smallest final error), and the gains are then kept for every reference.
"""

from __future__ import annotations

import math

import numpy as np

from piezokit import sim
from piezokit.cases.results import StepResult
from piezokit.cases.stick_slip.procedure import _response_time

#: Paper response times for X (§4.2.2), ms.
PAPER_X_MS = {1000.0: 26.9, 100.0: 3.8, 50.0: 2.5, 5.0: 2.4}


def attach_stepping(w, bench, ref_port, ku: float, kf: float, name: str = "fu"):
    """Add the f/u controller and the sawtooth generator; return the block whose output is the
    stepping piezo voltage (20 × sawtooth)."""
    a = w.add
    e = a(sim.Sum("+-", f"{name}_err", unit="um"))
    neg = a(sim.Gain(-1.0, f"{name}_neg"))
    absv = a(sim.Switch(f"{name}_abs", threshold=0.0, unit="um"))
    one = a(sim.Source(1.0, f"{name}_one"))
    mone = a(sim.Source(-1.0, f"{name}_mone"))
    direc = a(sim.Switch(f"{name}_dir", threshold=0.0))
    gu = a(sim.Gain(ku, f"{name}_ku", unit="V"))
    gf = a(sim.Gain(kf, f"{name}_kf", unit="Hz"))
    su = a(sim.Saturation(0.0, bench.sawtooth_max_amplitude, f"{name}_u", unit="V"))
    sf = a(sim.Saturation(0.0, bench.sawtooth_max_frequency, f"{name}_f", unit="Hz"))
    saw = a(sim.Sawtooth(f"{name}_saw", ramp=bench.sawtooth_ramp, max_amplitude=bench.sawtooth_max_amplitude,
                         max_frequency=bench.sawtooth_max_frequency))
    amp = a(sim.Gain(bench.amplifier_gain, f"{name}_amp", unit="V"))
    c = w.connect
    c(ref_port, e.inputs[0])
    c(w.sensor, e.inputs[1])
    c(e.output, neg.input)
    c(e.output, absv.inputs[0])
    c(e.output, absv.inputs[1])
    c(neg.output, absv.inputs[2])
    c(e.output, direc.inputs[0])
    c(one.output, direc.inputs[1])
    c(mone.output, direc.inputs[2])
    c(absv.output, gu.input)
    c(absv.output, gf.input)
    c(gu.output, su.input)
    c(gf.output, sf.input)
    c(su.output, saw.inputs[0])
    c(sf.output, saw.inputs[1])
    c(direc.output, saw.inputs[2])
    c(saw.output, amp.input)
    return amp, e


def step_run(bench, step_um: float, ku: float, kf: float, duration: float | None = None):
    """Closed-loop f/u response to a step of ``step_um`` µm at t = 1 ms; returns the result."""
    if duration is None:
        duration = 0.012 + 0.06 * step_um / 1000.0
    tt = np.array([0.0, 1e-3, 1e-3 + 1e-9, duration + 1.0])
    rr = np.array([0.0, 0.0, step_um, step_um])

    def attach(w):
        r = w.add(sim.Source((tt, rr), "x_r", unit="um"))
        amp, _ = attach_stepping(w, bench, r.output, ku, kf)
        w.connect(amp.output, w.actuator)
        w.probe(r.output, "x_r", "um")

    return bench.run_loop(attach, duration)


def _score(res, step_um):
    t, x = res.time, res["x"].ravel()
    tr = _response_time(t, x, 1e-3, 0.0, step_um)
    over = max(0.0, x.max() - step_um)
    final = float(np.abs(x[t > t[-1] - 3e-3] - step_um).max())
    return tr, over, final


def tune_gains(bench, ku_grid=(1.0, 3.0, 10.0), kf_grid=(2e3, 20e3)):
    """Trial-and-error gains on the 1 mm reference (§4.2.2): the fastest 5 % response time
    among the settings that neither overshoot by more than 5 % of the step nor keep a final error
    above 50 nm; K_u in V/µm, K_f in Hz/µm."""
    trials = []
    for ku in ku_grid:
        for kf in kf_grid:
            res = step_run(bench, 1000.0, ku, kf)
            tr, over, final = _score(res, 1000.0)
            ok = math.isfinite(tr) and over < 50.0 and final < 0.05
            trials.append((ku, kf, tr, over, final, ok))
    good = [q for q in trials if q[5]] or [q for q in trials if math.isfinite(q[2])] or trials
    best = min(good, key=lambda q: (q[2] if math.isfinite(q[2]) else 1e9, q[4]))
    return best[0], best[1], trials


def stepping_experiments(bench) -> StepResult:
    """Gains by trial on 1 mm, then steps of 1 mm, 100 µm, 50 µm and 5 µm (Fig 20)."""
    ku, kf, trials = tune_gains(bench)
    out = StepResult()
    runs = {}
    for step in (1000.0, 100.0, 50.0, 5.0):
        res = step_run(bench, step, ku, kf)
        tr, over, final = _score(res, step)
        runs[step] = res
        lab = f"{step / 1000:g} mm" if step >= 1000 else f"{step:g} µm"
        out.add(f"Fig 20 f/u step {lab}: response time (5 %)", tr * 1e3, PAPER_X_MS[step], "ms",
                "X axis; Y 40.7/4.7/2.8/2.7 ms, Z 27.7/3.4/1.9/1.1 ms in the paper")
        out.add(f"Fig 20 f/u step {lab}: max |error| over the last 3 ms", final * 1e3, None, "nm",
                "paper: 'static errors are close to zero'")
    out.add("f/u amplitude gain K_u (by trial on 1 mm)", ku, None, "V/µm", "not printed")
    out.add("f/u frequency gain K_f (by trial on 1 mm)", kf, None, "Hz/µm", "not printed")
    out.data.update(ku=ku, kf=kf, trials=trials, runs=runs)
    return out

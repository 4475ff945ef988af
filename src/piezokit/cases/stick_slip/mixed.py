"""Seed 002 §5: mixed stepping/scanning control with bumpless switching (Fig 24–26).

Structure (Fig 24), all on the 25 kHz board except the sawtooth generator:

* stepping: the f/u controller of :mod:`.stepping` on e = x_r − x_s;
* scanning: the discrete H∞ controller K_d; its input is ε_K = x_r − x_s in scanning mode;
* switch condition: scanning when m(t) < 1.2 µm, m(t) the straight line through the peaks of
  the reference (a :class:`~piezokit.sim.Switch` on m(t); Switch 1 selects the piezo voltage,
  Switch 2 the input of K);
* internal model: while stepping, K runs in closed loop with the nominal model G_nx (ZOH at
  25 kHz, behind the same 0–100 V range as the piezo), with the current position x_s as its
  reference, so its state and output are those of a loop at rest on the current position.

Reading chosen for the internal model (the paper gives only the block diagram and says that the
offline controller's reference is "the current position x_s" and that its voltage "approaches
that of the stepping mode controller"). The current position is taken in the frame of the piezo:
x̃_s = x_s − (motion accumulated by slips) = G_nx v_step, the position the internal model
attributes to the stepping voltage. The offline error is then ε_off = x̃_s − G_nx v_K =
G_nx (v_step − v_K): K in closed loop with G_nx makes v_K follow v_step (its slow part; the
sawtooth returns are filtered by the loop), so at the switch the piezo voltage is continuous and
K's state is that of a loop at rest. A first reading — G_nx with the multi-linear offset b0 of
Fig 7 placing the task centre at 50 V, so that v_K = 50 V + (x_s − x_c)/a0 — was tried and
rejected: the offline loop then sits on the 0 or 100 V rail whenever the stepping error exceeds
~1 µm, its integrator winds up and the switch gives a ~1 µm jump.

"Without the internal model" (``mode="cold"``): K's input is held at 0 while stepping (its
state stays at rest, output 0 V) and it starts cold at the switch.
"""

from __future__ import annotations

import math

import control
import numpy as np

from piezokit import sim
from piezokit.cases.results import StepResult
from piezokit.cases.stick_slip.stepping import attach_stepping

SWITCH_LEVEL = 1.2   # µm (§5.3)


def reference(duration: float, *, m0: float = 20.0, m1: float = 0.2, t_decrease: float | None = None,
              frequency: float = 1.0):
    """1 Hz sine of linearly decreasing amplitude m(t) from ``m0`` to ``m1`` µm over
    ``t_decrease`` s (default 90 % of ``duration``), held at ``m1`` after; returns (x_r, m) as
    functions of time."""
    td = 0.9 * duration if t_decrease is None else t_decrease

    def m(t):
        return np.maximum(m0 + (m1 - m0) * np.asarray(t) / td, m1)

    def xr(t):
        return m(t) * np.sin(2 * np.pi * frequency * np.asarray(t))

    return xr, m


def run_mixed(bench, K_d, g_n, ku: float, kf: float, duration: float, *, mode: str = "internal_model",
              m0: float = 20.0, m1: float = 0.2, t_decrease: float | None = None):
    """Run the mixed (``mode`` "internal_model" or "cold") or the stepping-only (``"stepping"``)
    controller on the decreasing sine; returns the bench result with probes x_r, m, v_K."""
    if mode not in ("internal_model", "cold", "stepping"):
        raise ValueError(f"mode: expected internal_model, cold or stepping, got {mode!r}")
    xr_f, m_f = reference(duration, m0=m0, m1=m1, t_decrease=t_decrease)
    g_d = control.sample_system(control.ss(g_n), bench.dt, "zoh")

    def attach(w):
        a, c = w.add, w.connect
        xr = a(sim.Source(xr_f, "x_r", unit="um"))
        mm = a(sim.Source(m_f, "m", unit="um"))
        v_step, _ = attach_stepping(w, bench, xr.output, ku, kf)
        w.probe(xr.output, "x_r", "um")
        w.probe(mm.output, "m", "um")
        if mode == "stepping":
            c(v_step.output, w.actuator)
            return
        e_scan = a(sim.Sum("+-", "scan_err", unit="um"))
        c(xr.output, e_scan.inputs[0])
        c(w.sensor, e_scan.inputs[1])
        sw2 = a(sim.Switch("switch2", threshold=SWITCH_LEVEL, unit="um"))
        k = a(sim.LTI(K_d, "K", unit="V"))
        ksat = a(sim.Saturation(*bench.voltage_range, "K_range", unit="V"))
        c(mm.output, sw2.inputs[0])
        c(e_scan.output, sw2.inputs[2])
        if mode == "internal_model":
            # offline loop: ε_off = x̃_s − G_nx v_K with x̃_s = G_nx v_step (see the module note)
            gm = a(sim.LTI(g_d, "G_nx", unit="um"))
            e_off = a(sim.Sum("+-", "offline_err", unit="V"))
            c(v_step.output, e_off.inputs[0])
            c(ksat.output, e_off.inputs[1])
            c(e_off.output, gm.input)
            c(gm.output, sw2.inputs[1])
            w.probe(gm.output, "offline_error", "um")
        else:
            zero = a(sim.Source(0.0, "K_idle"))
            c(zero.output, sw2.inputs[1])
        c(sw2.output, k.input)
        c(k.output, ksat.input)
        sw1 = a(sim.Switch("switch1", threshold=SWITCH_LEVEL, unit="V"))
        c(mm.output, sw1.inputs[0])
        c(v_step.output, sw1.inputs[1])
        c(ksat.output, sw1.inputs[2])
        c(sw1.output, w.actuator)
        w.probe(ksat.output, "v_K", "V")

    return bench.run_loop(attach, duration)


def switch_metrics(res, window: float = 0.02, settle_band: float = 0.02) -> dict:
    """Switching instant, transient (I) and tracking figures of one mixed run.

    * ``t_switch``: first sample with m(t) < 1.2 µm;
    * ``transient``: peak |x_s − x_r| within ``window`` after the switch (vibration (I));
    * ``inherited``: peak |x_s − x_r| over the 2 ms before the switch (the stepping loop's
      error that the scanning loop takes over);
    * ``added``: ``transient`` − ``inherited``, what the switch itself adds (≤ 0: nothing);
    * ``at_switch``: |x_s − x_r| at the switching sample (what the scanning loop starts from);
    * ``median_before``: median |x_s − x_r| over the 100 ms before the switch (the stepping
      loop's typical error, to set ``at_switch`` against);
    * ``recovery``: time after the switch until |x_s − x_r| stays within ``settle_band`` µm
      (within ``window``; NaN if it does not);
    * ``rms_after``: RMS |x_s − x_r| from 0.1 s after the switch to the end (positioning
      resolution while m(t) < 1.2 µm).
    """
    t, x = res.time, res["x"].ravel()
    xr, m = res["x_r"].ravel(), res["m"].ravel()
    e = x - xr
    below = np.flatnonzero(m < SWITCH_LEVEL)
    if below.size == 0:
        return {k: math.nan for k in ("t_switch", "transient", "rms_after", "before", "inherited", "added",
                                      "at_switch", "recovery", "median_before")}
    ts = t[below[0]]
    k = (t >= ts) & (t < ts + window)
    kb = (t >= ts - 0.1) & (t < ts)
    ki = (t >= ts - 0.002) & (t < ts)
    ka = t >= ts + 0.1
    transient, inherited = float(np.abs(e[k]).max()), float(np.abs(e[ki]).max())
    ek, tk = np.abs(e[k]), t[k]
    out = np.flatnonzero(ek > settle_band)
    recovery = 0.0 if out.size == 0 else (float(tk[out[-1] + 1] - ts) if out[-1] + 1 < tk.size else math.nan)
    return {"t_switch": float(ts), "transient": transient, "inherited": inherited, "added": transient - inherited,
            "before": float(np.abs(e[kb]).max()), "rms_after": float(np.sqrt(np.mean(e[ka] ** 2))),
            "at_switch": float(ek[0]), "recovery": recovery, "median_before": float(np.median(np.abs(e[kb])))}


def mixed_experiments(bench, design: StepResult, hyst: StepResult, stepping: StepResult, *,
                      duration: float = 4.5, m0: float = 20.0, m1: float = 0.2) -> StepResult:
    """Fig 25 (mixed, with and without the internal model) and Fig 26 (stepping only)."""
    K_d, g_n = design.data["K_d"], design.data["g_n"]
    ku, kf = stepping.data["ku"], stepping.data["kf"]
    runs, mets = {}, {}
    for mode in ("internal_model", "cold", "stepping"):
        runs[mode] = run_mixed(bench, K_d, g_n, ku, kf, duration, mode=mode, m0=m0, m1=m1)
        mets[mode] = switch_metrics(runs[mode])
    out = StepResult()
    im, cold, st = mets["internal_model"], mets["cold"], mets["stepping"]
    out.add("Fig 25 switch instant (m(t) < 1.2 µm)", im["t_switch"], None, "s",
            f"m(t) from {m0:g} to {m1:g} µm over {0.9 * duration:g} s")
    out.add("Fig 25 vibration (I) at the switch, with internal model", im["transient"] * 1e3, 80.0, "nm",
            "peak |x_s − x_r| in the 20 ms after the switch; paper: < 80 nm (X)")
    out.add("vibration (I) without internal model (K starts cold)", cold["transient"] * 1e3, None, "nm",
            "same measure; what the bumpless mechanism buys")
    out.add("tracking error just before the switch (stepping)", im["before"] * 1e3, None, "nm",
            "peak |x_s − x_r| over the last 100 ms of stepping")
    out.add("vibration (I) added by the switch, with internal model", im["added"] * 1e3, None, "nm",
            f"peak after − peak |x_s − x_r| over the 2 ms before ({im['inherited'] * 1e3:.0f} nm, inherited from "
            "the stepping loop); ≤ 0: the switch adds nothing")
    out.add("vibration (I) added by the switch, K starts cold", cold["added"] * 1e3, None, "nm", "same measure")
    out.add("tracking error at the switching sample, with internal model", im["at_switch"] * 1e3, None, "nm",
            "|x_s − x_r| the scanning loop starts from: the stepping loop's error at that instant")
    out.add("median tracking error over the 100 ms before the switch (stepping)", im["median_before"] * 1e3, None,
            "nm", f"the stepping loop's typical error; the switching sample's is "
            f"{im['at_switch'] / im['median_before']:.1f} × this" if im["median_before"] > 0 else
            "the stepping loop's typical error")
    out.add("time for the scanning loop to bring |x_s − x_r| within 20 nm after the switch", im["recovery"] * 1e3,
            None, "ms", "with internal model")
    out.add("Fig 26 resolution with scanning (mixed, RMS error after switch)", im["rms_after"] * 1e3, 5.0, "nm",
            "RMS |x_s − x_r| from 0.1 s after the switch; paper: 'reaches the sensor resolution'")
    out.add("Fig 26 resolution without internal model (RMS error after switch)", cold["rms_after"] * 1e3, None,
            "nm", "")
    out.add("Fig 26 resolution stepping only (RMS error, same window)", st["rms_after"] * 1e3, 25.0, "nm",
            "paper: 'around 25 nm'")
    out.data.update(runs=runs, metrics=mets)
    return out

"""Step 6 of seed 001: the feedforward–feedback loop of Fig. 24 closed around the bench.

Per axis, on the 5 kHz board: e = δ_R − δ_measured → K_d (the reduced H∞ controller, Tustin)
→ δ_RV → [Y only: the 4-impulse shaper as a FIR filter] → δ_RH → PI⁻¹ → V → bench. The
procedure only wires its blocks to the bench's ``actuator`` and ``sensor`` ports.

Experiments: the step series of Fig. 25–26 (Y_R = ±20 µm, Z_R = ±60 µm, interleaved so the
couplings show), harmonic responses of Fig. 27 (Y_R of 20 µm and Z_R of 60 µm amplitude), and
manipulation-force steps (20 mN on Y, 5 mN on Z: the d_Y, d_Z of eq 17–18 that the weights
were specified for).
"""

from __future__ import annotations

import control
import numpy as np

from piezokit import sim
from piezokit.cases.cantilever import characterize as C
from piezokit.cases.cantilever.procedure import F_MAX_Y, F_MAX_Z, Y_RANGE, Z_RANGE, Feedforward
from piezokit.cases.results import StepResult

#: s: how long each reference of the series is held. The static error is read over the last
#: 0.1 s of each hold: 1.5 s is five time constants of the slowest closed-loop mode (≈ 3 rad/s,
#: at the controllers' zero near −3 rad/s; the paper's K_Y has it at −2.84), so what is read is
#: the static error and not that mode's tail, which is reported apart (0.25–0.3 s after the step).
HOLD = 1.5
#: Step schedule (time s, axis, new reference µm) of the series of Fig. 25.
SCHEDULE = ((0.05, "y", +Y_RANGE), (0.05 + HOLD, "z", +Z_RANGE), (0.05 + 2 * HOLD, "y", -Y_RANGE),
            (0.05 + 3 * HOLD, "z", -Z_RANGE))
SERIES_END = 0.05 + 4 * HOLD


def _fir(taps: np.ndarray, fs: float) -> control.StateSpace:
    den = np.zeros(taps.size)
    den[0] = 1.0
    return control.ss(control.tf(taps, den, 1.0 / fs))


def make_attach(ff: Feedforward, kd_y, kd_z, ref_y, ref_z, fs: float, *, feedback: bool = True):
    """``attach(wiring)`` building Fig. 24 with references ``ref_y``, ``ref_z`` (any
    :class:`piezokit.sim.Source` value). ``feedback=False`` leaves only the feedforward."""

    def attach(w):
        for axis, ref, kd in (("Y", ref_y, kd_y), ("Z", ref_z, kd_z)):
            i = 0 if axis == "Y" else 1
            r = w.add(sim.Source(ref, f"ref_{axis}", unit="um"))
            inv = w.add(sim.Hysteresis(ff.inverse_y if axis == "Y" else ff.inverse_z, f"pi_inv_{axis}",
                                       unit="V"))
            if feedback:
                e = w.add(sim.Sum("+-", f"e_{axis}", unit="um"))
                k = w.add(sim.LTI(kd, f"K_{axis}", unit="um"))
                w.connect(r.output, e.inputs[0])
                w.connect(w.sensor[i], e.inputs[1])
                w.connect(e.output, k.input)
                rv = k.output
            else:
                rv = r.output
            w.probe(rv, f"{axis}_RV", "um")
            if axis == "Y" and ff.shaper_y is not None:
                shp = w.add(sim.LTI(_fir(ff.shaper_y, fs), "shaper_Y", unit="um"))
                w.connect(rv, shp.input)
                rv = shp.output
            w.connect(rv, inv.input)
            w.connect(inv.output, w.actuator[i])
            w.probe(r.output, f"ref_{axis}", "um")

    return attach


def _schedule_refs():
    ty, vy, tz, vz = [0.0], [0.0], [0.0], [0.0]
    for t, axis, v in SCHEDULE:
        tt, vv = (ty, vy) if axis == "y" else (tz, vz)
        tt += [t - 1e-9, t]
        vv += [vv[-1], v]
    return (np.array(ty + [SERIES_END]), np.array(vy + [vy[-1]])), (np.array(tz + [SERIES_END]), np.array(vz + [vz[-1]]))


def step_series(bench, ff: Feedforward, kd_y, kd_z) -> tuple[sim.SimulationResult, list]:
    """The series of Fig. 25; returns the record and one reading per step."""
    fs = bench.sample_rate
    ry, rz = _schedule_refs()
    res = bench.run_loop(make_attach(ff, kd_y, kd_z, ry, rz, fs), SERIES_END)
    t = res.time
    readings = []
    times = [s[0] for s in SCHEDULE] + [SERIES_END]
    prev = {"y": 0.0, "z": 0.0}
    for k, (t0, axis, v) in enumerate(SCHEDULE):
        t1 = times[k + 1]
        sig = res["Y"] if axis == "y" else res["Z"]
        other = res["Z"] if axis == "y" else res["Y"]
        step = v - prev[axis]
        rd = C.read_step(t, sig, t0, step, t1=t1 - 1e-4)
        rd2 = C.read_step(t, sig, t0, step, t1=t1 - 1e-4, band=0.02)
        win = (t >= t1 - 0.1) & (t < t1)
        static = abs(np.mean(sig[win]) - v) / abs(step)
        early = (t >= t0 + 0.25) & (t < t0 + 0.3)
        tail = abs(np.mean(sig[early]) - v) / abs(step)
        w = (t >= t0) & (t < t1)
        base = np.mean(other[(t >= t0 - 0.02) & (t < t0)])
        cpl = float(np.max(np.abs(other[w] - base)))
        readings.append({"t0": t0, "axis": axis, "from": prev[axis], "to": v, "overshoot": rd.overshoot,
                         "settling": rd.settling_time, "settling_2pct": rd2.settling_time,
                         "static_error": static, "error_at_0.3s": tail,
                         "coupling_peak": cpl})
        prev[axis] = v
    return res, readings


def force_steps(bench, ff: Feedforward, kd_y, kd_z) -> tuple[sim.SimulationResult, dict]:
    """Regulation (Y_R = Z_R = 0) under the maximal forces: F_Y = 20 mN at 0.05 s, F_Z = 5 mN
    at 0.35 s (eq 17–18: specification 1 µm / 2 µm of residual effect, 20 ms rejection)."""
    fs = bench.sample_rate
    end = 0.65
    fy = (np.array([0.0, 0.05 - 1e-9, 0.05, end]), np.array([0.0, 0.0, F_MAX_Y, F_MAX_Y]))
    fz = (np.array([0.0, 0.35 - 1e-9, 0.35, end]), np.array([0.0, 0.0, F_MAX_Z, F_MAX_Z]))
    res = bench.run_loop(make_attach(ff, kd_y, kd_z, 0.0, 0.0, fs), end, f_y=fy, f_z=fz)
    t = res.time
    out = {}
    for axis, t0, t1, spec in (("y", 0.05, 0.35, 1.0), ("z", 0.35, end, 2.0)):
        sig = res["Y"] if axis == "y" else res["Z"]
        w = (t >= t0) & (t < t1)
        dev = np.abs(sig[w])
        outside = np.flatnonzero(dev > spec)
        out[axis] = {"peak": float(dev.max()),
                     "recovery": float(t[w][outside[-1]] - t0) if outside.size else 0.0,
                     "final": float(np.mean(sig[(t >= t1 - 0.05) & (t < t1)])), "spec": spec}
    return res, out


def harmonic(bench, ff: Feedforward, kd_y, kd_z, freqs) -> dict:
    """Fig. 27: |Y/Y_R|, |Z/Y_R| (Y_R of 20 µm) and |Z/Z_R|, |Y/Z_R| (Z_R of 60 µm), in dB."""
    fs = bench.sample_rate
    out = {k: [] for k in ("YY", "ZY", "ZZ", "YZ")}
    for f in freqs:
        periods = max(5, int(round(0.2 * f)))
        dur = 0.25 + periods / f
        for axis, amp in (("y", Y_RANGE), ("z", Z_RANGE)):
            ref = (lambda t, a=amp, f=f: a * np.sin(2 * np.pi * f * t))
            ry, rz = (ref, 0.0) if axis == "y" else (0.0, ref)
            res = bench.run_loop(make_attach(ff, kd_y, kd_z, ry, rz, fs), dur)
            gy = abs(C.lockin(res.time, res["Y"], f, periods)) / amp
            gz = abs(C.lockin(res.time, res["Z"], f, periods)) / amp
            if axis == "y":
                out["YY"].append(gy)
                out["ZY"].append(gz)
            else:
                out["ZZ"].append(gz)
                out["YZ"].append(gy)
    return {k: 20 * np.log10(np.maximum(np.array(v), 1e-12)) for k, v in out.items()}


def run_closed_loop(bench, s3: StepResult, s5: StepResult, *, harmonic_points: int = 10) -> StepResult:
    """Step 6: series of steps, force rejection, harmonic responses."""
    out = StepResult()
    ff: Feedforward = s3.data["ff"]
    kd_y, kd_z = s5.data["y"]["Kd"], s5.data["z"]["Kd"]
    res, readings = step_series(bench, ff, kd_y, kd_z)
    out.data["series"] = res
    out.data["readings"] = readings
    for axis in ("y", "z"):
        A = axis.upper()
        rs = [r for r in readings if r["axis"] == axis]
        paper_ts = 40.0 if axis == "y" else 70.0
        out.add(f"{A}_R steps ±{Y_RANGE if axis == 'y' else Z_RANGE:g} µm: max overshoot (Fig. 26)",
                max(r["overshoot"] for r in rs), 0.0, "%")
        out.add(f"{A}_R steps: max 5 % settling time (Fig. 26)", 1e3 * max(r["settling"] for r in rs),
                paper_ts, "ms", "5 % band: the settling time the weights of eq 23–24 encode (corner 75 rad/s "
                "= 3/40 ms; see characterize.SETTLING_BAND)")
        out.add(f"{A}_R steps: max 2 % settling time", 1e3 * max(r["settling_2pct"] for r in rs), None, "ms",
                "the same steps read with a 2 % band (not the paper's reading; not scored)")
        out.add(f"{A}_R steps: max static error (Fig. 26)", 100 * max(r["static_error"] for r in rs), 0.0,
                "%", f"last 0.1 s of a {HOLD:g} s hold; paper: 'tends towards zero'; specification 10 %")
        out.add(f"{A}_R steps: max error 0.25–0.3 s after the step", 100 * max(r["error_at_0.3s"] for r in rs),
                None, "%", "the tail of the slow closed-loop mode (the static error before this reading "
                "held each step 0.3 s)")
    for axis in ("y", "z"):
        A, B = ("Y", "Z") if axis == "y" else ("Z", "Y")
        rs = [r for r in readings if r["axis"] == axis]
        amp = Y_RANGE if axis == "y" else Z_RANGE
        out.add(f"{A}_R → {B} coupling peak during the {A} steps (Fig. 25)",
                max(r["coupling_peak"] for r in rs), 10.0 if axis == "z" else None, "µm",
                f"relative to the {A}_R change: paper 17 % = 10 µm / 60 µm" if axis == "z" else
                "paper: negligible and rapidly rejected")
    fres, fo = force_steps(bench, ff, kd_y, kd_z)
    out.data["force"] = fres
    out.data["force_readings"] = fo
    out.add("F_Y = 20 mN step: peak deviation of Y (regulation)", fo["y"]["peak"], None, "µm",
            "open loop it would be c_Y·20 mN = 12.5 µm")
    out.add("F_Y = 20 mN step: time to stay within 1 µm (spec. 20 ms)", 1e3 * fo["y"]["recovery"], 20.0, "ms",
            "specification of §V-B, not a measured result of the paper")
    out.add("F_Z = 5 mN step: peak deviation of Z (regulation)", fo["z"]["peak"], None, "µm",
            "open loop it would be c_Z·5 mN = 25 µm")
    out.add("F_Z = 5 mN step: time to stay within 2 µm (spec. 20 ms)", 1e3 * fo["z"]["recovery"], 20.0, "ms",
            "specification of §V-B, not a measured result of the paper")
    freqs = np.geomspace(1.0, 300.0, harmonic_points)
    hz = harmonic(bench, ff, kd_y, kd_z, freqs)
    out.data["harmonic"] = (freqs, hz)
    out.add("max |Z/Y_R| over the tested frequencies (Fig. 27-a)", hz["ZY"].max(), -30.0, "dB",
            "paper: below −30 dB at every frequency")
    out.add("max |Y/Z_R| over the tested frequencies (Fig. 27-b)", hz["YZ"].max(), -20.0, "dB",
            "paper: below −20 dB at every frequency")
    out.add("max |Y/Y_R| (Fig. 27-a: no peak above 0 dB)", hz["YY"].max(), 0.0, "dB")
    out.add("max |Z/Z_R| (Fig. 27-b: no peak above 0 dB)", hz["ZZ"].max(), 0.0, "dB")
    return out

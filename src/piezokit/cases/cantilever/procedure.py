"""Seed 001's procedure, steps 1–4, run on a bench as if it were the experiment.

The functions take a ``bench`` — anything with ``measure(v_y, v_z, f_y=, f_z=)`` returning
sampled sensor records, ``run_loop(attach, duration)`` and ``sample_rate`` — and read only
what it returns. They never import the virtual plant (a test checks it).

1. :func:`characterize_hysteresis` — 0.05 Hz sines of 40 V and 20 V on each input (Fig. 5).
2. :func:`compensate_hysteresis` — PI model n = 15 identified at 40 V (eq 1), exact inverse in
   series (eq 2–3), compensated sines (Fig. 7–8).
3. :func:`compensate_vibration` — steps of the hysteresis-compensated axes (Fig. 9), Y
   second-order identification (eq 4, Fig. 12), the m = 4 shaper of eq 5, shaped steps for
   m = 1 … 6 (Fig. 13) and harmonic responses with / without it (Fig. 14).
4. :func:`decoupled_model` — steps, static planes, creep of the compensated system
   (Fig. 16–18), coupling gain a_ZY (eq 7), quadrilateral approximation (eq 15), D_YY and
   D_ZZ by ARMAX (eq 16), compliances and the maximal disturbances (eq 17–18).

Steps 5 and 6 are :mod:`piezokit.cases.cantilever.synthesis` and
:mod:`piezokit.cases.cantilever.closed_loop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import hysteresis as H
from piezokit.cases.cantilever import characterize as C
from piezokit.cases.results import StepResult
from piezokit.design.shaping import Shaper, binomial_shaper, residual_vibration
from piezokit.ident.hysteresis import fit_pi
from piezokit.ident.linear import fit_armax, fit_step_second_order

F_SINE = 0.05          # Hz, hysteresis characterization (§III-A)
N_HYST = 15            # plays of the identified PI model
M_SHAPER = 4           # impulses of the shaper (§III-B)
Y_RANGE, Z_RANGE = 20.0, 60.0   # µm, the references used throughout
F_MAX_Y, F_MAX_Z = 20.0, 5.0    # mN, maximal manipulation forces (§IV-E)


# ------------------------------------------------------------------------------------------
# feedforward (offline, for open-loop experiments)


def shaper_fir(shaper: Shaper, fs: float) -> np.ndarray:
    """Impulse response of the shaper on the 5 kHz grid (what the board can run).

    Reading: the board runs at 5 kHz, so each impulse delay t_i is split between the two
    neighbouring samples (linear interpolation of the delay) rather than rounded: with
    T_d ≈ 2.7 samples, rounding moves the impulses by up to 0.1 ms (≈ 0.6 rad of the mode) and
    costs the m = 4 shaper most of its vibration reduction.
    """
    k = shaper.times * fs
    h = np.zeros(int(math.floor(k[-1])) + 2)
    for a, kk in zip(shaper.amplitudes, k):
        i = int(math.floor(kk))
        f = kk - i
        h[i] += a * (1 - f)
        h[i + 1] += a * f
    return np.trim_zeros(h, "b")


@dataclass(frozen=True)
class Feedforward:
    """Hysteresis compensators (PI⁻¹ per axis) and the optional Y shaper, as identified."""

    inverse_y: H.PIParams
    inverse_z: H.PIParams
    shaper_y: np.ndarray | None = None   # FIR taps at the sample rate

    def voltages(self, y_ref: np.ndarray, z_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V_Y, V_Z for the references (Y_RV → shaper → Y_RH → PI⁻¹; Z_RV = Z_RH → PI⁻¹)."""
        y_rh = y_ref if self.shaper_y is None else np.convolve(y_ref, self.shaper_y)[: y_ref.size]
        return (H.simulate_pi(self.inverse_y, y_rh).output, H.simulate_pi(self.inverse_z, z_ref).output)

    def with_shaper(self, taps: np.ndarray | None) -> "Feedforward":
        return Feedforward(self.inverse_y, self.inverse_z, taps)


def _apply(bench, ff: Feedforward, y_ref, z_ref):
    vy, vz = ff.voltages(np.asarray(y_ref, float), np.asarray(z_ref, float))
    return bench.measure(vy, vz)


# ------------------------------------------------------------------------------------------
# step 1


def characterize_hysteresis(bench) -> StepResult:
    """0.05 Hz sines of 40 V and 20 V on V_Y (V_Z = 0), then on V_Z (Fig. 5).

    Each record lasts 1.75 periods; the loop is read on the last whole period.
    """
    out = StepResult()
    fs = bench.sample_rate
    for amp in (40.0, 20.0):
        t, v = C.sine(amp, F_SINE, 1.75 / F_SINE, fs)
        for axis in ("y", "z"):
            m = bench.measure(v, 0 * v) if axis == "y" else bench.measure(0 * v, v)
            sl = C.last_periods(t, F_SINE)
            u = (m.v_y if axis == "y" else m.v_z)[sl]
            direct, cross = (m.y, m.z) if axis == "y" else (m.z, m.y)
            out.data[f"raw_{axis}_{amp:g}"] = m
            if amp == 40.0:
                ratio = C.loop_ratio(u, direct[sl])
                paper = 17.0 if axis == "y" else 16.67
                A = axis.upper()
                out.add(f"V_{A}→{A} hysteresis h/H, 40 V, 0.05 Hz (Fig. 5-{'a' if axis == 'y' else 'd'})",
                        100 * ratio, paper, "%", kind="calibrated")
                out.add(f"V_{A}→{A} output peak-to-peak H, 40 V (Fig. 5)", np.ptp(direct[sl]),
                        42.0 if axis == "y" else 120.0, "µm", kind="calibrated")
                B = "Z" if axis == "y" else "Y"
                out.add(f"V_{A}→{B} coupling peak-to-peak, 40 V (Fig. 5-{'b' if axis == 'y' else 'c'})",
                        np.ptp(cross[sl]), None, "µm",
                        "the paper shows the curve without a number")
    return out


# ------------------------------------------------------------------------------------------
# step 2


def compensate_hysteresis(bench, s1: StepResult) -> StepResult:
    """Identify PI models (n = 15) on the 40 V records, invert them (eq 2–3), and apply sine
    references Y_RH (20 µm) and Z_RH (60 µm) through the inverses (Fig. 7–8)."""
    out = StepResult()
    fs = bench.sample_rate
    fits = {}
    for axis in ("y", "z"):
        m = s1.data[f"raw_{axis}_40"]
        u, y = (m.v_y, m.y) if axis == "y" else (m.v_z, m.z)
        # the record starts from the virgin state (zero memory), as fit_pi assumes
        fits[axis] = fit_pi(u, y, n=N_HYST, skip=int(0.25 / F_SINE * fs))
        A = axis.upper()
        out.add(f"PI model V_{A}→{A} fit RMS error (Fig. 7-{'a' if axis == 'y' else 'b'})",
                fits[axis].rms_pct, None, "% of range",
                "the paper shows the curves: Y fits worse (asymmetric loop), Z well")
    ff = Feedforward(fits["y"].model.inverse(), fits["z"].model.inverse())
    out.data["fits"] = fits
    out.data["ff"] = ff
    for axis, amp, paper in (("y", Y_RANGE, 8.75), ("z", Z_RANGE, 0.0)):
        t, r = C.sine(amp, F_SINE, 1.75 / F_SINE, fs)
        m = _apply(bench, ff, r, 0 * r) if axis == "y" else _apply(bench, ff, 0 * r, r)
        out.data[f"comp_{axis}"] = (t, r, m)
        sl = C.last_periods(t, F_SINE)
        direct, cross = (m.y, m.z) if axis == "y" else (m.z, m.y)
        A = axis.upper()
        raw = next(q.ours for q in s1.quantities if q.name.startswith(f"V_{A}→{A} hysteresis"))
        out.add(f"{A}_RH→{A} residual hysteresis with PI⁻¹ (Fig. 8-{'a' if axis == 'y' else 'd'})",
                100 * C.loop_ratio(r[sl], direct[sl]), paper, "%",
                f"from {raw:.1f} % without compensator")
        rawm = s1.data[f"raw_{axis}_40"]
        raw_cross = np.ptp((rawm.z if axis == "y" else rawm.y)[C.last_periods(rawm.time, F_SINE)])
        B = "Z" if axis == "y" else "Y"
        out.add(f"{A}_RH→{B} coupling peak-to-peak with PI⁻¹ (Fig. 8-{'b' if axis == 'y' else 'c'})",
                np.ptp(cross[sl]), None, "µm",
                f"{raw_cross:.2f} µm before; paper: "
                + ("unchanged" if axis == "y" else "slightly larger"))
    return out


# ------------------------------------------------------------------------------------------
# step 3


def _step_record(bench, ff: Feedforward, axis: str, height: float, duration: float, t0: float = 0.02):
    fs = bench.sample_rate
    t = np.arange(int(round(duration * fs)) + 1) / fs
    r = np.where(t >= t0, height, 0.0)
    m = _apply(bench, ff, r, 0 * r) if axis == "y" else _apply(bench, ff, 0 * r, r)
    return t, r, m


def harmonic_sweep(bench, ff: Feedforward, freqs, amplitude: float) -> np.ndarray:
    """|Y/Y_R| at each frequency (stepped sines on Y through ``ff``; 10 settling periods then
    at least 10 analysed)."""
    fs = bench.sample_rate
    mags = []
    for f in freqs:
        periods = max(10, int(round(0.04 * f)))
        dur = 0.08 + (10 + periods) / f
        t, r = C.sine(amplitude, f, dur, fs)
        m = _apply(bench, ff, r, 0 * r)
        mags.append(abs(C.lockin(t, m.y, f, periods)) / amplitude)
    return np.array(mags)


def compensate_vibration(bench, s2: StepResult, *, sweep_points: int = 28) -> StepResult:
    """Steps of Fig. 9, identification of eq 4 (Fig. 12), shaper of eq 5 (Fig. 13–14)."""
    out = StepResult()
    ff: Feedforward = s2.data["ff"]
    fs = bench.sample_rate
    t0 = 0.02
    ty, ry, my = _step_record(bench, ff, "y", Y_RANGE, 0.25, t0)
    tz, rz, mz = _step_record(bench, ff, "z", Z_RANGE, 0.25, t0)
    out.data["steps"] = {"y": (ty, ry, my), "z": (tz, rz, mz)}
    sy = C.read_step(ty, my.y, t0, Y_RANGE)
    sz = C.read_step(tz, mz.z, t0, Z_RANGE)
    out.add("Y_RH step 20 µm: overshoot (Fig. 9-a)", sy.overshoot, 77.0, "%", kind="calibrated")
    out.add("Y_RH step: ringing frequency (Fig. 9-a)", sy.oscillation, 5400.0, "rad/s",
            "plant mode set at 5900 rad/s, between Fig. 9's 5400 and eq 4's 6101", kind="calibrated")
    out.add("Z_RH step 60 µm: overshoot (Fig. 9-d)", sz.overshoot, 4.8, "%", kind="calibrated")
    sy2 = C.read_step(ty, my.y, t0, Y_RANGE, band=0.02)
    sz2 = C.read_step(tz, mz.z, t0, Z_RANGE, band=0.02)
    out.add("Y_RH step: 5 % settling time (§V-D: 40 ms)", 1e3 * sy.settling_time, 40.0, "ms",
            f"follows from the calibrated mode (ξ = 0.02); 2 % band: {1e3 * sy2.settling_time:.1f} ms; eq 4's own "
            "ω_n, ξ give 3/(ξω_n) = 25 ms (5 %), 33 ms (2 %): the paper's 40 ms is neither", kind="calibrated")
    out.add("Z_RH step: 5 % settling time (§V-D: > 100 ms)", 1e3 * sz.settling_time, None, "ms",
            f"paper: 'more than 100 ms'; 2 % band: {1e3 * sz2.settling_time:.1f} ms")
    # identification of eq 4 on the first 60 ms after the step
    win = (ty >= t0) & (ty <= t0 + 0.06)
    fit = fit_step_second_order(ty[win], my.y[win], step=Y_RANGE, t0=t0)
    out.data["fit2"] = fit
    out.add("Y_RH→Y identified static gain K (eq 4, Fig. 12)", fit.gain, 0.93, "",
            "not set: follows from the asymmetric hysteresis and the PI⁻¹ fit")
    out.add("Y_RH→Y identified ω_n (eq 4)", fit.omega_n, 6101.0, "rad/s",
            "the plant's mode (5900 rad/s) measured back by the eq 4 fit", kind="calibrated")
    out.add("Y_RH→Y identified ξ (eq 4)", fit.zeta, 0.02, "", "the plant's ξ = 0.02 measured back", kind="calibrated")
    out.add("Y_RH→Y second-order fit (Fig. 12)", fit.fit_percent, None, "%")
    # shapers m = 1 (none) ... 6
    over = {}
    records = {}
    for m_imp in range(1, 7):
        taps = None if m_imp == 1 else shaper_fir(binomial_shaper(fit.omega_n, fit.zeta, m_imp), fs)
        t, r, m = _step_record(bench, ff.with_shaper(taps), "y", Y_RANGE, 0.12, t0)
        over[m_imp] = C.read_step(t, m.y, t0, Y_RANGE)
        records[m_imp] = (t, r, m)
    shaper = binomial_shaper(fit.omega_n, fit.zeta, M_SHAPER)
    taps = shaper_fir(shaper, fs)
    out.data["shaper"] = shaper
    out.data["shaper_taps"] = taps
    out.data["ff"] = ff.with_shaper(taps)
    out.data["shaped_steps"] = records
    out.data["shaped_overshoot"] = {k: v.overshoot for k, v in over.items()}
    out.add("Y step without shaper: overshoot (Fig. 13)", over[1].overshoot, 72.22, "%",
            "the Fig. 9-a overshoot again (the plant matches 77 %)", kind="calibrated")
    out.add("Y step with the 4-impulse shaper: overshoot (Fig. 13)", over[4].overshoot, None, "%",
            "paper: 'highly reduced' (no number)")
    for k in (2, 3, 5, 6):
        out.add(f"Y step with the {k}-impulse shaper: overshoot (§III-B-2)", over[k].overshoot, None, "%",
                "paper: above 4 impulses the overshoot stops decreasing drastically")
    out.add("4-impulse shaper duration (m − 1)·T_d", 1e3 * shaper.duration, None, "ms")
    out.add("4-impulse shaper residual vibration at the identified mode", 100 * residual_vibration(
        shaper, fit.omega_n, fit.zeta), None, "%")
    # harmonic responses (Fig. 14), 5 µm amplitude
    freqs = np.geomspace(20.0, 2000.0, sweep_points)
    m0 = harmonic_sweep(bench, ff, freqs, 5.0)
    m4 = harmonic_sweep(bench, ff.with_shaper(taps), freqs, 5.0)
    out.data["harmonic"] = (freqs, m0, m4)
    out.add("Y harmonic response peak without shaper (Fig. 14)", 20 * np.log10(m0.max()), None, "dB",
            f"at {freqs[np.argmax(m0)]:.0f} Hz")
    out.add("Y harmonic response peak with the shaper (Fig. 14)", 20 * np.log10(m4.max()), None, "dB",
            "paper: the resonance peak is highly damped")
    return out


# ------------------------------------------------------------------------------------------
# step 4


def _armax_continuous(t, r, y, t0, window, orders, fs):
    """ARMAX (eq 16) on a step record from t0 − 5 ms over ``window`` s, then ZOH d2c.

    ``orders`` lists (na, nb, nc) to try, the paper's first; the first model whose poles all
    have a real logarithm (so that a continuous D(s) exists) and that is stable is kept.
    """
    from piezokit.errors import IdentificationError

    sel = (t >= t0 - 0.005) & (t <= t0 + window)
    u, yy = r[sel], y[sel] - np.mean(y[(t < t0) & (t >= t0 - 0.005)])
    last = None
    for na, nb, nc in orders:
        fitd = fit_armax(u, yy, na, nb, nc, nk=1, dt=1.0 / fs)
        try:
            sysc = C.d2c_zoh(fitd.to_tf())
        except IdentificationError as exc:
            last = exc
            continue
        g = control.tf(control.minreal(control.ss(sysc), verbose=False))
        if np.all(np.real(control.poles(g)) < 0):
            return fitd, g, (na, nb, nc)
    raise IdentificationError(f"no ARMAX order in {orders} gave a stable continuous model ({last})")


def decoupled_model(bench, s2: StepResult, s3: StepResult, *, creep_duration: float = 600.0) -> StepResult:
    """Characterize the compensated system (Fig. 15) and build the decoupled model."""
    out = StepResult()
    ff: Feedforward = s3.data["ff"]
    fs = bench.sample_rate
    t0 = 0.02
    # --- steps (Fig. 16)
    ty, ry, my = _step_record(bench, ff, "y", Y_RANGE, 0.3, t0)
    tz, rz, mz = _step_record(bench, ff, "z", Z_RANGE, 0.3, t0)
    out.data["steps"] = {"y": (ty, ry, my), "z": (tz, rz, mz)}
    sy = C.read_step(ty, my.y, t0, Y_RANGE)
    out.add("Y_RV step 20 µm: overshoot with the shaper (Fig. 16-a)", sy.overshoot, None, "%",
            "paper: vibration minimized")
    out.add("Y_RV step → Z final value (Fig. 16-b)", C.read_step(ty, my.z, t0, Y_RANGE).final, -0.4, "µm",
            "plant Y→Z gain set at −0.02 µm/µm", kind="calibrated")
    cz = C.read_step(tz, mz.y, t0, Z_RANGE)
    out.add("Z_RV step 60 µm → Y final value (Fig. 16-c)", cz.final, 4.0, "µm",
            "plant Z→Y coupling set for it (asymmetric)", kind="calibrated")
    out.add("Z_RV step → Y ringing frequency (Fig. 16-c 'very oscillating')", cz.oscillation, None, "rad/s")
    # --- static planes (Fig. 17)
    planes = {"y": [], "z": []}
    for axis, levels in (("y", (0.0, 30.0, 60.0)), ("z", (0.0, 10.0, 20.0))):
        amp = Y_RANGE if axis == "y" else Z_RANGE
        for lev in levels:
            t, r = C.sine(amp, F_SINE, 1.75 / F_SINE, fs)
            const = np.full_like(r, lev)
            m = _apply(bench, ff, r, const) if axis == "y" else _apply(bench, ff, const, r)
            sl = C.last_periods(t, F_SINE)
            planes[axis].append((lev, r[sl], m.y[sl], m.z[sl]))
    out.data["planes"] = planes
    qy = C.quadrilateral([(r, y) for _, r, y, _ in planes["y"]])
    qz = C.quadrilateral([(r, z) for _, r, _, z in planes["z"]])
    out.data["quad"] = {"y": qy, "z": qz}
    a_zy = C.linear_slope(planes["z"][0][1], planes["z"][0][2])
    a_yz = C.linear_slope(planes["y"][0][1], planes["y"][0][3])
    out.data["a_zy"] = a_zy
    out.add("∂Y/∂Z_RV = a_ZY, coupling gain (eq 7, Fig. 17-c)", a_zy, 0.2, "",
            "plant Z→Y coupling set for it", kind="calibrated")
    out.add("∂Z/∂Y_RV (eq 6, Fig. 17-b)", a_yz, 0.0, "", "plant Y→Z gain set at −0.02 µm/µm", kind="calibrated")
    out.add("Y_RV→Y residual hysteresis at Z_RV = 0 (Fig. 17-a)",
            100 * C.loop_ratio(planes["y"][0][1], planes["y"][0][2]), None, "%")
    out.add("α_Y nominal gain (eq 15, quadrilateral Fig. 19)", qy.alpha, 1.01, "")
    out.add("α_Y,min / α_Y,max (Fig. 19)", qy.alpha_min, None, "", f"α_max = {qy.alpha_max:.3f}")
    out.add("W_Ye uncertainty weight (eq 15)", qy.w_e, 0.2, "")
    out.add("α_Z nominal gain (eq 15)", qz.alpha, 0.99, "")
    out.add("W_Ze uncertainty weight (eq 15)", qz.w_e, 0.002, "",
            "same quadrilateral reading as for Y, over the three Fig. 17-d curves")
    # --- creep (Fig. 18)
    n = int(round(creep_duration * fs)) + 1
    t = np.arange(n) / fs
    step = np.where(t >= t0, 1.0, 0.0)
    mcy = _apply(bench, ff, Y_RANGE * step, 0 * step)
    mcz = _apply(bench, ff, 0 * step, Z_RANGE * step)
    dec = max(1, n // 6000)
    out.data["creep"] = {"t": t[::dec], "y_y": mcy.y[::dec], "y_z": mcy.z[::dec],
                         "z_y": mcz.y[::dec], "z_z": mcz.z[::dec]}
    creep_y = C.creep_drift(t, mcy.y, t0)
    creep_z = C.creep_drift(t, mcz.z, t0)
    creep_yz = C.creep_drift(t, mcy.z, t0)
    creep_zy = C.creep_drift(t, mcz.y, t0)
    out.add(f"Y creep, Y_RV = 20 µm, {creep_duration:g} s (Fig. 18-a)", creep_y, 4.0, "µm",
            "§IV-E quotes 6 µm for the same curve", kind="calibrated")
    out.add(f"Z creep, Z_RV = 60 µm, {creep_duration:g} s (Fig. 18-d)", creep_z, 15.0, "µm",
            "§IV-E quotes 13 µm for the same curve", kind="calibrated")
    out.add("Y_RV → Z coupling creep (Fig. 18-b)", creep_yz, 6.5, "µm", "§IV-E quotes 7.5 µm", kind="calibrated")
    out.add("Z_RV → Y coupling creep (Fig. 18-c)", creep_zy, -1.0, "µm", "paper: decreases from 6 to 5 µm", kind="calibrated")
    # --- D_YY, D_ZZ (eq 16): ARMAX on the steps, normalised by α so that G = α·D reproduces them
    fy_d, gy, oy = _armax_continuous(ty, ry, my.y, t0, 0.2, [(3, 3, 2), (3, 2, 2), (4, 4, 2), (2, 2, 1)], fs)
    fz_d, gz, oz = _armax_continuous(tz, rz, mz.z, t0, 0.2, [(4, 4, 2), (4, 3, 2), (3, 3, 2), (2, 2, 1)], fs)
    d_yy, d_zz = gy / qy.alpha, gz / qz.alpha
    out.data["D"] = {"y": d_yy, "z": d_zz}
    out.data["G"] = {"y": gy, "z": gz}
    out.data["armax"] = {"y": fy_d, "z": fz_d}
    out.add("D_YY ARMAX simulation fit (Fig. 21)", fy_d.fit_percent, None, "%",
            f"orders na, nb, nc = {oy}; paper: 3 poles, 2 zeros")
    out.add("D_ZZ ARMAX simulation fit (Fig. 21)", fz_d.fit_percent, None, "%",
            f"orders na, nb, nc = {oz}; paper: 4 poles, 4 zeros")
    out.add("D_YY static gain (eq 16)", float(control.dcgain(d_yy)), 0.852, "")
    out.add("D_ZZ static gain (eq 16)", float(control.dcgain(d_zz)), 0.973, "")
    # --- compliances (identified here with a force step; the paper takes them from [34])
    comp = {}
    for axis, fmax in (("y", F_MAX_Y), ("z", F_MAX_Z)):
        t = np.arange(int(0.3 * fs) + 1) / fs
        f = np.where(t >= t0, fmax / 2, 0.0)
        z0 = np.zeros_like(t)
        m = bench.measure(z0, z0, f_y=f if axis == "y" else None, f_z=f if axis == "z" else None)
        comp[axis] = C.read_step(t, m.y if axis == "y" else m.z, t0, fmax / 2).final / (fmax / 2)
    out.add("compliance c_Y from a 10 mN force step", comp["y"], 0.625, "µm/mN", "paper: from [34]", kind="calibrated")
    out.add("compliance c_Z from a 2.5 mN force step", comp["z"], 5.0, "µm/mN", "paper: from [34]", kind="calibrated")
    # --- maximal disturbances (eq 17–18): coupling + creep + force
    d_y = abs(cz.final) + abs(creep_y) + comp["y"] * F_MAX_Y
    d_z = comp["z"] * F_MAX_Z + abs(creep_z) + abs(creep_yz)
    out.data["d"] = {"y": d_y, "z": d_z}
    out.add("maximal disturbance d_Y (eq 17)", d_y, 22.5, "µm", "coupling + creep + c_Y·20 mN: a sum of calibrated terms", kind="calibrated")
    out.add("maximal disturbance d_Z (eq 18)", d_z, 45.5, "µm", "c_Z·5 mN + creep + coupling creep: a sum of calibrated terms",
            kind="calibrated")
    return out

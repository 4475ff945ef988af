"""Seed 002 §3 on the bench: scanning-mode identification and H∞ scanning control.

Every step sees only :class:`~piezokit.cases.stick_slip.plant.Bench` measurements:

1. :func:`identify_presliding` — PRBS around mid-range, ARMAX model at 25 kHz (§3.1.1, Fig 3),
   H1 frequency response and its peaks, input delay.
2. :func:`identify_hysteresis` — 50 Hz sines of 100 V and 50 V, MPI fit n = m = 16 (§3.1.2,
   Fig 5), multi-linear approximation a_m, a_M, a0, b0 (§3.1.3, Fig 6).
3. :func:`design_scanning` — nominal model G_nx = a0 · (unit-gain presliding model), input
   multiplicative uncertainty weight W_I from [a_m, a_M] and [0, T_r] (§3.2.3), eq 1 problem,
   H∞ synthesis, robust stability ‖W_I T‖∞ < 1, Tustin discretization at 25 kHz.
4. :func:`scanning_steps` — closed-loop steps of 1 µm and 500 nm on the bench (Fig 12).
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.linalg as sla
from scipy.signal import butter, find_peaks, lfilter

from piezokit import sim
from piezokit.cases.results import StepResult
from piezokit.errors import ParameterError
from piezokit.design import hinf_synthesis
from piezokit.design.discretize import discretize_design
from piezokit.design.plants import stick_slip_problem
from piezokit.design.robust import multiplicative_uncertainty_weight, robust_stability, uncertainty_coverage
from piezokit.design.weights import makeweight
from piezokit.hysteresis import simulate_mpi
from piezokit.ident.frequency import estimate_frf, fit_rational
from piezokit.ident.hysteresis import fit_mpi
from piezokit.ident.linear import prbs, select_armax

#: Paper values used as cross-checks only.
PAPER_RESONANCES_HZ = (2061.0, 3652.0, 6761.0)
V_MID = 50.0
#: ARMAX orders tried (na = nb; nc = 2): three lightly damped modes need na >= 6 and the
#: high-pass, the delay and the noise colour take more; chosen on a held-out 30 % of the record.
ARMAX_ORDERS = (6, 8, 10, 12)


def _ramp_to(v0: float, v1: float, n: int) -> np.ndarray:
    return v0 + (v1 - v0) * 0.5 * (1 - np.cos(np.pi * np.arange(n) / n))


def _d2c(tf_d: control.TransferFunction, dt: float) -> control.StateSpace:
    """Exact inverse of ZOH sampling (matrix logarithm) of a strictly proper discrete model."""
    sd = control.ss(tf_d)
    n = sd.nstates
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = sd.A
    m[:n, n:] = sd.B
    m[n, n] = 1.0
    lg = sla.logm(m) / dt
    if np.max(np.abs(lg.imag)) > 1e-6 * max(1.0, np.max(np.abs(lg.real))):
        raise ValueError("ZOH inverse has no real logarithm (a pole on the negative real axis)")
    lg = lg.real
    return control.ss(lg[:n, :n], lg[:n, n:], sd.C, sd.D)


def identify_presliding(bench, *, amplitude: float = 1.5, order: int = 14) -> StepResult:
    """PRBS identification of the linear presliding dynamics (§3.1.1, Fig 3).

    The piezo is brought smoothly to mid-range (50 V) and a PRBS of ±``amplitude`` V, one bit
    per 25 kHz sample, is applied around it (small enough not to slip: the contact must stay in
    presliding). ARMAX(na = nb, nc = 2) models for na in :data:`ARMAX_ORDERS` and input delays
    nk = 1, 2 are fitted by prediction-error minimization on the first 70 % of the record and
    scored by simulation fit on the last 30 % (:func:`~piezokit.ident.linear.select_armax`, the
    fewest parameters within 1 point of the best), then refitted on the whole record; the delay
    is the effective one (leading B coefficients ≈ 0 count). Resonances are read from its poles
    (ln z / T) and, independently, as the peaks of the H1 frequency-response estimate.
    """
    fs, dt = bench.sample_rate, bench.dt
    n_ramp, n_hold = 500, 250
    u = prbs(2**order - 1, order=order, amplitude=amplitude, seed=5)
    v = np.r_[_ramp_to(0.0, V_MID, n_ramp), np.full(n_hold, V_MID), V_MID + u]
    m = bench.measure(v)
    k = slice(n_ramp + n_hold, None)
    vi = m.voltage[k] - V_MID
    xi = m.position[k] - m.position[k].mean()
    xi = xi - np.polyval(np.polyfit(np.arange(xi.size), xi, 1), np.arange(xi.size))  # drift
    # ARMAX on high-passed records (2nd-order Butterworth at 300 Hz on both): the slow part of the
    # response is hysteresis and presliding drift, which a linear model cannot explain
    bh, ah = butter(2, 300.0 / (fs / 2), "high")
    vf, xf = lfilter(bh, ah, vi), lfilter(bh, ah, xi)
    selection = select_armax(vf, xf, [(n, n, 2) for n in ARMAX_ORDERS], nk=(1, 2), dt=dt, holdout=0.3)
    fit = selection.model
    nk = fit.effective_delay()
    res_armax = fit.resonances_hz()
    frf = estimate_frf(vi, xi, fs, nperseg=2048)
    mag_db = 20 * np.log10(np.abs(frf.response))
    band = (frf.frequency > 800) & (frf.frequency < 10e3)
    pk, _ = find_peaks(mag_db[band], prominence=3.0)
    res_frf = frf.frequency[band][pk]
    # continuous model for the H∞ design: rational fit of the H1 estimate with the identified
    # delay removed ((nk − 1/2) samples: transport plus the ZOH's half sample). The ARMAX model
    # itself has a real negative pole (noise), which has no exact ZOH inverse.
    tau = (nk - 0.5) * dt
    sel = (frf.frequency > 150.0) & (frf.frequency < 10e3)
    h = frf.response[sel] * np.exp(2j * np.pi * frf.frequency[sel] * tau)
    rat = fit_rational(frf.frequency[sel], h, 6, 4, weight=frf.coherence[sel])
    g_c = control.ss(rat.system)
    dc = float(np.real(control.evalfr(g_c, 0.0)))
    out = StepResult()
    for i, f0 in enumerate(PAPER_RESONANCES_HZ):
        near = res_armax[np.argmin(np.abs(res_armax - f0))] if res_armax.size else math.nan
        out.add(f"Fig 3b resonance {i + 1} (ARMAX poles)", near, f0, "Hz",
                "nearest identified pole pair; the bench's first mode is the LuGre bristle mode")
    ch = selection.chosen
    out.add("ARMAX simulation fit on the PRBS record", fit.fit_percent, None, "%",
            f"na = nb = {ch.na}, nc = {ch.nc}, nk = {ch.nk} chosen on a held-out 30 % "
            f"(validation fit {ch.validation_fit:.1f} %), records high-passed at 300 Hz")
    for i, f0 in enumerate(PAPER_RESONANCES_HZ):
        near = rat.resonances_hz[np.argmin(np.abs(rat.resonances_hz - f0))] if rat.resonances_hz.size else math.nan
        out.add(f"Fig 3b resonance {i + 1} (rational fit of the FRF)", near, f0, "Hz", "design model")
    out.add("identified input delay", nk * dt * 1e6, None, "µs", "ARMAX nk × 40 µs (transport + ZOH)")
    out.data.update(measurement=m, fit=fit, selection=selection, nk=nk, frf=frf, frf_peaks=res_frf,
                    resonances=res_armax, g_c=g_c, rational=rat, dc_gain=dc, slice=k, prbs=vi, response=xi)
    return out


def _branch_slopes(v: np.ndarray, y: np.ndarray, dv_min: float = 0.5) -> np.ndarray:
    dv = np.diff(v)
    ok = np.abs(dv) > dv_min * np.abs(dv).max() * 0.02
    return np.diff(y)[ok] / dv[ok]


def identify_hysteresis(bench) -> StepResult:
    """MPI model (n = m = 16) from 50 Hz sines of 100 V and 50 V, then the multi-linear
    approximation of the loop (§3.1.2–3.1.3, Fig 5–6).

    Readings: the sines are one-sided, v = A (1 − cos 2π·50 t)/2 (the piezo range is 0–100 V),
    three periods per amplitude, the whole 100 V record fitted, virgin curve included: the
    initial loading is what pins down the dead-zone (output) part of the MPI model — fitted on
    the closed loops alone, the dead-zone weights came out as a near-cancelling ±21 pair that
    matched the 100 V loop to 0.07 % but predicted the 50 V loop with a 126 % error; with the
    virgin curve the weights stay O(1) and the 50 V validation error is ~1.5 %. a_m and a_M are the smallest and largest local slopes dx/dv of the identified model
    along the 100 V major loop (just after a reversal / near the tip), a0 = (a_m + a_M)/2 the mean
    slope (the nominal gain of the multiplicative uncertainty), b0 the intercept of the line of
    slope a0 through the loop centre.
    """
    fs = bench.sample_rate
    n = int(round(fs / 50.0))
    t = np.arange(3 * n) / fs
    rec = {}
    for amp in (100.0, 50.0):
        v = amp * 0.5 * (1 - np.cos(2 * np.pi * 50.0 * t))
        rec[amp] = bench.measure(np.r_[np.zeros(50), v])
    u = np.concatenate([rec[a].voltage[50:] for a in (100.0, 50.0)])
    y = np.concatenate([rec[a].position[50:] - rec[a].position[0] for a in (100.0, 50.0)])
    # fit on the whole 100 V record from rest (virgin curve included, see the docstring),
    # decimated by 4 (125 points per 50 Hz period) to keep the fit fast; 50 V is the validation
    f100 = fit_mpi(rec[100.0].voltage[50::4], (rec[100.0].position[50:] - rec[100.0].position[0])[::4],
                   n=16, m=16, skip=0)
    mdl = f100.model
    vv = rec[100.0].voltage[50 + n:]
    yy = simulate_mpi(mdl, rec[100.0].voltage[50:]).output[n:] + f100.offset
    slopes = _branch_slopes(vv, yy)
    slopes = slopes[np.isfinite(slopes)]
    a_m, a_M = float(np.percentile(slopes, 1)), float(np.percentile(slopes, 99))
    a0 = 0.5 * (a_m + a_M)
    b0 = float(0.5 * (yy.max() + yy.min()) - a0 * 0.5 * (vv.max() + vv.min()))
    # 50 V loop predicted by the 100 V model (validation, Fig 5b)
    y50 = simulate_mpi(mdl, rec[50.0].voltage[50:]).output + f100.offset
    m50 = rec[50.0].position[50:] - rec[50.0].position[0]
    d50 = (y50[n:] - y50[n:].mean()) - (m50[n:] - m50[n:].mean())   # relative positions only
    err50 = float(np.sqrt(np.mean(d50**2)) / np.ptp(m50) * 100)
    out = StepResult()
    out.add("Fig 5a MPI fit RMS error, 100 V loop", f100.rms_pct, None, "% of range", "n = m = 16")
    out.add("Fig 5b MPI validation RMS error, 50 V loop", err50, None, "% of range",
            "model fitted on the 100 V loop")
    out.add("measured hysteresis h/H, 100 V", f100.hysteresis_pct, None, "%",
            "the paper quotes 10–15 % for PSS actuators in general (§1)")
    out.add("Fig 6 minimal slope a_m", a_m, None, "µm/V", "not printed")
    out.add("Fig 6 maximal slope a_M", a_M, None, "µm/V", "not printed")
    out.add("§3.1.3 mean slope a0", a0, 0.0253, "µm/V", "(a_m + a_M)/2 of the identified loop")
    out.data.update(records=rec, fit=f100, a_m=a_m, a_M=a_M, a0=a0, b0=b0, u=u, y=y, loop=(vv, yy),
                    model=mdl)
    return out


def scanning_weights(w_i):
    """Weights of eq 1 (the paper does not print them; chosen from its §3.2 specifications).

    W1: |S| below 0.001 at DC (static error ≪ 2 %), 0 dB crossing at 2π·250 rad/s (≈ 1 ms
    response, spec < 5 ms), |S| peak ≤ 2 at high frequency (no overshoot). W2 = 1/50 at low
    frequency (V per µm of error: a 2 µm error may use the 100 V range), rising from 6 kHz (×20 at
    high frequency) so that K rolls off before the structural modes. Wd: the input disturbance b0/a0 is slow
    (hysteresis offset): unit below 2π·10 rad/s, 0.01 above. Wt = W_I (the robust-stability
    constraint of eq 7 is put into the synthesis).
    """
    w1 = makeweight(1000.0, 2 * np.pi * 250.0, 0.5, name="W1")
    w2_c = 2 * np.pi * 6000.0
    w2 = control.ss(control.tf([1 / w2_c, 1 / 50.0], [1 / (20 * w2_c), 1.0]))
    wd = control.tf([0.01, 2 * np.pi * 10.0], [1.0, 2 * np.pi * 10.0])
    return w1, w2, control.ss(wd), control.ss(w_i)


def design_scanning(bench, ident: StepResult, hyst: StepResult) -> StepResult:
    """Nominal model, uncertainty weight, H∞ synthesis, robust stability, 25 kHz controller."""
    a_m, a_M, a0 = hyst.data["a_m"], hyst.data["a_M"], hyst.data["a0"]
    g_unit = ident.data["g_c"] * (1.0 / ident.data["dc_gain"])
    g_n = control.ss(g_unit * a0)
    t_r = ident.data["nk"] * bench.dt
    w_i, kbar = multiplicative_uncertainty_weight(a_m, a_M, t_r)
    cover = uncertainty_coverage(w_i, a_m, a_M, t_r)
    w1, w2, wd, wt = scanning_weights(w_i)
    prob = stick_slip_problem(g_n, w1, w2, wd, wt)
    des = hinf_synthesis(prob.P, 1, 1, time_limit=20.0)
    rs = robust_stability(g_n, des.K, w_i)
    kd, gamma_d, stable_d = discretize_design(des, bench.sample_rate)
    cl = control.feedback(g_n * des.K, 1)
    bw = float(control.bandwidth(cl)) / (2 * np.pi)
    out = StepResult()
    out.add("§3.2.3 uncertainty: relative gain spread r_k", (a_M - a_m) / (a_M + a_m), None, "",
            "(a_M − a_m)/(a_M + a_m)")
    out.add("§3.2.3 delay bound T_r", t_r * 1e6, None, "µs", "identified input delay")
    out.add("W_I coverage of the uncertainty set (≥ 1 covers)", cover, None, "", "")
    out.add("§3.2.3 γ_x of the H∞ design", des.gamma, 1.9024, "",
            "verified ‖F_l(P, K)‖∞; weights are ours (the paper does not print them)")
    out.add("controller order", des.order, None, "", "continuous, before Tustin at 25 kHz")
    out.add("25 kHz Tustin controller: sampled loop stable (1 = yes)", float(stable_d), None, "",
            "re-closed on the ZOH-sampled generalized plant")
    out.add("robust stability ‖W_I T‖∞ (< 1: robust)", rs.peak, None, "", "eq 7")
    out.add("nominal closed-loop bandwidth", bw, None, "Hz", "−3 dB of T")
    out.data.update(g_n=g_n, w_i=w_i, weights=(w1, w2, wd, wt), problem=prob, design=des, rs=rs, K_d=kd,
                    gamma_d=gamma_d, stable_d=stable_d, t_r=t_r, kbar=kbar, a_m=a_m, a_M=a_M, a0=a0)
    return out


def _response_time(t, x, t0, x0, x1, band=0.05):
    """Time from t0 until |x − x1| stays within band·|x1 − x0| (5 % response time)."""
    k = t >= t0
    tt, xx = t[k], x[k]
    outside = np.flatnonzero(np.abs(xx - x1) > band * abs(x1 - x0))
    if outside.size == 0:
        return 0.0
    if outside[-1] + 1 >= tt.size:
        return math.nan
    return float(tt[outside[-1] + 1] - t0)


def attach_scanning(w, K_d, ref_port, name="K"):
    """ε = x_r − x_s → K_d → piezo voltage (helper shared with the mixed controller)."""
    e = w.add(sim.Sum("+-", f"{name}_err"))
    k = w.add(sim.LTI(K_d, name, unit="V"))
    w.connect(ref_port, e.inputs[0])
    w.connect(w.sensor, e.inputs[1])
    w.connect(e.output, k.input)
    return k


def scanning_steps(bench, design: StepResult) -> StepResult:
    """Fig 12: closed-loop steps of 1 µm and 500 nm with the 25 kHz H∞ controller.

    The reference is brought smoothly to 0.6 µm (so that the piezo works around the middle of its
    range), then steps +1 µm at 40 ms and back, and +0.5 µm at 80 ms and back. Response time:
    5 % band; overshoot beyond the final value; static error: mean over the last 5 ms of each
    plateau.
    """
    kd = design.data["K_d"]
    base = 0.6
    tt = np.array([0.0, 0.02, 0.04, 0.04 + 1e-9, 0.06, 0.06 + 1e-9, 0.08, 0.08 + 1e-9, 0.10, 0.10 + 1e-9, 0.12])
    rr = np.array([0.0, base, base, base + 1.0, base + 1.0, base, base, base + 0.5, base + 0.5, base, base])

    def attach(w):
        r = w.add(sim.Source((tt, rr), "x_r", unit="um"))
        k = attach_scanning(w, kd, r.output)
        w.connect(k.output, w.actuator)
        w.probe(r.output, "x_r", "um")

    res = bench.run_loop(attach, 0.12)
    t, x = res.time, res["x"].ravel()
    out = StepResult()
    for amp, t0, paper_t, paper_os in ((1.0, 0.04, 1.2, 4.3), (0.5, 0.08, 0.8, 0.5)):
        x1 = base + amp
        k = (t >= t0) & (t < t0 + 0.02)
        tr = _response_time(t[k], x[k], t0, base, x1)
        os_ = max(0.0, (x[k].max() - x1) / amp * 100)
        k_end = (t >= t0 + 0.015) & (t < t0 + 0.02)
        se = abs(x[k_end].mean() - x1) / amp * 100
        lab = "1 µm" if amp == 1.0 else "500 nm"
        out.add(f"Fig 12 H∞ step {lab}: response time (5 %)", tr * 1e3, paper_t, "ms", "")
        out.add(f"Fig 12 H∞ step {lab}: overshoot", os_, paper_os, "%", "")
        out.add(f"Fig 12 H∞ step {lab}: static error", se, 1.2, "%", "paper: < 1.2 % for all axes")
    for key, lab in (("a0", "mean slope a0"), ("a_m", "minimal slope a_m"), ("a_M", "maximal slope a_M")):
        out.add(f"Fig 12 H∞ step on the linear model, {lab}: response time (5 %)",
                1e3 * model_response_time(design, bench, design.data[key]), None, "ms",
                "K_d on the ZOH-sampled nominal model scaled to this slope, with the identified delay; "
                "any step size (linear)")
    out.data.update(result=res, base=base)
    return out


def model_response_time(design: StepResult, bench, slope: float) -> float:
    """5 % response time (s) of K_d on the nominal model whose static gain is ``slope`` (µm/V)
    instead of a0: G_nx·slope/a0, ZOH-sampled at 25 kHz, behind the identified input delay.

    The bench's loop gain follows the local slope of the hysteresis loop (between a_m and a_M,
    Fig 6); this says how fast the same controller is on each linear approximation.

    Parameters
    ----------
    design : StepResult
        Output of :func:`design_scanning` (``g_n``, ``K_d``, ``t_r``, ``a0``).
    bench : Bench
        Supplies the sample period.
    slope : float
        µm/V, > 0.
    """
    if not (math.isfinite(slope) and slope > 0):
        raise ParameterError(f"slope: expected a positive slope in µm/V, got {slope}")
    d = design.data
    dt = bench.dt
    nk = int(round(d["t_r"] / dt))
    g = control.sample_system(control.ss(d["g_n"]) * (slope / d["a0"]), dt, "zoh")
    delay = control.tf([1.0], [1.0] + [0.0] * nk, dt)
    T = control.feedback(g * delay * d["K_d"], 1)
    t = np.arange(int(round(0.05 / dt))) * dt
    y = np.asarray(control.step_response(T, t).outputs).ravel()
    return _response_time(t, y, 0.0, 0.0, float(y[-1]))

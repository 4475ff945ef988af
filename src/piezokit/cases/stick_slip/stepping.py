"""Seed 002 §4: f/u proportional stepping control (Fig 19–20).

The sawtooth generator has three inputs: amplitude u (0–5 V), frequency f (up to 20 kHz) and
direction d; its output is amplified ×20 onto the piezo. The f/u law (ref. [29] of the paper) on
the measured error e = x_r − x_s, evaluated at the 25 kHz board rate:

.. math:: u = \\min(K_u |e|, 5\\,V), \\quad f = \\min(K_f |e|, 20\\,kHz), \\quad d = \\mathrm{sign}(e)

is a static map built from engine blocks: |e| = Switch(e > 0; e, −e), then gains and
saturations; d = Switch(e > 0; +1, −1). The generator clips amplitude and frequency itself.

The paper sets K_u, K_f "by trial and error" on a 1 mm reference; :func:`tune_gains` does the
same on the bench as a search: a log-spaced coarse grid over a box derived from the law and the
bench limits (:func:`gain_ranges`), then a bounded Nelder-Mead refinement; it keeps the feasible
trial (final error < 50 nm, overshoot < 5 %) of smallest final error and raises
:class:`~piezokit.errors.SynthesisError` when no trial is feasible. The gains are then kept for
every reference.

Criterion (our reading of "a good compromise between the positioning precision and the vibration
damping", §4.2.2): both are constraints (final error < 50 nm, overshoot < 5 %), precision the
objective. The other reading — damping the objective (least overshoot among the precise trials)
— was run (seed 002, 48 trials): it picks K_u = 2.14 V/µm, K_f = 2.2·10⁵ Hz/µm, lowers the
1 mm overshoot only from 11.4 to 10.7 µm, leaves the 100 / 50 µm response times at 7.7 / 6.8 ms
(5 µm: 2.5 ms), and costs the precision the paper also reports: final errors of the short steps
95–135 nm, stepping-only resolution 52 nm RMS (> 2 × the paper's 25 nm) and a 126 nm switch
transient. It is not kept.

What the law cannot do on this bench (measured, :func:`coasting`): at full speed the slider
coasts ≈ 8 µm after the drive stops, so gains precise enough to keep stepping at 50 nm errors
(K_u ≳ 2 V/µm: below it the sawtooth is too small to slip; K_f ≳ 10⁵ Hz/µm) start slowing
only ≈ 2 µm before the target and overshoot every step ≥ 10 µm by ≈ 10 µm; gains that slow down
early enough not to overshoot leave ≥ 0.4 µm of final error. The 100 µm and 50 µm response
times include the way back from that overshoot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from piezokit import sim
from piezokit.cases.results import StepResult
from piezokit.cases.stick_slip.procedure import _response_time
from piezokit.errors import ParameterError, SynthesisError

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


#: Tuning criterion on the 1 mm step (§4.2.2, "a good compromise between the positioning precision
#: and the vibration damping"): max |error| over the last 3 ms (µm) and overshoot (share of the step).
FINAL_ERROR_LIMIT = 0.05
OVERSHOOT_LIMIT = 0.05
TUNING_STEP = 1000.0


@dataclass(frozen=True)
class GainTrial:
    """One closed-loop 1 mm trial of the gain search.

    Attributes
    ----------
    ku : float
        Amplitude gain, V/µm.
    kf : float
        Frequency gain, Hz/µm.
    response_time : float
        5 % response time, s (nan: never settled).
    overshoot : float
        Overshoot beyond the reference, µm.
    final_error : float
        Max |x_s − x_r| over the last 3 ms, µm.
    stage : str
        "coarse" (log grid) or "refine" (Nelder-Mead).
    """

    ku: float
    kf: float
    response_time: float
    overshoot: float
    final_error: float
    stage: str

    @property
    def feasible(self) -> bool:
        """Settled, overshoot < 5 % of the step and final error < 50 nm."""
        return (math.isfinite(self.response_time) and self.overshoot < OVERSHOOT_LIMIT * TUNING_STEP
                and self.final_error < FINAL_ERROR_LIMIT)

    @property
    def cost(self) -> float:
        """Final error (µm) plus penalties for overshoot beyond 5 % and for not settling."""
        pen = 10.0 * max(0.0, self.overshoot / TUNING_STEP - OVERSHOOT_LIMIT)
        return self.final_error + pen + (0.0 if math.isfinite(self.response_time) else 10.0)


@dataclass(frozen=True)
class GainTuning:
    """Result of :func:`tune_gains`.

    Attributes
    ----------
    ku, kf : float
        Chosen gains (V/µm, Hz/µm): the feasible trial of smallest final error.
    ku_range, kf_range : (float, float)
        Search box (see :func:`gain_ranges`).
    trials : tuple of GainTrial
        Every trial, in the order run.
    """

    ku: float
    kf: float
    ku_range: tuple
    kf_range: tuple
    trials: tuple

    @property
    def best(self) -> GainTrial:
        """The chosen trial."""
        return next(q for q in self.trials if q.ku == self.ku and q.kf == self.kf)


def gain_ranges(bench, a0: float) -> tuple[tuple, tuple]:
    """Search box of (K_u, K_f) from the paper's f/u law and the bench limits.

    * K_u: one sawtooth period moves the piezo tip by about a0 · G_amp · K_u |e| (a0 the mean
      slope of Fig 6, G_amp = 20 the amplifier), so K_u* = 1 / (G_amp a0) makes one step equal
      the error (dead-beat per period). The box is one decade either side of K_u*.
    * K_f: the frequency saturates at f_max = 20 kHz for |e| > f_max / K_f. That error ranges
      from the encoder resolution (K_f = f_max / 5 nm: f is saturated for every measurable
      error, a larger K_f changes nothing) to a tenth of the 1 mm tuning step (K_f = f_max /
      100 µm: below it the stage would not run at full speed over most of the travel).

    Parameters
    ----------
    bench : Bench
        Supplies the amplifier gain, the generator's maximum frequency and the encoder resolution.
    a0 : float
        Mean slope of the identified hysteresis loop, µm/V (> 0).

    Returns
    -------
    ku_range, kf_range : (float, float)
        V/µm and Hz/µm.

    Raises
    ------
    ParameterError
        If ``a0`` is not a positive finite number.
    """
    a0 = float(a0)
    if not (math.isfinite(a0) and a0 > 0):
        raise ParameterError(f"a0: expected a positive mean slope in µm/V, got {a0}")
    ku0 = 1.0 / (bench.amplifier_gain * a0)
    f_max = bench.sawtooth_max_frequency
    return (ku0 / 10.0, ku0 * 10.0), (f_max / (0.1 * TUNING_STEP), f_max / bench.resolution)


def tune_gains(bench, a0: float, *, coarse: int = 5, max_refine: int = 24) -> GainTuning:
    """Gains on the 1 mm reference (§4.2.2: the paper tunes "by trial and error" on 1 mm, then
    keeps the gains for every reference): a search over :func:`gain_ranges`.

    1. Coarse: ``coarse`` × ``coarse`` log-spaced (K_u, K_f) over the box.
    2. Refine: Nelder-Mead in (log K_u, log K_f) within the box, from the coarse trial of lowest
       :attr:`GainTrial.cost`, at most ``max_refine`` more trials. Deterministic (no random
       source: the bench is deterministic).

    The chosen gains are the feasible trial (:attr:`GainTrial.feasible`) of smallest final
    error, ties broken by the response time (see the module text for this reading of §4.2.2).

    Parameters
    ----------
    bench : Bench
        The axis to run the 1 mm trials on.
    a0 : float
        Mean slope of Fig 6, µm/V (sets the K_u box).
    coarse : int
        Grid points per gain of the coarse stage.
    max_refine : int
        Most trials of the Nelder-Mead stage (0: coarse only).

    Returns
    -------
    GainTuning

    Raises
    ------
    SynthesisError
        If no trial meets the criterion (final error < 50 nm, overshoot < 5 %, settled).
    """
    ku_range, kf_range = gain_ranges(bench, a0)
    lo = np.log10([ku_range[0], kf_range[0]])
    hi = np.log10([ku_range[1], kf_range[1]])
    trials: list[GainTrial] = []
    cache: dict = {}

    def trial(p, stage):
        p = np.clip(p, lo, hi)
        key = tuple(np.round(p, 6))
        if key not in cache:
            ku, kf = 10.0 ** p
            tr, over, final = _score(step_run(bench, TUNING_STEP, ku, kf), TUNING_STEP)
            cache[key] = GainTrial(float(ku), float(kf), tr, over, final, stage)
            trials.append(cache[key])
        return cache[key].cost

    for lku in np.linspace(lo[0], hi[0], coarse):
        for lkf in np.linspace(lo[1], hi[1], coarse):
            trial(np.array([lku, lkf]), "coarse")
    start = min(trials, key=lambda q: (q.cost, _rt(q)))
    x0 = np.log10([start.ku, start.kf])
    step = (hi - lo) / (2 * (coarse - 1))
    sign = np.where(x0 + step <= hi, 1.0, -1.0)   # initial simplex inside the box
    simplex = np.array([x0, x0 + [sign[0] * step[0], 0.0], x0 + [0.0, sign[1] * step[1]]])
    if max_refine > 0:
        so.minimize(lambda p: trial(p, "refine"), x0, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                    options={"initial_simplex": simplex, "maxfev": max_refine, "xatol": 0.02, "fatol": 0.005})
    good = [q for q in trials if q.feasible]
    if not good:
        b = min(trials, key=lambda q: q.cost)
        raise SynthesisError(
            f"tune_gains: no (K_u, K_f) in [{ku_range[0]:.3g}, {ku_range[1]:.3g}] V/µm × [{kf_range[0]:.3g}, "
            f"{kf_range[1]:.3g}] Hz/µm meets final error < {FINAL_ERROR_LIMIT * 1e3:g} nm with overshoot "
            f"< {OVERSHOOT_LIMIT:.0%} on 1 mm after {len(trials)} trials (best {b.final_error * 1e3:.0f} nm "
            f"at K_u = {b.ku:.3g}, K_f = {b.kf:.3g})")
    best = min(good, key=lambda q: (q.final_error, _rt(q)))
    return GainTuning(best.ku, best.kf, ku_range, kf_range, tuple(trials))


def _rt(q: GainTrial) -> float:
    return q.response_time if math.isfinite(q.response_time) else math.inf


def full_speed(bench, duration: float = 0.012) -> float:
    """Open-loop stepping velocity (µm/s) at the generator's limits (5 V, 20 kHz, forward),
    fitted over the second half of ``duration``: the fastest any f/u gains can move the axis.

    Parameters
    ----------
    bench : Bench
        The axis.
    duration : float
        Run length, s.
    """
    def attach(w):
        a, c = w.add, w.connect
        saw = a(sim.Sawtooth("full_saw", ramp=bench.sawtooth_ramp, max_amplitude=bench.sawtooth_max_amplitude,
                             max_frequency=bench.sawtooth_max_frequency))
        for k, val in enumerate((bench.sawtooth_max_amplitude, bench.sawtooth_max_frequency, 1.0)):
            src = a(sim.Source(val, f"full_in{k}"))
            c(src.output, saw.inputs[k])
        amp = a(sim.Gain(bench.amplifier_gain, "full_amp", unit="V"))
        c(saw.output, amp.input)
        c(amp.output, w.actuator)

    res = bench.run_loop(attach, duration)
    t, x = res.time, res["x"].ravel()
    k = t > duration / 2
    return float(np.polyfit(t[k], x[k], 1)[0])


def coasting(bench, t_stop: float = 0.006, duration: float = 0.012) -> float:
    """How far the axis moves after a full-speed drive stops (µm), open loop.

    The generator runs at its limits (5 V, 20 kHz, forward) until ``t_stop``; then its frequency
    input drops to 0, which freezes the phase: the piezo voltage holds, the tip stands still,
    and what the encoder still shows is the slider coasting on. It is the least overshoot of
    any stepping law that drives at full speed until it reaches the target, and the distance
    before the target at which such a law must stop driving.

    Parameters
    ----------
    bench : Bench
        The axis.
    t_stop : float
        s, when the drive stops (> 0).
    duration : float
        s, run length (> ``t_stop``).

    Raises
    ------
    ParameterError
        If the times are not 0 < ``t_stop`` < ``duration``.
    """
    if not (0.0 < t_stop < duration):
        raise ParameterError(f"t_stop: expected 0 < t_stop < duration = {duration}, got {t_stop}")
    f_max = bench.sawtooth_max_frequency
    tt = np.array([0.0, t_stop, t_stop + 1e-9, duration + 1.0])

    def attach(w):
        a, c = w.add, w.connect
        saw = a(sim.Sawtooth("coast_saw", ramp=bench.sawtooth_ramp, max_amplitude=bench.sawtooth_max_amplitude,
                             max_frequency=f_max))
        inputs = (bench.sawtooth_max_amplitude, (tt, np.array([f_max, f_max, 0.0, 0.0])), 1.0)
        for k, val in enumerate(inputs):
            src = a(sim.Source(val, f"coast_in{k}"))
            c(src.output, saw.inputs[k])
        amp = a(sim.Gain(bench.amplifier_gain, "coast_amp", unit="V"))
        c(saw.output, amp.input)
        c(amp.output, w.actuator)

    res = bench.run_loop(attach, duration)
    t, x = res.time, res["x"].ravel()
    return float(np.mean(x[t > duration - 1e-3]) - np.interp(t_stop, t, x))


def stepping_experiments(bench, a0: float) -> StepResult:
    """Gains searched on 1 mm (:func:`tune_gains`), then steps of 1 mm, 100 µm, 50 µm and 5 µm
    (Fig 20).

    Parameters
    ----------
    bench : Bench
        The axis.
    a0 : float
        Mean slope of Fig 6, µm/V, which sets the K_u range.
    """
    tuning = tune_gains(bench, a0)
    ku, kf = tuning.ku, tuning.kf
    v_max = full_speed(bench)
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
        out.add(f"Fig 20 f/u step {lab}: overshoot", over, None, "µm",
                "the slider coasts on after the last slips; beyond 5 % of the step it sets the response time")
        t, x = res.time, res["x"].ravel()
        inside = np.flatnonzero((t >= 1e-3) & (np.abs(x - step) <= 0.05 * step))
        first = float(t[inside[0]] - 1e-3) if inside.size else math.nan
        out.add(f"Fig 20 f/u step {lab}: first entry into the 5 % band", first * 1e3, None, "ms",
                "the travel alone; response time − this = the way back from the overshoot")
    out.add("f/u amplitude gain K_u (by trial on 1 mm)", ku, None, "V/µm",
            f"search over [{tuning.ku_range[0]:.3g}, {tuning.ku_range[1]:.3g}]; not printed in the paper")
    out.add("f/u frequency gain K_f (by trial on 1 mm)", kf, None, "Hz/µm",
            f"search over [{tuning.kf_range[0]:.3g}, {tuning.kf_range[1]:.3g}]; not printed in the paper")
    out.add("f/u gain search: trials meeting the 1 mm criterion", sum(q.feasible for q in tuning.trials), None, "",
            f"of {len(tuning.trials)}; final error < 50 nm and overshoot < 5 % (see the report's search table)")
    out.add("open-loop stepping speed at 5 V, 20 kHz", v_max * 1e-3, None, "mm/s",
            "the generator's limit; 0.95 mm / this speed bounds the 1 mm response time from below")
    out.add("1 mm response-time bound from the stepping speed", 0.95 / (v_max * 1e-3) * 1e3, 26.9, "ms",
            "0.95 mm / full speed: no gains can do better on this bench")
    coast = coasting(bench)
    out.add("open-loop coasting after a full-speed drive stops", coast, None, "µm",
            "the slider runs on after the tip stops: more than the 5 % band of the 100 µm (5 µm) and 50 µm steps")
    precise = [q for q in tuning.trials if q.final_error < FINAL_ERROR_LIMIT]
    damped = [q for q in tuning.trials if q.overshoot < 0.05 * 100.0]
    out.add("f/u gain search: least 1 mm overshoot of the trials within 50 nm", min(q.overshoot for q in precise),
            None, "µm", f"the chosen gains keep the full 5 V amplitude until "
            f"{bench.sawtooth_max_amplitude / ku:.1f} µm from the target (5 V / K_u), then the slider coasts")
    out.add("f/u gain search: least final error of the trials overshooting < 5 µm",
            1e3 * min((q.final_error for q in damped), default=math.nan), None, "nm",
            "gains that slow down early enough not to overshoot the 100 µm band stall short of the target")
    out.data.update(ku=ku, kf=kf, tuning=tuning, trials=tuning.trials, runs=runs, full_speed=v_max, coasting=coast)
    return out

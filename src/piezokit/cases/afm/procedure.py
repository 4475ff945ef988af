"""Seed 004's procedure, run on a :class:`~piezokit.cases.afm.plant.Bench` as if it were the AFM.

Steps (the paper's sections):

1. :func:`identify` — §4.1: a 5 Hz, 150 V p-p sine (step I) and eq 9 (4 + 23 + 35 Hz, 50 V
   each; steps II-III), 60 000 samples of 50 µs each; §3.1/§4 preprocessing (median filter,
   the first 20 000 samples abandoned from the cost, the following 40 000 scored, the output
   centred on them; the model runs from the start of the record, see :func:`preprocess`); the
   three-step LM of eq 6-8 (n = 10, m = 5, cubic G); model verification on a third record
   (Fig. 5).
2. :func:`track` — §4.2: eq 10 (7/13/19 Hz), eq 11 (21/26/33 Hz) and the 23/34/45 Hz sum
   beyond the identification band (Figs. 6-8), under open loop, PID, the direct-inverse
   feedforward (PIINV) and PIINV + PID.
3. :func:`image` — §4.3: the CLV spiral (num_curves = 400, r_max = 160 k, v = 50 000 k) over
   the stripe grating with the four strategies of Fig. 9; images on the reference coordinates.

Readings (also in the report):

* Units. Table 1's model maps the sensor's displacement (µm) to volts: with it, ±75 V spans
  ±1.26 µm, and k_factor = 2.36/160 · 75/15 µm/V says the sensor moves 2.36 µm at 160 V while
  the sample (on the calibration block) moves 75/15 times as much. The identification works
  in sensor µm; trajectories (eq 10-11, the spiral) and tracking errors are in µm at the
  sample (×5). Eq 10-11's "3.3" are µm at the sample: 9.9 µm peak = 1.98 µm at the sensor ≈
  134 V, inside the ±160 V range (3.3 µm at the sensor would need ~5 times the range).
* Open loop = the voltage proportional to the desired displacement, u = r / k_factor (the
  paper: r_max is "voltage when under open-loop control").
* PID: P_G = 0.15, I_G = 0.2, D_G = 0 act on the error in µm at the sample and output volts,
  discrete at the 50 µs sample period with the integral gain per sample,
  u_I[k] = u_I[k-1] + I_G e[k] (K_i = I_G / T_s = 4000 V/(µm·s)). Read as volts per volt the
  loop would cross over near 700 Hz, on top of the tube's resonance; this reading crosses over
  near 50 Hz, which fits "some parts improved, occasionally worse, twist distortion".
* Thresholds r_i = (i-1)·max|y|/n (the printed r_i = (i-1)/max|y| is not homogeneous).
* PIINV + PID: u = PIINV(r_sensor) + PID(r - lever·x) (Fig. 3: the two outputs add).
* "Tracking error mostly less than 2 µm": read as the 95th percentile of |e| over the
  tracking window.

Beyond the paper: :func:`tune_integral_gain` picks the PID's I_G for the spiral on the bench
(the paper's I_G leaves the loop within a factor 2 of instability on the virtual tube).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from piezokit import sim
from piezokit.errors import SynthesisError
from piezokit.hysteresis import error_metrics, hysteresis_ratio, simulate_rdpi
from piezokit.ident.hyst_rdpi import fit_rdpi_inverse
from piezokit.ident.preprocess import median_filter
from piezokit.scan import Grid, Spiral, compare_images, reconstruct

#: Samples per record, abandoned at the start and kept (seed 004 §4).
N_RECORD, N_DISCARD, N_KEEP = 60_000, 20_000, 40_000
#: Median filter width (samples); the paper does not give it.
MEDIAN_WIDTH = 5
#: k_factor of §4.3: µm at the sample per volt.
K_FACTOR = 2.36 / 160 * 75 / 15
#: PID gains of §4.3 (see the module docstring for the units read).
P_G, I_G, D_G = 0.15, 0.2, 0.0

#: Tracking signals of §4.2: (label, frequencies in Hz), 3.3 µm each at the sample.
TRACKING = (("eq10", (7.0, 13.0, 19.0)), ("eq11", (21.0, 26.0, 33.0)), ("beyond", (23.0, 34.0, 45.0)))
TRACK_AMPLITUDE = 3.3
STRATEGIES = ("open_loop", "pid", "piinv", "piinv_pid")
LABELS = {"open_loop": "open loop", "pid": "PID", "piinv": "PIINV", "piinv_pid": "PIINV + PID"}


@dataclass
class Identification:
    """Step 1 output: the records (preprocessed), the fit and its verification."""

    records: dict
    fit: object
    verification: dict
    quantities: list = field(default_factory=list)


def preprocess(x) -> np.ndarray:
    """§3.1 and §4 on one sensor record: median filter, centred on the kept window.

    Returns the whole filtered record (N_RECORD samples) shifted so that samples
    N_DISCARD .. N_DISCARD + N_KEEP are symmetric around zero ("aligned to be symmetric around
    zero"). The fit scores only those samples (``skip = N_DISCARD``) but runs the model over
    the whole record, so the play memory at the first kept sample is set by the history, as
    the scanner's is. (Until issue 11 the fit started the model from zero memory at the first
    kept sample: on data made exactly with Table 1 that alone put c2 and g2/g1² 60-70 % off,
    see :mod:`piezokit.cases.afm.identifiability`.)
    """
    xf = median_filter(x, MEDIAN_WIDTH)
    k = xf[N_DISCARD:N_DISCARD + N_KEEP]
    return xf - 0.5 * (k.max() + k.min())


def identify(bench, *, refine: bool = True) -> Identification:
    """§4.1 on the X axis: records, preprocessing, eq 6-8, verification (Fig. 5)."""
    dt = bench.dt
    t = np.arange(N_RECORD) * dt
    u1 = 75.0 * np.sin(2 * np.pi * 5 * t)                                    # 150 V p-p, 5 Hz
    u2 = 50 * np.sin(8 * np.pi * t) + 50 * np.sin(46 * np.pi * t) + 50 * np.sin(70 * np.pi * t)  # eq 9
    u3 = 40 * np.sin(2 * np.pi * 10 * t) + 40 * np.sin(2 * np.pi * 17 * t) + 40 * np.sin(2 * np.pi * 29 * t)
    raw = {k: bench.measure(u) for k, u in (("step1", u1), ("step2", u2), ("verify", u3))}
    full = {k: (m.u_x, preprocess(m.x)) for k, m in raw.items()}
    keep = slice(N_DISCARD, N_DISCARD + N_KEEP)
    rec = {k: (u[keep].copy(), y[keep].copy()) for k, (u, y) in full.items()}
    (a1, y1), (_, y2), (a3, y3) = rec["step1"], rec["step2"], rec["verify"]
    # refine=True runs the paper's steps I-III first (info["step_rms"]["III"] is the plain
    # three-step result, the model kept when info["chosen"] == "III"), then the restarts.
    fit = fit_rdpi_inverse(full["step1"][0], full["step1"][1], dt, full["step2"][0], full["step2"][1], dt,
                           n=10, m=5, q=3, skip=N_DISCARD, refine=refine)
    best = fit
    # the model runs over the whole verification record, so its play memory is set by the
    # history like the scanner's; compared on the kept window
    u_hat = simulate_rdpi(best.model, full["verify"][1], dt).output[keep]
    rms_pct, max_pct = error_metrics(a3, u_hat)
    verification = {"u": a3, "y": y3, "u_hat": u_hat, "rms_pct": rms_pct, "max_pct": max_pct,
                    "rms_v": float(np.sqrt(np.mean((u_hat - a3) ** 2)))}
    records = {"raw": raw, "pre": rec,
               "h_ratio_5hz": hysteresis_ratio(a1, y1), "ptp_5hz": float(np.ptp(y1)),
               "ptp_eq9": float(np.ptp(y2)),
               "noise_rms": float(np.std(raw["step1"].x - median_filter(raw["step1"].x, 31)))}
    return Identification(records, fit, verification)


def feedforward_model(ident: Identification):
    """The PIINV used by the controllers."""
    return ident.fit.model


def _pid_system(dt: float, gains=(P_G, I_G, D_G)) -> control.StateSpace:
    """C(z) = P + I z/(z-1) (+ D (z-1)/z), V per µm at the sample, period dt; ``gains`` = (P, I, D)."""
    p, i, dg = (float(v) for v in gains)
    pi = control.tf([p + i, -p], [1.0, -1.0], dt)
    d = control.tf([dg, -dg], [1.0, 0.0], dt)
    return control.ss(pi + d if dg else pi)


def _attach(strategy: str, model, ref_sample: np.ndarray, lever: float, dt: float, gains=(P_G, I_G, D_G)):
    """Controller for ``strategy`` on the [x, y] reference ``ref_sample`` (µm at the sample,
    one row per 50 µs step); ``gains`` = the PID's (P, I, D)."""

    def attach(w):
        ref = w.add(sim.Source(ref_sample, "ref", width=2, unit="um"))
        mix = []
        for i, ax in enumerate("xy"):
            total = w.add(sim.Sum("++", f"u_{ax}", unit="V"))
            mix.append(total)
            if strategy in ("piinv", "piinv_pid"):
                to_sensor = w.add(sim.Gain(1.0 / lever, f"rs_{ax}", unit="um"))
                ff = w.add(sim.Hysteresis(model, f"piinv_{ax}", unit="V"))
                w.connect(ref.output[i], to_sensor.input)
                w.connect(to_sensor.output, ff.input)
                w.connect(ff.output, total.inputs[0])
            elif strategy in ("open_loop", "pid"):
                lin = w.add(sim.Gain(1.0 / K_FACTOR, f"ol_{ax}", unit="V"))
                w.connect(ref.output[i], lin.input)
                w.connect(lin.output, total.inputs[0])
            if strategy in ("pid", "piinv_pid"):
                meas = w.add(sim.Gain(lever, f"ms_{ax}", unit="um"))
                err = w.add(sim.Sum("+-", f"e_{ax}", unit="um"))
                pid = w.add(sim.LTI(_pid_system(dt, gains), f"pid_{ax}", unit="V"))
                w.connect(w.sensor[i], meas.input)
                w.connect(ref.output[i], err.inputs[0])
                w.connect(meas.output, err.inputs[1])
                w.connect(err.output, pid.input)
                w.connect(pid.output, total.inputs[1])
            else:
                zero = w.add(sim.Source(0.0, f"z_{ax}", unit="V"))
                w.connect(zero.output, total.inputs[1])
            w.connect(total.output, w.actuator[i])
        w.probe(ref.output, "ref", "um")

    return attach


@dataclass
class Tracking:
    """One tracking run: time, desired and actual x (µm at the sample), error statistics."""

    time: np.ndarray
    desired: np.ndarray
    actual: np.ndarray
    rms: float
    p95: float
    max: float

    @property
    def error(self) -> np.ndarray:
        return self.actual - self.desired


def track(bench, ident: Identification) -> dict:
    """§4.2 on the X axis: each tracking signal under each strategy (Figs. 6-8).

    The reference is applied from t = 0 (the scanner at rest); errors are evaluated on the
    window the paper uses for its records, samples 20 000 .. 60 000 (1 s to 3 s), on the
    median-filtered sensor (µm at the sample).
    """
    dt = bench.dt
    model = feedforward_model(ident)
    t = np.arange(N_RECORD) * dt
    out = {}
    for label, freqs in TRACKING:
        r = TRACK_AMPLITUDE * sum(np.sin(2 * np.pi * f * t) for f in freqs)
        ref = np.column_stack([r, np.zeros_like(r)])
        for s in STRATEGIES:
            res = bench.run_loop(_attach(s, model, ref, bench.lever, dt), (N_RECORD - 1) * dt)
            keep = slice(N_DISCARD, N_DISCARD + N_KEEP)
            x = bench.lever * median_filter(res["X"][:N_RECORD], MEDIAN_WIDTH)
            e = (x - r)[keep]
            out[(label, s)] = Tracking(t[keep], r[keep], x[keep], float(np.sqrt(np.mean(e**2))),
                                       float(np.percentile(np.abs(e), 95)), float(np.abs(e).max()))
    return out


@dataclass
class Imaging:
    """§4.3: the spiral, and per strategy the scan image and its comparison with the grating.

    ``tracking_rms``, ``band_rms`` (per :data:`BANDS`) and ``mean_error`` ((x, y)) are the
    x-y position errors measured by the sensors, µm at the sample.
    """

    spiral: Spiral
    images: dict
    comparisons: dict
    tracking_rms: dict
    truth: object
    truth_period: float
    band_rms: dict = field(default_factory=dict)
    mean_error: dict = field(default_factory=dict)


#: Radius bands of the spiral (µm at the sample) for :attr:`Imaging.band_rms`: the CLV spiral's
#: angular rate is v / (2π r), so r < 2 µm is above ~290 Hz and r > 8 µm below ~73 Hz.
BANDS = {"inner": (0.0, 2.0), "outer": (8.0, np.inf)}


def image(bench, ident: Identification, *, pixels: int = 200, strategies=STRATEGIES,
          gains=(P_G, I_G, D_G)) -> Imaging:
    """Spiral scan of the stripe grating under the four strategies of Fig. 9.

    The image is assembled on the *reference* coordinates (where the AFM believes the tip is),
    from the topography channel; it is compared with the grating's datasheet surface on the
    disc the spiral covers (cells without samples are filled, cells outside the disc are
    compared too, so a distorted scan is penalised everywhere). ``strategies`` and the PID
    ``gains`` (P, I, D) default to the paper's.
    """
    dt = bench.dt
    model = feedforward_model(ident)
    spiral = Spiral.seed004()
    steps = int(np.ceil(spiral.duration / dt)) + 1
    t = np.arange(steps) * dt
    xr, yr = spiral.reference(t)
    ref = np.column_stack([xr, yr]) * 1e6                        # µm at the sample
    r = spiral.radius / np.sqrt(2.0)                              # square inside the disc
    grid = Grid.from_bounds((-r, r, -r, r), pixels)
    images, comps, trk, bands, means = {}, {}, {}, {}, {}
    for s in strategies:
        res = bench.run_loop(_attach(s, model, ref, bench.lever, dt, gains), (steps - 1) * dt)
        z = res["Z"][:steps]
        img = reconstruct(xr, yr, z, grid, fill="nearest")
        images[s] = img
        comps[s] = compare_images(img, bench.sample, level="plane")
        ex = bench.lever * res["X"][:steps] - ref[:, 0]
        ey = bench.lever * res["Y"][:steps] - ref[:, 1]
        trk[s] = float(np.sqrt(np.mean(ex**2 + ey**2)))
        rad = np.hypot(ref[:, 0], ref[:, 1])
        bands[s] = {b: float(np.sqrt(np.mean((ex**2 + ey**2)[(rad >= lo) & (rad < hi)])))
                    for b, (lo, hi) in BANDS.items()}
        means[s] = (float(ex.mean()), float(ey.mean()))
    truth = reconstruct(xr, yr, bench.sample.height(xr, yr), grid, fill="nearest")
    return Imaging(spiral, images, comps, trk, truth, bench.sample.period * 1e6, bands, means)


def spiral_reference(dt: float) -> np.ndarray:
    """The §4.3 spiral as an [x, y] reference, µm at the sample, one row per sample of ``dt``."""
    spiral = Spiral.seed004()
    t = np.arange(int(np.ceil(spiral.duration / dt)) + 1) * dt
    xr, yr = spiral.reference(t)
    return np.column_stack([xr, yr]) * 1e6


#: Integral gains tried by :func:`tune_integral_gain` (V/µm per sample): the paper's I_G = 0.2
#: halved seven times (0.2 ... 0.0016).
I_CANDIDATES = tuple(I_G / 2**k for k in range(8))


@dataclass(frozen=True)
class GainSearch:
    """Result of :func:`tune_integral_gain`.

    Attributes
    ----------
    candidates : tuple of (float, float)
        (I_G, measured x-y RMS spiral error at the sample, µm) per candidate, P_G and D_G the paper's.
    baseline_rms : float
        The same error with PIINV alone (µm).
    best : float
        The I_G with the lowest measured error.
    best_rms : float
        Its error (µm), below ``baseline_rms`` (else :func:`tune_integral_gain` raises).
    """

    candidates: tuple
    baseline_rms: float
    best: float
    best_rms: float


def spiral_rms(bench, strategy: str, model, ref: np.ndarray, gains) -> float:
    """One run of ``ref`` under ``strategy`` with PID ``gains``; x-y RMS error from the sensors (µm at the sample)."""
    n = ref.shape[0]
    res = bench.run_loop(_attach(strategy, model, ref, bench.lever, bench.dt, gains), (n - 1) * bench.dt)
    ex = bench.lever * res["X"][:n] - ref[:, 0]
    ey = bench.lever * res["Y"][:n] - ref[:, 1]
    return float(np.sqrt(np.mean(ex**2 + ey**2)))


def tune_integral_gain(bench, ident: Identification, candidates=I_CANDIDATES) -> GainSearch:
    """Not in seed 004: the PID's integral gain of PIINV + PID chosen on the bench, by experiment.

    Each candidate I_G (P_G = 0.15, D_G = 0 as printed) runs the §4.3 spiral once; the score is
    the x-y RMS error *measured by the capacitive sensors* (no knowledge of the grating or of
    the plant). The identified model has no linear dynamics (the paper identifies none), so a
    model-based tuning cannot see the tube's resonance that limits the gain: on the bench the
    loop with I_G = 0.2 is within a factor of about 1.6 of instability, and its sensitivity
    peak amplifies the feedforward's error at the spiral's inner turns (hundreds of Hz).

    Raises
    ------
    SynthesisError
        When no candidate beats PIINV alone on the measured error.
    """
    ref = spiral_reference(bench.dt)
    model = feedforward_model(ident)
    base = spiral_rms(bench, "piinv", model, ref, (P_G, I_G, D_G))
    cands = tuple((float(i), spiral_rms(bench, "piinv_pid", model, ref, (P_G, i, D_G))) for i in candidates)
    finite = [c for c in cands if np.isfinite(c[1])]
    best = min(finite, key=lambda c: c[1]) if finite else (float("nan"), float("inf"))
    if not best[1] < base:
        raise SynthesisError(f"PID integral gain: none of {len(cands)} candidates beats PIINV alone on the "
                             f"spiral (best {best[1]:.3f} µm vs {base:.3f} µm)")
    return GainSearch(cands, base, best[0], best[1])

"""Calibration of the one sensor-noise level of seed 000 from case I.

§V prints n = 10 mV/√Hz, which the paper's own numbers exclude: at 2 % of the 0.5 V set-point
per √Hz, any z loop of ≥ 10 Hz bandwidth passes ≥ 30 pA of current SD, against the printed
≈ 7 pA of case I. The paper's case-I SD is nearly the same on the three trajectories
(7.18 / 6.82 / 6.92 pA), so it is set by the noise, not by the scan. We therefore take the
noise *shape* as printed (eq 14: n white, added to the sensor output, here white up to the
Nyquist frequency 1/(2 dt) of the simulation) and calibrate its one level on case I of the
raster (7.18 pA, Table 2) by bisection; the other six cases (II, III on every trajectory) and
the spiral and Lissajous case I are then predictions.

The level depends on the simulation step (the variance of sampled white noise is
ASD²/(2 dt)): the calibrated value belongs to dt = 1 µs, the scenarios' step.
"""

from __future__ import annotations

import dataclasses as dc
import math
from dataclasses import dataclass

from piezokit import _validate as V
from piezokit.errors import ParameterError

#: What the noise is calibrated on: (trajectory, case, paper SD in pA), Table 2.
TARGET = ("raster", "I", 7.18)


@dataclass(frozen=True)
class NoiseCalibration:
    """Result of :func:`calibrate_noise`.

    Attributes
    ----------
    noise_asd : float
        Calibrated one-sided ASD of n (V/√Hz).
    sd_pA : float
        Case-I current SD at that level (pA), over the calibration run.
    target_sd_pA : float
        The paper's SD aimed at (pA).
    iterations : int
        Bisection steps taken.
    trajectory : str
        Case-I trajectory used.
    duration : float
        Scan time of each calibration run (s).
    seed : int
        Noise seed of the calibration runs.
    """

    noise_asd: float
    sd_pA: float
    target_sd_pA: float
    iterations: int
    trajectory: str
    duration: float
    seed: int


def case_one_sd(noise_asd: float, *, trajectory: str = "raster", duration: float = 0.2,
                seed: int = 0) -> float:
    """Current SD of the case-I scenario ``stm-<trajectory>-siso-nocoupling`` at a noise level.

    Parameters
    ----------
    noise_asd : float
        One-sided ASD of the sensor noise n (V/√Hz).
    trajectory : {"raster", "spiral", "lissajous"}
        Case-I scenario.
    duration : float
        Scan time (s).
    seed : int
        Noise seed.

    Returns
    -------
    float
        SD of the tunneling current over the scan (eq 28, pA).
    """
    from piezokit import scenarios
    from piezokit.cases.stm import scenario as S

    V.nonnegative("noise_asd", noise_asd)
    V.positive("duration", duration)
    if trajectory not in S.TRAJECTORIES:
        raise ParameterError(f"trajectory: expected one of {', '.join(S.TRAJECTORIES)}, got {trajectory!r}")
    _, sc = scenarios.load(f"stm-{trajectory}-siso-nocoupling")
    sc = dc.replace(sc, plant=dc.replace(sc.plant, noise_asd=float(noise_asd)),
                    sim=dc.replace(sc.sim, seed=int(seed)))
    return float(S.simulate(sc, duration=duration).metrics["sd_z_pA"])


def calibrate_noise(target_sd_pA: float = TARGET[2], *, trajectory: str = TARGET[0],
                    duration: float = 0.2, seed: int = 0, lower: float = 1e-8, upper: float = 1e-4,
                    rtol: float = 0.005, max_iter: int = 40) -> NoiseCalibration:
    """Bisect the noise ASD (in log scale) until the case-I current SD equals ``target_sd_pA``.

    The SD grows monotonically with the level (surface residual and noise add in quadrature),
    so bisection on [``lower``, ``upper``] converges; each step runs the case-I scenario for
    ``duration`` s with the same noise ``seed``.

    Parameters
    ----------
    target_sd_pA : float
        The paper's case-I SD (pA; Table 2 raster: 7.18).
    trajectory : {"raster", "spiral", "lissajous"}
        Case-I scenario to calibrate on.
    duration : float
        Scan time of each run (s).
    seed : int
        Noise seed.
    lower, upper : float
        Bracket of the level (V/√Hz).
    rtol : float
        Stop when |SD/target − 1| ≤ rtol.
    max_iter : int
        Bisection steps allowed.

    Returns
    -------
    NoiseCalibration

    Raises
    ------
    ParameterError
        When the bracket does not contain the target or the bisection does not converge.
    """
    V.positive("target_sd_pA", target_sd_pA)
    V.positive("lower", lower)
    V.positive("rtol", rtol)
    V.integer("max_iter", max_iter, minimum=1)
    if not upper > lower:
        raise ParameterError(f"upper: expected a level above lower={lower:g} V/√Hz, got {upper!r}")
    kw = {"trajectory": trajectory, "duration": duration, "seed": seed}
    s_lo, s_hi = case_one_sd(lower, **kw), case_one_sd(upper, **kw)
    if not s_lo <= target_sd_pA <= s_hi:
        raise ParameterError(f"target_sd_pA: {target_sd_pA:g} pA is outside the SDs of the bracket "
                             f"[{s_lo:.3g}, {s_hi:.3g}] pA; widen lower/upper")
    lo, hi = math.log(lower), math.log(upper)
    for it in range(1, max_iter + 1):
        mid = 0.5 * (lo + hi)
        s = case_one_sd(math.exp(mid), **kw)
        if abs(s / target_sd_pA - 1.0) <= rtol:
            return NoiseCalibration(math.exp(mid), s, float(target_sd_pA), it, trajectory,
                                    float(duration), int(seed))
        if s < target_sd_pA:
            lo = mid
        else:
            hi = mid
    raise ParameterError(f"max_iter: the bisection did not reach rtol={rtol:g} in {max_iter} steps")

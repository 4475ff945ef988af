"""At which sample rate and loop delay the seed-000 H∞ controllers stay stable.

The paper designs and simulates continuous controllers and prints no sample rate; its only
hardware (a host computer with a PXIe-6361 I/O module) served the hysteresis identification.
A user who deploys the designs needs two figures, both measured here on the design's own
generalized plants (eq 24 for the MIMO loop, the per-axis problems for SISO):

* the **sampled loop** (:func:`sampled_loop`): the controller discretized (Tustin or ZOH) at
  f_s, the generalized plant sampled by ZOH (a DAC holding the command), optionally
  ``delay_steps`` whole samples of computation delay on the controls, closed and checked by
  :func:`piezokit.design.verify.check_loop` (stable iff every eigenvalue is inside the unit
  circle). With no delay this is :func:`piezokit.design.verify.check_sampled`'s loop.
  :func:`sampled_stability` scans :data:`RATES` and reports the lowest grid rate from which
  every faster grid rate is stable.
* the **delay margin** of the continuous loop (:func:`delay_margin`): the smallest delay τ,
  the same on every control, u(t − τ), that destabilizes u = K e on the physical plant,
  found by bisection on the loop with an order-``order`` Padé approximant of e^{−sτ} on each
  control (the SISO margin agrees with :func:`piezokit.design.robust.loop_margins`'s exact
  phase-margin/crossover value, a test checks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.discretize import discretize
from piezokit.design.verify import LoopCheck, check_loop
from piezokit.errors import ParameterError

#: Rates of the discrete-time synthesis variant, Hz.
DIGITAL_RATES = (25e3, 100e3, 1e6)
#: Sample rates scanned, Hz.
RATES = (25e3, 50e3, 100e3, 200e3, 300e3, 500e3, 700e3, 1e6, 1.5e6, 2e6, 3e6, 5e6, 7e6, 10e6,
         20e6, 50e6)


def unit_delays(width: int, steps: int, dt: float) -> control.StateSpace:
    """``steps`` samples of delay on each of ``width`` channels (a discrete shift register)."""
    V.integer("width", width, minimum=1)
    V.integer("steps", steps, minimum=1)
    n = width * steps
    a = np.zeros((n, n))
    a[width:, :-width] = np.eye(n - width)
    b = np.zeros((n, width))
    b[:width] = np.eye(width)
    c = np.zeros((width, n))
    c[:, -width:] = np.eye(width)
    return _ss.make_ss(a, b, c, np.zeros((width, width)), dt)


def sampled_loop(P, K, nmeas: int, ncon: int, sample_rate: float, method: str = "tustin",
                 delay_steps: int = 0) -> LoopCheck:
    """The generalized loop with ``K`` run at ``sample_rate``.

    Parameters
    ----------
    P : control.StateSpace
        Continuous generalized plant (controls last among the inputs, measurements last
        among the outputs).
    K : control.StateSpace
        Continuous controller.
    nmeas, ncon : int
        Number of measurements and controls.
    sample_rate : float
        f_s, Hz.
    method : {"tustin", "zoh"}
        Discretization of K; P is always sampled by ZOH.
    delay_steps : int
        Whole samples of computation delay on the controls (0: the command of sample k
        is applied at sample k, as :func:`~piezokit.design.verify.check_sampled` assumes).

    Returns
    -------
    LoopCheck
        ``stability_measure`` is the spectral radius of the sampled closed loop.
    """
    fs = V.positive("sample_rate", sample_rate)
    V.integer("delay_steps", delay_steps, minimum=0)
    kd = discretize(K, fs, method)
    if delay_steps:
        kd = control.series(kd, unit_delays(ncon, delay_steps, 1.0 / fs))
    return check_loop(discretize(P, fs, "zoh"), kd, nmeas, ncon)


@dataclass(frozen=True)
class SampledStability:
    """Sampled-loop stability of one design over :data:`RATES`.

    Attributes
    ----------
    design : str
        Name of the design ("SISO z", "MIMO", ...).
    method : str
        Discretization of the controller.
    delay_steps : int
        Samples of computation delay.
    rates : tuple of float
        Sample rates scanned, Hz.
    radius : tuple of float
        Spectral radius of the sampled closed loop at each rate.
    stable : tuple of bool
        Verdict of :func:`~piezokit.design.verify.check_loop` at each rate.
    """

    design: str
    method: str
    delay_steps: int
    rates: tuple
    radius: tuple
    stable: tuple

    @property
    def lowest_stable_rate(self) -> float:
        """Lowest scanned rate from which every faster scanned rate is stable, Hz (inf when
        the fastest is not)."""
        low = math.inf
        for f, ok in zip(reversed(self.rates), reversed(self.stable)):
            if not ok:
                break
            low = f
        return low


def sampled_stability(name: str, P, K, nmeas: int, ncon: int, method: str = "tustin",
                      delay_steps: int = 0, rates=RATES) -> SampledStability:
    """:func:`sampled_loop` at every rate of ``rates`` (Hz)."""
    checks = [sampled_loop(P, K, nmeas, ncon, f, method, delay_steps) for f in rates]
    return SampledStability(name, method, int(delay_steps), tuple(float(f) for f in rates),
                            tuple(c.stability_measure for c in checks), tuple(c.stable for c in checks))


def _delayed_loop_abscissa(G, K, tau: float, order: int) -> float:
    p = G.ninputs
    if tau > 0:
        num, den = control.pade(tau, order)
        d = control.ss(control.tf(num, den))
        dd = d
        for _ in range(p - 1):
            dd = control.append(dd, d)
        G = control.series(dd, G)
    cl = control.feedback(control.series(K, G), np.eye(G.noutputs) if G.noutputs > 1 else 1)
    return _ss.spectral_abscissa(np.asarray(cl.A, dtype=float))


def delay_margin(G, K, *, tau_max: float = 20e-6, order: int = 10, rtol: float = 1e-4) -> float:
    """Smallest delay on every control that destabilizes the continuous loop u = K(r − G u).

    Parameters
    ----------
    G : LTI
        Physical plant, controls → measurements (continuous).
    K : LTI
        Continuous controller, errors → controls.
    tau_max : float
        Upper end of the bisection, s; inf is returned when the loop is still stable there.
    order : int
        Order of the Padé approximant of each delay.
    rtol : float
        Relative width of the final bracket.

    Returns
    -------
    float
        The delay margin, s.
    """
    V.positive("tau_max", tau_max)
    V.integer("order", order, minimum=1)
    G, K = control.ss(G), control.ss(K)
    if _ss.timebase(G) or _ss.timebase(K):
        raise ParameterError("G, K: expected continuous-time systems")
    if _delayed_loop_abscissa(G, K, 0.0, order) >= 0:
        raise ParameterError("K: the loop is unstable without delay")
    if _delayed_loop_abscissa(G, K, tau_max, order) < 0:
        return math.inf
    lo, hi = 0.0, tau_max
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if _delayed_loop_abscissa(G, K, mid, order) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def stm_sampling(ds, *, rates=RATES) -> dict:
    """The seed-000 figures of ``piezokit reproduce stm``: sampled-loop stability of the SISO x,
    SISO z and MIMO designs of ``ds`` (:class:`~piezokit.cases.stm.designs.StmDesigns`), Tustin
    and ZOH, with 0 and 1 sample of computation delay, the continuous delay margins, and the
    discrete-time synthesis variant.

    Returns
    -------
    dict
        ``sampled``: list of :class:`SampledStability`; ``delay_margin_s``: {design: s};
        ``digital``: the SISO z and MIMO problems synthesized in discrete time at
        :data:`DIGITAL_RATES` with one sample of computation delay (:func:`digital_design`):
        verified γ, stability, order, largest controller pole modulus.
    """
    from piezokit.cases.stm.designs import loop_plant
    from piezokit.design.plants import stm_mimo_problem, stm_siso_problem

    probs = {"SISO x": (stm_siso_problem("x", frequency_unit=ds.frequency_unit), ds.siso["x"]),
             "SISO z": (stm_siso_problem("z", frequency_unit=ds.frequency_unit), ds.siso["z"]),
             "MIMO": (stm_mimo_problem(frequency_unit=ds.frequency_unit, coupling=ds.coupling), ds.mimo)}
    sampled = [sampled_stability(name, pb.P, d.K, pb.nmeas, pb.ncon, method, n, rates)
               for name, (pb, d) in probs.items() for method in ("tustin", "zoh") for n in (0, 1)]
    plants = {"SISO x": probs["SISO x"][0].plant, "SISO z": probs["SISO z"][0].plant,
              "MIMO": loop_plant(ds.coupling, ds.frequency_unit)}
    margins = {name: delay_margin(plants[name], probs[name][1].K, tau_max=1e-3) for name in probs}
    digital = []
    for name in ("SISO z", "MIMO"):
        for fs in DIGITAL_RATES:
            dd = digital_design(probs[name][0], fs, 1)
            kd = np.asarray(control.ss(dd.design.K).A, dtype=float)
            digital.append({"design": name, "sample_rate": fs, "delay_steps": 1, "gamma": dd.design.gamma,
                            "stable": bool(dd.design.stable), "order": dd.design.order,
                            "controller_radius": float(np.max(np.abs(np.linalg.eigvals(kd)))) if kd.size else 0.0})
    return {"sampled": sampled, "delay_margin_s": margins, "digital": digital}


def delayed_controls(Pd, ncon: int, delay_steps: int) -> control.StateSpace:
    """The discrete generalized plant ``Pd`` with ``delay_steps`` samples of delay on its last
    ``ncon`` inputs (the controls): what a controller computed in one sample period sees."""
    V.integer("delay_steps", delay_steps, minimum=0)
    if not delay_steps:
        return Pd
    dt = _ss.timebase(Pd)
    if not dt:
        raise ParameterError("Pd: expected a discrete-time plant")
    nw = Pd.ninputs - ncon
    pre = control.append(_ss.make_ss(np.zeros((0, 0)), np.zeros((0, nw)), np.zeros((nw, 0)), np.eye(nw), dt),
                         unit_delays(ncon, delay_steps, dt))
    return control.series(pre, Pd)


@dataclass(frozen=True)
class DigitalDesign:
    """An H∞ controller synthesized in discrete time at ``sample_rate`` with the paper's weights.

    Attributes
    ----------
    design : HinfDesign
        The synthesis on the ZOH-sampled generalized plant with the computation delay.
    controller : control.StateSpace
        What runs on the target: K_d followed by ``delay_steps`` samples of delay (discrete,
        dt = 1/sample_rate), u = controller(e).
    sample_rate : float
        Hz.
    delay_steps : int
        Samples of computation delay designed for and implemented.
    """

    design: object
    controller: control.StateSpace
    sample_rate: float
    delay_steps: int


def digital_design(problem, sample_rate: float, delay_steps: int = 1) -> DigitalDesign:
    """Synthesize ``problem`` (an :class:`~piezokit.design.plants.HinfProblem`, continuous) in
    discrete time: its generalized plant with the printed weights sampled by ZOH at
    ``sample_rate``, ``delay_steps`` samples of computation delay on the controls, then the
    verified, regularized synthesis of :func:`piezokit.cases.stm.designs._synth` (one BLAS
    thread). A variant of the paper's continuous design for a digital implementation; its γ
    says how far the printed weights are from what that rate allows."""
    from piezokit.cases.stm.designs import _synth
    from piezokit.design.plants import HinfProblem

    fs = V.positive("sample_rate", sample_rate)
    pd = delayed_controls(discretize(problem.P, fs, "zoh"), problem.ncon, delay_steps)
    d = _synth(HinfProblem(pd, problem.nmeas, problem.ncon, f"{problem.description} at {fs:g} Hz, "
                           f"{delay_steps} sample(s) of delay", problem.weights))
    k = control.ss(d.K)
    if delay_steps:
        k = control.series(k, unit_delays(problem.ncon, delay_steps, 1.0 / fs))
    return DigitalDesign(d, k, fs, int(delay_steps))

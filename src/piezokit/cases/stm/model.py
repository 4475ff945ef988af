"""The full nonlinear 3-axis STM of seed 000 (Ahmad et al., IEEE Access 2021, eq 1–15).

Loop simulated by :mod:`piezokit.sim` (SI units: m, A, V, s)::

    v_r ─►(+)─► K ─► u_b ─► FF comp (eq 16/17) ─► u ─► amp (eq 1, 9) ─► Bouc-Wen (eq 2, x/y)
           ▲(−)                                                          │
           │           ┌──────────── couplings C_xy, C_yx, C_zx, C_zy (eq 5–8) ◄┤
           │           ▼                                                  ▼
        v_x, v_y ◄─ sensors (eq 4) ◄─ z_xp + z_xy            piezo (eq 3, 10) ─► z_xp, z_yp, z_zp
        v_z = x_18 + n ◄─ current sensor (eq 14) ◄─ i_t = i_0 e^{-k d} (eq 12) ◄─ d (eq 11)

* Table 1 frequencies are read as **Hz** (ω = 2π·value): "4 kHz", "630 Hz" are printed with
  those units, and the rad/s reading would put the x/y piezo resonance at 100 Hz, below the
  10 Hz raster's fifth harmonic; ``frequency_unit="rad/s"`` is kept for comparison.
* Cross-couplings (eq 5–8): the text calls them "the commonly used high-pass filter" with
  ω_cc "the scanning speed", but the printed output equation ``z = G ω x + G u`` gives
  G (s + 2ω)/(s + ω), a lead-lag with DC gain 2 G_cc. ``coupling="high_pass"`` (default)
  uses G s/(s + ω) (:func:`piezokit.dynamics.high_pass`), ``"eq5"`` the literal printed form
  (:func:`piezokit.dynamics.coupling_eq5`, also what the eq 15 rows x_5, x_10, x_18 expand),
  ``"none"`` removes them (case I).
* Eq 11 ``d = d_0 + z_S + z_zx + z_zy − z_zp``: a positive z piezo displacement moves the tip
  towards the sample (this is also the sign of the x_16 term of the eq 15 x_18 row, so eq 11
  and eq 15 agree); z_S is counted positive *away* from the tip, the paper's sign.
* Eq 12 exactly: i_t = i_0 e^{−k d} for 0 ≤ d ≤ 1 nm, 0 beyond (``Tunneling`` block); i_0 is
  not printed; we fix the operating gap d_p (0.5 nm, inside the 0.1–1 nm tunneling region
  of §I) and i_0 = i_p e^{k d_p}, so that i_t(d_p) = i_p = 0.5 nA. The exponential is
  shift-invariant: d_p changes nothing but the distance to the 1 nm cut-off.
* Eq 16–17 feedforward ``u = (x_h + u_b)/G_h``: x_h is the Bouc-Wen state driven by the piezo
  voltage, i.e. the amplifier output v = G_v u. Taken literally (u, the amplifier *input*, on
  the left) the compensator cancels the hysteresis only for a unit-gain amplifier; with
  G_v = 15 it adds 14 x_h. The physically consistent reading (``compensator="amplifier"``,
  default) writes eq 16 at the amplifier output: v_c = (x̂_h + G_v u_b)/G_h, u = v_c/G_v, x̂_h
  the compensator's own Bouc-Wen model driven by v_c (:class:`BoucWenCompensator`), so that
  v_p = G_v u_b up to the amplifier lag — the "hysteresis compensated" plant the designs use.
  ``"literal"`` feeds the plant's own x_h = G_h v − v_p into u = (x_h + u_b)/G_h;
  ``"none"`` drives the amplifier with u_b directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.design import weights as W
from piezokit.design.plants import StmParams
from piezokit.errors import ParameterError
from piezokit.hysteresis.bouc_wen import BoucWenCompensator, BoucWenParams

COUPLINGS = ("high_pass", "eq5", "none")
COMPENSATORS = ("amplifier", "literal", "none")


@dataclass(frozen=True)
class StmModel:
    """Physical settings of the simulated STM (Table 1 lives in :class:`StmParams`).

    Attributes
    ----------
    table1 : StmParams
        Table 1 as printed (units as in :class:`piezokit.design.plants.StmParams`).
    frequency_unit : str
        ``"Hz"`` or ``"rad/s"``: how Table 1 bandwidths are read.
    coupling : str
        ``"high_pass"``, ``"eq5"`` or ``"none"`` (see module docstring).
    compensator : str
        ``"amplifier"``, ``"literal"`` or ``"none"`` (eq 16–17 reading).
    hysteresis : BoucWenParams
        Bouc-Wen set of §IV-B (Γ 0.7091, Φ 2.0476, Ψ 0.1949, G_h 1.143).
    gap : float
        Operating tip–sample distance d_p (m), where i_t = i_p.
    d_max : float
        Distance beyond which no current flows (m; eq 12: 1 nm).
    noise_asd : float
        One-sided ASD of the current-sensor output noise n (V/√Hz; §V prints 10 mV/√Hz, see
        ``docs/cases/stm.md`` for why the scenarios read it as 10 µV/√Hz).
    noise_bandwidth : float
        Corner (Hz) of a first-order low-pass shaping n; 0 keeps it white up to the Nyquist
        frequency 1/(2 dt) of the simulation (eq 14 literally, n added after the sensor).
    """

    table1: StmParams = StmParams()
    frequency_unit: str = "Hz"
    coupling: str = "high_pass"
    compensator: str = "amplifier"
    hysteresis: BoucWenParams = BoucWenParams(gamma=0.7091, phi=2.0476, psi=0.1949, gain=1.143)
    gap: float = 0.5e-9
    d_max: float = 1e-9
    noise_asd: float = 10e-3
    noise_bandwidth: float = 0.0

    def __post_init__(self) -> None:
        if self.frequency_unit not in ("Hz", "rad/s"):
            raise ParameterError(f"frequency_unit: expected 'Hz' or 'rad/s', got {self.frequency_unit!r}")
        if self.coupling not in COUPLINGS:
            raise ParameterError(f"coupling: expected one of {', '.join(COUPLINGS)}, got {self.coupling!r}")
        if self.compensator not in COMPENSATORS:
            raise ParameterError(f"compensator: expected one of {', '.join(COMPENSATORS)}, "
                                 f"got {self.compensator!r}")
        V.positive("gap", self.gap)
        V.positive("d_max", self.d_max)
        if self.gap >= self.d_max:
            raise ParameterError(f"gap: the operating gap {self.gap} m must be below d_max {self.d_max} m")
        V.nonnegative("noise_asd", self.noise_asd)
        V.nonnegative("noise_bandwidth", self.noise_bandwidth)

    # ------------------------------------------------------------------ SI values
    def w(self, value: float) -> float:
        """A Table 1 frequency in rad/s."""
        return W.to_rad_s(value, self.frequency_unit)

    @property
    def k(self) -> float:
        """Tunneling constant k (1/m): 1.65 Å⁻¹."""
        return self.table1.k_tunnel * 1e10

    @property
    def i_p(self) -> float:
        """Operating current (A): 0.5 nA."""
        return self.table1.i_p * 1e-9

    @property
    def i0(self) -> float:
        """i_0 of eq 12 (A) such that i_t(d_p) = i_p."""
        return self.i_p * math.exp(self.k * self.gap)

    @property
    def sensor_gain(self) -> float:
        """Capacitive sensor gain (V/m): 200 V/mm."""
        return self.table1.sensor_gain * 1e3

    @property
    def current_gain(self) -> float:
        """Current sensor gain (V/A): 1e9."""
        return self.table1.current_gain

    # ------------------------------------------------------------------ LTI blocks (SI)
    def amplifier(self) -> control.StateSpace:
        """Eq 1 / eq 9: G_v ω_v/(s + ω_v), V/V."""
        return dyn.first_order_lag(self.table1.amp_gain, self.w(self.table1.amp_bw))

    def xy_piezo(self) -> control.StateSpace:
        """Eq 3: 235 nm/V, 630 Hz, ζ 0.7 (m/V)."""
        p = self.table1
        return dyn.second_order(p.xy_gain * 1e-9, self.w(p.xy_bw), p.xy_zeta)

    def z_piezo(self) -> control.StateSpace:
        """Eq 10: 1.2 nm/V, 120 kHz, ζ 0.7 (m/V)."""
        p = self.table1
        return dyn.second_order(p.z_gain * 1e-9, self.w(p.z_bw), p.z_zeta)

    def position_sensor(self) -> control.StateSpace:
        """Eq 4: 200 V/mm, 8.5 kHz (V/m)."""
        return dyn.first_order_lag(self.sensor_gain, self.w(self.table1.sensor_bw))

    def current_sensor(self) -> control.StateSpace:
        """Eq 14 without the noise: 1e9 V/A, 13 kHz."""
        return dyn.first_order_lag(self.current_gain, self.w(self.table1.current_bw))

    def cross_coupling(self) -> control.StateSpace | None:
        """One coupling of eq 5–8 (m/m) in the chosen reading; None for ``"none"``."""
        if self.coupling == "none":
            return None
        f = dyn.high_pass if self.coupling == "high_pass" else dyn.coupling_eq5
        return f(self.table1.cc_gain, self.w(self.table1.cc_bw))


def build_diagram(model: StmModel, K: control.StateSpace, dt: float, *, surface=0.0,
                  pos_ref=None, current_ref=None, delay: float = 0.0,
                  controller_model: StmModel | None = None) -> sim.Diagram:
    """The closed-loop STM as a :class:`piezokit.sim.Diagram`.

    Parameters
    ----------
    model : StmModel
    K : control.StateSpace
        3×3 controller from the errors [v_xe, v_ye, v_ze] to [u_xb, u_yb, u_z] (V/V), the
        LFT's positive convention u = K e with e = v_r − v (a SISO design is block-diagonal).
    dt : float
        Plant step (s).
    surface : float, callable or array
        z_S(t) (m), any :class:`piezokit.sim.Source` value.
    pos_ref : callable or array, optional
        (n, 2) reference positions x_ref, y_ref (m); zero by default. The voltage references
        are v_r = G_c · position.
    current_ref : callable, float or array, optional
        Reference current (A); i_p by default. v_zr = G_zc · current.
    delay : float
        Loop delay (s) between the amplifier inputs u and the amplifiers (DAC, electronics),
        on the three axes; a whole number of plant steps; 0 (default) = none.
    controller_model : StmModel, optional
        The model the controller side believes in: the reference scalings G_c, G_zc and i_p,
        the feedforward's G_v and its Bouc-Wen model. Default: ``model`` itself. A robustness
        sweep passes the nominal model here and the perturbed one as ``model``.

    Returns
    -------
    sim.Diagram
        Probes: ``x_ref``, ``y_ref`` (m), ``x`` and ``y`` (tip position z_ap + z_ab, m),
        ``z_xp``, ``z_yp``, ``z_zp`` (m), ``v_x``, ``v_y``, ``v_z`` (V), ``i_t`` (A),
        ``d`` (m), ``u`` (3, V), ``u_b`` (3, V), ``z_S`` (m).
    """
    K = control.ss(K)
    if K.ninputs != 3 or K.noutputs != 3:
        raise ParameterError(f"K: expected a 3x3 controller, got {K.noutputs}x{K.ninputs}")
    m = model
    mc = model if controller_model is None else controller_model
    d = sim.Diagram(dt)
    gc, gz = mc.sensor_gain, mc.current_gain
    if pos_ref is None:
        pos_ref = np.zeros(2)
    if current_ref is None:
        current_ref = mc.i_p
    pref = d.add(sim.Source(pos_ref, "pos_ref", width=2, unit="m"))
    iref = d.add(sim.Source(current_ref, "i_ref", unit="A"))
    zs = d.add(sim.Source(surface, "z_S", unit="m"))
    noise = d.add(sim.WhiteNoise(m.noise_asd, "noise", unit="V"))
    gap = d.add(sim.Source(m.gap, "d0", unit="m"))
    refv = d.add(sim.Gain(np.diag([gc, gc]), "v_xyr", unit="V"))
    refz = d.add(sim.Gain(gz, "v_zr", unit="V"))
    d.connect(pref.output, refv.input)
    d.connect(iref.output, refz.input)
    err = d.add(sim.Sum("+-", "err", width=3, unit="V"))
    d.connect(refv.output, err.inputs[0][0:2])
    d.connect(refz.output, err.inputs[0][2])
    kb = d.add(sim.LTI(K, "K", unit="V"))
    d.connect(err.output, kb.input)
    u_all = d.add(sim.Gain(np.eye(3), "u", unit="V"))  # probe point of the amplifier inputs
    u_out = u_all.output
    if delay > 0:
        lag = d.add(sim.Delay(delay, "loop_delay", width=3, unit="V"))
        d.connect(u_all.output, lag.input)
        u_out = lag.output
    pos = {}
    for i, a in enumerate("xy"):
        amp = d.add(sim.LTI(m.amplifier(), f"amp_{a}", unit="V"))
        if m.compensator == "amplifier":
            gv = mc.table1.amp_gain
            pre = d.add(sim.Gain(gv, f"ff_in_{a}", unit="V"))
            ff = d.add(sim.Hysteresis(BoucWenCompensator(mc.hysteresis), f"ff_{a}", unit="V"))
            post = d.add(sim.Gain(1.0 / gv, f"ff_out_{a}", unit="V"))
            d.connect(kb.output[i], pre.input)
            d.connect(pre.output, ff.input)
            d.connect(ff.output, post.input)
            d.connect(post.output, u_all.input[i])
        d.connect(u_out[i], amp.input)
        bw = d.add(sim.BoucWen(m.hysteresis, f"bw_{a}", unit="V"))
        d.connect(amp.output, bw.input)
        if m.compensator == "literal":
            gh = m.hysteresis.gain
            xh = d.add(sim.Sum("+-", f"xh_{a}", unit="V"))      # x_h = G_h v − v_p
            ghv = d.add(sim.Gain(gh, f"ghv_{a}", unit="V"))
            d.connect(amp.output, ghv.input)
            d.connect(ghv.output, xh.inputs[0])
            d.connect(bw.output, xh.inputs[1])
            s = d.add(sim.Sum("++", f"ffs_{a}", unit="V"))
            d.connect(xh.output, s.inputs[0])
            d.connect(kb.output[i], s.inputs[1])
            g = d.add(sim.Gain(1.0 / gh, f"ff_{a}", unit="V"))
            d.connect(s.output, g.input)
            d.connect(g.output, u_all.input[i])
        elif m.compensator == "none":
            d.connect(kb.output[i], u_all.input[i])
        pz = d.add(sim.LTI(m.xy_piezo(), f"piezo_{a}", unit="m"))
        d.connect(bw.output, pz.input)
        pos[a] = pz
        d.probe(pz.output, f"z_{a}p")
    ampz = d.add(sim.LTI(m.amplifier(), "amp_z", unit="V"))
    d.connect(kb.output[2], u_all.input[2])
    d.connect(u_out[2], ampz.input)
    pzz = d.add(sim.LTI(m.z_piezo(), "piezo_z", unit="m"))
    d.connect(ampz.output, pzz.input)
    cc = m.cross_coupling()
    # sensed positions z_ap + z_ab (eq 4) and the distance of eq 11
    dist = d.add(sim.Sum("++++-" if cc is not None else "++-", "d", unit="m"))
    d.connect(gap.output, dist.inputs[0])
    d.connect(zs.output, dist.inputs[1])
    tips = {}
    for i, (a, b) in enumerate((("x", "y"), ("y", "x"))):
        tip = d.add(sim.Sum("++" if cc is not None else "+", a, unit="m"))
        d.connect(pos[a].output, tip.inputs[0])
        if cc is not None:
            c_ab = d.add(sim.LTI(cc, f"C{a}{b}", unit="m"))     # z_ab from z_bp (eq 5, 6)
            d.connect(pos[b].output, c_ab.input)
            d.connect(c_ab.output, tip.inputs[1])
            c_za = d.add(sim.LTI(cc, f"Cz{a}", unit="m"))      # z_za from z_ap (eq 7, 8)
            d.connect(pos[a].output, c_za.input)
            d.connect(c_za.output, dist.inputs[2 + i])
        tips[a] = tip
        sen = d.add(sim.LTI(m.position_sensor(), f"sensor_{a}", unit="V"))
        d.connect(tip.output, sen.input)
        d.connect(sen.output, err.inputs[1][i])
        d.probe(tip.output, a)
        d.probe(sen.output, f"v_{a}")
    d.connect(pzz.output, dist.inputs[len(dist.inputs) - 1])
    tun = d.add(sim.Tunneling(m.i0, m.k, "tunneling", d_max=m.d_max))
    d.connect(dist.output, tun.input)
    cs = d.add(sim.LTI(m.current_sensor(), "current_sensor", unit="V"))
    d.connect(tun.output, cs.input)
    vz = d.add(sim.Sum("++", "v_z", unit="V"))
    d.connect(cs.output, vz.inputs[0])
    if m.noise_bandwidth > 0:
        nf = d.add(sim.LTI(dyn.first_order_lag(1.0, dyn.hz(m.noise_bandwidth)), "noise_filter", unit="V"))
        d.connect(noise.output, nf.input)
        d.connect(nf.output, vz.inputs[1])
    else:
        d.connect(noise.output, vz.inputs[1])
    d.connect(vz.output, err.inputs[1][2])
    d.probe(pref.output[0], "x_ref", "m")
    d.probe(pref.output[1], "y_ref", "m")
    d.probe(pzz.output, "z_zp")
    d.probe(vz.output, "v_z")
    d.probe(tun.output, "i_t")
    d.probe(dist.output, "d")
    d.probe(u_all.output, "u")
    d.probe(kb.output, "u_b")
    d.probe(zs.output, "z_S")
    return d

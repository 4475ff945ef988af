"""Figures of an exported step (operations, memory) and the non-C targets (JSON, PyRPL).

Operation count: per step, one multiply per coefficient that is not 0 or ±1 and one add per
term beyond the first of each row — the work of the generated, unrolled C. Memory: the state
struct (states and the saturation counter) and the coefficients, which the C holds as literals
in the code (the ``coefficient_bytes`` figure is what a table-driven implementation would need).

PyRPL (Red Pitaya) IIR configuration, **untested on hardware**: PyRPL's IIR module takes a
strictly proper transfer function as continuous-time zeros and poles in Hz (complex, in
conjugate pairs) and a gain, and runs it at 125 MHz / ``loops``. The export gives the
continuous controller's zeros and poles (the design's continuous controller when the JSON has
one, else s = ln(z)/T of the discrete one), its strictly proper part's zpk gain ``k`` in
rad/s form (K(s) = k Π(s − z_i) / Π(s − p_i), z and p in rad/s), its DC gain, and the direct
term D, which the IIR cannot hold, for a PID module's proportional gain in parallel. Check the
gain convention of the PyRPL version in use before closing a loop on a stage.
"""

from __future__ import annotations

import math

import control
import numpy as np

from piezokit.errors import ExportError
from piezokit.export.controller import DiscreteController
from piezokit.export.realization import Realization

#: PyRPL IIR module: largest order (14 biquads).
PYRPL_MAX_ORDER = 28

_BYTES = {"float64": 8, "float32": 4, "q15": 2, "q31": 4}


def operation_count(r: Realization, *, anti_windup: bool = False, feedforward: bool = False,
                    saturation: bool = False) -> dict:
    """Multiplies, adds and comparisons per step of the generated C.

    Parameters
    ----------
    r : Realization
    anti_windup, feedforward, saturation : bool
        Options of the generated step.

    Returns
    -------
    dict
        ``multiplies``, ``adds``, ``compares``.
    """
    mul = add = 0
    for s in r.sections:
        for mat in (np.hstack([s.a, s.b]), np.hstack([s.c, s.d])):
            for row in mat:
                nz = row[row != 0.0]
                mul += int(np.count_nonzero(np.abs(nz) != 1.0))
                add += max(nz.size - 1, 0)
    p = r.noutputs
    if feedforward:
        add += p
    if anti_windup:
        add += p + r.order * p
        mul += r.order * p
    return {"multiplies": mul, "adds": add, "compares": 2 * p if saturation else 0}


def memory(r: Realization, fmt: str) -> dict:
    """Bytes of state and of coefficients for format ``fmt``."""
    w = _BYTES[fmt]
    coefs = sum(int(np.count_nonzero(m)) for s in r.sections for m in (s.a, s.b, s.c, s.d))
    return {"state_bytes": w * max(r.order, 1) + 4, "coefficients": coefs,
            "coefficient_bytes": coefs * w}


def realization_json(r: Realization, fmt: str, extra: dict | None = None) -> dict:
    """The realization's coefficients (per section A, B, C, D) for other tools."""
    secs = [{k: getattr(s, k).tolist() for k in ("a", "b", "c", "d")} for s in r.sections]
    out = {"kind": r.kind, "dt": r.dt, "sample_rate": 1.0 / r.dt, "format": fmt,
           "ninputs": r.ninputs, "noutputs": r.noutputs, "order": r.order,
           "convention": "sections in cascade; each: y = C x + D v, then x <- A x + B v; v of "
                         "section 0 is the controller input, the last y is the controller output",
           "sections": secs}
    if extra:
        out.update(extra)
    return out


def pyrpl_config(ctrl: DiscreteController) -> dict:
    """PyRPL IIR-module configuration of a SISO controller (module docstring; untested on hardware).

    Raises
    ------
    ExportError
        For a MIMO controller or one beyond the IIR module's order.
    """
    if ctrl.ninputs != 1 or ctrl.noutputs != 1:
        raise ExportError(f"target pyrpl: needs a SISO controller, got {ctrl.noutputs}x{ctrl.ninputs}")
    if ctrl.order > PYRPL_MAX_ORDER:
        raise ExportError(f"target pyrpl: order {ctrl.order} is beyond the IIR module's {PYRPL_MAX_ORDER}")
    if ctrl.continuous is not None:
        kc = control.ss(ctrl.continuous)
        source = "design's continuous controller"
    else:
        # matched pole-zero inverse map s = ln(z)/T of the discrete controller (d2c)
        a = ctrl.a
        from scipy.linalg import logm
        ac = np.real(logm(a)) / ctrl.dt if ctrl.order else a
        bc = np.linalg.solve(a - np.eye(ctrl.order), ac @ ctrl.b) if ctrl.order else ctrl.b
        kc = control.ss(ac, bc, ctrl.c, ctrl.d)
        source = "inverse ZOH (s = ln(z)/T) of the discrete controller"
    d = float(np.squeeze(kc.D))
    sp = control.ss(kc.A, kc.B, kc.C, np.zeros_like(kc.D))
    tf = control.tf(sp)
    num = np.trim_zeros(np.atleast_1d(np.squeeze(tf.num[0][0])), "f")
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    zeros, poles = np.roots(num), np.roots(den)
    k = float(num[0] / den[0]) if num.size else 0.0
    two_pi = 2.0 * math.pi

    def hz(v):
        return [[float(x.real / two_pi), float(x.imag / two_pi)] for x in np.sort_complex(v)]

    dc = float(np.real(np.squeeze(control.dcgain(sp)))) if np.all(np.abs(poles) > 0) else math.inf
    return {"target": "pyrpl.iir", "tested_on_hardware": False, "source": source,
            "zeros_hz": hz(zeros), "poles_hz": hz(poles), "zpk_gain_rad_s": k,
            "dc_gain": dc if math.isfinite(dc) else None, "parallel_proportional_gain": d,
            "note": "zeros/poles as [real, imag] in Hz of the strictly proper part; the direct "
                    "term goes to a PID module's P gain in parallel; check PyRPL's gain convention"}

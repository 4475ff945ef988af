"""Closed-loop verification: the exported controller as the controller of a simulated plant.

The plant is the continuous model discretized by ZOH at the controller rate
(:func:`piezokit.design.discretize.discretize` with ``"zoh"``): exactly what the engine
computes for a continuous plant driven by a sampled controller through a hold, and what the
stage sees from a DAC. Each step k: y_k = C_p x_k, e_k = r_k − y_k, u_k = K(e_k) (one call
of the controller — the compiled C through ctypes, or a Python reference), then
x_{k+1} = A_p x_k + B_p u_k. Stepping the C and the plant alternately keeps the real C step in
the loop, with its own state, for every format (fixed point included); the engine run of
:func:`engine_loop` (``LTI`` sampled controller, ``Saturation`` block) is the independent
reference this loop is checked against (tests/export/test_closed_loop.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from piezokit.design.discretize import discretize
from piezokit.errors import ExportError

_COST = "rms tracking error"


@dataclass(frozen=True)
class LoopResult:
    """Signals of a sampled closed loop, each (N, width): ``y`` plant output, ``u`` command,
    ``e`` error, and the reference ``r``."""

    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    e: np.ndarray

    @property
    def rms_error(self) -> np.ndarray:
        """RMS of e per channel."""
        return np.sqrt(np.mean(self.e ** 2, axis=0))


class FloatStepper:
    """Python float64 step of a realization (with the options of the generated C)."""

    def __init__(self, r, *, saturation=None, aw_gain=None) -> None:
        self.r, self.sat, self.aw = r, saturation, aw_gain
        self.xs = [np.zeros(s.order) for s in r.sections]

    def step(self, e: np.ndarray) -> np.ndarray:
        """One step; returns the output."""
        v = np.asarray(e, dtype=float)
        last = len(self.r.sections) - 1
        for i, s in enumerate(self.r.sections):
            w = s.c @ self.xs[i] + s.d @ v
            nxt = s.a @ self.xs[i] + s.b @ v
            if i == last and self.sat is not None:
                ws = np.clip(w, *self.sat)
                if self.aw is not None:
                    nxt = nxt + self.aw @ (ws - w)
                w = ws
            self.xs[i] = nxt
            v = w
        return v


class FixedStepper:
    """Wrap an integer step (the compiled C) with the plan's input and output conversions."""

    def __init__(self, int_step, plan) -> None:
        self.int_step, self.plan = int_step, plan

    def step(self, e: np.ndarray) -> np.ndarray:
        """Quantize e, step, dequantize the output."""
        q = self.plan.quantize_input(np.asarray(e).reshape(1, -1))[0]
        return self.plan.dequantize_output(self.int_step(q))


def plant_zoh(G, sample_rate: float) -> tuple[np.ndarray, ...]:
    """(A, B, C) of the ZOH-sampled plant; a plant with direct feedthrough is refused
    (it would close an algebraic loop with the controller's D)."""
    gd = discretize(control.ss(G), sample_rate, "zoh")
    if np.any(np.asarray(gd.D) != 0):
        raise ExportError("plant: direct feedthrough (D != 0) makes the sampled loop algebraic")
    return np.asarray(gd.A, float), np.asarray(gd.B, float), np.asarray(gd.C, float)


def sampled_loop(G, step, reference: np.ndarray, sample_rate: float, *, actuator=None) -> LoopResult:
    """Run the loop of the module docstring.

    Parameters
    ----------
    G : LTI
        Continuous plant (strictly proper), inputs = controller outputs.
    step : callable
        ``step(e) -> u`` of the controller (one call per sample, state inside).
    reference : numpy.ndarray
        (N, p) references, one row per sample.
    sample_rate : float
        Controller rate, Hz.
    actuator : (lo, hi), optional
        A saturation between controller and plant (as the engine's ``Saturation`` block).

    Returns
    -------
    LoopResult
    """
    a, b, c = plant_zoh(G, sample_rate)
    r = np.asarray(reference, dtype=float).reshape(-1, c.shape[0])
    n = r.shape[0]
    x = np.zeros(a.shape[0])
    ys, us, es = np.empty_like(r), np.empty((n, b.shape[1])), np.empty_like(r)
    for k in range(n):
        y = c @ x
        e = r[k] - y
        u = np.asarray(step(e), dtype=float)
        if actuator is not None:
            u = np.clip(u, *actuator)
        x = a @ x + b @ u
        ys[k], us[k], es[k] = y, u, e
    return LoopResult(r, ys, us, es)


def engine_loop(G, kd, reference: np.ndarray, sample_rate: float, *, actuator=None) -> LoopResult:
    """The same loop in the piezokit engine: ``Source → Sum → LTI(kd) [→ Saturation] → LTI(G)``,
    plant step = controller period."""
    from piezokit import sim

    p = control.ss(G).noutputs
    r = np.asarray(reference, dtype=float).reshape(-1, p)
    d = sim.Diagram(1.0 / sample_rate)
    src = d.add(sim.Source(r if p > 1 else r[:, 0], "ref", width=p))
    e = d.add(sim.Sum("+-", "e", width=p))
    k = d.add(sim.LTI(kd, "K"))
    g = d.add(sim.LTI(G, "G"))
    d.connect(src.output, e.inputs[0])
    d.connect(g.output, e.inputs[1])
    d.connect(e.output, k.input)
    u = k.output
    if actuator is not None:
        s = d.add(sim.Saturation(actuator[0], actuator[1], "sat", width=control.ss(G).ninputs))
        d.connect(k.output, s.input)
        u = s.output
    d.connect(u, g.input)
    d.probe(g.output, "y")
    d.probe(u, "u")
    d.probe(e.output, "e")
    res = d.build().simulate((r.shape[0] - 1) / sample_rate, progress=False)

    def mat(name):
        return np.asarray(res[name], dtype=float).reshape(r.shape[0], -1)

    return LoopResult(r, mat("y"), mat("u"), mat("e"))


def closed_loop_cost(ideal: LoopResult, exported: LoopResult) -> dict:
    """RMS tracking error of the ideal and the exported loops, the relative degradation, and
    the largest output difference relative to the reference's peak."""
    ri, rx = ideal.rms_error, exported.rms_error
    peak = max(float(np.max(np.abs(ideal.r))), 1e-300)
    return {"cost": _COST, "ideal": ri.tolist(), "exported": rx.tolist(),
            "relative_degradation": ((rx - ri) / np.maximum(ri, 1e-300)).tolist(),
            "max_output_difference_rel": float(np.max(np.abs(exported.y - ideal.y))) / peak}

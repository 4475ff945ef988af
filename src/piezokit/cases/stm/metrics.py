"""Figures of merit of seed 000 §V: MAE (eq 27), SD of the current (eq 28), ±5 % band share,
current step response."""

from __future__ import annotations

import numpy as np

BAND = 0.05  # ±5 % of the 0.5 nA reference (§IV-A)


def mae(reference: np.ndarray, actual: np.ndarray) -> float:
    """Eq 27: mean |R_a − Y_a| over the samples."""
    return float(np.mean(np.abs(np.asarray(reference) - np.asarray(actual))))


def sd(current: np.ndarray) -> float:
    """Eq 28: sample standard deviation (N − 1) of the current."""
    return float(np.std(np.asarray(current), ddof=1))


def in_band(current: np.ndarray, i_ref: float, band: float = BAND) -> float:
    """Share of samples with |i_t − i_ref| ≤ band · i_ref."""
    return float(np.mean(np.abs(np.asarray(current) - i_ref) <= band * i_ref))


def step_figures(time: np.ndarray, y: np.ndarray, t0: float, y0: float, y1: float,
                 band: float = 0.02) -> dict:
    """Settling time (to ±``band`` of the step), overshoot (%) and 10–90 % rise time of a step
    from ``y0`` to ``y1`` applied at ``t0``.

    Returns
    -------
    dict
        ``settling_ms``, ``overshoot_pct``, ``rise_ms``.
    """
    t = np.asarray(time) - t0
    k = t >= 0
    t, y = t[k], np.asarray(y)[k]
    h = y1 - y0
    rel = (y - y0) / h
    outside = np.nonzero(np.abs(rel - 1.0) > band)[0]
    settle = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < len(t) else (
        0.0 if not outside.size else float("nan"))
    over = float(max(0.0, (rel.max() - 1.0) * 100.0))
    try:
        t10 = t[np.nonzero(rel >= 0.1)[0][0]]
        t90 = t[np.nonzero(rel >= 0.9)[0][0]]
        rise = float(t90 - t10)
    except IndexError:
        rise = float("nan")
    return {"settling_ms": settle * 1e3, "overshoot_pct": over, "rise_ms": rise * 1e3}

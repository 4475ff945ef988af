"""Quantizer (an ADC): y = q floor(u/q + 1/2) elementwise. fp = [q]. Its output is held
between plant steps (see the hold rule in :mod:`piezokit.sim.diagram`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.sim.base import Packed, _Elementwise

CODE = 6
NAME = "quantizer"


class Quantizer(_Elementwise):
    """y = q·floor(u/q + 1/2): a sensor or ADC of resolution ``step`` (> 0)."""

    hold_rule = "hold"

    def __init__(self, step: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.step = V.positive("step", step)
        super().__init__(name, width, unit)

    def pack(self, dt):
        return Packed(CODE, np.array([self.step]), np.zeros(0, np.int64), np.zeros(0), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """sig[so + i] = q floor(u_i / q + 1/2)."""
    qs = fp[fo]
    for i in range(no):
        sig[so + i] = qs * np.floor(sig[in_idx[io + i]] / qs + 0.5)

"""Saturation: y = clip(u, lo, hi) elementwise. fp = [lo, hi]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.sim.base import Packed, _Elementwise

CODE = 4
NAME = "saturation"


class Saturation(_Elementwise):
    """y = clip(u, lower, upper) elementwise (amplifier rails, DAC range)."""

    hold_rule = "pass"

    def __init__(self, lower: float, upper: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.lower, self.upper = V.real("lower", lower), V.real("upper", upper)
        if self.lower >= self.upper:
            raise ParameterError(f"lower, upper: expected lower < upper, got {self.lower} >= {self.upper}")
        super().__init__(name, width, unit)

    def pack(self, dt):
        return Packed(CODE, np.array([self.lower, self.upper]), np.zeros(0, np.int64),
                      np.zeros(0), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """sig[so + i] = clip(u_i, lo, hi)."""
    lo = fp[fo]
    hi = fp[fo + 1]
    for i in range(no):
        v = sig[in_idx[io + i]]
        sig[so + i] = lo if v < lo else (hi if v > hi else v)

"""Product y = u0 · u1 elementwise."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.sim.base import NonlinearBlock, Packed, _Elementwise

CODE = 15
NAME = "product"


class Product(_Elementwise):
    """y = u0 · u1 elementwise (two inputs of ``width`` elements)."""

    hold_rule = "pass"

    def __init__(self, name: str, *, width: int = 1, unit: str = "") -> None:
        w = V.integer("width", width, minimum=1)
        NonlinearBlock.__init__(self, name, (w, w), (w,), unit=unit)

    def pack(self, dt):
        return Packed(CODE, np.zeros(0), np.zeros(0, np.int64), np.zeros(0), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """sig[so + i] = u0_i u1_i."""
    for i in range(no):
        sig[so + i] = sig[in_idx[io + i]] * sig[in_idx[io + no + i]]

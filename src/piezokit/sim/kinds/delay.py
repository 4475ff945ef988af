"""Pure delay y_k = u_{k−N}, elementwise ring buffer. ip = [N]; state = [position, N rows of w]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import DiagramError
from piezokit.sim.base import Packed, _Elementwise

CODE = 8
NAME = "delay"


class Delay(_Elementwise):
    """Pure delay y(t) = u(t − T), T a whole number of plant steps (>= 1 step)."""

    hold_rule = "pass"

    def __init__(self, time: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.time = V.positive("time", time)
        super().__init__(name, width, unit)

    def pack(self, dt):
        n = round(self.time / dt)
        if n < 1 or abs(n * dt - self.time) > 1e-6 * self.time:
            raise DiagramError(
                f"{self.name}: delay {self.time} s is not a whole number (>= 1) of plant steps dt = {dt} s")
        w = self.outputs[0].width
        # state: [position, buffer (n rows of w)]
        return Packed(CODE, np.zeros(0), np.array([n], np.int64), np.zeros(1 + n * w), False)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """The buffer row at the ring position (written N steps ago)."""
    pos = int(x[xo])
    for i in range(no):
        sig[so + i] = x[xo + 1 + pos * no + i]


@njit(cache=True)
def update(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Store the held input in the ring buffer, advance the position."""
    nd = ip[po]
    pos = int(x[xo])
    for i in range(no):
        x[xo + 1 + pos * no + i] = sig[in_idx[io + i]]
    pos += 1
    if pos == nd:
        pos = 0
    x[xo] = pos

"""Switch: y = u_a where s > threshold, else u_b, elementwise. fp = [threshold]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 14
NAME = "switch"


class Switch(NonlinearBlock):
    """Two-way switch: y = u_a where the control s > ``threshold``, else u_b (elementwise).

    Ports: ``inputs[0]`` the control s, ``inputs[1]`` u_a, ``inputs[2]`` u_b. Use it for mode
    switching (e.g. seed 002's stepping/scanning switch). The switch itself is memoryless; a
    bumpless transfer is obtained by the diagram around it (tracking of the offline controller).
    """

    hold_rule = "pass"

    def __init__(self, name: str, *, threshold: float = 0.5, width: int = 1, unit: str = "") -> None:
        self.threshold = V.real("threshold", threshold)
        w = V.integer("width", width, minimum=1)
        super().__init__(name, (w, w, w), (w,), input_labels=["s", "a", "b"], unit=unit)

    def pack(self, dt):
        return Packed(CODE, np.array([self.threshold]), np.zeros(0, np.int64), np.zeros(0), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Select u_a or u_b by the control input."""
    for i in range(no):
        if sig[in_idx[io + i]] > fp[fo]:
            sig[so + i] = sig[in_idx[io + no + i]]
        else:
            sig[so + i] = sig[in_idx[io + 2 * no + i]]

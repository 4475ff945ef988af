"""Tunneling law (seed 000 eq 12): y = i0 exp(−k max(d, 0)) for d <= d_max, else 0.
fp = [i0, k, d_max]."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 7
NAME = "tunneling"


class Tunneling(NonlinearBlock):
    """Tunneling current from the tip–sample distance (seed 000 eq 12).

    .. math::

        i_t = i_0 e^{-k d} \\;\\text{for}\\; 0 \\le d \\le d_{max}, \\qquad i_t = 0
        \\;\\text{for}\\; d > d_{max}

    A negative distance (tip crash) is clamped to d = 0, i.e. i_t = i_0.

    Parameters
    ----------
    i0 : float
        Current at zero distance (A, > 0).
    k : float
        Decay constant (1/m, > 0); seed 000: 1.65 Å⁻¹ = 1.65e10 m⁻¹.
    d_max : float
        Distance beyond which no current flows (m); seed 000: 1 nm.
    """

    hold_rule = "pass"

    def __init__(self, i0: float, k: float, name: str, *, d_max: float = 1e-9, unit: str = "A") -> None:
        self.i0, self.k = V.positive("i0", i0), V.positive("k", k)
        self.d_max = V.positive("d_max", d_max)
        super().__init__(name, (1,), (1,), input_labels=["d"], output_labels=["i"], unit=unit)

    def pack(self, dt):
        return Packed(CODE, np.array([self.i0, self.k, self.d_max]), np.zeros(0, np.int64),
                      np.zeros(0), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """The tunneling current of the distance input."""
    d = sig[in_idx[io]]
    if d > fp[fo + 2]:
        sig[so] = 0.0
    else:
        if d < 0.0:
            d = 0.0
        sig[so] = fp[fo] * math.exp(-fp[fo + 1] * d)

"""Sawtooth generator of a stick-slip drive (seed 002): inputs amplitude, frequency,
direction; fp = [ramp, max amplitude, max frequency]; state = [phase]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 13
NAME = "sawtooth"


class Sawtooth(NonlinearBlock):
    """Sawtooth voltage generator of a stick-slip drive (seed 002 §4.2.1, Fig 19).

    Inputs: ``inputs[0]`` amplitude A (V), ``inputs[1]`` frequency f (Hz, clipped to
    [0, ``max_frequency``]), ``inputs[2]`` direction d (forward where d >= 0). The phase φ ∈ [0, 1)
    advances by f·dt each step; each period is a slow ramp over the share ``ramp`` of the period
    and a fast return over the rest:

    forward: v = A φ/ramp for φ < ramp, A (1 − φ)/(1 − ramp) after; backward: v = A − forward.

    A is clipped to [0, ``max_amplitude``].
    """

    def __init__(self, name: str, *, ramp: float = 0.9, max_amplitude: float = 5.0,
                 max_frequency: float = 20e3, unit: str = "V") -> None:
        self.ramp = V.in_range("ramp", ramp, 0.0, 1.0)
        if not 0.0 < self.ramp < 1.0:
            raise ParameterError(f"ramp: expected a share strictly between 0 and 1, got {self.ramp}")
        self.max_amplitude = V.positive("max_amplitude", max_amplitude)
        self.max_frequency = V.positive("max_frequency", max_frequency)
        super().__init__(name, (1, 1, 1), (1,), input_labels=["amplitude", "frequency", "direction"],
                         unit=unit)

    def pack(self, dt):
        if self.max_frequency * dt > 0.5:
            raise DiagramError(f"{self.name}: max_frequency {self.max_frequency} Hz needs a plant step "
                               f"<= {0.5 / self.max_frequency:g} s, got dt = {dt}")
        return Packed(CODE, np.array([self.ramp, self.max_amplitude, self.max_frequency]),
                      np.zeros(0, np.int64), np.zeros(1), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """The voltage at the current phase; the phase advances by f dt."""
    amp = sig[in_idx[io]]
    amp = 0.0 if amp < 0.0 else (fp[fo + 1] if amp > fp[fo + 1] else amp)
    fr = sig[in_idx[io + 1]]
    fr = 0.0 if fr < 0.0 else (fp[fo + 2] if fr > fp[fo + 2] else fr)
    ph = x[xo]
    rp = fp[fo]
    v = amp * ph / rp if ph < rp else amp * (1.0 - ph) / (1.0 - rp)
    sig[so] = v if sig[in_idx[io + 2]] >= 0.0 else amp - v
    ph += fr * dt
    if ph >= 1.0:
        ph -= 1.0
    x[xo] = ph

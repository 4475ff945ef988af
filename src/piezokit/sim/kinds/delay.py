"""Pure delay y_k = u_{k−N}, elementwise ring buffer. ip = [N]; state = [position, R rows of w]
(R = N, or the rows of ``max_time`` when given: the ring uses the first N rows)."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError
from piezokit.sim.base import Packed, _Elementwise

CODE = 8
NAME = "delay"


def _steps(what: str, name: str, time: float, dt: float) -> int:
    n = round(time / dt)
    if n < 1 or abs(n * dt - time) > 1e-6 * time:
        raise DiagramError(f"{name}: {what} {time} s is not a whole number (>= 1) of plant steps dt = {dt} s")
    return n


class Delay(_Elementwise):
    """Pure delay y(t) = u(t − T), T a whole number of plant steps (>= 1 step).

    Parameters
    ----------
    time : float
        The delay T (s, > 0).
    name : str
        Block name.
    width : int
        Number of elements.
    max_time : float, optional
        Longest delay (s, >= ``time``) the ring buffer is allocated for. A compiled diagram
        then accepts any delay up to it without a rebuild
        (:meth:`~piezokit.sim.compile.CompiledDiagram.with_parameters`); the output is the
        same as with the buffer of ``time`` alone. Default: ``time``.
    """

    hold_rule = "pass"

    def __init__(self, time: float, name: str, *, width: int = 1, unit: str = "",
                 max_time: float | None = None) -> None:
        self.time = V.positive("time", time)
        self.max_time = None if max_time is None else V.positive("max_time", max_time)
        if self.max_time is not None and self.max_time < self.time:
            raise ParameterError(f"max_time: expected at least the delay {self.time} s, got {self.max_time} s")
        super().__init__(name, width, unit)

    def with_parameters(self, value) -> "Delay":
        """This block (same width and ``max_time``) with the delay ``value`` (s), or a block.

        Parameters
        ----------
        value : float or Delay

        Returns
        -------
        Delay
        """
        if isinstance(value, Delay):
            return self._same_block(value, "a delay")
        try:
            return Delay(value, self.name, width=self.outputs[0].width, unit=self.unit, max_time=self.max_time)
        except ParameterError as exc:
            raise ParameterError(f"{self.name}: {exc}") from None

    def pack(self, dt):
        n = _steps("delay", self.name, self.time, dt)
        rows = n if self.max_time is None else _steps("max_time", self.name, self.max_time, dt)
        if n > rows:  # pragma: no cover - max_time >= time, both whole steps
            raise DiagramError(f"{self.name}: delay of {n} steps above max_time ({rows} steps)")
        w = self.outputs[0].width
        # state: [position, buffer (rows of w; the ring uses the first n)]
        return Packed(CODE, np.zeros(0), np.array([n], np.int64), np.zeros(1 + rows * w), False)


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

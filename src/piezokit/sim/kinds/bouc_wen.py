"""Bouc-Wen hysteresis (seed 000 eq 2), integrated in closed form over each step for the
linearly interpolated input (:mod:`piezokit.hysteresis._bouc_wen_kernel`).
fp = [Γ, Φ, Ψ, G_h]; state = [x_h, v_prev]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit.errors import ParameterError
from piezokit.hysteresis import _bouc_wen_kernel as _bw
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 9
NAME = "bouc_wen"


class BoucWen(NonlinearBlock):
    """Bouc-Wen hysteresis (seed 000 eq 2) as an engine block: input v (V), output G_h v − x_h.

    Between plant steps the input is interpolated linearly and eq 2 is integrated exactly in
    closed form (:mod:`piezokit.hysteresis._bouc_wen_kernel`): no sub-steps are needed, for
    any increment (noise included), and the state stays within its bound.
    """

    hold_rule = "pass"

    def __init__(self, params, name: str, *, unit: str = "V") -> None:
        from piezokit.hysteresis.bouc_wen import BoucWenParams

        if not isinstance(params, BoucWenParams):
            raise ParameterError(f"params: expected BoucWenParams, got {type(params).__name__}")
        self.params = params
        super().__init__(name, (1,), (1,), input_labels=["v"], unit=unit)

    def with_parameters(self, value) -> "BoucWen":
        """This block with the Bouc-Wen set ``value`` (``BoucWenParams``, or a block).

        Parameters
        ----------
        value : BoucWenParams or BoucWen

        Returns
        -------
        BoucWen
        """
        from piezokit.hysteresis.bouc_wen import BoucWenParams

        if isinstance(value, BoucWenParams):
            return BoucWen(value, self.name, unit=self.unit)
        return self._same_block(value, "BoucWenParams or a BoucWen block")

    def pack(self, dt):
        # state: [x_h, v_prev]
        return Packed(CODE, self.params.pack(), np.zeros(0, np.int64), np.zeros(2), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Advance x_h exactly from the previous input to this one; y = G_h v − x_h."""
    v = sig[np.uint64(in_idx[io])]  # unsigned indices: no wrap-around code
    ux = np.uint64(xo)
    xh = _bw.advance(fp, fo, x[ux], x[ux + np.uint64(1)], v)
    x[ux] = xh
    x[ux + np.uint64(1)] = v
    sig[np.uint64(so)] = _bw.output(fp, fo, xh, v)

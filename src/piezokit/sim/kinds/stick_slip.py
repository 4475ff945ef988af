"""LuGre stick-slip slider (:mod:`piezokit.dynamics.friction`), fixed RK4 sub-steps per plant
step. fp = LuGre parameters, ip = [substeps]; state = [x_s, v_s, z, x_p previous]."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.dynamics import _friction_kernel as _fr
from piezokit.errors import ParameterError
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 12
NAME = "stick_slip"


class StickSlip(NonlinearBlock):
    """LuGre stick-slip slider (:mod:`piezokit.dynamics.friction`) as an engine block.

    Input: the piezo tip position x_p (m); output: the slider position x_s (m). Fixed RK4
    sub-steps per plant step (``substeps``; see :meth:`LuGreParams.substeps` for a choice).
    """

    def __init__(self, params, name: str, *, substeps: int = 1, unit: str = "m") -> None:
        from piezokit.dynamics.friction import LuGreParams

        if not isinstance(params, LuGreParams):
            raise ParameterError(f"params: expected LuGreParams, got {type(params).__name__}")
        self.params = params
        self.substeps = V.integer("substeps", substeps, minimum=1)
        super().__init__(name, (1,), (1,), input_labels=["x_p"], unit=unit)

    def with_parameters(self, value) -> "StickSlip":
        """This block (same sub-steps) with the LuGre set ``value`` (``LuGreParams``, or a block).

        Parameters
        ----------
        value : LuGreParams or StickSlip

        Returns
        -------
        StickSlip
        """
        from piezokit.dynamics.friction import LuGreParams

        if isinstance(value, LuGreParams):
            return StickSlip(value, self.name, substeps=self.substeps, unit=self.unit)
        return self._same_block(value, "LuGreParams or a StickSlip block")

    def pack(self, dt):
        # state: [x_s, v_s, z, x_p previous]
        return Packed(CODE, self.params.pack(), np.array([self.substeps], np.int64),
                      np.zeros(4), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Advance the slider over the step of the tip position; y = x_s."""
    xp = sig[in_idx[io]]
    _fr.advance(fp, fo, x, xo, x[xo + 3], xp, dt, ip[po])
    x[xo + 3] = xp
    sig[so] = x[xo]

"""Discrete hysteresis and creep operators of :mod:`piezokit.hysteresis` (one kind, sub-kind
in ip[0]). ip = [sub-kind, len fp, len ip, len state, model ip...]; fp = the model's; state =
its memory. The operator advances its memory in the output phase."""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _bouc_wen_kernel as _bw
from piezokit.hysteresis import _play_kernel as _pk
from piezokit.hysteresis import _preisach_kernel as _prk
from piezokit.hysteresis.registry import engine_codes
from piezokit.sim.base import NonlinearBlock, Packed

CODE = 10
NAME = "operator"

#: Operator models the kernel knows: dataclass name -> sub-kind code (see :func:`_operator`).
OPERATOR_CODES = engine_codes()   # from piezokit.hysteresis.registry: the one list of model kinds
#: Codes of the operators whose output changes under a held input (rate-dependent, creep).
_TIME_DEPENDENT = tuple(OPERATOR_CODES[c] for c in ("RDPIParams", "RDPIInverseParams", "CreepParams"))


@njit(cache=True)
def _operator(sub, fp, ip, state, u, dt):
    """Dispatch to the operator models of piezokit.hysteresis (codes of OPERATOR_CODES)."""
    if sub == 1:
        return _pk.pi_step(fp, ip, state, u, dt)
    elif sub == 2:
        return _pk.mpi_step(fp, ip, state, u, dt)
    elif sub == 3:
        return _pk.mpi_inverse_step(fp, ip, state, u, dt)
    elif sub == 4:
        return _pk.rdpi_step(fp, ip, state, u, dt)
    elif sub == 5:
        return _pk.rdpi_inverse_step(fp, ip, state, u, dt)
    elif sub == 6:
        return _prk.preisach_step(fp, ip, state, u, dt)
    elif sub == 7:
        return _prk.creep_step(fp, ip, state, u, dt)
    elif sub == 8:
        return _bw.compensator_step(fp, ip, state, u, dt)
    return np.nan


class Hysteresis(NonlinearBlock):
    """A discrete hysteresis or creep operator of :mod:`piezokit.hysteresis` as an engine block.

    Accepts the parameter dataclasses of the PI model and its inverse (``PIParams``; the exact
    inverse is ``params.inverse()``), the modified PI and its inverse, the rate-dependent PI
    and its direct inverse, Preisach, the LTI creep operator, and the seed 000 eq 16 Bouc-Wen
    compensator. The operator memory starts as ``model.engine_spec(u0)`` gives it (a first
    input ``u0``); ``dt`` passed to rate-dependent models is the plant step.

    Parameters
    ----------
    model : dataclass of piezokit.hysteresis
        The operator.
    name : str
        Block name.
    u0 : float
        Input the memory is initialised for (default 0: the virgin state).
    """

    def __init__(self, model, name: str, *, u0: float = 0.0, unit: str = "") -> None:
        code = OPERATOR_CODES.get(type(model).__name__)
        if code is None or not hasattr(model, "engine_spec"):
            raise ParameterError(f"model: expected one of {', '.join(OPERATOR_CODES)}, got {type(model).__name__}")
        self.model = model
        self.code = code
        # rate-independent operators map a held input to a held output; creep and the
        # rate-dependent PI models evolve in time
        self.hold_rule = "" if code in _TIME_DEPENDENT else "pass"
        self.u0 = V.real("u0", u0)
        super().__init__(name, (1,), (1,), unit=unit)

    def with_parameters(self, value) -> "Hysteresis":
        """This block (same ``u0``) with the operator ``value`` (a model dataclass, or a block).
        A compiled diagram accepts it if the memory keeps its size.

        Parameters
        ----------
        value : dataclass of piezokit.hysteresis or Hysteresis

        Returns
        -------
        Hysteresis
        """
        if isinstance(value, Hysteresis):
            return self._same_block(value, "a hysteresis model")
        try:
            return Hysteresis(value, self.name, u0=self.u0, unit=self.unit)
        except ParameterError as exc:
            raise ParameterError(f"{self.name}: {exc}") from None

    def pack(self, dt):
        fp, ip, st = self.model.engine_spec(self.u0)
        fp = np.ascontiguousarray(fp, np.float64)
        ip = np.ascontiguousarray(ip, np.int64)
        st = np.ascontiguousarray(st, np.float64)
        head = np.array([self.code, len(fp), len(ip), len(st)], np.int64)
        return Packed(CODE, fp, np.concatenate([head, ip]), st.copy(), True)


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Advance the operator's memory with the input; y = its output."""
    nfp = ip[po + 1]
    nip = ip[po + 2]
    ns = ip[po + 3]
    sig[so] = _operator(ip[po], fp[fo:fo + nfp], ip[po + 4:po + 4 + nip], x[xo:xo + ns], sig[in_idx[io]], dt)

"""Continuous linear blocks (:class:`LTI` with dt = 0, :class:`Gain`, :class:`Sum`), merged at build
time into groups (:func:`piezokit.sim.diagram._merge_linear`); this kind is a group's state.

The augmented update ``[x; y]⁺ = [A_d; C A_d] x + [B_d; C B_d] u + [G; C G] δ`` (δ: the
increments of the nf first-order-hold inputs) is one matrix M of n+p rows and n+m+nf columns
applied to z = [x; u; δ]. The state holds ``[x; y]``, so the output phase
is a copy. ip = [n, m, p, nf, (input, mode, producer, element) per FOH input (mode 1
predicted: the fourth entry is the steps N of the delay that produces the input, else 0; mode 2
read ahead from a source: its element), then the
block-sparse index of the update: rows per block (8 or 16), nb, ptr (nb + 1), kept columns,
slot of each row]; fp holds, per block, the entries of each kept column
(:func:`piezokit.sim.diagram._blocks`): the update skips the columns that are exact zeros
in all the block's rows, and the rows are grouped into blocks by their patterns (merged
groups are mostly block-structured: 36 % nonzeros in the 40-state loop).
"""

from __future__ import annotations

import control
import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.sim.base import LinearBlock
from piezokit.sim.kinds import _linear as _la

CODE = 2
NAME = "lti"


def _as_statespace(name: str, sys) -> control.StateSpace:
    if isinstance(sys, control.TransferFunction):
        sys = control.ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise ParameterError(
            f"{name}: expected a python-control StateSpace or TransferFunction, got {type(sys).__name__}"
        )
    for m, lab in ((sys.A, "A"), (sys.B, "B"), (sys.C, "C"), (sys.D, "D")):
        if not np.all(np.isfinite(np.asarray(m, dtype=float))):
            raise ParameterError(f"{name}: matrix {lab} contains NaN or inf")
    return sys



class LTI(LinearBlock):
    """A linear system from python-control.

    Continuous systems (``sys.dt == 0``) are discretized exactly by ZOH at the plant step
    (after merging with the linear blocks they are wired to). Discrete systems
    (``sys.dt > 0``) run at their own sample period, which must be a whole multiple of the
    plant step, and hold their output between samples (a DAC).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        The system. Its input and output counts set the port widths.
    name : str
        Block name.
    unit : str
        Unit of the outputs.
    """

    def __init__(self, sys, name: str, *, unit: str = "") -> None:
        sys = _as_statespace(name, sys)
        if sys.dt is True:
            raise ParameterError(f"{name}: a discrete system needs a numeric sample period, got dt=True")
        self.sys = sys
        self.sample_period = float(sys.dt) if sys.dt else 0.0
        super().__init__(name, (sys.ninputs,), (sys.noutputs,), unit=unit)

    def with_parameters(self, value) -> "LTI":
        """This block with the system ``value`` (python-control StateSpace or TransferFunction,
        or an :class:`LTI` block of the same name); see :meth:`Block.with_parameters`.

        Parameters
        ----------
        value : control.StateSpace, control.TransferFunction or LTI

        Returns
        -------
        LTI
        """
        if isinstance(value, (control.StateSpace, control.TransferFunction)):
            try:
                return LTI(value, self.name, unit=self.unit)
            except ParameterError as exc:
                raise ParameterError(f"{self.name}: {exc}") from None
        return self._same_block(value, "a python-control StateSpace or TransferFunction, or an LTI block")

    @property
    def is_sampled(self) -> bool:
        """True for a discrete-time system (runs at its own sample period)."""
        return self.sample_period > 0

    def matrices(self):
        s = self.sys
        return (np.asarray(s.A, float).reshape(s.nstates, s.nstates),
                np.asarray(s.B, float).reshape(s.nstates, s.ninputs),
                np.asarray(s.C, float).reshape(s.noutputs, s.nstates),
                np.asarray(s.D, float).reshape(s.noutputs, s.ninputs))


class Gain(LinearBlock):
    """Static gain y = K u (K scalar or matrix).

    Parameters
    ----------
    gain : float or array_like, shape (p, m)
        The gain; a scalar applies to each of ``width`` elements.
    """

    def __init__(self, gain, name: str, *, width: int = 1, unit: str = "") -> None:
        k = np.asarray(gain, dtype=float)
        if k.ndim == 0:
            w = V.integer("width", width, minimum=1)
            k = float(V.real("gain", float(k))) * np.eye(w)
        elif k.ndim != 2:
            raise ParameterError(f"gain: expected a scalar or a 2-D matrix, got shape {k.shape}")
        if not np.all(np.isfinite(k)):
            raise ParameterError("gain: contains NaN or inf")
        self.k = k
        super().__init__(name, (k.shape[1],), (k.shape[0],), unit=unit)

    def with_parameters(self, value) -> "Gain":
        """This block with the gain ``value`` (a scalar, applied to each element, or a matrix
        of the same shape; or a :class:`Gain` block of the same name).

        Parameters
        ----------
        value : float, array_like or Gain

        Returns
        -------
        Gain
        """
        if isinstance(value, Gain):
            return self._same_block(value, "a gain")
        try:
            return Gain(value, self.name, width=self.k.shape[1], unit=self.unit)
        except (ParameterError, TypeError, ValueError) as exc:
            raise ParameterError(f"{self.name}: {exc}") from None

    def matrices(self):
        p, m = self.k.shape
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), self.k.copy()


class Sum(LinearBlock):
    """Summing junction y = Σ s_i u_i.

    Parameters
    ----------
    signs : str
        One ``+`` or ``-`` per input port, e.g. ``"+-"`` for a tracking error r − y.
    width : int
        Number of elements of each input and of the output.
    """

    def __init__(self, signs: str, name: str, *, width: int = 1, unit: str = "") -> None:
        if not isinstance(signs, str) or not signs or set(signs) - {"+", "-"}:
            raise ParameterError(f"signs: expected a string of '+' and '-', got {signs!r}")
        w = V.integer("width", width, minimum=1)
        self.signs = signs
        self.width = w
        super().__init__(name, [w] * len(signs), (w,), unit=unit)

    def matrices(self):
        w = self.width
        d = np.hstack([(1.0 if s == "+" else -1.0) * np.eye(w) for s in self.signs])
        return np.zeros((0, 0)), np.zeros((0, d.shape[1])), np.zeros((w, 0)), d


@njit(cache=True)
def foh_increment(w, prev, done, n_delay):
    """δ of a predicted first-order-hold input: w_k − w_{k−1}, zero while ``done`` (the steps of
    the run so far) ≤ ``n_delay`` (the steps of the delay producing the input, 0 if none): the
    first sample is held, and a delayed copy's first sample is held as the undelayed one's was.
    The one rule of both kernels (:mod:`._specialize_linear` emits a call to it)."""
    return w - prev if done > n_delay else 0.0


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Copy the outputs held in the augmented state."""
    ux = np.uint64(xo + ip[po])
    us = np.uint64(so)
    for i in range(np.uint64(no)):
        sig[us + i] = x[ux + i]


@njit(cache=True)
def update(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Advance the group's augmented state over the step: [x; y] = M z with z = [x; w; δ],
    M block-sparse (blocks of 8 or 16 rows, per block its nonzero columns, see
    :func:`piezokit.sim.diagram._blocks`), multiplied by the vector code of
    :func:`~piezokit.sim.kinds._linear.block_product_8` / ``_16`` (intrinsics: they compile
    into the kernel, where a helper call would pass every array as an exploded struct)."""
    n = ip[po]
    if n > 0:
        m = ip[po + 1]
        nf = ip[po + 3]
        na = n + no
        # z = [x; w; δ] in the scratch vector
        ux = np.uint64(xo)
        for j in range(np.uint64(n)):
            sx[j] = x[ux + j]
        un = np.uint64(n)
        ui = np.uint64(io)
        for j in range(np.uint64(ni)):
            sx[un + j] = sig[np.uint64(in_idx[ui + j])]
        if nf > 0:
            # δ of each first-order-hold input: read ahead (a source's next sample) or predicted
            # (w_k - w_{k-1}, zero on the first step of a run from rest, and for the output of
            # a delay of N steps on the first N + 1 steps: its first sample is then held as
            # the undelayed signal's was); the previous inputs and the count of steps done
            # live after the augmented state, at x[xo + na:]
            xp = np.uint64(xo + na)
            done = x[xp + np.uint64(nf)]
            row_next = k + 1 - k0
            for i in range(np.uint64(nf)):
                e = np.uint64(po + 4) + np.uint64(4) * i
                wj = sx[np.uint64(n + ip[e])]
                if ip[e + np.uint64(1)] == 2:
                    sb = np.uint64(ip[e + np.uint64(2)])
                    d = src_data[np.uint64(src_off[sb] + row_next * out_len[sb] + ip[e + np.uint64(3)])] - wj
                else:
                    d = foh_increment(wj, x[xp + i], done, ip[e + np.uint64(3)])
                    x[xp + i] = wj
                sx[np.uint64(n + m) + i] = d
            if done < 4.0e15:  # exact in float64 up to 2**53
                x[xp + np.uint64(nf)] = done + 1.0
        # [x; y]⁺ = M z, block by block into the scratch vector (whole blocks, rows grouped by
        # their pattern), then each of the na rows from its slot
        e0 = po + 4 + 4 * nf
        if ip[e0] == 8:
            _la.block_product_8(fp, fo, ip, e0, sx, su)
        else:
            _la.block_product_16(fp, fo, ip, e0, sx, su)
        nb = ip[e0 + 1]
        # unsigned indices: no negative-index wrap-around code in this copy
        slot = np.uint64(e0 + 3 + nb + ip[e0 + 2 + nb])
        uxo = np.uint64(xo)
        for i in range(np.uint64(na)):
            x[uxo + i] = su[np.uint64(ip[slot + i])]

"""Sources: samples computed chunk by chunk by the run loop (:class:`Source`, :class:`Step`,
:class:`Sine`, :class:`WhiteNoise`); the kernel copies the row of step k."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.sim.base import SourceBlock

CODE = 1
NAME = "source"

#: The exponent bits of a float64 (all set: ±inf or NaN).
_EXPONENT = 0x7FF0000000000000


@njit(cache=True)
def _all_finite(a):
    bits = a.view(np.int64)
    top = 0
    for i in range(bits.shape[0]):
        e = bits[i] & _EXPONENT
        top = e if e > top else top
    return top != _EXPONENT


def all_finite(a) -> bool:
    """True if no element of the float array ``a`` is ±inf or NaN (one compiled pass over the
    bits, without the temporary boolean array of ``np.isfinite``)."""
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return True
    if not a.flags.c_contiguous:
        return bool(np.all(np.isfinite(a)))
    return bool(_all_finite(a.reshape(-1)))


class Source(SourceBlock):
    """Signal given as a constant, samples, a (time, value) table, or a function of time.

    Parameters
    ----------
    values : float, array_like, callable, (t, v) tuple or scan trajectory
        - a scan trajectory of :mod:`piezokit.scan` (anything with ``reference(timepts)``
          returning the x and y arrays): a width-2 source [x_ref, y_ref] (m);
        - a scalar or 1-D vector: constant;
        - a callable ``f(t)`` of the time vector, returning shape (n,) or (n, width);
        - a tuple ``(t_table, v_table)``: linear interpolation, held beyond the table;
        - an ndarray with one row per plant step (at least as many as the run has steps).
    hold : {"linear", "zoh"}, optional
        Behaviour between plant steps as seen by linear groups (see :class:`SourceBlock`):
        default ``"zoh"``, exact for a signal that is constant over each step (arrays of DAC
        samples, constants) and for jumps at a plant step (a step written with ``np.where``
        or as a table ``([0, t0 - 1e-9, t0, T], [0, 0, 1, 1])``). Give ``hold="linear"`` for
        a smooth signal (a scan line, a sine):
        the loop is then second-order in dt.
    """

    random = False

    def __init__(self, values, name: str, *, width: int | None = None, unit: str = "",
                 hold: str | None = None) -> None:
        if hold not in (None, "linear", "zoh"):
            raise ParameterError(f"hold: expected 'linear' or 'zoh', got {hold!r}")
        self.hold = hold or "zoh"
        if hasattr(values, "reference") and callable(values.reference):
            traj = values
            values = lambda t: np.column_stack(traj.reference(t))  # noqa: E731
            width = width or 2
        self.values = values
        if callable(values):
            w = width or 1
        elif isinstance(values, tuple):
            if len(values) != 2:
                raise ParameterError(f"{name}: a table source is a (t, v) pair, got {len(values)} items")
            tt = V.time_vector(f"{name}: table time", values[0])
            vv = np.asarray(values[1], dtype=float)
            vv = vv.reshape(len(vv), -1) if vv.ndim <= 2 else vv
            if vv.shape[0] != len(tt):
                raise ParameterError(f"{name}: table has {len(tt)} times and {vv.shape[0]} values")
            V.finite_array(f"{name}: table values", vv, ndim=2)
            self._table = (tt, vv)
            w = vv.shape[1]
        else:
            a = np.asarray(values, dtype=float)
            if not all_finite(a):
                raise ParameterError(f"{name}: values contain NaN or inf")
            w = 1 if a.ndim == 0 else (a.shape[0] if a.ndim == 1 and width and width > 1 and a.shape[0] == width
                                       else (1 if a.ndim == 1 else a.shape[1]))
            if width is not None and w != width:
                raise ParameterError(f"{name}: values have width {w}, expected {width}")
        super().__init__(name, w, unit)

    def check_steps(self, n):
        v = self.values
        if callable(v) or isinstance(v, tuple):
            return
        a = np.asarray(v, dtype=float)
        if not (a.ndim == 0 or (a.ndim == 1 and a.shape[0] == self.outputs[0].width and a.shape[0] > 1)):
            if a.shape[0] < n:
                raise ParameterError(
                    f"{self.name}: {a.shape[0]} samples given, the run needs {n} (one per plant step)")

    def chunk(self, start, t, rng, dt):
        v = self.values
        if callable(v) or isinstance(v, tuple):
            return self.samples(t, rng)
        a = np.asarray(v, dtype=float)
        w = self.outputs[0].width
        if a.ndim == 0 or (a.ndim == 1 and a.shape[0] == w and w > 1):
            return self.samples(t, rng)
        a = a.reshape(a.shape[0], -1)[start:start + len(t)]
        if a.shape[0] < len(t):  # the row after the run's last step (never read for a held source)
            a = np.vstack([a, np.repeat(a[-1:], len(t) - a.shape[0], axis=0)])
        if not all_finite(a):
            raise ParameterError(f"{self.name}: samples contain NaN or inf")
        return np.ascontiguousarray(a, dtype=float)

    def samples(self, t, rng):
        n, w = len(t), self.outputs[0].width
        v = self.values
        if callable(v):
            out = np.asarray(v(t), dtype=float)
            if out.shape == (n,) and w == 1:
                out = out[:, None]
            if out.shape != (n, w):
                raise ParameterError(f"{self.name}: function returned shape {out.shape}, expected ({n}, {w})")
        elif isinstance(v, tuple):
            tt, vv = self._table
            out = np.column_stack([np.interp(t, tt, vv[:, j]) for j in range(w)])
        else:
            a = np.asarray(v, dtype=float)
            if a.ndim == 0 or (a.ndim == 1 and a.shape[0] == w and w > 1):
                out = np.broadcast_to(a.reshape(1, w), (n, w))
            else:
                a = a.reshape(a.shape[0], -1)
                if a.shape[0] < n:
                    raise ParameterError(
                        f"{self.name}: {a.shape[0]} samples given, the run needs {n} (one per plant step)")
                out = a[:n]
        if not all_finite(out):
            raise ParameterError(f"{self.name}: samples contain NaN or inf")
        return np.ascontiguousarray(out, dtype=float)


class Step(SourceBlock):
    """Step of ``amplitude`` at time ``t0`` (s) on top of ``offset``."""

    random = False

    def __init__(self, amplitude: float, name: str, *, t0: float = 0.0, offset: float = 0.0,
                 unit: str = "") -> None:
        self.amplitude = V.real("amplitude", amplitude)
        self.t0 = V.nonnegative("t0", t0)
        self.offset = V.real("offset", offset)
        super().__init__(name, 1, unit)

    def samples(self, t, rng):
        # in place (one array, not four: a chunk's temporaries cost page faults); same operations
        out = (t >= self.t0 - 1e-15).astype(float)
        out *= self.amplitude
        out += self.offset
        return out[:, None]


class Sine(SourceBlock):
    """``offset + amplitude sin(2π frequency t + phase)``; frequency in Hz, phase in rad."""

    random = False

    hold = "linear"

    def __init__(self, amplitude: float, frequency: float, name: str, *, phase: float = 0.0,
                 offset: float = 0.0, unit: str = "") -> None:
        self.amplitude = V.real("amplitude", amplitude)
        self.frequency = V.positive("frequency", frequency)
        self.phase = V.real("phase", phase)
        self.offset = V.real("offset", offset)
        super().__init__(name, 1, unit)

    def samples(self, t, rng):
        # in place (one array, not five: a chunk's temporaries cost page faults); same operations
        out = np.multiply(2 * np.pi * self.frequency, t)
        out += self.phase
        np.sin(out, out=out)
        out *= self.amplitude
        out += self.offset
        return out[:, None]


class WhiteNoise(SourceBlock):
    """Band-limited white noise of one-sided amplitude spectral density ``asd``.

    The samples are independent Gaussians held over each plant step dt, with standard
    deviation σ = asd / sqrt(2 dt): their one-sided PSD is asd² up to the Nyquist frequency
    1/(2 dt). Example: a current-sensor noise of 10 mV/√Hz is ``WhiteNoise(10e-3, ...)``.

    Parameters
    ----------
    asd : float
        Amplitude spectral density (unit/√Hz, >= 0).
    width : int
        Number of independent channels.
    """

    def __init__(self, asd: float, name: str, *, width: int = 1, unit: str = "") -> None:
        self.asd = V.nonnegative("asd", asd)
        super().__init__(name, width, unit)

    def with_parameters(self, value) -> "WhiteNoise":
        """This source with the amplitude spectral density ``value`` (or a block).

        Parameters
        ----------
        value : float or WhiteNoise

        Returns
        -------
        WhiteNoise
        """
        if isinstance(value, WhiteNoise):
            return self._same_block(value, "an ASD")
        try:
            return WhiteNoise(value, self.name, width=self.outputs[0].width, unit=self.unit)
        except ParameterError as exc:
            raise ParameterError(f"{self.name}: {exc}") from None

    def samples(self, t, rng):
        return self.chunk(0, t, rng, t[1] - t[0] if len(t) > 1 else 1.0)

    def chunk(self, start, t, rng, dt):
        sigma = self.asd / math.sqrt(2.0 * dt)
        return sigma * rng.standard_normal((len(t), self.outputs[0].width))


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """Copy this step's samples."""
    base = np.uint64(src_off[b] + (k - k0) * no)
    us = np.uint64(so)
    for i in range(np.uint64(no)):
        sig[us + i] = src_data[base + i]

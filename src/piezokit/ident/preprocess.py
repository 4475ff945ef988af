"""Preprocessing of hysteresis records, seed 004 §3.1.

Seed 004 filters the output with a median filter, abandons the initial hysteresis loop
(the first 20 000 of 60 000 samples, keeping the middle 40 000) and aligns the output
symmetric around zero. :func:`preprocess` does the three steps; each is also available alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError


def median_filter(y, width: int = 5) -> np.ndarray:
    """Running median of odd ``width`` samples (``scipy.signal.medfilt``, zero-padded ends
    replaced by the shrinking-window median so the first and last samples are not pulled
    towards 0)."""
    y = V.finite_array("y", y)
    w = V.integer("width", width, minimum=1)
    if w % 2 == 0:
        raise DataError(f"width: the median filter width must be odd, got {w}")
    if w == 1:
        return y.copy()
    from scipy.signal import medfilt      # imported here: scipy.signal takes seconds to import

    out = medfilt(y, w)
    h = w // 2
    for i in range(min(h, y.shape[0])):
        out[i] = np.median(y[: i + h + 1])
        out[-1 - i] = np.median(y[y.shape[0] - 1 - i - h:])
    return out


def first_loop_end(u) -> int:
    """Index where the first full input cycle ends: the second return to the starting
    direction after two reversals (first loop = initial loading + one reversal + return)."""
    u = V.finite_array("u", u, min_len=3)
    d = np.sign(np.diff(u))
    d = d[d != 0]
    idx = np.flatnonzero(np.diff(u) != 0)
    if d.size < 3:
        raise DataError("u: the record has no input reversal, there is no first loop to discard")
    rev = np.flatnonzero(d[1:] != d[:-1]) + 1      # positions (in d) where the direction changes
    if rev.size < 2:
        raise DataError("u: the record has fewer than two input reversals, it holds no complete loop")
    return int(idx[rev[1]]) + 1


def centre(y) -> np.ndarray:
    """Shift ``y`` so that it is symmetric around zero: y - (max + min)/2."""
    y = V.finite_array("y", y)
    return y - 0.5 * (y.max() + y.min())


@dataclass(frozen=True, eq=False)
class Preprocessed:
    """Output of :func:`preprocess`.

    Attributes
    ----------
    time, input, output : ndarray
        The retained samples (time may be None when not given).
    start : int
        Index of the first retained sample in the original record.
    shift : float
        The constant subtracted from the (filtered) output to centre it.
    """

    time: np.ndarray | None
    input: np.ndarray
    output: np.ndarray
    start: int
    shift: float


def preprocess(u, y, t=None, median_width: int = 5, discard_first_loop: bool = True,
               centre_output: bool = True) -> Preprocessed:
    """Seed 004 §3.1: median-filter the output, discard the first loop, centre the output.

    Parameters
    ----------
    u, y : array_like, shape (N,)
        Input and measured output.
    t : array_like, shape (N,), optional
        Time (s), checked strictly increasing.
    median_width : int
        Odd median filter width (1 disables it).
    discard_first_loop : bool
        Drop the samples up to the end of the first input cycle (:func:`first_loop_end`).
    centre_output : bool
        Subtract (max + min)/2 of the retained output.

    Returns
    -------
    Preprocessed
    """
    u = V.finite_array("u", u)
    y = V.finite_array("y", y)
    V.same_length(u=u, y=y)
    if t is not None:
        t = V.time_vector("t", t)
        V.same_length(t=t, u=u)
    yf = median_filter(y, median_width)
    start = first_loop_end(u) if discard_first_loop else 0
    yk = yf[start:]
    shift = 0.5 * (yk.max() + yk.min()) if centre_output else 0.0
    return Preprocessed(None if t is None else t[start:], u[start:], yk - shift, start, float(shift))


def _schmitt_crossings(u: np.ndarray, band: float = 0.25) -> np.ndarray:
    """Indices where the de-meaned input crosses its mid-range, with hysteresis ±band·ptp.

    The state is +1 once u >= mid + band·ptp, -1 once u <= mid - band·ptp, and keeps its
    value in between, so noise near the middle does not count as crossings. Returns the
    indices where the state changes (the first defined state is not a change).
    """
    mid = 0.5 * (u.max() + u.min())
    h = band * np.ptp(u)
    s = np.zeros(u.shape[0], dtype=np.int8)
    s[u >= mid + h] = 1
    s[u <= mid - h] = -1
    k = np.flatnonzero(s)
    if k.size == 0:
        return np.zeros(0, dtype=np.int64)
    sk = s[k]
    change = np.flatnonzero(sk[1:] != sk[:-1]) + 1
    return k[change]


def warmup_samples(u, t=None, seconds: float | None = None) -> int:
    """Number of leading samples that initialise the operator memory (the warm-up).

    A fit simulates the operators from the first sample but leaves the warm-up out of the
    cost (the fits' ``skip``), because the memory the record started with is unknown.

    By default the warm-up is the input's first full excursion: it ends at the input's second
    reversal. Reversals are found robustly against noise: the de-meaned input (minus its
    mid-range (max + min)/2) crosses zero with a hysteresis band of ±25 % of the range, and
    each half-cycle between crossings holds one extreme. The extreme of the first, partial
    half-cycle counts as a reversal only if it differs from the first sample by more than 5 %
    of the range (otherwise the record began at or just after it, going away from it). By
    the second reversal the input has swept from one extreme to the other, which sets the
    memory of every play of threshold up to half that sweep, whatever memory the record
    started with. A record with too few crossings (a step, a ramp, a creep record) has no
    full cycle: the warm-up is 0.

    Parameters
    ----------
    u : array_like, shape (N,)
        Input samples.
    t : array_like, shape (N,), optional
        Time (s); needed with ``seconds``.
    seconds : float, optional
        Warm-up duration (s) instead of the detected cycle (0 disables the warm-up).

    Returns
    -------
    int
        Samples in the warm-up, 0 <= k < N.
    """
    u = V.finite_array("u", u, min_len=1)
    if seconds is not None:
        seconds = V.nonnegative("warmup", seconds)
        if seconds == 0.0:
            return 0
        if t is None:
            raise DataError("warmup: a warm-up in seconds needs a time column")
        t = V.finite_array("t", t)
        k = int(np.searchsorted(t, t[0] + seconds, side="left"))
        if k >= u.shape[0]:
            raise DataError(f"warmup: {seconds:g} s is longer than the record ({t[-1] - t[0]:g} s)")
        return k
    if u.shape[0] < 3 or np.ptp(u) == 0.0:
        return 0
    c = _schmitt_crossings(u)[:3]              # three half-cycles are enough
    bounds = np.r_[0, c]                       # half-cycles [bounds[j], bounds[j+1])
    extremes = []
    for j in range(c.size):
        seg = u[bounds[j]:bounds[j + 1]]
        upper = u[c[j]] < u[bounds[j]] if j == 0 else u[c[j]] < u[c[j - 1]]   # a maximum before a fall
        extremes.append(int(bounds[j] + (np.argmax(seg) if upper else np.argmin(seg))))
    if extremes and abs(u[extremes[0]] - u[0]) <= 0.05 * np.ptp(u):
        extremes = extremes[1:]                # the record began at (or just after) that extreme
    if len(extremes) < 2:
        return 0
    return extremes[1] + 1


@dataclass(frozen=True)
class RecordStart:
    """How a record begins: a rest (constant input) and/or a step.

    Attributes
    ----------
    rest_samples : int
        Leading samples whose input stays within ``tolerance`` of the first one (0: none;
        fewer than 10 samples do not count as a rest).
    rest_s : float or None
        Duration of the rest (s), None without a time column or without a rest.
    step : float or None
        Size of a jump right after the rest (or at the first sample), input units, when it
        exceeds ``step_fraction`` of the input range in one sample; else None.
    step_at : int or None
        Index of the sample after the jump.
    step_at_s : float or None
        Time of that sample (s) from the record start.
    """

    rest_samples: int
    rest_s: float | None
    step: float | None
    step_at: int | None
    step_at_s: float | None

    def describe(self) -> list[str]:
        """Sentences for the text output (empty when the record starts neither way)."""
        lines = []
        if self.rest_samples:
            dur = f" ({self.rest_s:.4g} s)" if self.rest_s is not None else ""
            lines.append(f"the record starts with a rest: constant input for {self.rest_samples} samples{dur}")
        if self.step is not None:
            at = f" at {self.step_at_s:.4g} s" if self.step_at_s is not None else ""
            lines.append(f"the input steps by {self.step:.4g}{at} (sample {self.step_at})")
        return lines

    def to_dict(self) -> dict:
        """JSON-ready form (None for what is absent)."""
        return {"rest": ({"samples": self.rest_samples, "duration_s": self.rest_s} if self.rest_samples else None),
                "step": ({"size": self.step, "at_sample": self.step_at, "at_s": self.step_at_s}
                         if self.step is not None else None)}


def record_start(u, t=None, tolerance: float = 1e-3, step_fraction: float = 0.1,
                 min_rest: int = 10) -> RecordStart:
    """Detect a leading constant-input segment (rest) and a step at the start of a record.

    Parameters
    ----------
    u : array_like, shape (N,)
        Input samples.
    t : array_like, shape (N,), optional
        Time (s), for durations.
    tolerance : float
        A rest is a run of samples within ``tolerance · ptp(u)`` of the first sample.
    step_fraction : float
        A step is a one-sample jump larger than ``step_fraction · ptp(u)`` right after the
        rest (or at the first sample when there is none).
    min_rest : int
        Shortest run of constant samples reported as a rest.

    Returns
    -------
    RecordStart
    """
    u = V.finite_array("u", u, min_len=1)
    span = float(np.ptp(u))
    n = u.shape[0]
    if span == 0.0:
        rest = n
    else:
        moved = np.flatnonzero(np.abs(u - u[0]) > tolerance * span)
        rest = int(moved[0]) if moved.size else n
    rest_samples = rest if rest >= min_rest else 0
    rest_s = None
    if t is not None and rest_samples:
        t = V.finite_array("t", t)
        rest_s = float(t[min(rest, n - 1)] - t[0])
    step = step_at = step_at_s = None
    k = rest_samples if rest_samples else 0     # the jump from sample k-1 to k (or 0 to 1)
    k = max(k, 1)
    if span > 0.0 and k < n and abs(u[k] - u[k - 1]) > step_fraction * span:
        step, step_at = float(u[k] - u[k - 1]), int(k)
        step_at_s = float(t[k] - t[0]) if t is not None else None
    return RecordStart(rest_samples, rest_s, step, step_at, step_at_s)


def window_slice(t, t0: float | None, t1: float | None) -> slice:
    """Samples with t0 <= t <= t1 (seconds, on the record's time axis).

    Parameters
    ----------
    t : array_like, shape (N,) or None
        Time (s) of the record; None when it has no time column (an error).
    t0, t1 : float or None
        Window bounds (s); None for the record's start or end.

    Returns
    -------
    slice
        Indices of the window (at least 2 samples).
    """
    if t is None:
        raise DataError("window: the record has no time column (give --time-col), a window is in seconds")
    t = V.finite_array("t", t, min_len=2)
    lo = t[0] if t0 is None else V.real("window start", t0)
    hi = t[-1] if t1 is None else V.real("window end", t1)
    if lo >= hi:
        raise DataError(f"window: start {lo:g} s must be before end {hi:g} s")
    tol = 0.5 * float(np.mean(np.diff(t)))
    if lo < t[0] - tol or hi > t[-1] + tol:
        raise DataError(f"window: {lo:g}:{hi:g} s is outside the record ({t[0]:g} to {t[-1]:g} s)")
    i0 = int(np.searchsorted(t, lo - 1e-9 * tol, side="left"))
    i1 = int(np.searchsorted(t, hi + 1e-9 * tol, side="right"))
    if i1 - i0 < 2:
        raise DataError(f"window: {lo:g}:{hi:g} s holds {i1 - i0} samples, at least 2 are needed")
    return slice(i0, i1)

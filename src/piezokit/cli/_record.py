"""Record preparation shared by ``fit``, ``compensate`` and ``validate``: load, window, warm-up.

- ``--window T0:T1`` keeps the samples with T0 <= t <= T1 (seconds on the record's time axis;
  either side may be empty for the record's start or end). Sample indices are not accepted:
  a window needs a time column.
- The warm-up is the first part of the (windowed) record: the operators are simulated over
  it but it is left out of the cost and of the metrics, because the memory the record
  started with is unknown. By default it is the input's first full excursion
  (:func:`piezokit.ident.preprocess.warmup_samples`); ``--warmup SECONDS`` sets it,
  ``--warmup 0`` turns it off, and ``--skip N`` gives it in samples instead.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from piezokit.errors import ParameterError

#: Records with at least this many samples report the stages of the work on stderr.
PROGRESS_SAMPLES = 200_000

#: Seconds between the "still fitting" lines of a long stage.
HEARTBEAT_S = 5.0


def parse_window(text: Optional[str]) -> tuple[Optional[float], Optional[float]] | None:
    """``"T0:T1"`` (seconds; either side may be empty) -> ``(t0, t1)``; None for no window."""
    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) != 2 or not (parts[0].strip() or parts[1].strip()):
            raise ValueError
        t0 = float(parts[0]) if parts[0].strip() else None
        t1 = float(parts[1]) if parts[1].strip() else None
    except ValueError:
        raise ParameterError(f"--window: expected T0:T1 in seconds (e.g. 0.1:0.5), got {text!r}") from None
    for v in (t0, t1):
        if v is not None and not np.isfinite(v):
            raise ParameterError(f"--window: bounds must be finite numbers, got {text!r}")
    if t0 is not None and t1 is not None and t0 >= t1:
        raise ParameterError(f"--window: T0 = {t0:g} s must be before T1 = {t1:g} s")
    return t0, t1


def parse_warmup(text: str) -> Optional[float]:
    """``"auto"`` -> None (detect the first input cycle); otherwise seconds >= 0."""
    if text.strip().lower() == "auto":
        return None
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"--warmup: expected 'auto' or a duration in seconds, got {text!r}") from None
    if not np.isfinite(v) or v < 0:
        raise ParameterError(f"--warmup: expected a duration >= 0 s, got {text!r}")
    return v


@dataclass(frozen=True, eq=False)
class Prepared:
    """A record ready for a fit or a prediction.

    Attributes
    ----------
    record : MeasuredData
        The windowed record (canonical units).
    window : tuple or None
        ``(t0, t1)`` of the kept samples (s), None without ``--window``.
    warmup : int
        Leading samples simulated but left out of the cost and metrics.
    warmup_source : str
        ``"first input cycle"``, ``"--warmup"``, ``"--skip"`` or ``"none"``.
    start : RecordStart
        Rest and step at the start of the (windowed) record.
    """

    record: object
    window: Optional[tuple]
    warmup: int
    warmup_source: str
    start: object

    def warmup_dict(self) -> dict:
        """JSON form of the warm-up."""
        t = self.record.time
        secs = float(t[self.warmup] - t[0]) if (t is not None and self.warmup) else (0.0 if t is not None else None)
        return {"samples": int(self.warmup), "duration_s": secs, "source": self.warmup_source}

    def notes(self) -> list[str]:
        """Text lines on the window, the record's start and the warm-up."""
        win = []
        if self.window is not None:
            win = [f"window: {self.window[0]:.6g} to {self.window[1]:.6g} s ({self.record.input.shape[0]} samples)"]
        return win + self.start.describe() + [self.describe_warmup()]

    def describe_warmup(self) -> str:
        """One sentence for the text output."""
        if self.warmup == 0:
            return "warm-up: none (operator memory from the model's initial state)"
        d = self.warmup_dict()
        dur = f", {d['duration_s']:.4g} s" if d["duration_s"] is not None else ""
        return f"warm-up: {self.warmup} samples{dur} ({self.warmup_source}), simulated but left out of the metrics"


def load_record(data: Path, time_col, input_col, output_col, time_unit, input_unit, output_unit):
    """Read a record (``piezokit.io.data.load_data``) with the command-line column options."""
    from piezokit.io.data import load_data

    return load_data(data, time_col=time_col or None, input_col=input_col, output_col=output_col,
                     time_unit=time_unit, input_unit=input_unit, output_unit=output_unit)


def prepare(d, window: Optional[str], warmup: str, skip: Optional[int], uses_warmup: bool) -> Prepared:
    """Window a loaded record and choose its warm-up.

    Parameters
    ----------
    d : MeasuredData
        The loaded record.
    window : str or None
        ``--window`` text.
    warmup : str
        ``--warmup`` text (``"auto"`` or seconds).
    skip : int or None
        ``--skip`` (samples); exclusive with an explicit ``--warmup``.
    uses_warmup : bool
        Whether the model kind starts with a warm-up by default (not creep).

    Returns
    -------
    Prepared
    """
    from piezokit.io.data import MeasuredData
    from piezokit.ident import preprocess as P

    bounds = parse_window(window)
    seconds = parse_warmup(warmup)
    win = None
    if bounds is not None:
        sl = P.window_slice(d.time, *bounds)
        d = MeasuredData(time=d.time[sl], input=d.input[sl], output=d.output[sl], source=d.source)
        win = (float(d.time[0]), float(d.time[-1]))
    n = d.input.shape[0]
    if skip is not None:
        if warmup.strip().lower() != "auto":
            raise ParameterError("--skip and --warmup: give one of them (both set the warm-up)")
        if skip < 0 or skip >= n:
            raise ParameterError(f"--skip: expected 0 <= skip < {n} (the samples in the record), got {skip}")
        k, source = int(skip), "--skip"
    elif seconds is not None:
        k, source = P.warmup_samples(d.input, d.time, seconds=seconds), "--warmup"
    elif uses_warmup:
        k, source = P.warmup_samples(d.input), "first input cycle"
    else:
        k, source = 0, "none"
    if k == 0:
        source = "none"
    return Prepared(d, win, k, source, P.record_start(d.input, d.time))


class Stages:
    """Stage lines on stderr (``fit pi: fitted ... [12.3 s]``) for large records.

    ``t0`` is the ``time.perf_counter()`` the elapsed times count from (the command's start).
    """

    def __init__(self, label: str, n_samples: int, t0: Optional[float] = None) -> None:
        self.label = label
        self.enabled = n_samples >= PROGRESS_SAMPLES
        self.t0 = time.perf_counter() if t0 is None else t0

    def __call__(self, message: str) -> None:
        """Write ``label: message [elapsed]`` on stderr when enabled."""
        if self.enabled:
            sys.stderr.write(f"{self.label}: {message} [{time.perf_counter() - self.t0:.1f} s]\n")
            sys.stderr.flush()

    @contextlib.contextmanager
    def heartbeat(self, message: str, every: Optional[float] = None):
        """While the body runs, write ``label: message ... [elapsed]`` every ``every`` seconds
        (default :data:`HEARTBEAT_S`).

        The lines come from a daemon thread; a numba kernel that holds the GIL delays them
        until it returns, so a line can come late but never claims progress that was not made
        (it reports only that the work is still running, and for how long).
        """
        if not self.enabled:
            yield
            return
        stop = threading.Event()
        every = HEARTBEAT_S if every is None else every

        def beat():
            while not stop.wait(every):
                self(f"{message} ...")

        th = threading.Thread(target=beat, daemon=True)
        th.start()
        try:
            yield
        finally:
            stop.set()
            th.join()


def display_unit(unit: str, kind: str) -> tuple[str, float]:
    """Label and divisor that show canonical values in the unit given on the command line."""
    from piezokit.io.data import unit_factor

    factor = unit_factor(f"{kind}_unit", unit)
    label = {"um": "µm", "1": ""}.get(unit, unit)
    return label, factor


def fmt_pct(value) -> str:
    """``"1.23"`` or ``"n/a"`` for NaN / None."""
    if value is None or not np.isfinite(value):
        return "n/a"
    return f"{value:.4g}"

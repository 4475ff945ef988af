"""Matplotlib helpers for simulation results (a ``Figure`` on the Agg canvas, no pyplot state).

Legends and axis labels are words for a reader ("reference position", "position (nm)"); the
signal names of a result (``z_ref``) are only keys. Pass ``labels`` to name each signal; a
signal without a label is shown under its name with underscores as spaces.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

_SCALES = {"m": (1e9, "nm"), "A": (1e9, "nA"), "V": (1.0, "V"), "": (1.0, "")}


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def scaled(values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """Values in a readable unit (m → nm, A → nA).

    Parameters
    ----------
    values : array_like
        Values in SI units.
    unit : str
        Their SI unit ("m", "A", "V", ...).

    Returns
    -------
    values : ndarray
        Scaled values.
    unit : str
        The unit they are now in.
    """
    k, u = _SCALES.get(unit, (1.0, unit))
    return np.asarray(values) * k, u


def signals_figure(result, panels: Sequence[Sequence[str]], *, title: str = "", time_unit: str = "ms",
                   labels: dict | None = None, ylabels: Sequence[str] | None = None):
    """The matplotlib Figure of :func:`plot_signals`: one subplot per panel against time.

    Parameters
    ----------
    result : SimulationResult
        The run (``time``, ``signals``, ``units``).
    panels : sequence of sequence of str
        Signal names per panel; signals in a panel should share a unit (metres are shown in
        nm, amperes in nA).
    title : str
        Figure title.
    time_unit : {"s", "ms", "us"}
        Unit of the time axis.
    labels : dict, optional
        Signal name → legend text in words ("z_ref" → "reference position"); a signal without
        one is shown under its name with underscores as spaces.
    ylabels : sequence of str, optional
        Per panel, the quantity on the y axis in words; the unit is appended in brackets.

    Returns
    -------
    matplotlib.figure.Figure
    """
    tk = {"s": 1.0, "ms": 1e3, "us": 1e6}[time_unit]
    fig = _figure((9, 2.4 * len(panels) + 0.6))
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)
    for i, (ax, names) in enumerate(zip(axes[:, 0], panels)):
        unit_txt = ""
        for n in names:
            v, unit_txt = scaled(result.signals[n], result.units.get(n, ""))
            ax.plot(result.time * tk, v, lw=1.0, label=(labels or {}).get(n, n.replace("_", " ")))
        what = ylabels[i] if ylabels else ""
        ax.set_ylabel(f"{what} ({unit_txt})" if what and unit_txt else (what or unit_txt))
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel(f"time ({time_unit})")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_signals(result, panels: Sequence[Sequence[str]], path: str | Path, *,
                 title: str = "", time_unit: str = "ms", labels: dict | None = None,
                 ylabels: Sequence[str] | None = None) -> Path:
    """One subplot per panel, each with the named signals of ``result`` against time.

    Parameters
    ----------
    result : SimulationResult
        The run (``time``, ``signals``, ``units``).
    panels : sequence of sequence of str
        Signal names per panel; signals in a panel should share a unit (metres are shown in
        nm, amperes in nA).
    path : str or Path
        PNG file written.
    title : str
        Figure title.
    time_unit : {"s", "ms", "us"}
        Unit of the time axis.
    labels : dict, optional
        Signal name → legend text in words ("z_ref" → "reference position").
    ylabels : sequence of str, optional
        Per panel, the quantity on the y axis in words; the unit is appended in brackets.

    Returns
    -------
    Path
        ``path``.
    """
    fig = signals_figure(result, panels, title=title, time_unit=time_unit, labels=labels, ylabels=ylabels)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_xy(x: np.ndarray, y: np.ndarray, path: str | Path, *, xlabel: str, ylabel: str,
            title: str = "", ref: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """An x–y plot (hysteresis loop, scan path), optionally over a reference curve.

    Parameters
    ----------
    x, y : ndarray
        The curve.
    path : str or Path
        PNG file written.
    xlabel, ylabel : str
        Axis labels in words, with units.
    title : str
        Figure title.
    ref : tuple of ndarray, optional
        A reference curve (x, y), drawn dashed and labelled "reference".

    Returns
    -------
    Path
        ``path``.
    """
    fig = _figure((5.5, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    if ref is not None:
        ax.plot(ref[0], ref[1], "k--", lw=0.8, label="reference")
    ax.plot(x, y, lw=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if ref is not None:
        ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path

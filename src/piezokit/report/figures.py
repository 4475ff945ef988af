"""Matplotlib helpers (Agg backend, no screen needed) for simulation results."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

_SCALES = {"m": (1e9, "nm"), "A": (1e9, "nA"), "V": (1.0, "V"), "": (1.0, "")}


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def scaled(values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """Values in a readable unit (m → nm, A → nA)."""
    k, u = _SCALES.get(unit, (1.0, unit))
    return np.asarray(values) * k, u


def plot_signals(result, panels: Sequence[Sequence[str]], path: str | Path, *,
                 title: str = "", time_unit: str = "ms", labels: dict | None = None) -> Path:
    """One subplot per panel, each with the named signals of ``result`` against time.

    Signals in a panel should share a unit; metres are shown in nm, amperes in nA.
    """
    plt = _mpl()
    tk = {"s": 1.0, "ms": 1e3, "us": 1e6}[time_unit]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.4 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, names in zip(axes[:, 0], panels):
        unit_txt = ""
        for n in names:
            v, unit_txt = scaled(result.signals[n], result.units.get(n, ""))
            ax.plot(result.time * tk, v, lw=1.0, label=(labels or {}).get(n, n))
        ax.set_ylabel(unit_txt)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel(f"time ({time_unit})")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_xy(x: np.ndarray, y: np.ndarray, path: str | Path, *, xlabel: str, ylabel: str,
            title: str = "", ref: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """An x–y plot (hysteresis loop, scan path), optionally over a reference curve."""
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    if ref is not None:
        ax.plot(ref[0], ref[1], "k--", lw=0.8, label="reference")
    ax.plot(x, y, lw=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

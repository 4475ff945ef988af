"""PNG figures of scan images and trajectories (matplotlib, Agg back-end, no pyplot state).

Lateral axes are drawn in nm (or µm when the image is wider than 5 µm); the colour bar is
labelled with the value's SI unit scaled to a readable prefix (pm, nm, µm for m; pA, nA for
A; mV, V for V). Images are drawn with y upwards (row 0 at the bottom).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from piezokit.errors import ParameterError

_PREFIXES = [(1e-15, "f"), (1e-12, "p"), (1e-9, "n"), (1e-6, "µ"), (1e-3, "m"), (1.0, ""), (1e3, "k")]


def si_scale(value: float, unit: str) -> tuple[float, str]:
    """Factor and prefixed unit for showing magnitudes around ``value``: (1e-9, "nm") for 3e-9 m."""
    v = abs(value)
    if not unit or v == 0 or not math.isfinite(v):
        return 1.0, unit
    best = _PREFIXES[0]
    for f, p in _PREFIXES:
        if v >= f:
            best = (f, p)
    return best[0], best[1] + unit


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _wrapped(title: str, fig, fontsize: float) -> str:
    """``title`` broken into lines that fit the figure's width (≈ 0.6 em per character)."""
    import textwrap

    chars = max(20, int(fig.get_figwidth() * 72 / (0.6 * fontsize)))
    return textwrap.fill(title, width=chars)


def image_figure(image, title: str | None = None, cmap: str = "afmhot"):
    """The matplotlib Figure of :func:`render_image_png` (physical axes, labelled colour bar).

    The title is the figure's title, above the image and its colour bar, and is wrapped to the
    figure's width, so a long title is never cut off.

    Parameters
    ----------
    image : ScanImage
        The image.
    title : str, optional
        Title; by default the coverage.
    cmap : str
        Matplotlib colour map.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from piezokit.scan.imaging import ScanImage

    if not isinstance(image, ScanImage):
        raise ParameterError(f"image: expected a ScanImage, got {type(image).__name__}")
    fxy, uxy = (1e-6, "µm") if max(image.xreal, image.yreal) > 5e-6 else (1e-9, "nm")
    finite = image.data[np.isfinite(image.data)]
    span = float(finite.max() - finite.min()) if finite.size else 0.0
    fz, uz = si_scale(span if span > 0 else (abs(finite).max() if finite.size else 0.0), image.units_z)
    fig = _figure((6.0, 5.0 * min(max(image.yreal / image.xreal, 0.5), 2.0) + 0.5))
    ax = fig.add_subplot(1, 1, 1)
    ext = [image.x0 / fxy, (image.x0 + image.xreal) / fxy, image.y0 / fxy, (image.y0 + image.yreal) / fxy]
    im = ax.imshow(image.data / fz, origin="lower", extent=ext, cmap=cmap, interpolation="nearest",
                   aspect="equal")
    ax.set_xlabel(f"x ({uxy})")
    ax.set_ylabel(f"y ({uxy})")
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    cax = make_axes_locatable(ax).append_axes("right", size="5%", pad=0.12)  # as tall as the image
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(f"z ({uz})")
    text = title if title is not None else f"coverage {100 * image.coverage:.1f} %"
    fig.suptitle(_wrapped(text, fig, 12.0), fontsize=12.0)
    fig.tight_layout()
    return fig


def render_image_png(image, path, title: str | None = None, cmap: str = "afmhot") -> Path:
    """Write ``image`` (a ScanImage) as a PNG with physical axes and a labelled colour bar.

    Parameters
    ----------
    image : ScanImage
        The image.
    path : str or Path
        PNG file written.
    title : str, optional
        Title (wrapped to the figure's width); by default the coverage.
    cmap : str
        Matplotlib colour map.

    Returns
    -------
    Path
    """
    fig = image_figure(image, title, cmap)
    out = Path(path)
    fig.savefig(out)
    return out


def render_path_png(path_obj, path, title: str | None = None, every: int = 1) -> Path:
    """Write a ScanPath as a PNG: x(t) and y(t) on the left, the x–y path on the right."""
    from piezokit.scan.trajectories import ScanPath

    if not isinstance(path_obj, ScanPath):
        raise ParameterError(f"path_obj: expected a ScanPath, got {type(path_obj).__name__}")
    if not isinstance(every, int) or every < 1:
        raise ParameterError(f"every: expected an integer >= 1, got {every!r}")
    p = path_obj
    span = max(np.ptp(p.x), np.ptp(p.y))
    f, u = (1e-6, "µm") if span > 5e-6 else (1e-9, "nm")
    fig = _figure((11.0, 4.5))
    a1 = fig.add_subplot(2, 2, 1)
    a2 = fig.add_subplot(2, 2, 3, sharex=a1)
    a3 = fig.add_subplot(1, 2, 2)
    s = slice(None, None, every)
    a1.plot(p.t[s], p.x[s] / f, lw=0.8)
    a1.set_ylabel(f"x ({u})")
    a2.plot(p.t[s], p.y[s] / f, lw=0.8, color="C1")
    a2.set_ylabel(f"y ({u})")
    a2.set_xlabel("t (s)")
    a3.plot(p.x[s] / f, p.y[s] / f, lw=0.5)
    a3.set_aspect("equal")
    a3.set_xlabel(f"x ({u})")
    a3.set_ylabel(f"y ({u})")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    return out

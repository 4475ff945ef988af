"""Figures in the spirit of seed 004 Figs. 5-9, the images (PNG + .gwy) and the HTML report."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piezokit.cases.afm import procedure as P
from piezokit.cases.results import pyplot, quantity_tables, save_figure
from piezokit.io.gwy import save_gwy
from piezokit.report.html import Figure, Report, write_html
from piezokit.scan import render_image_png


def fig_records(ident, out: Path) -> str:
    """The identification records (input vs preprocessed output) and the fit of eq 8."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for a, key, title in ((ax[0], "step1", "step I: 5 Hz, 150 V p-p"), (ax[1], "step2", "steps II-III: eq 9")):
        u, y = ident.records["pre"][key]
        a.plot(u, y, lw=0.4)
        a.set(xlabel="u (V)", ylabel="sensor x (µm, filtered, centred)", title=title)
        a.grid(alpha=0.3)
    f = ident.fit
    n = min(4000, f.measured.shape[0])
    t = np.arange(n) * 50e-6 * 1e3
    ax[2].plot(t, f.measured[:n], lw=0.8, label="u measured")
    ax[2].plot(t, f.predicted[:n], "--", lw=0.8, label="û (eq 8 model)")
    ax[2].set(xlabel="t (ms)", ylabel="V", title=f"identified model on eq 9, RMS {f.rms:.2f} V")
    ax[2].legend(fontsize=8)
    ax[2].grid(alpha=0.3)
    return save_figure(fig, out / "fig_identification.png")


def fig_verification(ident, out: Path) -> str:
    """Fig. 5: actual vs modelled input on a third record (10 + 17 + 29 Hz, 40 V each)."""
    plt = pyplot()
    v = ident.verification
    fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    n = 8000
    t = np.arange(n) * 50e-6
    ax[0].plot(t, v["u"][:n], lw=0.9, label="actual input")
    ax[0].plot(t, v["u_hat"][:n], "--", lw=0.9, label="modelled input")
    ax[0].set(ylabel="u (V)", title=f"Fig. 5 — model verification, RMS {v['rms_pct']:.2f} % of range")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, v["u_hat"][:n] - v["u"][:n], lw=0.7)
    ax[1].set(xlabel="t (s, from the first kept sample at 1 s)", ylabel="error (V)")
    for a in ax:
        a.grid(alpha=0.3)
    return save_figure(fig, out / "fig05_verification.png")


def fig_tracking(tracking, label: str, number: int, title: str, out: Path) -> str:
    """Figs. 6-8: desired and actual trajectory, tracking error, for each strategy."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    n = 8000
    ff = tracking[(label, "piinv")]
    t = ff.time[:n]
    ax[0].plot(t, ff.desired[:n], "k", lw=1.0, label="desired")
    for s in P.STRATEGIES:
        tr = tracking[(label, s)]
        ax[0].plot(t, tr.actual[:n], lw=0.7, label=f"actual, {P.LABELS[s]}")
        ax[1].plot(t, tr.error[:n], lw=0.7, label=f"{P.LABELS[s]} (95 %: {tr.p95:.2f} µm)")
    ax[0].set(ylabel="x at the sample (µm)", title=f"Fig. {number} — {title}")
    ax[1].axhline(2, color="k", ls=":", lw=0.8)
    ax[1].axhline(-2, color="k", ls=":", lw=0.8, label="paper: 'mostly < 2 µm'")
    ax[1].set(xlabel="t (s)", ylabel="error (µm)")
    for a in ax:
        a.legend(fontsize=7, ncol=2)
        a.grid(alpha=0.3)
    return save_figure(fig, out / f"fig{number:02d}_tracking_{label}.png")


def fig_images(imaging, out: Path) -> str:
    """Fig. 9: the four strategies' images (a) open loop (b) PID (c) PIINV (d) PIINV + PID."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(9.5, 9))
    for a, s, tag in zip(ax.ravel(), P.STRATEGIES, "abcd"):
        im = imaging.images[s]
        ext = [1e6 * im.x0, 1e6 * (im.x0 + im.xreal), 1e6 * im.y0, 1e6 * (im.y0 + im.yreal)]
        a.imshow(1e9 * im.data, origin="lower", extent=ext, cmap="afmhot")
        c = imaging.comparisons[s]
        a.set(title=f"({tag}) {P.LABELS[s]}: corr {c.correlation:.2f}", xlabel="x (µm)", ylabel="y (µm)")
        edges = np.arange(-12, 13, imaging.truth_period)
        for e in edges:
            if ext[0] <= e <= ext[1]:
                a.axvline(e, color="c", lw=0.6)
    fig.suptitle("Fig. 9 — spiral scans of the stripe grating (cyan: true stripe edges)")
    return save_figure(fig, out / "fig09_images.png")


def write_report(ident, tracking, imaging, quantities, out: Path, intro: str, sections) -> Path:
    """Write the figures, the PNG images, ``images.gwy`` and ``report.html``; return the html path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = [Figure(fig_records(ident, out), "Identification records (§4.1) after §3.1 preprocessing and the "
                   "fitted eq 8 model."),
            Figure(fig_verification(ident, out), "Fig. 5: actual vs modelled input on a verification record."),
            Figure(fig_tracking(tracking, "eq10", 6, "eq 10, 7 + 13 + 19 Hz", out), "Fig. 6 (eq 10)."),
            Figure(fig_tracking(tracking, "eq11", 7, "eq 11, 21 + 26 + 33 Hz", out), "Fig. 7 (eq 11)."),
            Figure(fig_tracking(tracking, "beyond", 8, "23 + 34 + 45 Hz, beyond the identification band", out),
                   "Fig. 8 (beyond the identification band)."),
            Figure(fig_images(imaging, out), "Fig. 9: images on the reference coordinates.")]
    for s in P.STRATEGIES:
        render_image_png(imaging.images[s], out / f"image_{s}.png", title=f"spiral, {P.LABELS[s]}")
    render_image_png(imaging.truth, out / "image_truth.png", title="grating (truth on the same grid)")
    save_gwy(out / "images.gwy", {P.LABELS[s]: imaging.images[s] for s in P.STRATEGIES} | {"truth": imaging.truth})
    tables = quantity_tables(quantities)
    rep = Report(title="Seed 004 — direct-inverse RDPI tracking control of an AFM tube scanner", intro=intro,
                 tables=tables, figures=tuple(figs), sections=tuple(sections))
    return write_html(rep, out / "report.html")

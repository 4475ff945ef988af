"""Figures (in the spirit of seed 001 Fig. 5, 7–9, 12–14, 16–18, 21, 25–27) and the HTML report."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np

from piezokit.cases.cantilever import characterize as C
from piezokit.cases.results import pyplot, quantity_tables, save_figure
from piezokit.report.html import Figure, Report, write_html


def _grid(title: str, rows=2, cols=2, size=(9.5, 7)):
    plt = pyplot()
    fig, ax = plt.subplots(rows, cols, figsize=size, squeeze=False)
    fig.suptitle(title)
    for a in ax.ravel():
        a.grid(alpha=0.3)
    return fig, ax


def fig_loops(s1, out: Path) -> str:
    fig, ax = _grid("Fig. 5 — hysteresis and couplings, 0.05 Hz sines (raw voltages)")
    for amp in (40, 20):
        my, mz = s1.data[f"raw_y_{amp}"], s1.data[f"raw_z_{amp}"]
        ax[0, 0].plot(my.v_y, my.y, lw=0.7, label=f"{amp} V")
        ax[0, 1].plot(my.v_y, my.z, lw=0.7, label=f"{amp} V")
        ax[1, 0].plot(mz.v_z, mz.y, lw=0.7, label=f"{amp} V")
        ax[1, 1].plot(mz.v_z, mz.z, lw=0.7, label=f"{amp} V")
    for a, (xl, yl) in zip(ax.ravel(), (("V_Y (V)", "Y (µm)"), ("V_Y (V)", "Z (µm)"), ("V_Z (V)", "Y (µm)"),
                                      ("V_Z (V)", "Z (µm)"))):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig05_hysteresis.png")


def fig_pi(s2, out: Path) -> str:
    fig, ax = _grid("Fig. 7 — PI model (n = 15) vs measurement; Fig. 8 — with PI⁻¹ in series", 2, 3, (13, 7))
    for j, axis in enumerate(("y", "z")):
        f = s2.data["fits"][axis]
        A = axis.upper()
        ax[j, 0].plot(f.input, f.measured, lw=0.7, label="measured")
        ax[j, 0].plot(f.input, f.predicted, "--", lw=0.9, label="PI model")
        ax[j, 0].set_xlabel(f"V_{A} (V)")
        ax[j, 0].set_ylabel(f"{A} (µm)")
        ax[j, 0].legend(fontsize=8)
        t, r, m = s2.data[f"comp_{axis}"]
        direct, cross = (m.y, m.z) if axis == "y" else (m.z, m.y)
        B = "Z" if axis == "y" else "Y"
        ax[j, 1].plot(r, direct, lw=0.7)
        ax[j, 1].plot(r, r, "k:", lw=0.7)
        ax[j, 1].set_xlabel(f"{A}_RH (µm)")
        ax[j, 1].set_ylabel(f"{A} (µm)")
        ax[j, 2].plot(r, cross, lw=0.7)
        ax[j, 2].set_xlabel(f"{A}_RH (µm)")
        ax[j, 2].set_ylabel(f"{B} (µm)")
    return save_figure(fig, out / "fig07_08_pi_compensation.png")


def fig_steps(steps: dict, title: str, name: str, out: Path, fit=None, t0=0.02) -> str:
    fig, ax = _grid(title)
    for j, axis in enumerate(("y", "z")):
        t, r, m = steps[axis]
        A = axis.upper()
        for i, (sig, lab) in enumerate(((m.y, "Y"), (m.z, "Z"))):
            a = ax[j, i]  # paper layout: a Y→Y, b Y→Z, c Z→Y, d Z→Z
            a.plot(1e3 * t, sig, lw=0.8, label="measured")
            a.set_title(f"{A} step → {lab}", fontsize=9)
            a.set_xlabel("time (ms)")
            a.set_ylabel(f"{lab} (µm)")
        if axis == "y" and fit is not None:
            tt = t[t >= t0] - t0
            y = np.asarray(control.step_response(fit.to_tf() * r[-1], tt).outputs).ravel()
            ax[0, 0].plot(1e3 * (tt + t0), y, "--", lw=0.8, label="eq 4 model (Fig. 12)")
            ax[0, 0].legend(fontsize=8)
    return save_figure(fig, out / name)


def fig_shaper(s3, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    for k, (t, r, m) in s3.data["shaped_steps"].items():
        if k in (1, 2, 4):
            lab = "no shaper" if k == 1 else f"{k}-impulse shaper"
            ax[0].plot(1e3 * t, m.y, lw=0.9 if k != 4 else 1.4, label=lab)
    ax[0].set_xlabel("time (ms)")
    ax[0].set_ylabel("Y (µm)")
    ax[0].set_title("Fig. 13 — Y step, with and without input shaping", fontsize=10)
    ax[0].legend(fontsize=8)
    f, m0, m4 = s3.data["harmonic"]
    ax[1].semilogx(f, 20 * np.log10(m0), "o-", ms=3, label="without shaper")
    ax[1].semilogx(f, 20 * np.log10(m4), "s-", ms=3, label="4-impulse shaper")
    ax[1].set_xlabel("frequency (Hz)")
    ax[1].set_ylabel("|Y / Y_R| (dB)")
    ax[1].set_title("Fig. 14 — harmonic response of Y", fontsize=10)
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3, which="both")
    return save_figure(fig, out / "fig13_14_shaper.png")


def fig_planes(s4, out: Path) -> str:
    fig, ax = _grid("Fig. 17 — static planes of the compensated system; Fig. 19 quadrilateral")
    for lev, r, y, z in s4.data["planes"]["y"]:
        ax[0, 0].plot(r, y, lw=0.7, label=f"Z_RV = {lev:g} µm")
        ax[0, 1].plot(r, z, lw=0.7, label=f"Z_RV = {lev:g} µm")
    for lev, r, y, z in s4.data["planes"]["z"]:
        ax[1, 0].plot(r, y, lw=0.7, label=f"Y_RV = {lev:g} µm")
        ax[1, 1].plot(r, z, lw=0.7, label=f"Y_RV = {lev:g} µm")
    q = s4.data["quad"]["y"]
    _, r0, y0, _ = s4.data["planes"]["y"][0]
    ia, ib = np.argmin(r0), np.argmax(r0)
    A, B = (r0[ia], y0[ia]), (r0[ib], y0[ib])
    for sa, sb in ((q.alpha_max, q.alpha_min), (q.alpha_min, q.alpha_max)):
        # the quadrilateral: sides of slopes sa from A and sb from B, meeting at a vertex
        x = (B[1] - A[1] + sa * A[0] - sb * B[0]) / (sa - sb)
        ax[0, 0].plot([A[0], x, B[0]], [A[1], A[1] + sa * (x - A[0]), B[1]], "k--", lw=0.8)
    ax[0, 0].plot([A[0], B[0]], [A[1], B[1]], "k:", lw=0.8)
    for a, (xl, yl) in zip(ax.ravel(), (("Y_RV (µm)", "Y (µm)"), ("Y_RV (µm)", "Z (µm)"), ("Z_RV (µm)", "Y (µm)"),
                                      ("Z_RV (µm)", "Z (µm)"))):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.legend(fontsize=7)
    return save_figure(fig, out / "fig17_static_planes.png")


def fig_creep(s4, out: Path) -> str:
    c = s4.data["creep"]
    fig, ax = _grid("Fig. 18 — creep of the compensated system (Y_RV = 20 µm, then Z_RV = 60 µm)")
    for a, key, lab in ((ax[0, 0], "y_y", "Y_RV → Y"), (ax[0, 1], "y_z", "Y_RV → Z"), (ax[1, 0], "z_y", "Z_RV → Y"),
                        (ax[1, 1], "z_z", "Z_RV → Z")):
        a.plot(c["t"], c[key], lw=0.7)
        a.set_title(lab, fontsize=9)
        a.set_xlabel("time (s)")
        a.set_ylabel("µm")
    return save_figure(fig, out / "fig18_creep.png")


def fig_armax(s4, out: Path, t0=0.02) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    for a, axis in zip(ax, ("y", "z")):
        t, r, m = s4.data["steps"][axis]
        sig = m.y if axis == "y" else m.z
        G = s4.data["G"][axis]
        tt = t[t >= t0] - t0
        y = np.asarray(control.step_response(G * r[-1], tt).outputs).ravel()
        a.plot(1e3 * t, sig, lw=0.8, label="measured")
        a.plot(1e3 * (tt + t0), y, "--", lw=1.0, label="α·D(s) identified (eq 16)")
        a.set_xlabel("time (ms)")
        a.set_ylabel(f"{axis.upper()} (µm)")
        a.set_title(f"Fig. 21 — {axis.upper()}_RV step", fontsize=10)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig21_armax.png")


def fig_series(s6, out: Path) -> str:
    res = s6.data["series"]
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for a, axis in zip(ax, ("Y", "Z")):
        a.plot(res.time, res[f"ref_{axis}"], "k--", lw=0.8, label=f"{axis}_R")
        a.plot(res.time, res[axis], lw=0.9, label=axis)
        a.set_ylabel(f"{axis} (µm)")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    ax[1].set_xlabel("time (s)")
    fig.suptitle("Fig. 25 — closed loop (feedforward + H∞ feedback) on the virtual cantilever")
    return save_figure(fig, out / "fig25_closed_loop_steps.png")


def fig_zoom(s6, out: Path) -> str:
    res = s6.data["series"]
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    for rd in s6.data["readings"]:
        a = ax[0] if rd["axis"] == "y" else ax[1]
        sig = res["Y"] if rd["axis"] == "y" else res["Z"]
        w = (res.time >= rd["t0"] - 0.005) & (res.time < rd["t0"] + 0.2)
        a.plot(1e3 * (res.time[w] - rd["t0"]), (sig[w] - rd["from"]) / (rd["to"] - rd["from"]), lw=0.9,
               label=f"{rd['from']:+g} → {rd['to']:+g} µm")
    for a, axis in zip(ax, ("Y", "Z")):
        a.axhspan(1 - C.SETTLING_BAND, 1 + C.SETTLING_BAND, color="0.85")
        a.set_xlabel("time after the step (ms)")
        a.set_ylabel(f"normalized {axis}")
        a.set_title(f"Fig. 26 — zoom of the {axis} steps (5 % band shaded)", fontsize=10)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig26_zoom.png")


def fig_harmonic(s6, out: Path) -> str:
    f, h = s6.data["harmonic"]
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    ax[0].semilogx(f, h["YY"], "o-", ms=3, label="|Y/Y_R|")
    ax[0].semilogx(f, h["ZY"], "s-", ms=3, label="|Z/Y_R|")
    ax[0].axhline(-30, color="k", ls=":", lw=0.8)
    ax[1].semilogx(f, h["ZZ"], "o-", ms=3, label="|Z/Z_R|")
    ax[1].semilogx(f, h["YZ"], "s-", ms=3, label="|Y/Z_R|")
    ax[1].axhline(-20, color="k", ls=":", lw=0.8)
    for a, t in zip(ax, ("Fig. 27-a — Y_R sine of 20 µm", "Fig. 27-b — Z_R sine of 60 µm")):
        a.set_xlabel("frequency (Hz)")
        a.set_ylabel("magnitude (dB)")
        a.set_title(t, fontsize=10)
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig27_harmonic.png")


def fig_force(s6, out: Path) -> str:
    res = s6.data["force"]
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for a, axis, lim in zip(ax, ("Y", "Z"), (1.0, 2.0)):
        a.plot(res.time, res[axis], lw=0.9)
        a.axhspan(-lim, lim, color="0.88")
        a.set_ylabel(f"{axis} (µm)")
        a.grid(alpha=0.3)
    ax[1].set_xlabel("time (s)")
    fig.suptitle("Manipulation forces in regulation: F_Y = 20 mN at 0.05 s, F_Z = 5 mN at 0.35 s")
    return save_figure(fig, out / "force_rejection.png")


def write_report(steps: dict, quantities: list, out: Path, intro: str, sections) -> Path:
    """All figures and ``report.html`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    s1, s2, s3, s4, s6 = (steps[k] for k in ("1", "2", "3", "4", "6"))
    figs = [
        Figure(fig_loops(s1, out), "Fig. 5: raw hysteresis V→Y, V→Z at 40 V and 20 V, 0.05 Hz"),
        Figure(fig_pi(s2, out), "Fig. 7–8: identified PI models; loops with the PI inverse in series"),
        Figure(fig_steps(s3.data["steps"], "Fig. 9 — steps of the hysteresis-compensated system (Y_RH = 20, "
                         "Z_RH = 60 µm)", "fig09_steps.png", out, fit=s3.data["fit2"]),
               "Fig. 9 / 12: step responses and the identified second-order model of Y"),
        Figure(fig_shaper(s3, out), "Fig. 13–14: input shaping (eq 5) in the time and frequency domains"),
        Figure(fig_steps(s4.data["steps"], "Fig. 16 — steps of the compensated system (Y_RV = 20, Z_RV = 60 µm)",
                         "fig16_steps.png", out), "Fig. 16: steps of the system of Fig. 15"),
        Figure(fig_planes(s4, out), "Fig. 17 / 19: static planes and the quadrilateral of the nominal Y loop"),
        Figure(fig_creep(s4, out), "Fig. 18: creep"),
        Figure(fig_armax(s4, out), "Fig. 21: identified D_YY, D_ZZ (scaled by α) against the steps"),
        Figure(fig_series(s6, out), "Fig. 25: closed-loop step series"),
        Figure(fig_zoom(s6, out), "Fig. 26: zoom of each closed-loop step"),
        Figure(fig_harmonic(s6, out), "Fig. 27: closed-loop harmonic responses"),
        Figure(fig_force(s6, out), "Manipulation-force rejection (the d of eq 17–18)"),
    ]
    rep = Report(title="Seed 001 — 2-DOF piezocantilever: PI compensation, ZV shaping, decoupled H∞",
                 intro=intro,
                 tables=quantity_tables(quantities),
                 figures=tuple(figs), sections=tuple(sections))
    return write_html(rep, out / "report.html")

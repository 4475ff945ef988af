"""Figures (in the spirit of seed 002 Fig 3, 5–6, 12, 20, 25, 26) and the HTML report."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piezokit.cases.results import pyplot, quantity_tables, save_figure
from piezokit.report.html import Figure, Report, Table, write_html

READINGS = (
    ("Readings of the paper",
     "Garbled or unstated parts and the reading used: the PRBS amplitude and the ARMAX orders are not given "
     "(±1.5 V around 50 V; na = nb ∈ {6, 8, 10, 12}, nc = 2, nk ∈ {1, 2} chosen by simulation fit on a held-out "
     "30 % of the record, the fewest parameters within 1 point of the best; records high-passed at 300 Hz because "
     "the slow part is hysteresis). With na = nb = 6 fixed, one pole pair fell between the first two modes "
     "(3130 Hz for both): the high-pass and the noise colour take poles too. The 50 Hz MPI sines are one-sided, v = A(1 − cos)/2 for A = 100 V and 50 V. a_m, a_M "
     "of Fig 6 are the 1st/99th percentiles of the local slope of the identified 100 V loop and a0 = (a_m + a_M)/2. "
     "T_r is the identified input delay (nk samples). The weights W1, W2, Wd of eq 1 are not printed: ours follow "
     "the §3.2 specs (see procedure.scanning_weights); Wt = W_I puts eq 7 into the synthesis. 'Response time' is "
     "read as the 5 % settling time. The f/u law is u = min(K_u|e|, 5 V), f = min(K_f|e|, 20 kHz), d = sign(e), "
     "gains searched on the 1 mm step as the paper tunes them ('by trial and error' on 1 mm): a 5 × 5 log grid over "
     "K_u ∈ [0.1, 10]/(20 a0) (20 a0 K_u = 1 makes one sawtooth stroke equal the error) and K_f ∈ [f_max/100 µm, "
     "f_max/5 nm] (the error above which f saturates, from a tenth of the step to the encoder resolution), then "
     "Nelder-Mead in log space; kept: the trial with final error < 50 nm and overshoot < 5 % of smallest final "
     "error (the search raises an error when none qualifies; table below). m(t) decreases linearly (20 → 0.2 µm over "
     "4.05 s, not 'to less than 1 µm' over an unstated time, to keep the run short). Internal model: the offline "
     "loop K–G_nx is driven by ε_off = G_nx(v_step − v_K), i.e. the current position taken in the piezo frame; "
     "see mixed.py for the rejected first reading."),
    ("The virtual plant",
     "24-play asymmetric MPI piezo (≈ 2.3 µm at 100 V), LuGre contact with a 20 g slider (bristle mode 2061 Hz, "
     "F_c = 1 N, F_s = 1.3 N), two structural modes (3652, 6761 Hz) on the measured position, 40 µs encoder delay, "
     "5 nm quantization, 2 µs plant step, 25 kHz board. The procedure only sees Bench.measure / Bench.run_loop."),
    ("Known shortfalls",
     "Stepping speed: the bench's full stepping speed (5 V, 20 kHz) is measured open loop and printed; 0.95 mm at "
     "that speed bounds the 1 mm response time from below (about 35 ms against the paper's 26.9 ms), whatever the "
     "gains. Response times of the shorter steps: measured open loop, the slider coasts about 8 µm after a "
     "full-speed drive stops (the coasting row), more than the 5 % band of the 100 µm (5 µm) and 50 µm (2.5 µm) "
     "steps. The search table shows the trade-off the f/u law leaves: every trial within 50 nm on 1 mm overshoots "
     "by more than 10 µm (they keep the full 5 V until 5 V/K_u ≈ 2 µm from the target, then coast), and every "
     "trial overshooting less than 5 µm stalls at least 0.4 µm short (low K_f or K_u: the sawtooth no longer "
     "slips at small errors). So the 100 and 50 µm steps enter their band in about the paper's response time "
     "(first-entry rows) and their response time adds the way back. The other reading of the paper's tuning "
     "criterion (least overshoot among the precise trials) was run and is not kept: it lowers the overshoot by "
     "0.7 µm only, leaves 100 / 50 µm at 7.7 / 6.8 ms, and raises the stepping-only resolution to 52 nm and the "
     "switch transient to 126 nm (stepping.py). Vibration (I) as the paper's '< 80 nm' row is the peak tracking "
     "error after the switch: it is the error the stepping loop hands over at the switching sample (a row) plus "
     "about 1 nm; the scanning loop removes it within about 3 ms, and the 'added by the switch' rows (peak after "
     "minus the peak over the 2 ms before) are ≤ 0 with the internal model and tens of nm with a cold start. The "
     "miss of 80 nm is therefore the stepping loop's tracking error on the 1.2 µm sine (its median over the 100 ms "
     "before the switch is about 80 nm, a row), not the switch. "
     "Scanning steps (Fig 12): the same K_d on the linear model takes 2.3 ms with the mean slope a0, 5.2 ms with "
     "the minimal slope a_m and 1.4 ms with a_M; the bench's 1 µm step (2.0 ms) is near a0 and its 500 nm step "
     "(3.2 ms), taken after a reversal where the loop is at its flattest, between a0 and a_m. That the design is "
     "slower than the paper's 1.2 ms with no overshoot is our weights: we kept W2 rolling K off before the "
     "structural modes, since with a flat W2 the loop reached 1.5 kHz and overshot 40 % on the bench. Vibration "
     "(III) (switch back to stepping) is not reproduced: the paper does not treat it either."),
)


def search_table(stepping) -> Table:
    """The f/u gain search of :func:`~piezokit.cases.stick_slip.stepping.tune_gains`, one row per trial."""
    tu = stepping.data["tuning"]
    rows = tuple((q.stage, f"{q.ku:.4g}", f"{q.kf:.4g}", f"{q.response_time * 1e3:.2f}", f"{q.overshoot:.2f}",
                  f"{q.final_error * 1e3:.0f}", "yes" if q.feasible else "no",
                  "← chosen" if (q.ku, q.kf) == (tu.ku, tu.kf) else "") for q in tu.trials)
    return Table("f/u gain search on the 1 mm step",
                 ("stage", "K_u (V/µm)", "K_f (Hz/µm)", "response time (ms)", "overshoot (µm)",
                  "final error (nm)", "meets criterion", ""), rows,
                 note=(f"box K_u ∈ [{tu.ku_range[0]:.3g}, {tu.ku_range[1]:.3g}] V/µm, K_f ∈ [{tu.kf_range[0]:.3g}, "
                       f"{tu.kf_range[1]:.3g}] Hz/µm; criterion: final error (max |e| over the last 3 ms) < 50 nm, "
                       "overshoot < 5 % of the step"))


def fig_prbs(s, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    d = s.data
    fs = 25_000.0
    n = 500
    t = np.arange(n) / fs * 1e3
    ax[0].plot(t, d["response"][:n], lw=0.8, label="measured (detrended)")
    ax[0].set_xlabel("time (ms)")
    ax[0].set_ylabel("x_s (µm)")
    ax[0].set_title("Fig 3a — PRBS response (±1.5 V around 50 V)", fontsize=10)
    fr = d["frf"]
    ax[1].semilogx(fr.frequency, 20 * np.log10(np.abs(fr.response)), lw=0.8, label="H1 estimate")
    import control

    w = 2 * np.pi * fr.frequency
    hr = np.array([control.evalfr(d["g_c"], 1j * x) for x in w])
    ax[1].semilogx(fr.frequency, 20 * np.log10(np.abs(hr)), "--", lw=0.9, label="design model (delay removed)")
    for f0 in (2061, 3652, 6761):
        ax[1].axvline(f0, color="k", ls=":", lw=0.7)
    ax[1].set_xlabel("frequency (Hz)")
    ax[1].set_ylabel("|x/v| (dB µm/V)")
    ax[1].set_title("Fig 3b — frequency response; dotted: paper's resonances", fontsize=10)
    for a in ax:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig03_prbs.png")


def fig_hysteresis(s, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    d = s.data
    for amp in (100.0, 50.0):
        r = d["records"][amp]
        ax[0].plot(r.voltage[50:], r.position[50:] - r.position[0], lw=0.8, label=f"measured {amp:g} V")
    vv, yy = d["loop"]
    ax[0].plot(vv, yy, "--", lw=0.9, label="MPI n = m = 16")
    ax[0].set_title("Fig 5 — 50 Hz loops and the identified MPI model", fontsize=10)
    v = np.linspace(0, 100, 3)
    ax[1].plot(vv, yy, lw=0.9, label="identified loop")
    c = (vv.min() + vv.max()) / 2
    yc = (yy.min() + yy.max()) / 2
    for a_, lab, ls in ((d["a_m"], "a_m", ":"), (d["a_M"], "a_M", "-."), (d["a0"], "a0", "--")):
        ax[1].plot(v, yc + a_ * (v - c), ls, lw=1, label=f"{lab} = {a_:.4f} µm/V")
    ax[1].set_title("Fig 6 — multi-linear approximation", fontsize=10)
    for a in ax:
        a.set_xlabel("v (V)")
        a.set_ylabel("x_s (µm)")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig05_06_hysteresis.png")


def fig_scanning(s, out: Path) -> str:
    plt = pyplot()
    res = s.data["result"]
    fig, ax = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    ax[0].plot(res.time * 1e3, res["x_r"].ravel(), "k--", lw=0.8, label="x_r")
    ax[0].plot(res.time * 1e3, res["x"].ravel(), lw=0.8, label="x_s (encoder)")
    ax[0].set_ylabel("µm")
    ax[1].plot(res.time * 1e3, res["v"].ravel(), lw=0.8)
    ax[1].set_ylabel("v (V)")
    ax[1].set_xlabel("time (ms)")
    ax[0].set_title("Fig 12 — H∞ scanning control: steps of 1 µm and 500 nm", fontsize=10)
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    return save_figure(fig, out / "fig12_scanning.png")


def fig_stepping(s, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.5))
    for a, (step, res) in zip(ax.ravel(), s.data["runs"].items()):
        a.plot(res.time * 1e3, res["x_r"].ravel(), "k--", lw=0.8)
        a.plot(res.time * 1e3, res["x"].ravel(), lw=0.9)
        a.set_title(f"Fig 20 — f/u step {step:g} µm", fontsize=10)
        a.set_xlabel("time (ms)")
        a.set_ylabel("x_s (µm)")
        a.grid(alpha=0.3)
    return save_figure(fig, out / "fig20_stepping.png")


def fig_mixed(s, out: Path) -> str:
    plt = pyplot()
    runs, mets = s.data["runs"], s.data["metrics"]
    fig, ax = plt.subplots(3, 1, figsize=(11, 9))
    r = runs["internal_model"]
    ts = mets["internal_model"]["t_switch"]
    ax[0].plot(r.time, r["x_r"].ravel(), "k--", lw=0.6, label="x_r")
    ax[0].plot(r.time, r["x"].ravel(), lw=0.6, label="x_s, mixed (internal model)")
    ax[0].plot(r.time, r["m"].ravel(), ":", lw=0.8, label="m(t)")
    ax[0].axvline(ts, color="r", lw=0.8)
    ax[0].set_title("Fig 25 — decreasing 1 Hz sine; red: switch at m(t) < 1.2 µm", fontsize=10)
    ax[0].set_ylabel("µm")
    k = (r.time > ts - 0.05) & (r.time < ts + 0.1)
    for mode, lab in (("internal_model", "with internal model"), ("cold", "without (K starts cold)")):
        q = runs[mode]
        ax[1].plot((q.time[k] - ts) * 1e3, (q["x"].ravel() - q["x_r"].ravel())[k] * 1e3, lw=0.8, label=lab)
    ax[1].set_xlabel("time after the switch (ms)")
    ax[1].set_ylabel("x_s − x_r (nm)")
    ax[1].set_title("Vibration (I) at the switch", fontsize=10)
    kk = r.time > ts + 0.1
    for mode, lab in (("internal_model", "mixed stepping/scanning"), ("stepping", "stepping only")):
        q = runs[mode]
        ax[2].plot(q.time[kk], q["x"].ravel()[kk], lw=0.7, label=lab)
    ax[2].plot(r.time[kk], r["x_r"].ravel()[kk], "k--", lw=0.6, label="x_r")
    ax[2].set_xlabel("time (s)")
    ax[2].set_ylabel("µm")
    ax[2].set_title("Fig 26 — mixed vs stepping only below 1.2 µm", fontsize=10)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return save_figure(fig, out / "fig25_26_mixed.png")


def write_report(steps: dict, quantities: list, out: Path, wall: float) -> Path:
    """All figures and ``report.html`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    figs = [
        Figure(fig_prbs(steps["presliding"], out), "Fig 3: PRBS identification of the presliding dynamics"),
        Figure(fig_hysteresis(steps["hysteresis"], out), "Fig 5–6: MPI model and multi-linear approximation"),
        Figure(fig_scanning(steps["scanning"], out), "Fig 12: H∞ scanning steps on the bench"),
        Figure(fig_stepping(steps["stepping"], out), "Fig 20: f/u stepping control, X axis"),
        Figure(fig_mixed(steps["mixed"], out), "Fig 25–26: mixed control, switch transient, resolution"),
    ]
    intro = (f"Seed 002 procedure run on the virtual stick-slip axis in {wall:.1f} s. Every identified model and "
             "controller below comes from bench measurements; the paper's values are shown for comparison only.")
    rep = Report(title="Seed 002 — stick-slip axis: mixed stepping/scanning control", intro=intro,
                 tables=tuple(quantity_tables(quantities)) + (search_table(steps["stepping"]),),
                 figures=tuple(figs), sections=READINGS)
    return write_html(rep, out / "report.html")

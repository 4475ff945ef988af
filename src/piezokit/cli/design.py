"""``piezokit design DESIGN.toml``: H∞ synthesis from a design file → controller JSON + report.

Design file (TOML)::

    [problem]
    kind = "stm_siso"          # stm_siso | stm_mimo | cantilever | mixed_sensitivity | state_space
    axis = "x"                 # stm_siso: x|y|z, cantilever: y|z
    frequency_unit = "Hz"      # stm_*: Hz | rad/s
    db = "amplitude"           # stm_*: amplitude | power
    # mixed_sensitivity:
    #   plant = {num = [...], den = [...]}   (SISO, highest power first, proper; or a gain)
    #   w1 = {dc_gain = 100, crossover = 10, hf_gain = 0.5}   (or {num, den}, or a number > 0)
    #   w2 = 0.1 ; w3 = {...}
    # state_space: A, B, C, D (lists of rows), nmeas, ncon, dt (optional, s)

    [synthesis]
    regularize = 1e-3          # or true; omitted: rank-deficient D12/D21 is an error
    tol = 1e-3
    time_limit = 20
    method = "riccati"         # riccati | lmi (no rank condition on D12/D21) | auto

    [reduce]                   # optional
    order = 2

    [discretize]               # optional
    sample_rate = 5000         # Hz
    method = "tustin"          # tustin | zoh
    prewarp = 1000.0           # rad/s, optional

Unknown tables or keys, NaN/inf, non-positive weights, a zero plant, an improper transfer
function and a ``[reduce] order`` above the synthesized controller's order are one-line errors
(exit code 2) naming the field. An order equal to the controller's means no reduction (said so).

What is printed and written is verified on the controller that is written (the reduced one
when ``[reduce]`` is given). JSON fields:

* ``gamma_written``, ``order_written``: verified ‖F_l(P, K)‖∞ (null when the loop is unstable)
  and order of the written controller; ``synthesis`` has the full-order design's figures;
* ``closed_loop_stable``: eigenvalues of F_l(P, K) (states of P and K) in the open left
  half-plane (unit disc for a discrete P); ``plant_loop_stable``: the same for the SISO
  physical plant loop, when the problem has one;
* ``discrete``: the discrete controller, ``loop_stable`` (F_l(ZOH(P), K_d), eigenvalues
  strictly inside the unit circle, and the sampled plant loop when there is one),
  ``spectral_radius``, ``gamma`` (sampled loop, weights sampled too), ``margins`` (SISO);
* ``unstable_loops``: descriptions of the loops verified unstable; ``summary``: the printed
  lines; ``warnings``: regularization, time limit, ``γ > 1: the weights are not met``.

When a loop is unstable a line with ``UNSTABLE`` is printed (stderr; also in the stdout summary
with ``--out``) and the exit code is 1 unless ``--allow-unstable`` is given. The files are still
written, marked unstable.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import typer

from piezokit.cli._common import dumps, one_line_errors, print_json
from piezokit.cli._design_file import build_problem, check_tables
from piezokit.cli._design_file import section as _section


def _bounds(problem):
    """(label, weight) pairs bounding S, T, KS for the report, by problem kind."""
    w = problem.weights
    d = problem.description
    if d.startswith("seed 000 SISO"):
        ax = d.split()[3]
        return {"S": w.get(f"W{ax}e"), "T": w.get(f"W{ax}t")}
    if d.startswith("seed 001"):
        return {"S": w.get("W1"), "T": w.get("We")}
    if d.startswith("mixed"):
        return {"S": w.get("w1"), "KS": w.get("w2"), "T": w.get("w3")}
    return {}



def render_report(problem, K, gamma: float, path: Path) -> None:
    """PNG with |S|, |T|, |KS| against γ/|W| (SISO problems) or σ̄(F_l) against γ.

    Parameters
    ----------
    problem : HinfProblem
    K : control.StateSpace
        The controller that is written (reduced if reduction was asked for).
    gamma : float
        Its verified ‖F_l(P, K)‖∞.
    path : Path
        PNG file.
    """
    import control
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from piezokit.design import _ss
    from piezokit.design.robust import sensitivity_functions

    fig = Figure(figsize=(7, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    gam_txt = f"{gamma:.4g}" if np.isfinite(gamma) else "inf (unstable loop)"
    if problem.plant is not None and problem.plant.ninputs == 1:
        poles = np.abs(np.concatenate([np.atleast_1d(problem.plant.poles()),
                                       np.atleast_1d(K.poles())]))
        poles = poles[poles > 0]
        om = np.logspace(np.log10(poles.min()) - 2, np.log10(min(poles.max(), 1e9)) + 1, 800)
        fns = sensitivity_functions(problem.plant, K, om)
        colors = {"S": "C0", "T": "C1", "KS": "C2"}
        for name, mag in fns.items():
            ax.loglog(om, mag, color=colors[name], label=f"|{name}|")
        for name, wt in _bounds(problem).items():
            if wt is None or not np.isfinite(gamma):
                continue
            if isinstance(wt, (int, float)):
                wm = np.full_like(om, abs(float(wt)))
            else:
                wm = np.abs(np.asarray(control.frequency_response(wt, om).frdata)).reshape(-1)
            ax.loglog(om, gamma / wm, "--", color=colors[name], label=f"γ/|W_{name}|")
    else:
        p = _ss.abcd(problem.P)
        a, b, c, d = _ss.lft_lower(p, _ss.abcd(K), problem.nmeas, problem.ncon)
        ev = np.abs(np.linalg.eigvals(a))
        ev = ev[ev > 0]
        om = np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 800)
        sv = np.linalg.svd(_ss.freqresp_abcd(a, b, c, d, om, _ss.timebase(problem.P)),
                           compute_uv=False)[:, 0]
        ax.loglog(om, sv, label="σ̄(F_l(P, K))")
        if np.isfinite(gamma):
            ax.axhline(gamma, ls="--", color="k", label="γ")
    ax.set_title(f"{problem.description}\nγ = {gam_txt}, order {K.nstates}", fontsize=9)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("magnitude")
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, hi * 1e-9), hi)  # keep the interesting decades visible
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


@dataclass(frozen=True)
class DesignRun:
    """What :func:`run_design` made and verified.

    Attributes
    ----------
    result : dict
        JSON-ready result (see the module docstring for its fields).
    problem : HinfProblem
    design : HinfDesign
        The full-order synthesis.
    K : control.StateSpace
        The controller that is written: reduced when ``[reduce]`` asks for it, before
        discretization (the discrete one is in ``result["discrete"]``).
    unstable : tuple of str
        One description per closed loop verified unstable (empty when all are stable).
    """

    result: dict
    problem: object
    design: object
    K: object
    unstable: tuple[str, ...]


def _finite_or_none(x: float):
    import math

    return float(x) if math.isfinite(x) else None


def _mats(sys) -> dict:
    import numpy as np

    return {k: np.asarray(getattr(sys, k), dtype=float) for k in ("A", "B", "C", "D")}


def _reduce(cfg: dict, design, out: dict):
    """The controller after ``[reduce]`` (or the synthesized one), with ``out["reduced"]`` set."""
    from piezokit import _validate as V
    from piezokit.design.reduction import reduce_design
    from piezokit.errors import ParameterError

    if "reduce" not in cfg:
        return design.K
    if "order" not in cfg["reduce"]:
        raise ParameterError("[reduce] order: required (the reduced controller's order)")
    order = V.integer("[reduce] order", cfg["reduce"]["order"], minimum=0)
    if design.dt:
        raise ParameterError("[reduce]: balanced reduction needs a continuous-time problem "
                             f"(this one has dt = {design.dt:g} s)")
    if order > design.order:
        raise ParameterError(f"[reduce] order: {order} is above the order {design.order} of the "
                             f"synthesized controller; expected at most {design.order}")
    if order == design.order:
        out["reduced"] = {"requested_order": order, "order": design.order, "error_bound": 0.0,
                          "note": f"order {order} equals the synthesized controller's order: "
                                  "no reduction"}
        return design.K
    with _section("[reduce]"):
        red = reduce_design(design, order, sample_rate=cfg.get("discretize", {}).get("sample_rate"))
    out["reduced"] = {"requested_order": order, "order": red.order,
                      "error_bound": _finite_or_none(red.reduction.error_bound),
                      "n_residualized": red.reduction.n_residualized,
                      "n_kept_unstable": red.reduction.n_kept_unstable}
    if red.order != order:
        out["reduced"]["note"] = (f"order {red.order}, not {order}: fast modes were residualized "
                                  "at the sample rate")
    return red.K


def _sampled(cfg: dict, problem, K, out: dict, unstable: list) -> None:
    """``out["discrete"]``: K discretized as asked, closed on the ZOH-sampled plant, verified."""
    import math

    from piezokit.design.verify import check_sampled
    from piezokit.errors import ParameterError

    dc = cfg["discretize"]
    if out["dt"]:
        raise ParameterError(f"[discretize]: the problem is already discrete-time "
                             f"(dt = {out['dt']:g} s); remove this table")
    method = dc.get("method", "tustin")
    with _section("[discretize]"):
        chk = check_sampled(problem.P, K, problem.nmeas, problem.ncon, dc["sample_rate"], method,
                            dc.get("prewarp"), problem.plant)
    fs = float(dc["sample_rate"])
    disc = {**_mats(chk.controller), "dt": 1.0 / fs, "method": method,
            "prewarp": dc.get("prewarp"), "loop_stable": chk.stable,
            "gamma": _finite_or_none(chk.loop.gamma), "plant_loop_stable": None, "margins": None}
    what = f"sampled closed loop at {fs:g} Hz ({method} controller, ZOH plant)"
    rho = chk.loop.stability_measure
    if chk.plant_loop is not None:
        rho = max(rho, chk.plant_loop.spectral_radius)
    disc["spectral_radius"] = rho
    detail = f"spectral radius {rho:.6g}"
    if (disc_gamma := _finite_or_none(chk.loop.gamma)) is not None:
        detail += f", sampled γ = {disc_gamma:.4g} with the weights ZOH-sampled too"
    if chk.plant_loop is not None:
        m = chk.plant_loop.margins
        disc["plant_loop_stable"] = chk.plant_loop.stable
        disc["margins"] = {"gain_margin_db": _finite_or_none(m.gain_margin_db),
                           "phase_margin_deg": _finite_or_none(m.phase_margin),
                           "sensitivity_peak": _finite_or_none(m.sensitivity_peak)}
        if math.isfinite(m.gain_margin_db):
            detail += f", gain margin {m.gain_margin_db:.3g} dB"
    out["discrete"] = disc
    out["sample_rate"] = fs
    out["summary"].append(f"{what}: {'stable' if chk.stable else 'UNSTABLE'} ({detail})")
    if not chk.stable:
        unstable.append(f"{what} ({detail})")


def _check_discretize(cfg: dict) -> None:
    """``[discretize]`` values, checked before the synthesis (which can take seconds)."""
    from piezokit import _validate as V
    from piezokit.errors import ParameterError

    if "discretize" not in cfg:
        return
    dc = cfg["discretize"]
    if "sample_rate" not in dc:
        raise ParameterError("[discretize] sample_rate: required (Hz)")
    V.positive("[discretize] sample_rate", dc["sample_rate"])
    if dc.get("method", "tustin") not in ("tustin", "zoh"):
        raise ParameterError(f"[discretize] method: expected 'tustin' or 'zoh', got {dc['method']!r}")
    if dc.get("prewarp") is not None:
        V.positive("[discretize] prewarp", dc["prewarp"])


def _continuous(problem, design, K, out: dict, unstable: list) -> None:
    """Close the written controller on P (and on the SISO plant) and state the verdict."""
    from piezokit.design.verify import check_loop, plant_loop_stable

    loop = check_loop(problem.P, K, problem.nmeas, problem.ncon)
    out["gamma_written"] = _finite_or_none(loop.gamma)
    out["order_written"] = int(K.nstates)
    out["closed_loop_stable"] = loop.stable
    plant_ok = None
    if problem.plant is not None and problem.plant.ninputs == 1 and not design.dt:
        plant_ok = plant_loop_stable(problem.plant, K)
    out["plant_loop_stable"] = plant_ok
    gam = "inf" if out["gamma_written"] is None else f"{out['gamma_written']:.4g}"
    reduced = " (reduced)" if K is not design.K else ""
    out["summary"].append(f"gamma = {gam} (verified closed-loop norm of the written controller), "
                          f"order {K.nstates}{reduced}")
    if "reduced" in out and "note" in out["reduced"]:
        out["summary"].append(f"reduce: {out['reduced']['note']}")
    what = "continuous closed loop" if not design.dt else f"closed loop at dt = {design.dt:g} s"
    key = "max Re λ" if not design.dt else "spectral radius"
    ok = loop.stable and plant_ok is not False
    detail = f"{key} = {loop.stability_measure:.6g}"
    if plant_ok is False:
        detail += ", plant loop unstable"
    out["summary"].append(f"{what}: {'stable' if ok else 'UNSTABLE'} ({detail})")
    if not ok:
        unstable.append(f"{what} ({detail})")
    if design.dt:
        out["discrete"] = {**_mats(K), "dt": design.dt, "loop_stable": loop.stable,
                           "spectral_radius": loop.stability_measure,
                           "gamma": out["gamma_written"]}
        out["sample_rate"] = 1.0 / design.dt
    if out["gamma_written"] is not None and out["gamma_written"] > 1:
        out["warnings"].append(f"γ = {out['gamma_written']:.4g} > 1: the weights are not met")


def run_design(cfg: dict) -> DesignRun:
    """Synthesize, optionally reduce and discretize, then verify the loops of what is written.

    Parameters
    ----------
    cfg : dict
        The parsed design file.

    Returns
    -------
    DesignRun
        ``result`` holds ``gamma_written`` and ``order_written`` (those of the controller that
        is written), ``closed_loop_stable`` (its verified loop on P, at P's time base),
        ``discrete.loop_stable`` (the sampled loop, when ``[discretize]`` is given) and
        ``synthesis`` (the full-order design).
    """
    from piezokit.design.hinf import hinf_synthesis

    check_tables(cfg)
    _check_discretize(cfg)
    problem = build_problem(cfg)
    syn = cfg.get("synthesis", {})
    with _section("[synthesis]"):
        design = hinf_synthesis(problem.P, problem.nmeas, problem.ncon,
                                regularize=syn.get("regularize"), tol=syn.get("tol", 1e-3),
                                time_limit=syn.get("time_limit", 20.0),
                                method=syn.get("method", "riccati"))
    out: dict = {"problem": problem.description, "dt": design.dt, "summary": [], "warnings": []}
    K = _reduce(cfg, design, out)
    out["synthesis"] = design.summary()
    out["continuous"] = None if design.dt else _mats(K)
    out["discrete"] = None
    out["sample_rate"] = None
    unstable: list[str] = []
    _continuous(problem, design, K, out, unstable)
    if "discretize" in cfg:
        _sampled(cfg, problem, K, out, unstable)
    out["unstable_loops"] = list(unstable)
    return DesignRun(out, problem, design, K, tuple(unstable))


def register(app: typer.Typer) -> None:
    """Add the ``design`` command to ``app``."""

    @app.command("design")
    @one_line_errors
    def design_cmd(
        design_file: Path = typer.Argument(..., help="TOML design file"),
        out: Path = typer.Option(None, "--out", "-o", help="write the controller JSON here"),
        report: Path = typer.Option(None, "--report", help="write a PNG of S, T, KS vs weights"),
        allow_unstable: bool = typer.Option(
            False, "--allow-unstable",
            help="exit 0 even when a verified closed loop is unstable (it is still reported)"),
    ) -> None:
        """H∞ controller from a design file: JSON with matrices, γ, order and sample rate.

        The summary states the verified stability of the closed loop of the controller that is
        written, continuous and sampled. When one is unstable a line with UNSTABLE is printed
        and the exit code is 1, unless --allow-unstable is given.
        """
        import warnings

        from piezokit.io.files import read_toml

        cfg = read_toml(design_file, "design file")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            run = run_design(cfg)
        result = run.result
        result["warnings"] = [str(w.message) for w in caught
                              if "piezokit" in type(w.message).__module__] + result["warnings"]
        if report is not None:
            render_report(run.problem, run.K, result["gamma_written"] or float("inf"), report)
            result["report"] = str(report)
        if out is not None:
            Path(out).write_text(dumps(result) + "\n")
            for line in result["summary"]:
                typer.echo(line)
            typer.echo(f"wrote {out}" + (f", report {report}" if report is not None else ""))
        else:
            print_json(result)
        for w in result["warnings"]:
            typer.echo(f"warning: {w}", err=True)
        if run.unstable:
            for u in run.unstable:
                typer.echo(f"UNSTABLE: {u}", err=True)
            if not allow_unstable:
                typer.echo("exit code 1: a verified closed loop is unstable (--allow-unstable "
                           "accepts it)", err=True)
                raise typer.Exit(1)

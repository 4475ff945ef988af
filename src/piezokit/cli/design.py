"""``piezokit design DESIGN.toml``: H∞ synthesis from a design file → controller JSON + report.

Design file (TOML)::

    [problem]
    kind = "stm_siso"          # stm_siso | stm_mimo | cantilever | mixed_sensitivity | state_space
    axis = "x"                 # stm_siso: x|y|z, cantilever: y|z
    frequency_unit = "Hz"      # stm_*: Hz | rad/s
    db = "amplitude"           # stm_*: amplitude | power
    # mixed_sensitivity:
    #   plant = {num = [...], den = [...]}
    #   w1 = {dc_gain = 100, crossover = 10, hf_gain = 0.5}   (or {num, den}, or a number)
    #   w2 = 0.1 ; w3 = {...}
    # state_space: A, B, C, D (lists of rows), nmeas, ncon, dt (optional, s)

    [synthesis]
    regularize = 1e-3          # or true; omitted: rank-deficient D12/D21 is an error
    tol = 1e-3
    time_limit = 20

    [reduce]                   # optional
    order = 2

    [discretize]               # optional
    sample_rate = 5000         # Hz
    method = "tustin"          # tustin | zoh
    prewarp = 1000.0           # rad/s, optional
"""

from __future__ import annotations

from pathlib import Path

import typer

from piezokit.cli._common import dumps, one_line_errors, print_json


def _lti(spec, name):
    import control

    from piezokit.design import weights as W
    from piezokit.errors import ParameterError

    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return float(spec)
    if not isinstance(spec, dict):
        raise ParameterError(f"{name}: expected a number or a table, got {type(spec).__name__}")
    if {"num", "den"} <= spec.keys():
        try:
            return control.tf(spec["num"], spec["den"])
        except (ValueError, TypeError) as exc:
            raise ParameterError(f"{name}: bad num/den ({exc})") from None
    if {"dc_gain", "crossover", "hf_gain"} <= spec.keys():
        return W.makeweight(spec["dc_gain"], spec["crossover"], spec["hf_gain"])
    raise ParameterError(f"{name}: expected keys num/den or dc_gain/crossover/hf_gain, "
                         f"got {sorted(spec)}")


def build_problem(cfg: dict):
    """The :class:`~piezokit.design.plants.HinfProblem` described by the ``[problem]`` table."""
    import control
    import numpy as np

    from piezokit.design import plants
    from piezokit.design import _ss
    from piezokit.errors import ParameterError

    prob = cfg.get("problem")
    if not isinstance(prob, dict):
        raise ParameterError("[problem]: missing table")
    kind = prob.get("kind")
    opts = {k: prob[k] for k in ("frequency_unit", "db") if k in prob}
    if kind == "stm_siso":
        return plants.stm_siso_problem(prob.get("axis", "x"), **opts)
    if kind == "stm_mimo":
        return plants.stm_mimo_problem(**opts)
    if kind == "cantilever":
        return plants.cantilever_problem(prob.get("axis", "y"))
    if kind == "mixed_sensitivity":
        if "plant" not in prob:
            raise ParameterError("[problem] plant: required for mixed_sensitivity")
        ws = {k: _lti(prob[k], k) for k in ("w1", "w2", "w3") if k in prob}
        return plants.mixed_sensitivity(_lti(prob["plant"], "plant"), **ws)
    if kind == "state_space":
        mats = {}
        for k in "ABCD":
            if k not in prob:
                raise ParameterError(f"[problem] {k}: required for state_space")
            try:
                mats[k] = np.atleast_2d(np.asarray(prob[k], dtype=float))
            except (ValueError, TypeError):
                raise ParameterError(f"[problem] {k}: expected a list of numeric rows") from None
        a, b, c, d = mats["A"], mats["B"], mats["C"], mats["D"]
        if a.shape[0] != a.shape[1]:
            raise ParameterError(f"[problem] A: expected a square matrix, got {a.shape[0]}x{a.shape[1]}")
        n = a.shape[0]
        if b.shape[0] != n:
            raise ParameterError(f"[problem] B: expected {n} rows (A is {n}x{n}), got {b.shape[0]}")
        if c.shape[1] != n:
            raise ParameterError(f"[problem] C: expected {n} columns (A is {n}x{n}), got {c.shape[1]}")
        if d.shape != (c.shape[0], b.shape[1]):
            raise ParameterError(f"[problem] D: expected shape {(c.shape[0], b.shape[1])}, got {d.shape}")
        dt = prob.get("dt", 0)
        P = control.ss(a, b, c, d, dt)
        _ss.abcd(P, "P")
        return plants.HinfProblem(P, prob.get("nmeas", 1), prob.get("ncon", 1), "state_space")
    raise ParameterError(f"[problem] kind: expected stm_siso, stm_mimo, cantilever, "
                         f"mixed_sensitivity or state_space, got {kind!r}")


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


def render_report(problem, design, path: Path) -> None:
    """PNG with |S|, |T|, |KS| against γ/|W| (SISO problems) or σ̄(F_l) against γ."""
    import matplotlib

    matplotlib.use("Agg")
    import control
    import matplotlib.pyplot as plt
    import numpy as np

    from piezokit.design import _ss
    from piezokit.design.robust import sensitivity_functions

    fig, ax = plt.subplots(figsize=(7, 4.5))
    gam = design.gamma
    if problem.plant is not None and problem.plant.ninputs == 1:
        poles = np.abs(np.concatenate([np.atleast_1d(problem.plant.poles()), design.K.poles()]))
        poles = poles[poles > 0]
        om = np.logspace(np.log10(poles.min()) - 2, np.log10(min(poles.max(), 1e9)) + 1, 800)
        fns = sensitivity_functions(problem.plant, design.K, om)
        colors = {"S": "C0", "T": "C1", "KS": "C2"}
        for name, mag in fns.items():
            ax.loglog(om, mag, color=colors[name], label=f"|{name}|")
        for name, wt in _bounds(problem).items():
            if wt is None:
                continue
            if isinstance(wt, (int, float)):
                wm = np.full_like(om, abs(float(wt)))
            else:
                wm = np.abs(np.asarray(control.frequency_response(wt, om).frdata)).reshape(-1)
            ax.loglog(om, gam / wm, "--", color=colors[name], label=f"γ/|W_{name}|")
        ax.set_title(f"{problem.description}\nγ = {gam:.4g}, order {design.order}", fontsize=9)
    else:
        a, b, c, d = _ss.abcd(design.closed_loop)
        ev = np.abs(np.linalg.eigvals(a))
        om = np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 800)
        sv = np.linalg.svd(_ss.freqresp_abcd(a, b, c, d, om, design.dt), compute_uv=False)[:, 0]
        ax.loglog(om, sv, label="σ̄(F_l(P, K))")
        ax.axhline(gam, ls="--", color="k", label="γ")
        ax.set_title(f"{problem.description}\nγ = {gam:.4g}, order {design.order}", fontsize=9)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("magnitude")
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, hi * 1e-9), hi)  # keep the interesting decades visible
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_design(cfg: dict) -> tuple[dict, object, object]:
    """Synthesize (and optionally reduce / discretize) from a parsed design file.

    Returns the JSON-ready result, the problem and the design.
    """
    import numpy as np

    from piezokit.design.discretize import check_discrete_loop, discretize
    from piezokit.design.hinf import hinf_synthesis
    from piezokit.design.reduction import reduce_design
    from piezokit.errors import ParameterError

    problem = build_problem(cfg)
    syn = cfg.get("synthesis", {})
    unknown = set(syn) - {"regularize", "tol", "time_limit"}
    if unknown:
        raise ParameterError(f"[synthesis]: unknown keys {sorted(unknown)}")
    design = hinf_synthesis(problem.P, problem.nmeas, problem.ncon,
                            regularize=syn.get("regularize"), tol=syn.get("tol", 1e-3),
                            time_limit=syn.get("time_limit", 20.0))
    K = design.K
    out = {"gamma": design.gamma, "order": design.order, "stable": design.stable,
           "synthesis": design.summary(), "problem": problem.description}
    if "reduce" in cfg:
        red = reduce_design(design, cfg["reduce"].get("order", design.order),
                            sample_rate=cfg.get("discretize", {}).get("sample_rate"))
        K = red.K
        out["reduced"] = {"order": red.order, "gamma": red.gamma, "stable": red.stable,
                          "error_bound": red.reduction.error_bound}
        out["order"] = red.order
    def mats(sys):
        return {k: np.asarray(getattr(sys, k), dtype=float) for k in ("A", "B", "C", "D")}
    out["continuous"] = mats(K)
    out["sample_rate"] = None
    if "discretize" in cfg:
        dc = cfg["discretize"]
        fs = dc.get("sample_rate")
        if fs is None:
            raise ParameterError("[discretize] sample_rate: required (Hz)")
        kd = discretize(K, fs, dc.get("method", "tustin"), dc.get("prewarp"))
        out["discrete"] = {**mats(kd), "dt": 1.0 / fs}
        out["sample_rate"] = float(fs)
        if problem.plant is not None and problem.plant.ninputs == 1:
            chk = check_discrete_loop(problem.plant, kd, fs)
            out["discrete"]["loop_stable"] = chk.stable
            m = chk.margins
            out["discrete"]["margins"] = {"gain_margin_db": m.gain_margin_db if np.isfinite(m.gain_margin_db) else None,
                                          "phase_margin_deg": m.phase_margin if np.isfinite(m.phase_margin) else None,
                                          "sensitivity_peak": m.sensitivity_peak}
    return out, problem, design


def register(app: typer.Typer) -> None:
    """Add the ``design`` command to ``app``."""

    @app.command("design")
    @one_line_errors
    def design_cmd(
        design_file: Path = typer.Argument(..., help="TOML design file"),
        out: Path = typer.Option(None, "--out", "-o", help="write the controller JSON here"),
        report: Path = typer.Option(None, "--report", help="write a PNG of S, T, KS vs weights"),
    ) -> None:
        """H∞ controller from a design file: JSON with matrices, γ, order and sample rate."""
        import warnings

        from piezokit.io.files import read_toml

        cfg = read_toml(design_file, "design file")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result, problem, design = run_design(cfg)
        result["warnings"] = [str(w.message) for w in caught
                              if "piezokit" in type(w.message).__module__]
        if report is not None:
            render_report(problem, design, report)
            result["report"] = str(report)
        if out is not None:
            Path(out).write_text(dumps(result) + "\n")
            rate = f", discretized at {result['sample_rate']:g} Hz" if result.get("sample_rate") else ""
            typer.echo(f"gamma = {result['gamma']:.4g} (verified closed-loop norm), order {result['order']}, "
                       f"{'stable' if result['stable'] else 'UNSTABLE'}{rate}; wrote {out}"
                       + (f", report {report}" if report is not None else ""))
            for w in result["warnings"]:
                typer.echo(f"warning: {w}", err=True)
        else:
            print_json(result)

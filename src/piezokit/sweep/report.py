"""The HTML report of a sweep: percentiles and worst case per metric, pass fractions, the
paired comparison of variants, histograms, metric-vs-parameter scatter plots, failed samples,
and the worst sample re-run with full signals (a run folder of the case, ``worst/``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit.report.html import Figure, Report, Table, write_html
from piezokit.sweep.store import to_columns

PERCENTILES = (5, 50, 95)


@dataclass(frozen=True)
class MetricSummary:
    """Statistics of one metric under one variant (over the samples that did not fail)."""

    variant: str
    metric: str
    ok: int
    failed: int
    percentiles: tuple[float, ...]
    worst: float
    worst_sample: int


def _worst_index(v: np.ndarray, lower_is_worse: bool) -> int:
    w = np.where(np.isfinite(v), v, np.inf if lower_is_worse else -np.inf)
    return int(np.argmin(w) if lower_is_worse else np.argmax(w))


def summarize(cols: dict, metrics, variants, lower_is_worse=frozenset()) -> list[MetricSummary]:
    """Per variant and metric: counts, percentiles (5, 50, 95) and the worst value.

    Parameters
    ----------
    cols : dict
        Columns of the result table (:func:`piezokit.sweep.store.to_columns`).
    metrics, variants : sequence of str
    lower_is_worse : set of str
        Metrics whose smallest value is the worst.

    Returns
    -------
    list of MetricSummary
    """
    out = []
    for var in variants:
        sel = cols["variant"] == var
        ok = sel & (cols["status"] == "ok")
        for m in metrics:
            v = cols[m][ok]
            if v.size:
                k = _worst_index(v, m in lower_is_worse)
                pc = tuple(float(x) for x in np.percentile(v, PERCENTILES))
                worst, ws = float(v[k]), int(cols["sample"][ok][k])
            else:
                pc, worst, ws = tuple(np.nan for _ in PERCENTILES), np.nan, -1
            out.append(MetricSummary(var, m, int(ok.sum()), int((sel & ~ok).sum()), pc, worst, ws))
    return out


def pass_fractions(cols: dict, limits, variants) -> dict:
    """Variant -> fraction of its samples meeting every limit (a failed sample does not).

    Parameters
    ----------
    cols : dict
    limits : sequence of Limit
    variants : sequence of str

    Returns
    -------
    dict
    """
    out = {}
    for var in variants:
        sel = cols["variant"] == var
        ok = cols["status"][sel] == "ok"
        for lim in limits:
            ok &= lim.passed(cols[lim.metric][sel])
        out[var] = float(ok.mean()) if sel.any() else float("nan")
    return out


def _paired(cols: dict, metric: str, a: str, b: str, lower_is_worse: bool):
    """Per sample values of ``metric`` under variants a and b (samples where both are ok)."""
    va = {s: v for s, v, var, st in zip(cols["sample"], cols[metric], cols["variant"], cols["status"])
          if var == a and st == "ok"}
    vb = {s: v for s, v, var, st in zip(cols["sample"], cols[metric], cols["variant"], cols["status"])
          if var == b and st == "ok"}
    common = sorted(set(va) & set(vb))
    x, y = np.array([va[s] for s in common]), np.array([vb[s] for s in common])
    better = (y > x) if lower_is_worse else (y < x)
    return common, x, y, better


def _fig(nplots: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    ncol = min(nplots, 3)
    nrow = -(-nplots // ncol)
    fig = MplFigure(figsize=(4.2 * ncol, 3.2 * nrow), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(nrow, ncol, i + 1) for i in range(nplots)]


def _histograms(cols, metrics, variants, path: Path, info) -> Path:
    fig, axes = _fig(len(metrics))
    for ax, m in zip(axes, metrics):
        ok = cols["status"] == "ok"
        vals = cols[m][ok & np.isfinite(cols[m])]
        bins = np.histogram_bin_edges(vals, bins=20) if vals.size else 10
        for var in variants:
            v = cols[m][ok & (cols["variant"] == var)]
            if v.size:
                ax.hist(v, bins=bins, alpha=0.55, label=var)
        ax.set_xlabel(f"{m} ({info.get(m, ('', ''))[1]})")
        ax.set_ylabel("samples")
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=90)
    return path


def _scatter(cols, metric, params, variants, path: Path, info) -> Path:
    fig, axes = _fig(len(params))
    ok = cols["status"] == "ok"
    for ax, p in zip(axes, params):
        for var in variants:
            sel = ok & (cols["variant"] == var)
            ax.plot(cols[p][sel], cols[metric][sel], ".", ms=4, alpha=0.7, label=var)
        bad = ~ok
        if bad.any():
            ax.plot(cols[p][bad], np.full(bad.sum(), np.nanmax(cols[metric]) if ok.any() else 0.0), "kx",
                    ms=5, label="failed")
        ax.set_xlabel(p)
        ax.set_ylabel(f"{metric} ({info.get(metric, ('', ''))[1]})")
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=90)
    return path


def write_report(plan, table, out_dir: Path, *, rerun_worst: bool = True) -> Path:
    """Write ``report.html``, its figures and the worst sample's run folder into ``out_dir``.

    Parameters
    ----------
    plan : SweepPlan
        The sweep (spec, adapter, base target).
    table : pyarrow.Table
        Every row (:meth:`piezokit.sweep.store.ResultStore.read`).
    out_dir : Path
        The sweep folder.
    rerun_worst : bool
        Re-run the worst sample of ``worst_by`` with full signals into ``out_dir/worst``.

    Returns
    -------
    Path
        The report.
    """
    from piezokit.sweep.spec import sample_values

    spec, ad = plan.spec, plan.adapter
    out_dir = Path(out_dir)
    cols = to_columns(table)
    variants, metrics, params = list(spec.variants), list(spec.metrics), list(spec.param_paths())
    info = ad.metrics
    lw = ad.lower_is_worse
    n_fail = int((cols["status"] == "failed").sum())
    tables = []
    rows = []
    for s in summarize(cols, metrics, variants, lw):
        rows.append((s.metric, s.variant, s.ok, s.failed, *s.percentiles, s.worst, s.worst_sample,
                     info[s.metric][1]))
    tables.append(Table("Metrics over the samples", ("metric", "variant", "ok", "failed", "p5", "p50", "p95",
                                                     "worst", "worst sample", "unit"), tuple(rows),
                        "Percentiles over the samples that ran; worst = the largest value "
                        f"(the smallest for {', '.join(sorted(lw))})."))
    if spec.limits:
        fr = pass_fractions(cols, spec.limits, variants)
        crit = " and ".join(lim.text() for lim in spec.limits)
        tables.append(Table("Samples meeting the limits", ("variant", "fraction", "criterion"),
                            tuple((v, fr[v], crit) for v in variants),
                            "A failed sample counts as not meeting them."))
    if len(variants) >= 2:
        a, b = variants[0], variants[1]
        prow = []
        for m in metrics:
            common, x, y, better = _paired(cols, m, a, b, m in lw)
            if common:
                prow.append((m, len(common), float(np.median(x)), float(np.median(y)),
                             float(np.median(y - x)), float(better.mean())))
        tables.append(Table(f"Paired: {b} against {a} on the same plant samples",
                            ("metric", "pairs", f"median {a}", f"median {b}", f"median ({b} - {a})",
                             f"fraction {b} better"), tuple(prow)))
    if n_fail:
        fails = [(int(s), v, r) for s, v, st, r in zip(cols["sample"], cols["variant"], cols["status"],
                                                       cols["reason"]) if st == "failed"]
        tables.append(Table(f"Failed samples ({n_fail})", ("sample", "variant", "reason"), tuple(fails[:50]),
                            "first 50 shown" if n_fail > 50 else ""))
    figs = [Figure(_histograms(cols, metrics, variants, out_dir / "histograms.png", info).name,
                   "Histograms of the metrics per variant.")]
    for m in metrics:
        if params:
            f = _scatter(cols, m, params, variants, out_dir / f"scatter_{m}.png", info)
            figs.append(Figure(f.name, f"{m} against each varied parameter (relative ones as factors)."))
    sections = []
    if rerun_worst:
        ws = [s for s in summarize(cols, [spec.worst_by], variants, lw) if s.worst_sample >= 0]
        if ws:
            sign = -1 if spec.worst_by in lw else 1
            w = max(ws, key=lambda s: sign * s.worst)
            vals = sample_values(spec, [w.worst_sample])[0]
            target = plan.target(vals, w.variant)
            import shutil

            from piezokit.sweep.run import _pinned_here

            shutil.rmtree(out_dir / "worst", ignore_errors=True)
            with _pinned_here():   # one BLAS thread, as the sample ran: the same numbers
                summary = ad.rerun(target, out_dir / "worst")
            sections.append((f"Worst sample ({spec.worst_by})",
                             f"Sample {w.worst_sample} under {w.variant}: {spec.worst_by} = {w.worst:.4g} "
                             f"{info[spec.worst_by][1]}; re-run (same seed and parameters) with full signals "
                             f"and figures in worst/report.html (re-run value "
                             f"{summary.metrics.get(spec.worst_by, float('nan')):.4g})."))
    par = ", ".join(f"{p.path}: {p.dist} {p.args}{' (factor)' if p.relative else ''}" for p in spec.parameters)
    intro = (f"Scenario {plan.label}; {spec.samples} samples x {len(variants)} variant(s) "
             f"({', '.join(variants)}); root seed {spec.seed}; {table.num_rows} rows, {n_fail} failed. "
             f"Varied: {par}.")
    rep = Report(title=f"Sweep of {plan.label}", intro=intro, tables=tuple(tables), figures=tuple(figs),
                 sections=tuple(sections))
    return write_html(rep, out_dir / "report.html")

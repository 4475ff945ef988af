"""Sweep benchmark: 2 local workers against 1, and the per-sample overhead of dispatch and writing.

1. **Speed-up.** A short STM sweep (case III, 2 ms settle + 8 ms of scan = 10 001 plant steps
   per sample, a kernel run of ~50 ms) run through ``run_sweep`` with 1 worker (in-process) and 2
   loky workers, interleaved, ``--repeat`` times; medians of the wall times. The workers are
   warmed first (kernel loaded, nothing to compile). CPU times of the main process and of
   the worker processes (psutil) are printed beside them, since the machine is shared.
2. **Per-sample overhead.** The same machinery with a case whose evaluation returns at once:
   the wall time per sample is then only dispatch (pickling, loky queues), the progress bar
   and the Parquet appends, compared with a 50 ms simulation.
3. **Build cost.** What a parameter change costs per STM sample: the rebuild of the diagram
   (the path before ``CompiledDiagram.with_parameters``) against re-parameterizing the kept
   one, beside the kernel run and the whole sample on either path (CPU times, interleaved).

Run: ``PYTHONPATH=src .venv/bin/python bench/sweep.py [--repeat 5] [--samples 48] [--only build]``
(``--only build`` takes at least 21 repetitions).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import psutil

from piezokit.sweep import run_sweep
from piezokit.sweep.spec import from_dict

STM = {"scenario": "stm-raster-mimo", "seed": 1, "metrics": ["mae_x_pct", "max_dev_pct"],
       "set": {"scenario.sim.settle": 0.002, "scenario.sim.duration": 0.008},
       "parameters": {"table1.xy_gain": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": True},
                      "table1.z_bw": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": True},
                      "scenario.sim.seed": {"dist": "seed"}}}


@dataclass(frozen=True)
class _T:
    x: float = 0.0


class Instant:
    """A case whose evaluation costs nothing: what remains is the sweep's own overhead."""

    name = "instant"
    metrics = {"y": ("x", "")}
    lower_is_worse = frozenset()

    def base(self, scenario):
        return _T()

    def check(self, t):
        pass

    def evaluate(self, t):
        return {"y": t.x}


def _cpu(procs) -> float:
    tot = 0.0
    for p in procs:
        try:
            c = p.cpu_times()
            tot += c.user + c.system
        except psutil.NoSuchProcess:
            pass
    return tot


def _timed(spec, workers: int, adapter=None) -> tuple[float, float, float]:
    """Wall time, main-process CPU and worker CPU of one sweep into a fresh folder."""
    me = psutil.Process()
    with tempfile.TemporaryDirectory() as tmp:
        kids0 = me.children(recursive=True)
        c_kids0 = _cpu(kids0)
        c0, t0 = time.process_time(), time.perf_counter()
        run_sweep(spec, Path(tmp) / "s", workers=workers, progress=True, adapter=adapter)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        kids = me.children(recursive=True)
        c_kids = _cpu(kids) - c_kids0 if workers > 1 else 0.0
    return wall, cpu, c_kids


def speedup(repeat: int, samples: int) -> None:
    spec = from_dict(dict(STM, samples=samples))
    warm = from_dict(dict(STM, samples=4))
    _timed(warm, 1)
    _timed(warm, 2)          # loky keeps its workers: they stay warm for the timed runs
    res = {1: [], 2: []}
    for _ in range(repeat):
        for w in (1, 2):
            res[w].append(_timed(spec, w))
    print(f"\n1. {samples} STM samples (10 001 steps each), medians of {repeat} interleaved runs")
    print(f"{'workers':>8} {'wall s':>8} {'s/sample':>9} {'main CPU s':>11} {'worker CPU s':>13}")
    med = {}
    for w, rows in res.items():
        wall = statistics.median(r[0] for r in rows)
        med[w] = wall
        print(f"{w:>8} {wall:8.2f} {wall / samples:9.3f} {statistics.median(r[1] for r in rows):11.2f} "
              f"{statistics.median(r[2] for r in rows):13.2f}")
    print(f"speed-up 2 workers / 1: {med[1] / med[2]:.2f}x  (runs: "
          f"{', '.join(f'{a[0] / b[0]:.2f}' for a, b in zip(res[1], res[2]))})")


def overhead(repeat: int, n: int = 400) -> None:
    data = {"scenario": "stm-raster-mimo", "samples": n, "seed": 1, "metrics": ["y"],
            "parameters": {"x": {"dist": "uniform", "low": 0.0, "high": 1.0}}}
    spec = from_dict(data)
    ad = Instant()
    _timed(spec, 2, ad)
    print(f"\n2. per-sample overhead, {n} instant samples, medians of {repeat} runs")
    for w in (1, 2):
        rows = [_timed(spec, w, ad) for _ in range(repeat)]
        wall = statistics.median(r[0] for r in rows) / n
        cpu = statistics.median(r[1] for r in rows) / n
        print(f"workers {w}: {wall * 1e3:.2f} ms wall / sample ({wall / 0.05 * 100:.1f} % of 50 ms), "
              f"main-process CPU {cpu * 1e3:.2f} ms / sample")


def build_cost(repeat: int) -> None:
    """Per-sample cost of a parameter change: the rebuild against ``with_parameters``.

    Interleaved, each repetition draws a new true plant (Table 1 perturbed by up to 10 %, as
    a sweep sample does), then times in one process, BLAS pinned to one thread as in a sweep:
    (a) the rebuild a sample used to do (``build_diagram`` + ``Diagram.build``), (b) the same
    compiled diagram from the kept one (``stm_plant_blocks`` + ``with_parameters``), (c) the
    kernel run, and (d, e) the whole sample through the sweep adapter (sources, run,
    metrics) on the rebuild path and on the kept-diagram path. CPU times (process_time),
    medians.
    """
    from dataclasses import fields, replace

    from threadpoolctl import threadpool_limits

    from piezokit import scenarios
    from piezokit.cases.stm.model import build_diagram
    from piezokit.sweep.targets import StmCase, stm_plant_blocks

    _, sc = scenarios.load("stm-raster-mimo")
    sc = replace(sc, sim=replace(sc.sim, settle=0.002, duration=0.003))
    new, old = StmCase(), StmCase(reuse=False)
    base = new.base(sc)
    K = base.controllers.controller("mimo")
    mdl = sc.plant.model(True)
    traj = sc.scan.trajectory("raster")
    names = [f.name for f in fields(base.table1) if isinstance(getattr(base.table1, f.name), float)]
    rng = np.random.default_rng(0)

    def pos_ref(t):
        return np.column_stack(traj.reference(t - sc.sim.settle))

    def make(plant):
        return build_diagram(plant, K, sc.sim.dt, pos_ref=pos_ref, controller_model=mdl).build()

    threadpool_limits(limits=1)
    kept = make(mdl)
    new.evaluate(base)                  # fills the adapter's kept diagram
    rows = {k: [] for k in ("rebuild", "with_parameters", "kernel", "sample_rebuild", "sample_kept")}
    for _ in range(repeat):
        t1 = replace(base.table1, **{n: getattr(base.table1, n) * rng.uniform(0.9, 1.1) for n in names})
        plant = replace(mdl, table1=t1)
        target = replace(base, table1=t1)
        c0 = time.process_time()
        make(plant)
        c1 = time.process_time()
        cd = kept.with_parameters(stm_plant_blocks(plant))
        c2 = time.process_time()
        cd.simulate(sc.sim.settle + sc.sim.duration, seed=0, log_every=sc.sim.log_every)
        c3 = time.process_time()
        old.evaluate(target)
        c4 = time.process_time()
        new.evaluate(target)
        c5 = time.process_time()
        for k, v in zip(rows, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c5 - c4)):
            rows[k].append(v)
    med = {k: statistics.median(v) * 1e3 for k, v in rows.items()}
    print(f"\n3. one STM sample (5 001 steps, case III), CPU ms, medians of {repeat} interleaved runs, 1 BLAS thread")
    print(f"   rebuild (build_diagram + Diagram.build)   {med['rebuild']:7.2f}")
    print(f"   with_parameters (+ stm_plant_blocks)      {med['with_parameters']:7.2f}   "
          f"rebuild / with_parameters = {med['rebuild'] / med['with_parameters']:.1f}x")
    print(f"   kernel run                                {med['kernel']:7.2f}")
    print(f"   whole sample, rebuild path                {med['sample_rebuild']:7.2f}")
    print(f"   whole sample, kept diagram                {med['sample_kept']:7.2f}   "
          f"ratio {med['sample_rebuild'] / med['sample_kept']:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--only", choices=("build", "overhead", "speedup"), help="run one section")
    a = ap.parse_args()
    print(f"machine: {psutil.cpu_count()} CPUs, load average {psutil.getloadavg()}")
    if a.only in (None, "build"):
        build_cost(max(a.repeat, 21) if a.only else a.repeat)
    if a.only in (None, "overhead"):
        overhead(a.repeat)
    if a.only in (None, "speedup"):
        speedup(a.repeat, a.samples)
    print(f"load average at the end {psutil.getloadavg()}")


if __name__ == "__main__":
    main()

"""Running a sweep through joblib: loky processes locally, or a Dask ``distributed`` cluster.

Each task is one (sample, variant); its row (parameters, metrics, status and reason) comes
back to the main process, which appends finished rows to the Parquet store every
``flush_seconds`` or ``flush_rows`` rows. A worker builds the STM designs and loads the
compiled engine kernel once (both cached per process) and then only builds each sample's
diagram. A sample that fails (a diverging simulation, a parameter its dataclass rejects) is
a row with ``status = "failed"`` and its reason.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from piezokit.errors import ParameterError, ScenarioError
from piezokit.sweep import store as ST
from piezokit.sweep.spec import SweepSpec, sample_values
from piezokit.sweep.targets import adapter_for, resolve

BACKENDS = ("loky", "dask")


@dataclass(frozen=True)
class SweepPlan:
    """A sweep made ready to run: the scenario loaded, the adapter chosen, every path checked.

    Attributes
    ----------
    spec : SweepSpec
    label : str
        The scenario's name.
    adapter : object
        The case adapter (:data:`piezokit.sweep.targets.CASES`).
    base : object
        The nominal target.
    """

    spec: SweepSpec
    label: str
    adapter: object
    base: object

    def target(self, sample_values_: dict, variant: str):
        """The target of one sample under ``variant`` (see :func:`~piezokit.sweep.targets.resolve`)."""
        s = self.spec
        return resolve(self.base, s.fixed, (variant, s.variants[variant]), sample_values_, s.relative_paths())


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir : Path
        The sweep folder.
    rows : int
        Rows in the store (all samples × variants when complete).
    new_rows : int
        Rows written by this call.
    failed : int
        Rows with status ``failed`` in the store.
    complete : bool
        Every (sample, variant) has its row.
    wall_s : float
        Wall time of this call (s).
    """

    out_dir: Path
    rows: int
    new_rows: int
    failed: int
    complete: bool
    wall_s: float


def prepare(spec: SweepSpec, adapter=None) -> SweepPlan:
    """Load the scenario and check every path and metric of ``spec`` before anything runs.

    Parameters
    ----------
    spec : SweepSpec
    adapter : object, optional
        A case adapter to use instead of the scenario model's own (benchmarks, tests).

    Returns
    -------
    SweepPlan

    Raises
    ------
    ScenarioError
        Unknown scenario, a path that names no field, a metric the case does not report.
    """
    from piezokit import scenarios

    label, data = scenarios._read(spec.scenario)
    model = data.get("model")
    label, sc = scenarios.load(spec.scenario)
    ad = adapter if adapter is not None else adapter_for(model)
    bad = [m for m in spec.metrics if m not in ad.metrics]
    if bad:
        raise ScenarioError(f"metrics: {bad[0]!r} is not a metric of the {ad.name} case; "
                            f"valid: {', '.join(ad.metrics)}")
    clash = set(spec.param_paths()) & (set(ST.KEY_COLUMNS) | {ST.TIME_COLUMN} | set(spec.metrics))
    if clash:
        raise ScenarioError(f"parameters: {sorted(clash)[0]!r} is also a result column name")
    plan = SweepPlan(spec=spec, label=label, adapter=ad, base=ad.base(sc))
    from piezokit.sweep.targets import override

    first = sample_values(spec, [0])[0]
    rel = spec.relative_paths()
    for v in spec.variants:   # every path and type checked now, with one-line errors
        t = plan.target({}, v)
        ad.check(t)
        for p, x in first.items():   # paths and types only: a drawn value may be rejected per sample
            override(t, p, x, f"parameters.{p}", relative=p in rel, validate=False)
    return plan


#: Process id whose BLAS pools are pinned to one thread (see :func:`_one_blas_thread`).
_PINNED = {"pid": None}


def _one_blas_thread() -> None:
    """Pin this process's BLAS/OpenMP pools to one thread, once per process.

    Linear algebra with another number of threads sums in another order; a sample run in the
    main process, a loky worker or a Dask worker would then differ in the last bits, which a
    diverging sample amplifies. With one thread everywhere a sample gives the same numbers on
    every backend (and the workers do not oversubscribe the cores).
    """
    from threadpoolctl import threadpool_limits

    if _PINNED["pid"] != os.getpid():
        threadpool_limits(limits=1)
        _PINNED["pid"] = os.getpid()


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]


def run_task(adapter, base, fixed: dict, variant: tuple, values: dict, relative: tuple,
             metrics: tuple, sample: int) -> dict:
    """Evaluate one (sample, variant) and return its row (runs in a worker).

    Parameters
    ----------
    adapter, base, fixed, variant, values, relative
        See :func:`piezokit.sweep.targets.resolve`.
    metrics : tuple of str
        Metric columns to fill.
    sample : int
        The sample index.

    Returns
    -------
    dict
        Column -> value; ``status`` is ``"failed"`` with a ``reason`` when the sample could
        not be evaluated or gave a non-finite metric.
    """
    _one_blas_thread()
    t0 = time.perf_counter()
    row = {"sample": int(sample), "variant": variant[0], "status": "ok", "reason": ""}
    row.update({p: float(v) for p, v in values.items()})
    row.update({m: math.nan for m in metrics})
    try:
        target = resolve(base, fixed, variant, values, relative)
        m = adapter.evaluate(target)
        for k in metrics:
            v = float(m[k])
            row[k] = v
            if not math.isfinite(v) and row["status"] == "ok":
                row.update(status="failed", reason=f"non-finite metric {k} = {v}")
    except Exception as exc:  # recorded with its reason, never dropped (KeyboardInterrupt passes)
        row.update(status="failed", reason=_one_line(exc))
        row.update({k: math.nan for k in metrics})
    row[ST.TIME_COLUMN] = time.perf_counter() - t0
    return row


def fingerprint(spec: SweepSpec) -> dict:
    """What must not change between a sweep and its ``--resume`` (everything but ``samples``)."""
    return {"scenario": spec.scenario, "seed": spec.seed, "metrics": list(spec.metrics),
            "fixed": spec.fixed, "variants": spec.variants,
            "parameters": [[p.path, p.dist, {k: list(v) if isinstance(v, tuple) else v for k, v in p.args.items()},
                            p.relative] for p in spec.parameters]}


def _prepare_folder(spec: SweepSpec, out_dir: Path, resume: bool, overwrite: bool) -> Path:
    from piezokit.cases.runfolder import check_out_dir

    out = check_out_dir(out_dir, overwrite=overwrite or resume)
    info = out / "sweep.json"
    fp = fingerprint(spec)
    if resume:
        if not info.is_file():
            raise ParameterError(f"--resume: {out} holds no sweep (no sweep.json); run without --resume")
        old = json.loads(info.read_text(encoding="utf-8"))
        if old.get("fingerprint") != json.loads(json.dumps(fp)):
            diff = [k for k in fp if json.loads(json.dumps(fp[k])) != old.get("fingerprint", {}).get(k)]
            raise ParameterError(f"--resume: the sweep file differs from the one that started {out} "
                                 f"(key {diff[0] if diff else '?'}); use another --out or --overwrite")
    else:
        if out.exists() and overwrite:
            shutil.rmtree(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.toml").write_text(spec.source, encoding="utf-8")
        tmp = out / ".sweep.json.tmp"
        tmp.write_text(json.dumps({"fingerprint": fp}, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, info)
    return out


class _Backend:
    """joblib configuration for ``backend``; owns a LocalCluster it started."""

    def __init__(self, backend: str, workers: int, address: str | None) -> None:
        if backend not in BACKENDS:
            raise ParameterError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ParameterError(f"--workers: expected an integer >= 1, got {workers!r}")
        if address is not None and backend != "dask":
            raise ParameterError("--address: only with --backend dask")
        self.backend, self.workers, self.address = backend, workers, address
        self.client = self.cluster = None

    def __enter__(self):
        import joblib

        if self.backend == "loky":
            self._cfg = joblib.parallel_config(backend="loky", n_jobs=self.workers)
        else:
            try:
                from distributed import Client, LocalCluster
            except ImportError:
                raise ParameterError("--backend dask: needs the 'distributed' package "
                                     "(pip install 'piezokit[cluster]')") from None
            if self.address:
                try:
                    self.client = Client(self.address, timeout="30s")
                except OSError as exc:
                    raise ParameterError(f"--address: cannot reach the Dask scheduler at {self.address} "
                                         f"({_one_line(exc)})") from None
            else:
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None)
                self.client = Client(self.cluster)
            self._cfg = joblib.parallel_config(backend="dask", n_jobs=-1)
        self._cfg.__enter__()
        return self

    def __exit__(self, *exc):
        self._cfg.__exit__(*exc)
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False


@contextlib.contextmanager
def _pinned_here():
    """One BLAS thread in this process while the sweep runs (tasks run here when workers = 1)."""
    from threadpoolctl import threadpool_limits

    before = _PINNED["pid"]
    with threadpool_limits(limits=1):
        _PINNED["pid"] = os.getpid()
        try:
            yield
        finally:
            _PINNED["pid"] = before


def run_sweep(spec: SweepSpec, out_dir: Path, *, workers: int = 1, backend: str = "loky",
              address: str | None = None, resume: bool = False, overwrite: bool = False,
              progress: bool = True, flush_seconds: float = 1.0, flush_rows: int = 64,
              batch_size: int | str = 1, adapter=None) -> SweepOutcome:
    """Run every (sample, variant) of ``spec`` not yet in ``out_dir`` and append the rows.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : Path
        The sweep folder: ``sweep.toml`` (the file), ``sweep.json`` (what ``--resume``
        checks), ``results/part-*.parquet``.
    workers : int
        Local worker processes (loky), or LocalCluster workers (dask without ``address``).
    backend : {"loky", "dask"}
    address : str, optional
        A Dask scheduler (``tcp://host:8786``) for ``backend="dask"``.
    resume : bool
        Continue a sweep in ``out_dir``: only the missing rows are run.
    overwrite : bool
        Replace an existing sweep folder.
    progress : bool
        Show a progress bar with an ETA (rich, on stderr).
    flush_seconds, flush_rows : float, int
        Append finished rows at least this often.
    batch_size : int or "auto"
        Tasks per joblib batch. 1 (default): a row comes back as soon as its sample is done,
        so an interruption loses only the samples running; joblib's ``"auto"`` groups fast
        tasks and returns a group's rows together.
    adapter : object, optional
        Case adapter instead of the scenario model's (benchmarks, tests).

    Returns
    -------
    SweepOutcome

    Raises
    ------
    ParameterError, ScenarioError
        Bad options or sweep file; the folder is not a sweep to resume.
    KeyboardInterrupt
        After writing every row that had finished.
    """
    import joblib
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    from piezokit._interrupt import deferred, interrupted

    t0 = time.perf_counter()
    be = _Backend(backend, workers, address)
    plan = prepare(spec, adapter)
    out = _prepare_folder(spec, Path(out_dir), resume, overwrite)
    store = ST.ResultStore(out, ST.schema(spec.param_paths(), spec.metrics))
    done = store.done()
    todo = [(i, v) for i in range(spec.samples) for v in spec.variants if (i, v) not in done]
    values = dict(zip(sorted({i for i, _ in todo}), sample_values(spec, sorted({i for i, _ in todo}))))
    # a tuple, not a frozenset: joblib's dask backend scatters the members of a set argument
    # and hands the task Futures instead of the strings (seen with joblib 1.5, distributed 2026.11)
    rel = tuple(sorted(spec.relative_paths()))
    new = 0
    buffer: list = []
    last = time.perf_counter()
    cols = (TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*cols, console=Console(stderr=True), disable=not progress, transient=False) as bar:
        task = bar.add_task("sweep", total=len(todo))
        try:
            if todo:
                with be, _pinned_here():
                    par = joblib.Parallel(return_as="generator_unordered", batch_size=batch_size)
                    gen = par(joblib.delayed(run_task)(plan.adapter, plan.base, spec.fixed,
                                                       (v, spec.variants[v]), values[i], rel, spec.metrics, i)
                              for i, v in todo)
                    for row in gen:
                        buffer.append(row)
                        bar.advance(task)
                        if interrupted():   # a Ctrl-C that a finalizer swallowed: stop now, not at the end
                            raise KeyboardInterrupt
                        now = time.perf_counter()
                        if len(buffer) >= flush_rows or now - last >= flush_seconds:
                            with deferred():
                                store.append(buffer)
                            new += len(buffer)
                            buffer, last = [], now
        finally:   # also on Ctrl-C or a crashed worker: every finished row is kept
            with deferred():
                store.append(buffer)
            new += len(buffer)
    t = store.read()
    status = t.column("status").to_pylist()
    return SweepOutcome(out_dir=out, rows=t.num_rows, new_rows=new, failed=status.count("failed"),
                        complete=t.num_rows == spec.samples * len(spec.variants),
                        wall_s=time.perf_counter() - t0)

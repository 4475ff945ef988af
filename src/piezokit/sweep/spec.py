"""The sweep file (TOML): a scenario, varied parameters with their distributions, samples, metrics.

::

    scenario = "stm-raster-mimo"      # built-in name or path of a scenario file
    samples = 200
    seed = 2026                       # sample i draws from SeedSequence(seed).spawn(n)[i]
    metrics = ["mae_x_pct", "max_dev_pct"]
    worst_by = "max_dev_pct"          # the metric whose worst sample is re-run (default: first)

    [set]                             # fixed changes for every sample
    "scenario.sim.duration" = 0.05

    [variants]                        # a paired sweep: every plant sample runs under each
    II = { "scenario.case" = "II" }
    III = { "scenario.case" = "III" }

    [limits]                          # pass/fail per sample: fraction reported per variant
    max_dev_pct = { max = 5.0 }

    [parameters]
    "table1.xy_gain" = { dist = "uniform", low = 0.8, high = 1.2, relative = true }

Paths are dotted into the case's sweep target (see :mod:`piezokit.sweep.targets`): for the STM
``scenario.<section>.<field>`` (the scenario's frozen dataclasses), ``table1.<field>`` (the
true plant's Table 1) and ``delay`` (loop delay, s). Distributions: ``uniform`` (low, high),
``normal`` (mean, sd), ``lognormal`` (median, sigma of the log), ``grid`` (values; the grid
parameters form a full factorial, sample i takes point i mod the grid size), ``integers``
(low, high, both included), ``seed`` (a noise seed drawn from the sample's stream) and
``weight`` (the multiplicative uncertainty set of
:func:`piezokit.design.robust.multiplicative_uncertainty_weight`: a gain factor k in
[gain_min, gain_max] and a delay θ in [0, delay_max], the perturbations k e^{-θs} that the
weight w_I covers; the delay goes to the path named by ``delay``). ``relative = true`` makes
the drawn value a factor on the nominal value (``weight`` gains are always factors).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from piezokit.errors import ScenarioError

#: Largest number of samples of one sweep (the plan lists every task up front).
MAX_SAMPLES = 10_000_000

DISTRIBUTIONS = ("uniform", "normal", "lognormal", "grid", "integers", "seed", "weight")
_KEYS = {  # dist -> (required keys, optional keys)
    "uniform": (("low", "high"), ("relative",)),
    "normal": (("mean", "sd"), ("relative",)),
    "lognormal": (("median", "sigma"), ("relative",)),
    "grid": (("values",), ("relative",)),
    "integers": (("low", "high"), ()),
    "seed": ((), ()),
    "weight": (("gain_min", "gain_max"), ("delay_max", "delay")),
}
_TOP = ("scenario", "samples", "seed", "metrics", "worst_by", "set", "variants", "limits", "parameters")


@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    Attributes
    ----------
    path : str
        Dotted path into the sweep target.
    dist : str
        One of :data:`DISTRIBUTIONS`.
    args : dict
        The distribution's numbers (see the module docstring), checked.
    relative : bool
        The drawn value multiplies the nominal value.
    """

    path: str
    dist: str
    args: dict
    relative: bool = False

    def paths(self) -> tuple[str, ...]:
        """The target paths this parameter sets (two for a ``weight`` with a delay)."""
        d = self.args.get("delay")
        return (self.path, d) if self.dist == "weight" and d else (self.path,)

    def draw(self, rng: np.random.Generator) -> tuple:
        """Values for :meth:`paths`, drawn from ``rng`` (``grid`` is set by the plan, not here)."""
        a = self.args
        if self.dist == "uniform":
            return (float(rng.uniform(a["low"], a["high"])),)
        if self.dist == "normal":
            return (float(rng.normal(a["mean"], a["sd"])),)
        if self.dist == "lognormal":
            return (float(a["median"] * math.exp(a["sigma"] * rng.standard_normal())),)
        if self.dist == "integers":
            return (int(rng.integers(a["low"], a["high"] + 1)),)
        if self.dist == "seed":
            return (int(rng.integers(0, 2**31 - 1)),)
        if self.dist == "weight":
            k = float(rng.uniform(a["gain_min"], a["gain_max"]))
            theta = float(rng.uniform(0.0, a.get("delay_max", 0.0)))
            return (k, theta) if a.get("delay") else (k,)
        raise ScenarioError(f"parameters.{self.path}: grid values are set by the plan")  # pragma: no cover


@dataclass(frozen=True)
class Limit:
    """A pass criterion on one metric: ``min <= value <= max`` (either bound optional)."""

    metric: str
    min: float | None = None
    max: float | None = None

    def passed(self, values: np.ndarray) -> np.ndarray:
        """Boolean per value (NaN, a failed sample, never passes)."""
        v = np.asarray(values, float)
        ok = np.isfinite(v)
        if self.min is not None:
            ok &= v >= self.min
        if self.max is not None:
            ok &= v <= self.max
        return ok

    def text(self) -> str:
        """The criterion in words, e.g. ``max_dev_pct <= 5``."""
        parts = []
        if self.min is not None:
            parts.append(f"{self.min:g} <=")
        parts.append(self.metric)
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return " ".join(parts)


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file.

    Attributes
    ----------
    scenario : str
        Built-in scenario name or scenario file path (relative paths resolved against the
        sweep file's folder).
    samples : int
        Number of plant samples (each run under every variant).
    seed : int
        Root seed: sample i uses ``np.random.SeedSequence(seed).spawn(samples)[i]``.
    metrics : tuple of str
        Metrics collected per sample (numbers of the case's ``METRICS``).
    worst_by : str
        Metric whose worst sample is re-run with full signals.
    fixed : dict
        Path -> value set for every sample (``[set]``).
    variants : dict
        Variant name -> {path: value}; ``{"base": {}}`` for an unpaired sweep.
    limits : tuple of Limit
    parameters : tuple of Parameter
    source : str
        The sweep file's text (kept with the results, so ``--resume`` can check it).
    """

    scenario: str
    samples: int
    seed: int
    metrics: tuple[str, ...]
    worst_by: str
    fixed: dict
    variants: dict
    limits: tuple[Limit, ...]
    parameters: tuple[Parameter, ...]
    source: str = ""

    def param_paths(self) -> tuple[str, ...]:
        """Every path set by the parameters, in file order (the result columns)."""
        return tuple(p for par in self.parameters for p in par.paths())

    def relative_paths(self) -> frozenset:
        """Paths whose drawn value multiplies the nominal value (a weight's delay is absolute)."""
        return frozenset(p.path for p in self.parameters if p.relative)

    def with_samples(self, n: int) -> "SweepSpec":
        """The same sweep with ``n`` samples (the ``--samples`` option)."""
        from dataclasses import replace

        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
            raise ScenarioError(f"--samples: expected an integer from 1 to {MAX_SAMPLES}, got {n!r}")
        return replace(self, samples=n)


def _num(where: str, value: Any, *, integer: bool = False) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise ScenarioError(f"{where}: expected {'an integer' if integer else 'a number'}, got {value!r}")
    if not integer and not math.isfinite(float(value)):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return int(value) if integer else float(value)


def _path(where: str, path: Any) -> str:
    if not isinstance(path, str) or not path or any(not p.isidentifier() for p in path.split(".")):
        raise ScenarioError(f"{where}: expected a dotted path such as 'table1.xy_gain', got {path!r}")
    return path


def _parameter(path: str, table: Any) -> Parameter:
    where = f"parameters.{path}"
    _path("parameters", path)
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: expected a table such as {{ dist = \"uniform\", low = 0.8, high = 1.2 }}, "
                            f"got {table!r}")
    dist = table.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ScenarioError(f"{where}.dist: expected one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    req, opt = _KEYS[dist]
    unknown = sorted(set(table) - {"dist", *req, *opt})
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} for dist {dist!r}; valid keys: "
                            f"{', '.join(('dist',) + req + opt)}")
    missing = [k for k in req if k not in table]
    if missing:
        raise ScenarioError(f"{where}: missing key {missing[0]!r} for dist {dist!r}")
    relative = table.get("relative", False)
    if not isinstance(relative, bool):
        raise ScenarioError(f"{where}.relative: expected true or false, got {relative!r}")
    a: dict = {}
    if dist == "grid":
        vals = table["values"]
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(f"{where}.values: expected a non-empty list of numbers, got {vals!r}")
        a["values"] = tuple(_num(f"{where}.values[{i}]", v) for i, v in enumerate(vals))
    elif dist == "integers":
        a["low"] = _num(f"{where}.low", table["low"], integer=True)
        a["high"] = _num(f"{where}.high", table["high"], integer=True)
        if a["high"] < a["low"]:
            raise ScenarioError(f"{where}.high: expected >= low ({a['low']}), got {a['high']}")
    elif dist == "weight":
        from piezokit.design.robust import multiplicative_uncertainty_weight

        a["gain_min"] = _num(f"{where}.gain_min", table["gain_min"])
        a["gain_max"] = _num(f"{where}.gain_max", table["gain_max"])
        a["delay_max"] = _num(f"{where}.delay_max", table.get("delay_max", 0.0))
        if a["gain_min"] <= 0 or a["gain_max"] <= a["gain_min"]:
            raise ScenarioError(f"{where}.gain_max: expected 0 < gain_min < gain_max, got "
                                f"[{a['gain_min']}, {a['gain_max']}]")
        if a["delay_max"] < 0:
            raise ScenarioError(f"{where}.delay_max: expected a number >= 0, got {a['delay_max']}")
        if "delay" in table:
            a["delay"] = _path(f"{where}.delay", table["delay"])
        elif a["delay_max"] > 0:
            raise ScenarioError(f"{where}.delay: expected the path that receives the sampled delay "
                                "(e.g. \"delay\") when delay_max > 0")
        # the set sampled is the one the weight covers: checked here, once
        multiplicative_uncertainty_weight(a["gain_min"], a["gain_max"], a["delay_max"])
        relative = True
    elif dist != "seed":
        for k in req:
            a[k] = _num(f"{where}.{k}", table[k])
        if dist == "uniform" and a["high"] <= a["low"]:
            raise ScenarioError(f"{where}.high: expected > low ({a['low']}), got {a['high']}")
        if dist == "normal" and a["sd"] < 0:
            raise ScenarioError(f"{where}.sd: expected a number >= 0, got {a['sd']}")
        if dist == "lognormal" and (a["median"] <= 0 or a["sigma"] < 0):
            raise ScenarioError(f"{where}: expected median > 0 and sigma >= 0, got "
                                f"median {a['median']}, sigma {a['sigma']}")
    return Parameter(path=path, dist=dist, args=a, relative=relative)


def _assignments(where: str, table: Any) -> dict:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: expected a table of path = value, got {table!r}")
    out = {}
    for k, v in table.items():
        _path(where, k)
        if isinstance(v, (dict, list)):
            raise ScenarioError(f"{where}.{k}: expected a number, string or boolean, got {v!r}")
        out[k] = v
    return out


def from_dict(data: dict, where: str = "sweep file", source: str = "", base: Path | None = None) -> SweepSpec:
    """Check a parsed sweep file and return its :class:`SweepSpec`.

    Parameters
    ----------
    data : dict
        The parsed TOML.
    where : str
        Label used in error messages.
    source : str
        The file's text (kept in the spec).
    base : Path, optional
        Folder against which a relative scenario path is resolved.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ScenarioError
        One line naming the key and what was expected.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: expected a table")
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(_TOP)}")
    sc = data.get("scenario")
    if not isinstance(sc, str) or not sc:
        raise ScenarioError(f"{where}: scenario: expected a built-in scenario name or a .toml path, got {sc!r}")
    if base is not None and (sc.endswith(".toml") or "/" in sc) and not Path(sc).is_absolute():
        sc = str(base / sc)
    samples = data.get("samples", 100)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
        raise ScenarioError(f"{where}: samples: expected an integer from 1 to {MAX_SAMPLES}, got {samples!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{where}: seed: expected an integer >= 0, got {seed!r}")
    metrics = data.get("metrics")
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise ScenarioError(f"{where}: metrics: expected a non-empty list of metric names, got {metrics!r}")
    if len(set(metrics)) != len(metrics):
        raise ScenarioError(f"{where}: metrics: a metric is listed twice in {metrics!r}")
    worst_by = data.get("worst_by", metrics[0])
    if worst_by not in metrics:
        raise ScenarioError(f"{where}: worst_by: expected one of the metrics ({', '.join(metrics)}), got {worst_by!r}")
    fixed = _assignments(f"{where}: set", data.get("set", {}))
    vt = data.get("variants", {"base": {}})
    if not isinstance(vt, dict) or not vt:
        raise ScenarioError(f"{where}: variants: expected a table of name = {{ path = value }}, got {vt!r}")
    variants = {}
    for name, tab in vt.items():
        if not name.replace("-", "_").isidentifier():
            raise ScenarioError(f"{where}: variants: expected a name of letters, digits, _ or -, got {name!r}")
        variants[name] = _assignments(f"{where}: variants.{name}", tab)
    lt = data.get("limits", {})
    if not isinstance(lt, dict):
        raise ScenarioError(f"{where}: limits: expected a table of metric = {{ min = .., max = .. }}")
    limits = []
    for m, tab in lt.items():
        if m not in metrics:
            raise ScenarioError(f"{where}: limits.{m}: expected one of the metrics ({', '.join(metrics)})")
        if not isinstance(tab, dict) or not tab or set(tab) - {"min", "max"}:
            raise ScenarioError(f"{where}: limits.{m}: expected a table with min and/or max, got {tab!r}")
        limits.append(Limit(m, *(None if tab.get(k) is None else _num(f"{where}: limits.{m}.{k}", tab[k])
                                 for k in ("min", "max"))))
    pt = data.get("parameters")
    if not isinstance(pt, dict) or not pt:
        raise ScenarioError(f"{where}: parameters: expected a table of path = {{ dist = ... }}")
    params = tuple(_parameter(p, t) for p, t in pt.items())
    seen: set = set()
    for par in params:
        for p in par.paths():
            if p in seen or p in fixed:
                raise ScenarioError(f"{where}: parameters.{par.path}: path {p!r} is set twice")
            seen.add(p)
    return SweepSpec(scenario=sc, samples=samples, seed=seed, metrics=tuple(metrics), worst_by=worst_by,
                     fixed=fixed, variants=variants, limits=tuple(limits), parameters=params, source=source)


def load(path: str | Path) -> SweepSpec:
    """Read and check a sweep file.

    Parameters
    ----------
    path : str or Path
        The sweep file (TOML).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ScenarioError
        The file is missing or unreadable, or a key is wrong (one line naming it).
    """
    from piezokit.io.files import parse_toml, read_text

    p = Path(path)
    text = read_text(p, "sweep file", ScenarioError)
    data = parse_toml(text, f"sweep file {str(p)!r}", ScenarioError)
    return from_dict(data, f"sweep file {p.name}", source=text, base=p.parent)


def sample_values(spec: SweepSpec, indices=None) -> list[dict]:
    """The parameter values of samples ``indices`` (default: all), reproducibly.

    Sample i draws its random parameters, in file order, from a generator seeded by
    ``np.random.SeedSequence(spec.seed).spawn(spec.samples)[i]``; child i does not depend on
    the number of samples, so a larger ``--samples`` keeps the first ones. Grid parameters form
    a full factorial (in file order, the last varying fastest); sample i takes point
    i mod the number of grid points.

    Parameters
    ----------
    spec : SweepSpec
    indices : iterable of int, optional

    Returns
    -------
    list of dict
        Path -> value (relative values are factors, applied by the target).
    """
    # child i of SeedSequence(seed).spawn(n), built directly (spawn(n) would hold n objects)
    def child(i: int) -> np.random.SeedSequence:
        return np.random.SeedSequence(spec.seed, spawn_key=(i,))

    grids = [p for p in spec.parameters if p.dist == "grid"]
    points = list(itertools.product(*(p.args["values"] for p in grids))) if grids else [()]
    out = []
    for i in (range(spec.samples) if indices is None else indices):
        rng = np.random.default_rng(child(i))
        point = dict(zip((p.path for p in grids), points[i % len(points)]))
        vals: dict = {}
        for p in spec.parameters:
            if p.dist == "grid":
                vals[p.path] = point[p.path]
            else:
                vals.update(zip(p.paths(), p.draw(rng)))
        out.append(vals)
    return out

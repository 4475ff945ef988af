"""What a sweep varies, per case model: a frozen *target* dataclass and how to evaluate it.

A sample is the case's base target with dotted-path overrides (:func:`override`), checked by
the dataclasses' own validation. A case adapter gives the base target of a scenario, the
metrics it can report, and runs a target (metrics only, or a full run folder for the worst
sample). Nothing is compiled per sample: the engine runs one numba kernel for all diagrams,
and each worker process builds the STM diagram (the case's own
:func:`piezokit.cases.stm.model.build_diagram`) once per structure — scenario, variant, loop
delay, controllers — and hands every sample its true plant through
:meth:`CompiledDiagram.with_parameters <piezokit.sim.compile.CompiledDiagram.with_parameters>`
(:class:`StmDiagrams`), which gives the rows a rebuild would, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import typing
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError, ScenarioError


def _coerce(obj, head: str, cur, value, where: str, relative: bool):
    """The value stored in field ``head`` of ``obj`` for ``value`` (type-checked)."""
    from piezokit.scenarios import _tname, _type_ok

    tp = typing.get_type_hints(type(obj))[head]
    if relative:
        if tp is not float:
            raise ScenarioError(f"{where}: relative = true needs a number field, {head!r} is {_tname(tp)}")
        return float(cur) * float(value)
    if tp is float and _type_ok(value, tp):
        return float(value)
    if tp is int and isinstance(value, float) and value.is_integer():
        return int(value)          # a seed or a count read back from a float column
    if _type_ok(value, tp):
        return value
    raise ScenarioError(f"{where}: expected {_tname(tp)}, got {type(value).__name__} {value!r}")


def override(obj, path: str, value, where: str, *, relative: bool = False, validate: bool = True):
    """A copy of the frozen dataclass ``obj`` with the field at dotted ``path`` set to ``value``.

    Parameters
    ----------
    obj : dataclass instance
        Frozen dataclass (nested dataclasses are sections).
    path : str
        Dotted field path, e.g. ``scenario.sim.seed``.
    value : number, str or bool
        New value; with ``relative`` a factor on the current (float) value.
    where : str
        Key named in error messages.
    relative : bool
        Multiply the current value by ``value``.
    validate : bool
        Build the copy (running the dataclasses' validation); False only checks the path and
        the type, and returns ``obj`` unchanged (a sweep checks its paths before drawing
        values that a sample may legitimately get rejected for).

    Returns
    -------
    dataclass instance

    Raises
    ------
    ScenarioError
        Unknown field, a section given a value, a wrong type, or a value the dataclass's
        validation rejects (one line naming ``where``).
    """
    head, _, rest = path.partition(".")
    names = [f.name for f in dataclasses.fields(obj)]
    if head not in names:
        raise ScenarioError(f"{where}: unknown field {head!r} of {type(obj).__name__}; valid: {', '.join(names)}")
    cur = getattr(obj, head)
    if rest:
        if not dataclasses.is_dataclass(cur):
            raise ScenarioError(f"{where}: {head!r} is a value, not a section with field {rest!r}")
        new = override(cur, rest, value, where, relative=relative, validate=validate)
    elif dataclasses.is_dataclass(cur):
        raise ScenarioError(f"{where}: {head!r} is a section; name one of its fields "
                            f"({', '.join(f.name for f in dataclasses.fields(cur))})")
    else:
        new = _coerce(obj, head, cur, value, where, relative)
    if not validate:
        return obj
    try:
        return dataclasses.replace(obj, **{head: new})
    except ParameterError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class Controllers:
    """The nominal STM controllers as plain matrices, the form shipped to workers.

    python-control systems hold closures that plain pickle refuses; matrices travel bit for bit
    with any serializer (loky's cloudpickle, Dask's).

    Attributes
    ----------
    siso, mimo : tuple of np.ndarray
        (A, B, C, D) of the block-diagonal SISO and of the MIMO controller.
    coupling, frequency_unit : str
        The design readings.
    """

    siso: tuple
    mimo: tuple
    coupling: str
    frequency_unit: str

    @classmethod
    def of(cls, designs) -> "Controllers":
        """From :class:`piezokit.cases.stm.designs.StmDesigns`.

        Parameters
        ----------
        designs : StmDesigns

        Returns
        -------
        Controllers
        """
        def mats(k):
            return tuple(np.array(m, dtype=float, order="C") for m in (k.A, k.B, k.C, k.D))

        return cls(mats(designs.controller("siso")), mats(designs.controller("mimo")),
                   designs.coupling, designs.frequency_unit)

    def controller(self, kind: str):
        """The 3×3 controller of ``kind`` (``"siso"`` or ``"mimo"``) as a python-control system.

        Parameters
        ----------
        kind : str

        Returns
        -------
        control.StateSpace
        """
        import control

        return control.ss(*(self.mimo if kind == "mimo" else self.siso))


@dataclass(frozen=True)
class StmTarget:
    """What an STM sweep sample varies.

    Attributes
    ----------
    scenario : piezokit.cases.stm.scenario.Scenario
        The scenario (paths ``scenario.<section>.<field>``); its plant readings are the
        nominal model the controllers are designed for.
    table1 : piezokit.design.plants.StmParams
        Table 1 of the *true* plant (paths ``table1.<field>``; units of :class:`StmParams`).
    delay : float
        Loop delay before the amplifiers (s), rounded to whole plant steps when run.
    controllers : Controllers or None
        The nominal designs, synthesized once in the main process and shipped to the workers
        (None: each process synthesizes its own).
    """

    scenario: object
    table1: object
    delay: float = 0.0
    controllers: object = None

    def __post_init__(self) -> None:
        V.nonnegative("delay", self.delay)


def stm_plant_blocks(m) -> dict:
    """The blocks of :func:`~piezokit.cases.stm.model.build_diagram` that read the true
    plant's Table 1, with their values for the plant ``m`` (overrides for
    :meth:`~piezokit.sim.compile.CompiledDiagram.with_parameters`).

    The controller side (reference scalings, feedforward) reads the nominal model, and the
    gap, noise, hysteresis and compensator settings are scenario readings: those stay in the
    diagram built once (:class:`StmDiagrams` keys on the scenario). ``tests/sweep/
    test_targets.py`` perturbs every Table 1 field and checks that a diagram re-parameterized
    with these blocks runs exactly as one built for the perturbed plant, so a Table 1 reading
    added to ``build_diagram`` without being listed here fails there.

    Parameters
    ----------
    m : piezokit.cases.stm.model.StmModel
        The true plant.

    Returns
    -------
    dict
        Block name -> python-control system or block.
    """
    from piezokit import dynamics as dyn
    from piezokit import sim

    amp, piezo, sensor = m.amplifier(), m.xy_piezo(), m.position_sensor()
    out = {"amp_x": amp, "amp_y": amp, "amp_z": amp, "piezo_x": piezo, "piezo_y": piezo,
           "piezo_z": m.z_piezo(), "sensor_x": sensor, "sensor_y": sensor,
           "current_sensor": m.current_sensor(),
           "tunneling": sim.Tunneling(m.i0, m.k, "tunneling", d_max=m.d_max)}
    if m.reference_filter == "sensor":
        out["v_zr_filter"] = dyn.first_order_lag(1.0, m.w(m.table1.current_bw))
    cc = m.cross_coupling()
    if cc is not None:
        out.update(Cxy=cc, Czx=cc, Cyx=cc, Czy=cc)
    return out


def _fingerprint(controllers):
    """A hashable, exact key of shipped controllers (None: the process's own designs)."""
    if controllers is None:
        return None
    mats = tuple(controllers.siso) + tuple(controllers.mimo)
    return (controllers.coupling, controllers.frequency_unit) + tuple((m.shape, m.tobytes()) for m in mats)


class StmDiagrams:
    """The compiled STM loops of one process, one per structure, re-parameterized per sample.

    The key holds everything that shapes the diagram but the true plant's Table 1: the
    scenario (its noise seed and scan duration aside: they are arguments of the run), the
    loop delay and the controllers. On a miss the sample's own diagram is built (the plain
    path, :func:`~piezokit.cases.stm.scenario.simulate`'s ``make``) and kept; a hit runs the
    kept diagram with the sample's plant blocks (:func:`stm_plant_blocks`). At most ``size``
    diagrams are kept (least recently used dropped; ~0.2 MB each), so a sweep over a scenario
    field that changes every sample only costs what a rebuild costs.

    Parameters
    ----------
    size : int
        Diagrams kept (the default holds a grid of 32 scenario points, cycled over the samples).
    """

    def __init__(self, size: int = 32) -> None:
        self.size = V.integer("size", size, minimum=1)
        self._kept: OrderedDict = OrderedDict()
        self._lock = threading.Lock()      # a Dask worker may run tasks in threads
        self.hits = 0
        self.misses = 0

    @staticmethod
    def key(t: "StmTarget", delay: float):
        """The structure of target ``t`` with loop delay ``delay`` (s).

        Parameters
        ----------
        t : StmTarget
        delay : float

        Returns
        -------
        tuple
        """
        sc = t.scenario
        sc = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, seed=0, duration=0.0))
        return (sc, float(delay), _fingerprint(t.controllers))

    def compiled(self, t: "StmTarget", plant, delay: float):
        """The ``compiled`` argument of :func:`~piezokit.cases.stm.scenario.simulate` for a sample.

        Parameters
        ----------
        t : StmTarget
        plant : StmModel
            The sample's true plant.
        delay : float
            The loop delay (s, whole plant steps).

        Returns
        -------
        callable
            ``make -> CompiledDiagram``.
        """
        key = self.key(t, delay)

        def get(make):
            with self._lock:
                base = self._kept.get(key)
                if base is not None:
                    self.hits += 1
                    self._kept.move_to_end(key)
            if base is not None:
                return base.with_parameters(stm_plant_blocks(plant))
            base = make()                          # built for this very plant
            with self._lock:
                self.misses += 1
                self._kept[key] = base
                while len(self._kept) > self.size:
                    self._kept.popitem(last=False)
            return base

        return get


class StmCase:
    """Sweep adapter of the ``stm`` scenario model (:mod:`piezokit.cases.stm.scenario`).

    Parameters
    ----------
    reuse : bool
        Re-parameterize one compiled diagram per structure and process (:class:`StmDiagrams`);
        False rebuilds the diagram for every sample (the reference path the tests compare with).
    """

    name = "stm"

    def __init__(self, reuse: bool = True) -> None:
        self.reuse = bool(reuse)

    @property
    def diagrams(self) -> StmDiagrams | None:
        """This process's diagrams (:data:`DIAGRAMS`; the adapter travels to the workers with
        every task, the diagrams stay in each process), or None without ``reuse``."""
        return DIAGRAMS if self.reuse else None

    @property
    def metrics(self) -> dict:
        """Numeric metrics a sample reports: key -> (description, unit)."""
        from piezokit.cases.stm.scenario import METRICS

        out = {k: v for k, v in METRICS.items() if k not in ("trajectory", "case", "image_correlation")}
        out["loop_delay_s"] = ("loop delay applied (whole plant steps)", "s")
        return out

    #: Metrics for which the smallest value is the worst; for the others the largest is.
    lower_is_worse = frozenset({"in_band"})

    def base(self, scenario) -> StmTarget:
        """The nominal target of ``scenario`` (true plant = Table 1, no delay).

        Parameters
        ----------
        scenario : piezokit.cases.stm.scenario.Scenario

        Returns
        -------
        StmTarget
        """
        from piezokit.cases.stm.designs import designs
        from piezokit.design.plants import StmParams

        ds = designs(scenario.plant.coupling, scenario.plant.frequency_unit)
        return StmTarget(scenario=scenario, table1=StmParams(), delay=0.0, controllers=Controllers.of(ds))

    def _plant(self, t: StmTarget):
        from piezokit.cases.stm.scenario import CASES

        sc = t.scenario
        nominal = sc.plant.model(CASES[sc.case][1])
        steps = round(t.delay / sc.sim.dt)
        return dataclasses.replace(nominal, table1=t.table1), steps * sc.sim.dt

    def check(self, t: StmTarget) -> None:
        """Refuse a target whose design readings differ from its shipped designs.

        Parameters
        ----------
        t : StmTarget

        Raises
        ------
        ScenarioError
            ``scenario.plant.coupling`` or ``frequency_unit`` was changed by the sweep.
        """
        if t.controllers is not None and (t.controllers.coupling, t.controllers.frequency_unit) != (
                t.scenario.plant.coupling, t.scenario.plant.frequency_unit):
            raise ScenarioError("scenario.plant: coupling and frequency_unit are design readings; "
                                "set them in the scenario file, not in the sweep")

    def evaluate(self, t: StmTarget) -> dict:
        """Simulate the target; its metrics (:attr:`metrics`).

        Parameters
        ----------
        t : StmTarget

        Returns
        -------
        dict
        """
        from piezokit.cases.stm.scenario import simulate

        plant, delay = self._plant(t)
        self.check(t)
        diagrams = self.diagrams
        compiled = None if diagrams is None else diagrams.compiled(t, plant, delay)
        r = simulate(t.scenario, plant=plant, delay=delay, controllers=t.controllers, compiled=compiled)
        m = dict(r.metrics)
        m["loop_delay_s"] = delay
        return m

    def rerun(self, t: StmTarget, out_dir: Path):
        """Run the target with full signals and figures into the run folder ``out_dir``.

        Parameters
        ----------
        t : StmTarget
        out_dir : Path

        Returns
        -------
        piezokit.cases.runfolder.RunSummary
        """
        from piezokit.cases.stm.scenario import run

        plant, delay = self._plant(t)
        return run(t.scenario, Path(out_dir), plant=plant, delay=delay, controllers=t.controllers)


#: The compiled STM loops of this process (module state: one per worker process).
DIAGRAMS = StmDiagrams()

#: Scenario model -> sweep adapter.
CASES = {"stm": StmCase()}


def adapter_for(model: str):
    """The sweep adapter of a scenario model.

    Parameters
    ----------
    model : str
        The scenario's ``model`` key.

    Returns
    -------
    StmCase
        (or another adapter of :data:`CASES`)

    Raises
    ------
    ScenarioError
        No adapter for that model.
    """
    if model not in CASES:
        raise ScenarioError(f"scenario: model {model!r} cannot be swept yet; sweeps support {', '.join(CASES)}")
    return CASES[model]


def resolve(base, fixed: dict, variant: tuple[str, dict], values: dict, relative):
    """The target of one (sample, variant): ``base`` with ``[set]``, the variant, then the sample.

    Parameters
    ----------
    base : dataclass instance
        The adapter's base target.
    fixed : dict
        ``[set]`` path -> value.
    variant : (str, dict)
        Variant name and its path -> value.
    values : dict
        The sample's path -> value.
    relative : collection of str
        Paths whose value is a factor on the nominal value.

    Returns
    -------
    dataclass instance
    """
    t = base
    for p, v in fixed.items():
        t = override(t, p, v, f"set.{p}")
    name, over = variant
    for p, v in over.items():
        t = override(t, p, v, f"variants.{name}.{p}")
    for p, v in values.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ScenarioError(f"parameters.{p}: drew a non-finite value {v}")
        t = override(t, p, v, f"parameters.{p}", relative=p in relative)
    return t

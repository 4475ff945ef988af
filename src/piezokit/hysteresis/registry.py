"""The one registry of hysteresis and creep model kinds.

Every place that needs to know "which model kinds exist" reads :data:`OPERATORS`:

- serialization (:func:`piezokit.hysteresis.serialize.model_from_dict`) picks the class by
  ``kind``, and each dataclass's ``to_dict()["kind"]`` is :func:`kind_of` of its class;
- the engine's operator codes (``piezokit.sim.kinds.operator.OPERATOR_CODES``) are
  :func:`engine_codes` (the numeric codes are those the kernel branches on, so they never
  change for an existing kind);
- the command line (``piezokit fit``, ``compensate``, ``validate``) dispatches on the entries:
  :attr:`OperatorKind.fit` (with :attr:`OperatorKind.sizes` as the default sizes),
  :attr:`OperatorKind.predict` and :attr:`OperatorKind.compensated`.

Adding a model kind is one :class:`OperatorKind` line in :data:`OPERATORS` (plus, for an
engine operator, its kernel branch in ``sim/_kernel.py`` on the new code).

Identification routines live in the layer below (:mod:`piezokit.ident`); the fit adapters
here import them only when called, so importing the models never imports the fits. The
parameter classes are named by module path and imported on first use, so reading the
registry (e.g. for ``piezokit --help``) does not import the numba kernels.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from piezokit.errors import DataError, ParameterError


@dataclass(frozen=True)
class OperatorKind:
    """One registered model kind.

    Attributes
    ----------
    kind : str
        Name used in model JSON files (``"kind"``) and on the command line.
    class_path : str
        ``"module:ClassName"`` of the frozen parameter dataclass (:attr:`params_class`).
    engine_code : int or None
        Sub-kind code of the engine's operator block (None: not an engine operator; Bouc-Wen
        is a continuous block of its own and the log creep law has no memory).
    direction : str
        What the model maps: ``"forward"`` (record input -> record output), ``"inverse"``
        (record output -> record input) or ``"time"`` (time after a step -> output).
    predict : callable
        ``predict(model, x, dt) -> ndarray``: the model's response to ``x`` from its default
        initial memory (``dt`` the sample period in s; ignored by rate-independent models),
        without the fitted offset.
    sizes : tuple of (str, int)
        Size arguments of the fit and their defaults (``--n`` overrides them all).
    fit : callable or None
        ``fit(record, sizes, skip) -> FitResult`` for a record with ``input``, ``output``,
        ``time`` and ``dt``; None when the kind has no fit.
    compensated : callable or None
        ``compensated(model, offset, u, y, dt) -> (x, z)``: the pair whose hysteresis ratio
        h/H is the residual hysteresis with the model's inverse or compensator in series;
        None when the kind has neither.
    uses_warmup : bool
        Whether fits and predictions start with a warm-up (operators whose memory is set by
        input cycles; not the creep lags, which start at rest).
    needs_time : bool
        Whether the model needs the sample period (rate-dependent models, creep).
    """

    kind: str
    class_path: str
    engine_code: Optional[int]
    direction: str
    predict: Callable[..., np.ndarray]
    sizes: tuple = ()
    fit: Optional[Callable[..., Any]] = None
    compensated: Optional[Callable[..., tuple]] = None
    uses_warmup: bool = True
    needs_time: bool = False

    def __post_init__(self) -> None:
        if self.direction not in ("forward", "inverse", "time"):
            raise ParameterError(f"direction: expected 'forward', 'inverse' or 'time', got {self.direction!r}")

    @property
    def class_name(self) -> str:
        """Name of the parameter dataclass (the key of ``sim.blocks.OPERATOR_CODES``)."""
        return self.class_path.split(":")[1]

    @property
    def params_class(self) -> type:
        """The frozen parameter dataclass (imported on first use)."""
        module, name = self.class_path.split(":")
        return getattr(importlib.import_module(module), name)

    def default_sizes(self, n: int = 0) -> dict:
        """Size arguments of the fit: the defaults, or ``n`` for all of them when ``n > 0``.

        Parameters
        ----------
        n : int
            Common size (``--n``); 0 keeps the defaults.

        Returns
        -------
        dict
            Keyword arguments of the fit (e.g. ``{"n": 15}``).
        """
        return {name: (n if n > 0 else default) for name, default in self.sizes}

    def signals(self, u: np.ndarray, y: np.ndarray, t) -> tuple[np.ndarray, np.ndarray]:
        """``(model input, target)`` of a record, by :attr:`direction`.

        Parameters
        ----------
        u, y : ndarray
            The record's input and output.
        t : ndarray or None
            Its time (s); needed for ``direction == "time"``.

        Returns
        -------
        tuple of ndarray
            What the model reads and what it predicts.
        """
        if self.direction == "forward":
            return u, y
        if self.direction == "inverse":
            return y, u
        if t is None:
            raise DataError(f"{self.kind}: the record needs a time column")
        return t - t[0], y


# --- predictions (from the default initial memory) -------------------------------------------

def _predict_pi(m, x, dt):
    from piezokit.hysteresis.prandtl_ishlinskii import simulate
    return simulate(m, x).output


def _predict_mpi(m, x, dt):
    from piezokit.hysteresis.modified_pi import simulate
    return simulate(m, x).output


def _predict_rdpi(m, x, dt):
    from piezokit.hysteresis.rate_dependent_pi import simulate
    return simulate(m, x, dt).output


def _predict_preisach(m, x, dt):
    from piezokit.hysteresis.preisach import simulate
    return simulate(m, x).output


def _predict_creep(m, x, dt):
    from piezokit.hysteresis.creep import simulate
    return simulate(m, x, dt).output


def _predict_log_creep(m, x, dt):
    return m.response(x)


def _predict_bouc_wen(m, x, dt):
    from piezokit.hysteresis.bouc_wen import simulate
    return simulate(m, x).output


def _predict_bouc_wen_compensator(m, x, dt):
    from piezokit.hysteresis.bouc_wen import compensate
    return compensate(m, x).output


# --- fits (imported from piezokit.ident when called) -----------------------------------------

def _fit_pi(d, sizes, skip):
    from piezokit.ident.hysteresis import fit_pi
    return fit_pi(d.input, d.output, n=sizes["n"], skip=skip)


def _fit_mpi(d, sizes, skip):
    from piezokit.ident.hysteresis import fit_mpi
    return fit_mpi(d.input, d.output, n=sizes["n"], m=sizes["m"], skip=skip)


def _fit_bouc_wen(d, sizes, skip):
    from piezokit.ident.hysteresis import fit_bouc_wen
    return fit_bouc_wen(d.input, d.output, skip=skip)


def _fit_preisach(d, sizes, skip):
    from piezokit.ident.preisach import fit_preisach
    return fit_preisach(d.input, d.output, levels=sizes["levels"], skip=skip)


def _fit_creep(d, sizes, skip):
    from piezokit.ident.hysteresis import fit_creep
    if d.time is None:
        raise DataError("creep: the record needs a time column (--time-col)")
    return fit_creep(d.time, d.input, d.output, n_tau=sizes["n_tau"])


def _fit_rdpi_inverse(d, sizes, skip):
    from piezokit.ident.hyst_rdpi import fit_rdpi_inverse
    dt = d.dt
    return fit_rdpi_inverse(d.input, d.output, dt, d.input, d.output, dt, n=sizes["n"], skip=skip)


# --- compensation: the pair whose h/H is the residual hysteresis -----------------------------

def _series(predict):
    """An exact inverse (or the eq 16 compensator) in series: the reference that makes the
    compensator output the recorded input u is r = model(u), so the relation is r -> y."""

    def compensated(m, offset, u, y, dt):
        return predict(m, u, dt) + offset, y

    return compensated


def _direct_inverse(m, offset, u, y, dt):
    """A direct-inverse model maps y to û; the residual is h/H of û -> u."""
    return _predict_rdpi(m, y, dt) + offset, u


def _series_bouc_wen_compensator(m, offset, u, y, dt):
    return _predict_bouc_wen(m.params, u, dt) + offset, y


_M = "piezokit.hysteresis."

_ENTRIES = (
    OperatorKind("pi", _M + "prandtl_ishlinskii:PIParams", 1, "forward", _predict_pi,
                 (("n", 15),), _fit_pi, _series(_predict_pi)),
    OperatorKind("mpi", _M + "modified_pi:MPIParams", 2, "forward", _predict_mpi,
                 (("n", 16), ("m", 16)), _fit_mpi, _series(_predict_mpi)),
    OperatorKind("mpi_inverse", _M + "modified_pi:MPIInverseParams", 3, "inverse", _predict_mpi),
    OperatorKind("rdpi", _M + "rate_dependent_pi:RDPIParams", 4, "forward", _predict_rdpi,
                 needs_time=True),
    OperatorKind("rdpi_inverse", _M + "rate_dependent_pi:RDPIInverseParams", 5, "inverse", _predict_rdpi,
                 (("n", 10),), _fit_rdpi_inverse, _direct_inverse, needs_time=True),
    OperatorKind("preisach", _M + "preisach:PreisachParams", 6, "forward", _predict_preisach,
                 (("levels", 10),), _fit_preisach),
    OperatorKind("creep", _M + "creep:CreepParams", 7, "forward", _predict_creep,
                 (("n_tau", 6),), _fit_creep, uses_warmup=False, needs_time=True),
    OperatorKind("bouc_wen_compensator", _M + "bouc_wen:BoucWenCompensator", 8, "inverse",
                 _predict_bouc_wen_compensator, compensated=_series_bouc_wen_compensator),
    OperatorKind("bouc_wen", _M + "bouc_wen:BoucWenParams", None, "forward", _predict_bouc_wen,
                 (), _fit_bouc_wen, _series(_predict_bouc_wen)),
    OperatorKind("log_creep", _M + "creep:LogCreepParams", None, "time", _predict_log_creep,
                 uses_warmup=False, needs_time=True),
)

#: Registered model kinds, by ``kind`` name.
OPERATORS: dict[str, OperatorKind] = {e.kind: e for e in _ENTRIES}

_BY_CLASS = {e.class_path: e for e in _ENTRIES}


def kind_of(model) -> str:
    """Registered ``kind`` name of a model object (its exact class, not a subclass).

    Parameters
    ----------
    model : object
        A parameter dataclass of :mod:`piezokit.hysteresis`.

    Returns
    -------
    str
    """
    cls = type(model)
    entry = _BY_CLASS.get(f"{cls.__module__}:{cls.__qualname__}")
    if entry is None:
        raise ParameterError(f"model: {type(model).__name__} is not a registered model kind")
    return entry.kind


def entry_of(model) -> OperatorKind:
    """The :class:`OperatorKind` of a model object.

    Parameters
    ----------
    model : object
        A parameter dataclass of :mod:`piezokit.hysteresis`.

    Returns
    -------
    OperatorKind
    """
    return OPERATORS[kind_of(model)]


def get(kind: str) -> OperatorKind:
    """The entry named ``kind``; ParameterError listing the kinds when unknown.

    Parameters
    ----------
    kind : str

    Returns
    -------
    OperatorKind
    """
    if kind not in OPERATORS:
        raise ParameterError(f"model: unknown kind {kind!r} (expected one of {', '.join(OPERATORS)})")
    return OPERATORS[kind]


def fittable() -> tuple[str, ...]:
    """Kinds with a fit, in registry order."""
    return tuple(k for k, e in OPERATORS.items() if e.fit is not None)


def engine_codes() -> dict[str, int]:
    """Engine operator codes keyed by dataclass name (``sim.blocks.OPERATOR_CODES``)."""
    return {e.class_name: e.engine_code for e in _ENTRIES if e.engine_code is not None}

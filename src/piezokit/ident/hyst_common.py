"""Typed fit result and the data checks shared by the hysteresis identification routines."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError, IdentificationError
from piezokit.hysteresis.metrics import error_metrics, hysteresis_ratio


@dataclass(frozen=True, eq=False)
class FitResult:
    """Result of fitting a hysteresis or creep model to measured data.

    Attributes
    ----------
    kind : str
        Model kind (``"pi"``, ``"mpi"``, ``"bouc_wen"``, ``"preisach"``, ``"creep"``,
        ``"log_creep"``, ``"rdpi_inverse"``).
    model : object
        The fitted parameter dataclass (``PIParams``, ``MPIParams``, ...).
    offset : float
        Output offset fitted with the model (output units); predictions are model + offset.
    input, measured, predicted : ndarray
        The samples used in the cost (after ``skip``): input, measured output, model output.
    rms_pct, max_pct : float
        RMS and max |error| as % of ptp(measured).
    hysteresis_pct : float
        Hysteresis ratio h/H of the measured loop, % (NaN for creep records).
    elapsed : float
        Wall time of the fit (s), compilation included on a first call.
    info : dict
        Solver details (``nfev``, ``cost``, ``status`` ... where available).
    """

    kind: str
    model: Any
    offset: float
    input: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    rms_pct: float
    max_pct: float
    hysteresis_pct: float
    elapsed: float
    info: dict = field(default_factory=dict)

    @property
    def rms(self) -> float:
        """RMS error in output units."""
        e = self.predicted - self.measured
        return float(np.sqrt(np.mean(e * e)))

    def to_dict(self) -> dict:
        """JSON-ready summary: ``model``, ``rms_pct``, ``max_pct``, ``hysteresis_pct``, ``params``,
        ``converged`` (the solver's verified status, None when the solver reports none)."""
        params = self.model.to_dict()
        params["offset"] = self.offset
        return {"model": self.kind, "converged": self.info.get("converged"),
                "rms_pct": self.rms_pct, "max_pct": self.max_pct,
                "hysteresis_pct": self.hysteresis_pct, "rms": self.rms, "elapsed_s": self.elapsed,
                "n_samples": int(self.measured.shape[0]), "params": params}


def check_pair(u, y, n_params: int, u_name: str = "u", y_name: str = "y") -> tuple[np.ndarray, np.ndarray]:
    """Validate an input/output record; one-line :class:`DataError` naming the problem."""
    u = V.finite_array(u_name, u, min_len=1)
    y = V.finite_array(y_name, y, min_len=1)
    n = V.same_length(**{u_name: u, y_name: y})
    if n <= n_params:
        raise DataError(f"{n} samples is too few to fit {n_params} parameters (need more samples than parameters)")
    if np.ptp(u) == 0.0:
        raise DataError(f"{u_name}: input is constant, it does not excite the hysteresis")
    return u, y


def check_skip(skip: int, n: int, n_params: int) -> int:
    skip = V.integer("skip", skip, minimum=0)
    if n - skip <= n_params:
        raise DataError(f"skip = {skip} leaves {n - skip} samples, too few to fit {n_params} parameters")
    return skip


def make_result(kind, model, offset, u, y, yp, elapsed, info=None, loop=True) -> FitResult:
    """The :class:`FitResult` of a finished solver run, with its verdict verified.

    Non-finite predictions or offset raise :class:`IdentificationError`. ``info["converged"]``
    is the solver's own verdict (scipy ``status > 0``: a convergence test was met, not the
    evaluation limit nor a failure) and holds only for finite results.
    """
    info = dict(info or {})
    if not (np.all(np.isfinite(yp)) and np.isfinite(offset)):
        raise IdentificationError(f"{kind} fit: the solver returned non-finite predictions "
                                  f"(status {info.get('status')}); the data do not determine "
                                  "the model")
    if "status" in info:
        info["converged"] = bool(int(info["status"]) > 0)
    rms_pct, max_pct = error_metrics(y, yp)
    h = 100.0 * hysteresis_ratio(u, y) if loop else float("nan")
    return FitResult(kind=kind, model=model, offset=float(offset), input=u, measured=y, predicted=yp,
                     rms_pct=rms_pct, max_pct=max_pct, hysteresis_pct=h, elapsed=elapsed, info=info)

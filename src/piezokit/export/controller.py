"""The controller to export: a discrete, causal, stable LTI system as float64 arrays.

Sources: a python-control ``StateSpace`` or ``TransferFunction`` with ``dt > 0`` (continuous
ones are discretized by :func:`piezokit.design.discretize.discretize` at a rate the user
names), or the controller JSON written by ``piezokit design ... --out`` (its ``discrete``
table, or its ``continuous`` table and a rate).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from piezokit.errors import ExportError, ParameterError

#: Largest state order any target accepts (the generated C unrolls every coefficient).
MAX_ORDER = 64


@dataclass(frozen=True)
class DiscreteController:
    """A discrete controller x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].

    Attributes
    ----------
    a, b, c, d : numpy.ndarray
        float64 matrices, shapes (n, n), (n, m), (p, n), (p, m).
    dt : float
        Sample period, s.
    name : str
        C identifier prefix of the generated code (``[a-z_][a-z0-9_]*``).
    continuous : control.StateSpace or None
        The continuous controller it was discretized from, when known (PyRPL target).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float
    name: str = "ctrl"
    continuous: object = None

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, float) and self.dt > 0 and math.isfinite(self.dt)):
            raise ParameterError(f"dt: expected a positive sample period in s, got {self.dt!r}")
        n, m, p = self.a.shape[0], self.b.shape[1], self.c.shape[0]
        if self.a.shape != (n, n) or self.b.shape != (n, m) or self.c.shape != (p, n) or self.d.shape != (p, m):
            raise ParameterError(f"A, B, C, D: inconsistent shapes {self.a.shape}, {self.b.shape}, "
                                 f"{self.c.shape}, {self.d.shape}")
        if not self.name.isidentifier() or not self.name.isascii() or self.name != self.name.lower():
            raise ParameterError(f"name: expected a lower-case C identifier, got {self.name!r}")
        for lab, mat in zip("ABCD", (self.a, self.b, self.c, self.d)):
            if not np.all(np.isfinite(mat)):
                raise ParameterError(f"{lab}: contains NaN or inf")

    @property
    def order(self) -> int:
        """Number of states n."""
        return self.a.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of inputs m."""
        return self.b.shape[1]

    @property
    def noutputs(self) -> int:
        """Number of outputs p."""
        return self.c.shape[0]

    @property
    def sample_rate(self) -> float:
        """1/dt, Hz."""
        return 1.0 / self.dt

    def spectral_radius(self) -> float:
        """max |λ(A)| (0 for a static gain)."""
        return float(np.max(np.abs(np.linalg.eigvals(self.a)))) if self.order else 0.0

    def to_statespace(self) -> control.StateSpace:
        """The python-control ``StateSpace`` with this ``dt``."""
        return control.ss(self.a, self.b, self.c, self.d, self.dt)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Response to ``u`` of shape (N, m) from zero state, shape (N, p), in float64.

        The same recursion as the engine's sampled LTI block (output, then update).
        """
        u = np.asarray(u, dtype=float).reshape(-1, self.ninputs)
        x = np.zeros(self.order)
        y = np.empty((u.shape[0], self.noutputs))
        for k in range(u.shape[0]):
            y[k] = self.c @ x + self.d @ u[k]
            x = self.a @ x + self.b @ u[k]
        return y


def _mats(sys) -> tuple[np.ndarray, ...]:
    n = sys.nstates
    return (np.asarray(sys.A, float).reshape(n, n), np.asarray(sys.B, float).reshape(n, sys.ninputs),
            np.asarray(sys.C, float).reshape(sys.noutputs, n),
            np.asarray(sys.D, float).reshape(sys.noutputs, sys.ninputs))


def check_exportable(ctrl: DiscreteController, max_order: int = MAX_ORDER) -> DiscreteController:
    """Raise :class:`ExportError` when ``ctrl`` cannot run as a real-time controller.

    Checks: order at most ``max_order``, every pole strictly inside the unit circle
    (an unstable controller's states overflow any fixed word and drift in float).
    """
    if ctrl.order > max_order:
        raise ExportError(f"controller: order {ctrl.order} is beyond the target's limit of {max_order} states")
    rho = ctrl.spectral_radius()
    if rho >= 1.0:
        raise ExportError(f"controller: unstable (spectral radius {rho:.6g} >= 1); export needs every "
                          f"pole strictly inside the unit circle")
    return ctrl


def from_system(sys, *, rate: float | None = None, method: str = "tustin", name: str = "ctrl",
                max_order: int = MAX_ORDER) -> DiscreteController:
    """A checked :class:`DiscreteController` from a python-control system.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Discrete (``dt > 0``) or continuous; a transfer function must be proper (causal).
    rate : float, optional
        Sample rate, Hz: required for a continuous ``sys``; for a discrete one it must agree
        with ``1/sys.dt``.
    method : {"tustin", "zoh"}
        Discretization of a continuous ``sys``.
    name : str
        C identifier prefix.
    max_order : int
        Largest accepted order.

    Returns
    -------
    DiscreteController
    """
    from piezokit.design.discretize import discretize

    cont = None
    if isinstance(sys, control.TransferFunction):
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                num = np.trim_zeros(np.atleast_1d(sys.num[i][j]), "f")
                den = np.trim_zeros(np.atleast_1d(sys.den[i][j]), "f")
                if num.size > den.size:
                    raise ExportError(f"controller: non-causal (improper) transfer function from input {j} "
                                      f"to output {i}: numerator degree {num.size - 1} > denominator "
                                      f"degree {den.size - 1}")
        sys = control.ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise ParameterError(f"sys: expected a python-control StateSpace or TransferFunction, "
                             f"got {type(sys).__name__}")
    if sys.dt is True:
        raise ParameterError("sys: discrete system with unspecified sample time (dt=True)")
    if not sys.dt:
        if rate is None:
            raise ParameterError("rate: required to discretize a continuous controller (Hz)")
        cont = sys
        sys = discretize(sys, rate, method)
    elif rate is not None and abs(1.0 / float(sys.dt) - float(rate)) > 1e-9 * float(rate):
        raise ParameterError(f"rate: {rate:g} Hz does not match the controller's dt = {sys.dt:g} s")
    a, b, c, d = _mats(sys)
    ctrl = DiscreteController(a, b, c, d, float(sys.dt), name, cont)
    return check_exportable(ctrl, max_order)


def load_design(path: str | Path, *, rate: float | None = None, method: str = "tustin",
                name: str = "ctrl", max_order: int = MAX_ORDER) -> DiscreteController:
    """Controller from the JSON of ``piezokit design --out``.

    Uses its ``discrete`` table (``A, B, C, D, dt``); without one, its ``continuous`` table
    discretized at ``rate`` Hz.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    rate, method, name, max_order
        As for :func:`from_system`.

    Returns
    -------
    DiscreteController
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ParameterError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: expected a JSON object (a piezokit design result)")

    def mats(tab, label):
        if not isinstance(tab, dict):
            raise ParameterError(f"{path}: '{label}' must be a table with A, B, C, D")
        out = []
        for k in "ABCD":
            if k not in tab:
                raise ParameterError(f"{path}: '{label}.{k}' missing")
            try:
                out.append(np.atleast_2d(np.asarray(tab[k], dtype=float)))
            except (TypeError, ValueError):
                raise ParameterError(f"{path}: '{label}.{k}' must be a list of numeric rows") from None
        a, b, c, d = out
        n = a.shape[0] if a.size else 0
        m, p = d.shape[1], d.shape[0]
        return a.reshape(n, n), b.reshape(n, m), c.reshape(p, n), d

    cont = None
    if "continuous" in doc:
        cont = control.ss(*mats(doc["continuous"], "continuous"))
    if "discrete" in doc:
        a, b, c, d = mats(doc["discrete"], "discrete")
        dt = doc["discrete"].get("dt")
        if not isinstance(dt, (int, float)) or isinstance(dt, bool) or not dt > 0:
            raise ParameterError(f"{path}: 'discrete.dt' must be a positive number of seconds")
        sys = control.ss(a, b, c, d, float(dt))
    elif cont is not None:
        sys = cont
    else:
        raise ParameterError(f"{path}: expected a 'discrete' or 'continuous' controller table")
    ctrl = from_system(sys, rate=rate, method=method, name=name, max_order=max_order)
    if ctrl.continuous is None and cont is not None:
        ctrl = DiscreteController(ctrl.a, ctrl.b, ctrl.c, ctrl.d, ctrl.dt, ctrl.name, cont)
    return ctrl

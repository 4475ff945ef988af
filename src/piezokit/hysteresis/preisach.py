"""Discretized Preisach model: a weighted triangle of relay operators.

For loops the PI family cannot fit (ferroelectric, strongly asymmetric, non-congruent minor
loops), the classical Preisach model

.. math::

    y(t) = y_0 + \\iint_{\\alpha \\ge \\beta} \\mu(\\alpha, \\beta)\\,
    \\gamma_{\\alpha\\beta}[u](t)\\, d\\alpha\\, d\\beta

is discretized on an L-level grid of the Preisach plane: relay k switches to +1 when
u >= alpha_k and to -1 when u <= beta_k (beta_k <= alpha_k), and the output is
y = y_0 + sum_k mu_k s_k. Seed 001 §III-A cites Preisach [35] as the alternative to PI; the
seeds give no Preisach parameters. Weights are identified by NNLS
(:func:`piezokit.ident.preisach.fit_preisach`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _checks as C
from piezokit.hysteresis import _preisach_kernel as _k
from piezokit.hysteresis.response import OperatorResponse


def preisach_grid(levels: int, u_min: float, u_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Relay thresholds on a triangular grid of ``levels`` cells per side.

    Cell centres alpha_i = u_min + (i + 1/2) d, beta_j = u_min + (j + 1/2) d, d =
    (u_max - u_min)/levels, for all j <= i: L(L+1)/2 relays. Diagonal relays (alpha = beta)
    are pure switches and carry the reversible part.
    """
    L = V.integer("levels", levels, minimum=1)
    lo, hi = V.real("u_min", u_min), V.real("u_max", u_max)
    if hi <= lo:
        raise ParameterError(f"u_max: must exceed u_min, got [{lo}, {hi}]")
    c = lo + (np.arange(L) + 0.5) * (hi - lo) / L
    i, j = np.tril_indices(L)
    return c[i].copy(), c[j].copy()


@dataclass(frozen=True, eq=False)
class PreisachParams:
    """Parameters of a discretized Preisach model.

    Attributes
    ----------
    alpha : array_like, shape (R,)
        Up-switching thresholds (input units).
    beta : array_like, shape (R,)
        Down-switching thresholds (input units), beta <= alpha.
    weights : array_like, shape (R,)
        Relay weights mu_k (output units); >= 0 for a model with counter-clockwise loops.
    offset : float
        y_0 (output units).
    """

    alpha: np.ndarray
    beta: np.ndarray
    weights: np.ndarray
    offset: float = 0.0

    def __post_init__(self) -> None:
        a = C.vector("alpha", self.alpha)
        b = C.vector("beta", self.beta)
        w = C.vector("weights", self.weights)
        C.same_size(alpha=a, beta=b, weights=w)
        if (b > a).any():
            raise ParameterError("beta: every relay needs beta <= alpha")
        V.real("offset", self.offset)
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "beta", b)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "offset", float(self.offset))

    @property
    def n(self) -> int:
        """Number of relays."""
        return int(self.alpha.shape[0])

    def state_at(self, u0: float = 0.0) -> np.ndarray:
        """Relay states after a loading from negative saturation up to ``u0``."""
        u0 = V.real("u0", u0)
        return np.where(self.alpha <= u0, 1.0, -1.0)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vectors ``(fp, ip)`` for :func:`._preisach_kernel.preisach_step`."""
        fp = np.concatenate([self.alpha, self.beta, self.weights, [self.offset]]).astype(np.float64)
        return fp, np.array([self.n], dtype=np.int64)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._preisach_kernel.preisach_step`."""
        fp, ip = self.pack()
        return fp, ip, self.state_at(u0)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "alpha": self.alpha.tolist(), "beta": self.beta.tolist(),
                "weights": self.weights.tolist(), "offset": self.offset}


def simulate(params: PreisachParams, u, state0=None) -> OperatorResponse:
    """Response of the discretized Preisach model to the samples ``u``.

    Parameters
    ----------
    params : PreisachParams
    u : array_like, shape (N,)
        Input samples (rate-independent).
    state0 : array_like, shape (R,), optional
        Relay states in {-1, +1}; by default ``params.state_at(u[0])``.

    Returns
    -------
    OperatorResponse
    """
    if not isinstance(params, PreisachParams):
        raise ParameterError(f"params: expected PreisachParams, got {type(params).__name__}")
    u = C.signal("u", u)
    state = params.state_at(u[0]) if state0 is None else C.state_vector("state0", state0, params.n)
    fp, ip = params.pack()
    out = np.empty_like(u)
    _k.preisach_simulate(fp, ip, state, u, 1.0, out)
    return OperatorResponse(input=u, output=out, state=state)


def relay_outputs(alpha, beta, u, state0=None) -> np.ndarray:
    """Relay outputs ``R[i, k]`` in {-1, +1} (the Preisach regressor); y = y0 + R @ mu."""
    a = C.vector("alpha", alpha)
    b = C.vector("beta", beta)
    u = C.signal("u", u)
    state = np.where(a <= u[0], 1.0, -1.0) if state0 is None else C.state_vector("state0", state0, a.shape[0])
    out = np.empty((u.shape[0], a.shape[0]))
    _k.relay_matrix(np.ascontiguousarray(a), np.ascontiguousarray(b), state, u, out)
    return out

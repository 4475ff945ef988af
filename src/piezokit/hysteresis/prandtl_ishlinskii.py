"""Classical Prandtl-Ishlinskii (PI) hysteresis model and its exact inverse.

Seed 001 (Rakotondrabe et al., IEEE T-ASE 2011), eq 1-3. The output is a weighted sum of
play (backlash) operators,

.. math::

    y(t) = \\sum_{j=1}^{n} w_j\\, z_j(t), \\qquad
    z_j(t) = \\max\\{u(t) - r_j,\\ \\min\\{u(t) + r_j,\\ z_j(t^-)\\}\\}

(the extracted eq 1 reads ``min{V - r_j, δ(t⁻)}``; the play operator of the cited reference
[38] has ``u + r_j`` in the inner ``min`` and the operator's own previous output ``z_j(t⁻)``,
which is the reading used here). The exact inverse is again a PI model (eq 2-3):

.. math::

    r'_k = \\sum_{j=1}^{k} w_j (r_k - r_j), \\qquad
    w'_1 = \\frac{1}{w_1}, \\qquad
    w'_k = \\frac{-w_k}{(\\sum_{j=1}^{k} w_j)(\\sum_{j=1}^{k-1} w_j)}.

It exists when ``r_1 = 0`` (so that the model has no dead band), ``w_1 > 0`` and every
cumulative weight :math:`W_k = \\sum_{j \\le k} w_j > 0` (the initial loading curve
:math:`\\varphi(r) = \\sum_j w_j \\max(r - r_j, 0)` is then strictly increasing with slope
:math:`W_k` on :math:`[r_k, r_{k+1}]`). The inverse of the inverse is the model itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _checks as C
from piezokit.hysteresis import _play_kernel as _k
from piezokit.hysteresis.response import OperatorResponse


@dataclass(frozen=True, eq=False)
class PIParams:
    """Parameters of a classical Prandtl-Ishlinskii model (seed 001 eq 1).

    Attributes
    ----------
    thresholds : array_like, shape (n,)
        Play thresholds r_j, in units of the input (e.g. V), strictly increasing, >= 0.
    weights : array_like, shape (n,)
        Weights w_j, in output units per input unit (e.g. µm/V).
    """

    thresholds: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        r = C.thresholds("thresholds", self.thresholds, first_zero=False)
        w = C.vector("weights", self.weights)
        C.same_size(thresholds=r, weights=w)
        object.__setattr__(self, "thresholds", r)
        object.__setattr__(self, "weights", w)

    @property
    def n(self) -> int:
        """Number of play operators."""
        return int(self.thresholds.shape[0])

    @classmethod
    def uniform(cls, n: int, input_amplitude: float, weights=None) -> "PIParams":
        """Thresholds r_j = (j-1)/n · A, j = 1..n, over the input amplitude A.

        Parameters
        ----------
        n : int
            Number of play operators (>= 1).
        input_amplitude : float
            A > 0, half the peak-to-peak of the input the model is meant for (input units).
        weights : array_like, optional
            Weights; by default ``w_1 = 1`` and the others zero (the identity).
        """
        n = V.integer("n", n, minimum=1)
        a = V.positive("input_amplitude", input_amplitude)
        r = np.arange(n) * a / n
        w = np.zeros(n) if weights is None else weights
        if weights is None:
            w[0] = 1.0
        return cls(thresholds=r, weights=w)

    def check_invertible(self) -> None:
        """Raise :class:`~piezokit.errors.ParameterError` unless the exact inverse exists.

        Conditions (seed 001 eq 2-3): r_1 = 0, w_1 > 0 and every cumulative weight
        W_k = w_1 + ... + w_k > 0.
        """
        if self.thresholds[0] != 0.0:
            raise ParameterError(f"PI not invertible: the first threshold must be 0, got {self.thresholds[0]}")
        if self.weights[0] <= 0.0:
            raise ParameterError(f"PI not invertible: the first weight must be > 0, got {self.weights[0]}")
        cum = np.cumsum(self.weights)
        if (cum <= 0.0).any():
            k = int(np.argmax(cum <= 0.0))
            raise ParameterError(
                f"PI not invertible: cumulative weight w_1+...+w_{k + 1} = {cum[k]:.6g} must be > 0"
            )

    def inverse(self) -> "PIParams":
        """The exact inverse PI model (seed 001 eq 2-3), itself a :class:`PIParams`.

        Returns
        -------
        PIParams
            Thresholds r'_k = sum_{j<=k} w_j (r_k - r_j) in output units, weights w'_k.

        Raises
        ------
        ParameterError
            When :meth:`check_invertible` fails.
        """
        self.check_invertible()
        r, w = self.thresholds, self.weights
        cum = np.cumsum(w)
        r_inv = np.array([np.dot(w[: k + 1], r[k] - r[: k + 1]) for k in range(self.n)])
        w_inv = np.empty(self.n)
        w_inv[0] = 1.0 / w[0]
        w_inv[1:] = -w[1:] / (cum[1:] * cum[:-1])
        return PIParams(thresholds=r_inv, weights=w_inv)

    def initial_loading(self, r) -> np.ndarray:
        """Initial loading curve φ(r) = sum_j w_j max(r - r_j, 0) (and φ(-r) = -φ(r)).

        This is the output for a monotone input from 0 to ``r`` starting at zero memory; the
        initial loading curve of the inverse model is φ⁻¹.
        """
        x = np.asarray(r, dtype=np.float64)
        a = np.abs(x)[..., None]
        return np.sign(x) * np.sum(self.weights * np.maximum(a - self.thresholds, 0.0), axis=-1)

    def inverse_state(self, state) -> np.ndarray:
        """Memory of :meth:`inverse` consistent with this model's play memory ``state``.

        z'_k = (sum_{j<=k} w_j) z_k + sum_{j>k} w_j z_j. With it, PI⁻¹ started from
        ``inverse_state(z)`` and fed the model's output reproduces the model's input exactly,
        whatever the history that led to ``z``.
        """
        z = C.state_vector("state", state, self.n)
        w = self.weights
        cum = np.cumsum(w)
        tail = np.concatenate([np.cumsum((w * z)[::-1])[::-1][1:], [0.0]])
        return cum * z + tail

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel parameter vectors ``(fp, ip)`` (layout in :mod:`._play_kernel`)."""
        fp = np.concatenate([self.thresholds, self.weights]).astype(np.float64)
        return fp, np.array([self.n], dtype=np.int64)

    def state_at(self, u0: float = 0.0) -> np.ndarray:
        """Play memory after an initial loading from zero memory to the input ``u0``."""
        u0 = V.real("u0", u0)
        return np.clip(0.0, u0 - self.thresholds, u0 + self.thresholds)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._play_kernel.pi_step` (the engine contract)."""
        fp, ip = self.pack()
        return fp, ip, self.state_at(u0)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "thresholds": self.thresholds.tolist(), "weights": self.weights.tolist()}


def simulate(params: PIParams, u, state0=None) -> OperatorResponse:
    """Response of the PI model (seed 001 eq 1) to the input samples ``u``.

    Parameters
    ----------
    params : PIParams
        Model (use ``params.inverse()`` to run the exact inverse).
    u : array_like, shape (N,)
        Input samples. Only their order matters: the model is rate-independent.
    state0 : array_like, shape (n,), optional
        Initial play memory; zero by default (the virgin state).

    Returns
    -------
    OperatorResponse
        ``output[i] = sum_j w_j z_j(t_i)``; ``state`` the play memory after the last sample.
    """
    if not isinstance(params, PIParams):
        raise ParameterError(f"params: expected PIParams, got {type(params).__name__}")
    u = C.signal("u", u)
    state = np.zeros(params.n) if state0 is None else C.state_vector("state0", state0, params.n)
    fp, ip = params.pack()
    out = np.empty_like(u)
    _k.pi_simulate(fp, ip, state, u, 1.0, out)
    return OperatorResponse(input=u, output=out, state=state)


def play_outputs(thresholds, u, state0=None) -> np.ndarray:
    """Matrix of play outputs ``P[i, j] = F_{r_j}[u](t_i)`` (the PI regressor).

    The PI output is ``P @ weights``; identification solves for the weights by least squares.
    """
    r = C.thresholds("thresholds", thresholds, first_zero=False)
    u = C.signal("u", u)
    state = np.zeros(r.shape[0]) if state0 is None else C.state_vector("state0", state0, r.shape[0])
    out = np.empty((u.shape[0], r.shape[0]))
    _k.play_matrix(np.ascontiguousarray(r), state, u, out)
    return out

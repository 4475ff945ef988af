"""Modified Prandtl-Ishlinskii (MPI) model for asymmetric loops, and its analytic inverse.

Seed 002 (Oubellil et al., Sensors and Actuators A 2019), §3.1.2 and Fig. 4, after Kuhnen
[ref 32 there]: a superposition of weighted play operators followed by a superposition of
weighted one-sided dead-zone operators,

.. math::

    y = S[H[u]], \\qquad H[u] = \\sum_{i=1}^{n} w_{h,i} F_{r_{h,i}}[u], \\qquad
    S(z) = \\sum_{i=1}^{m} w_{s,i}\\, D_{r_{s,i}}(z),

    D_s(z) = \\max(z - s, 0)\\ (s > 0), \\quad \\min(z - s, 0)\\ (s < 0), \\quad z\\ (s = 0).

The seed uses n = 16 plays and m = 16 dead zones identified by quadratic programming; it gives
no parameter values. Here the dead-zone thresholds are signed, sorted, and exactly one is 0
(the linear part of S, as in Fig. 4 where thresholds ±r_s appear in pairs around it).

The inverse is analytic: :math:`u = H^{-1}[S^{-1}(y)]`, with :math:`H^{-1}` the inverse PI
model (seed 001 eq 2-3) and :math:`S^{-1}` again a dead-zone superposition. On each side of 0,
with cumulative slopes :math:`W_i = \\sum_{|j| \\le i} w_{s,j}` taken outwards from the
zero threshold,

.. math::

    s'_i = S(s_i), \\qquad w'_0 = 1 / w_0, \\qquad w'_i = \\frac{-w_i}{W_i W_{i-1}},

so that :math:`S^{-1}` has slope :math:`1/W_i` where :math:`S` has slope :math:`W_i`. It
exists when the PI part is invertible and every :math:`W_i > 0` on both sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _checks as C
from piezokit.hysteresis import _play_kernel as _k
from piezokit.hysteresis.prandtl_ishlinskii import PIParams
from piezokit.hysteresis.response import OperatorResponse


def _dead_zone_parts(s: np.ndarray, w: np.ndarray):
    """Index of the zero threshold and the cumulative slopes outward on each side."""
    i0 = int(np.flatnonzero(s == 0.0)[0])
    up = np.cumsum(w[i0:])                    # W_0, W_1, ... for thresholds s_i0, s_i0+1, ...
    down = np.cumsum(w[i0::-1])               # W_0, W_-1, ... for thresholds s_i0, s_i0-1, ...
    return i0, up, down


def _check_dead_zones(s: np.ndarray, w: np.ndarray) -> None:
    if (np.diff(s) <= 0).any():
        raise ParameterError("dz_thresholds: must be strictly increasing")
    if np.count_nonzero(s == 0.0) != 1:
        raise ParameterError("dz_thresholds: exactly one dead-zone threshold must be 0 (the linear part)")


def _invert_dead_zones(s: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thresholds and weights of S^-1 (Kuhnen's formula, both sides)."""
    i0, up, down = _dead_zone_parts(s, w)
    if (up <= 0).any() or (down <= 0).any():
        raise ParameterError("MPI not invertible: every cumulative dead-zone slope (outward from the "
                             "zero threshold) must be > 0")
    s_inv = _dead_zone_eval(s, w, s)
    w_inv = np.empty_like(w)
    w_inv[i0] = 1.0 / w[i0]
    w_inv[i0 + 1:] = -w[i0 + 1:] / (up[1:] * up[:-1])
    if i0 > 0:
        w_inv[i0 - 1::-1] = -w[i0 - 1::-1] / (down[1:] * down[:-1])
    return s_inv, w_inv


def _dead_zone_eval(s: np.ndarray, w: np.ndarray, z) -> np.ndarray:
    z = np.asarray(z, dtype=np.float64)[..., None]
    d = np.where(s > 0, np.maximum(z - s, 0.0), np.where(s < 0, np.minimum(z - s, 0.0), z))
    return np.sum(w * d, axis=-1)


@dataclass(frozen=True, eq=False)
class MPIParams:
    """Parameters of the modified PI model y = S[H[u]] (seed 002 §3.1.2).

    Attributes
    ----------
    thresholds : array_like, shape (n,)
        Play thresholds r_h (input units, e.g. V), strictly increasing, >= 0.
    weights : array_like, shape (n,)
        Play weights w_h (units of the intermediate signal z per input unit).
    dz_thresholds : array_like, shape (m,)
        Signed dead-zone thresholds r_s in units of z, strictly increasing, one equal to 0.
    dz_weights : array_like, shape (m,)
        Dead-zone weights w_s (output units per unit of z, e.g. µm/V).
    """

    thresholds: np.ndarray
    weights: np.ndarray
    dz_thresholds: np.ndarray
    dz_weights: np.ndarray

    def __post_init__(self) -> None:
        pi = PIParams(self.thresholds, self.weights)
        s = C.vector("dz_thresholds", self.dz_thresholds)
        w = C.vector("dz_weights", self.dz_weights)
        C.same_size(dz_thresholds=s, dz_weights=w)
        _check_dead_zones(s, w)
        object.__setattr__(self, "thresholds", pi.thresholds)
        object.__setattr__(self, "weights", pi.weights)
        object.__setattr__(self, "dz_thresholds", s)
        object.__setattr__(self, "dz_weights", w)

    @property
    def n(self) -> int:
        """Number of play operators."""
        return int(self.thresholds.shape[0])

    @property
    def m(self) -> int:
        """Number of dead-zone operators."""
        return int(self.dz_thresholds.shape[0])

    @property
    def play_part(self) -> PIParams:
        """The PI operator H."""
        return PIParams(self.thresholds, self.weights)

    def saturation(self, z) -> np.ndarray:
        """The static dead-zone superposition S(z)."""
        return _dead_zone_eval(self.dz_thresholds, self.dz_weights, z)

    def inverse(self) -> "MPIInverseParams":
        """The analytic inverse u = H⁻¹[S⁻¹(y)] (raises ParameterError if it does not exist)."""
        pi_inv = self.play_part.inverse()
        s_inv, w_inv = _invert_dead_zones(self.dz_thresholds, self.dz_weights)
        return MPIInverseParams(pi_inv.thresholds, pi_inv.weights, s_inv, w_inv)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vectors ``(fp, ip)`` for :func:`._play_kernel.mpi_step`."""
        fp = np.concatenate([self.thresholds, self.weights, self.dz_thresholds, self.dz_weights])
        return fp.astype(np.float64), np.array([self.n, self.m], dtype=np.int64)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._play_kernel.mpi_step` (the engine contract)."""
        fp, ip = self.pack()
        return fp, ip, self.play_part.state_at(u0)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "thresholds": self.thresholds.tolist(), "weights": self.weights.tolist(),
                "dz_thresholds": self.dz_thresholds.tolist(), "dz_weights": self.dz_weights.tolist()}


@dataclass(frozen=True, eq=False)
class MPIInverseParams:
    """Inverse modified PI u = H'[S'(y)]: dead zones S' = S⁻¹ first, then plays H' = H⁻¹.

    Attributes
    ----------
    thresholds, weights : array_like, shape (n,)
        Play thresholds (units of z) and weights of H⁻¹.
    dz_thresholds, dz_weights : array_like, shape (m,)
        Dead-zone thresholds (output units) and weights of S⁻¹; one threshold is 0.
    """

    thresholds: np.ndarray
    weights: np.ndarray
    dz_thresholds: np.ndarray
    dz_weights: np.ndarray

    def __post_init__(self) -> None:
        MPIParams.__post_init__(self)  # same fields, same checks

    @property
    def n(self) -> int:
        return int(self.thresholds.shape[0])

    @property
    def m(self) -> int:
        return int(self.dz_thresholds.shape[0])

    def inverse(self) -> MPIParams:
        """The direct model back."""
        pi = PIParams(self.thresholds, self.weights).inverse()
        s, w = _invert_dead_zones(self.dz_thresholds, self.dz_weights)
        return MPIParams(pi.thresholds, pi.weights, s, w)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vectors ``(fp, ip)`` for :func:`._play_kernel.mpi_inverse_step`."""
        return MPIParams.pack(self)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._play_kernel.mpi_inverse_step`; ``u0`` is the first
        desired output."""
        fp, ip = self.pack()
        z0 = float(_dead_zone_eval(self.dz_thresholds, self.dz_weights, V.real("u0", u0)))
        return fp, ip, PIParams(self.thresholds, self.weights).state_at(z0)

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return MPIParams.to_dict(self)


def simulate(params: MPIParams | MPIInverseParams, u, state0=None) -> OperatorResponse:
    """Response of the MPI model y = S[H[u]], or of its inverse, to the samples ``u``.

    Parameters
    ----------
    params : MPIParams or MPIInverseParams
        The direct model (seed 002 §3.1.2) or its analytic inverse (``params.inverse()``).
    u : array_like, shape (N,)
        Input samples (for the inverse: desired outputs).
    state0 : array_like, shape (n,), optional
        Initial play memory; zero by default.

    Returns
    -------
    OperatorResponse
    """
    if not isinstance(params, (MPIParams, MPIInverseParams)):
        raise ParameterError(f"params: expected MPIParams or MPIInverseParams, got {type(params).__name__}")
    u = C.signal("u", u)
    state = np.zeros(params.n) if state0 is None else C.state_vector("state0", state0, params.n)
    fp, ip = params.pack()
    out = np.empty_like(u)
    if isinstance(params, MPIParams):
        _k.mpi_simulate(fp, ip, state, u, 1.0, out)
    else:
        _k.mpi_inverse_simulate(fp, ip, state, u, 1.0, out)
    return OperatorResponse(input=u, output=out, state=state)

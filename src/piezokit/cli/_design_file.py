"""The design file of ``piezokit design``: tables, keys and values checked before any synthesis.

Every error is a one-line :class:`~piezokit.errors.ParameterError` naming the table and field
(``[problem] plant: improper transfer function ...``). Numbers must be finite (TOML allows
``nan`` and ``inf``), weights positive, transfer functions proper and not zero.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError

TABLES = {
    "problem": None,  # keys depend on the kind, see PROBLEM_KEYS
    "synthesis": {"regularize", "tol", "time_limit", "method"},
    "reduce": {"order"},
    "discretize": {"sample_rate", "method", "prewarp"},
}

PROBLEM_KEYS = {
    "stm_siso": {"axis", "frequency_unit", "db"},
    "stm_mimo": {"frequency_unit", "db"},
    "cantilever": {"axis"},
    "mixed_sensitivity": {"plant", "w1", "w2", "w3"},
    "state_space": {"A", "B", "C", "D", "nmeas", "ncon", "dt"},
}


@contextlib.contextmanager
def section(prefix: str):
    """Prefix ``prefix`` to the message of a :class:`ParameterError` raised inside the block."""
    try:
        yield
    except ParameterError as exc:
        msg = str(exc)
        if msg.startswith("["):
            raise
        raise ParameterError(f"{prefix} {msg}") from None


def check_tables(cfg: dict) -> None:
    """Refuse unknown tables and unknown keys (a typo must not be silently ignored)."""
    unknown = set(cfg) - set(TABLES)
    if unknown:
        raise ParameterError(f"design file: unknown table(s) {sorted(unknown)}; expected "
                             f"{', '.join(f'[{t}]' for t in TABLES)}")
    for name, keys in TABLES.items():
        if name in cfg and not isinstance(cfg[name], dict):
            raise ParameterError(f"[{name}]: expected a table, got {type(cfg[name]).__name__}")
        if keys is not None and name in cfg:
            bad = set(cfg[name]) - keys
            if bad:
                raise ParameterError(f"[{name}]: unknown keys {sorted(bad)}; expected some of "
                                     f"{sorted(keys)}")


def _poly(name: str, value: Any) -> np.ndarray:
    """Coefficients (highest power first) as finite floats with leading zeros stripped."""
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{name}: expected a non-empty list of numbers, highest power first")
    c = np.array([V.real(f"{name}[{i}]", v) for i, v in enumerate(value)])
    nz = np.flatnonzero(c)
    return c[nz[0]:] if nz.size else np.zeros(1)


def lti_spec(spec: Any, name: str, *, weight: bool):
    """A SISO system (or a constant) from a design-file value.

    Parameters
    ----------
    spec : number or dict
        A number (constant), ``{num, den}`` (coefficients, highest power first) or, for a
        weight, ``{dc_gain, crossover, hf_gain}`` (:func:`~piezokit.design.weights.makeweight`).
    name : str
        Field name for error messages (``"[problem] w1"``).
    weight : bool
        Weights must be positive constants; a plant constant must be nonzero.

    Returns
    -------
    float or control.TransferFunction or control.StateSpace
    """
    import control

    from piezokit.design import weights as W

    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        v = V.real(name, spec)
        if weight and v <= 0:
            raise ParameterError(f"{name}: expected a positive constant weight, got {v:g}")
        if v == 0:
            raise ParameterError(f"{name}: the plant is zero; expected a nonzero gain")
        return v
    if not isinstance(spec, dict):
        raise ParameterError(f"{name}: expected a number or a table, got {type(spec).__name__}")
    keys = set(spec)
    if keys == {"num", "den"}:
        num = _poly(f"{name} num", spec["num"])
        den = _poly(f"{name} den", spec["den"])
        if not den.any():
            raise ParameterError(f"{name} den: the denominator is zero")
        if not num.any():
            what = "weight" if weight else "plant"
            raise ParameterError(f"{name} num: the {what} is zero (all numerator coefficients 0)")
        if num.size > den.size:
            raise ParameterError(f"{name}: improper transfer function (numerator degree "
                                 f"{num.size - 1} > denominator degree {den.size - 1}); "
                                 "expected a proper one")
        return control.tf(num, den)
    if weight and keys == {"dc_gain", "crossover", "hf_gain"}:
        with section(name):
            return W.makeweight(spec["dc_gain"], spec["crossover"], spec["hf_gain"])
    expected = "num/den or dc_gain/crossover/hf_gain" if weight else "num/den"
    raise ParameterError(f"{name}: expected keys {expected}, got {sorted(keys)}")


def _matrix(name: str, value: Any) -> np.ndarray:
    try:
        m = np.atleast_2d(np.asarray(value, dtype=float))
    except (ValueError, TypeError):
        raise ParameterError(f"{name}: expected a list of numeric rows") from None
    if m.ndim != 2:
        raise ParameterError(f"{name}: expected a list of numeric rows, got {m.ndim} dimensions")
    if not np.all(np.isfinite(m)):
        raise ParameterError(f"{name}: contains NaN or inf")
    return m


def _state_space(prob: dict):
    import control

    from piezokit.design import plants

    mats = {}
    for k in "ABCD":
        if k not in prob:
            raise ParameterError(f"[problem] {k}: required for state_space")
        mats[k] = _matrix(f"[problem] {k}", prob[k])
    a, b, c, d = mats["A"], mats["B"], mats["C"], mats["D"]
    if a.shape[0] != a.shape[1]:
        raise ParameterError(f"[problem] A: expected a square matrix, got {a.shape[0]}x{a.shape[1]}")
    n = a.shape[0]
    if b.shape[0] != n:
        raise ParameterError(f"[problem] B: expected {n} rows (A is {n}x{n}), got {b.shape[0]}")
    if c.shape[1] != n:
        raise ParameterError(f"[problem] C: expected {n} columns (A is {n}x{n}), got {c.shape[1]}")
    if d.shape != (c.shape[0], b.shape[1]):
        raise ParameterError(f"[problem] D: expected shape {(c.shape[0], b.shape[1])}, got {d.shape}")
    dt = V.nonnegative("[problem] dt", prob.get("dt", 0))
    nmeas = V.integer("[problem] nmeas", prob.get("nmeas", 1), minimum=1)
    ncon = V.integer("[problem] ncon", prob.get("ncon", 1), minimum=1)
    return plants.HinfProblem(control.ss(a, b, c, d, dt), nmeas, ncon, "state_space")


def build_problem(cfg: dict):
    """The :class:`~piezokit.design.plants.HinfProblem` described by the ``[problem]`` table.

    Parameters
    ----------
    cfg : dict
        The parsed design file.

    Returns
    -------
    HinfProblem
    """
    from piezokit.design import plants

    prob = cfg.get("problem")
    if not isinstance(prob, dict):
        raise ParameterError("[problem]: missing table")
    kind = prob.get("kind")
    if kind not in PROBLEM_KEYS:
        raise ParameterError(f"[problem] kind: expected stm_siso, stm_mimo, cantilever, "
                             f"mixed_sensitivity or state_space, got {kind!r}")
    bad = set(prob) - PROBLEM_KEYS[kind] - {"kind"}
    if bad:
        raise ParameterError(f"[problem]: unknown keys {sorted(bad)} for kind {kind!r}; expected "
                             f"some of {sorted(PROBLEM_KEYS[kind])}")
    opts = {k: prob[k] for k in ("frequency_unit", "db") if k in prob}
    with section("[problem]"):
        if kind == "stm_siso":
            return plants.stm_siso_problem(prob.get("axis", "x"), **opts)
        if kind == "stm_mimo":
            return plants.stm_mimo_problem(**opts)
        if kind == "cantilever":
            return plants.cantilever_problem(prob.get("axis", "y"))
        if kind == "state_space":
            return _state_space(prob)
        if "plant" not in prob:
            raise ParameterError("[problem] plant: required for mixed_sensitivity")
        ws = {k: lti_spec(prob[k], f"[problem] {k}", weight=True)
              for k in ("w1", "w2", "w3") if k in prob}
        return plants.mixed_sensitivity(lti_spec(prob["plant"], "[problem] plant", weight=False),
                                        **ws)

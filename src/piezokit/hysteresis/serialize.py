"""JSON round trip of the hysteresis models (``to_dict`` on each dataclass, and back)."""

from __future__ import annotations

import json
from pathlib import Path

from piezokit.errors import ParameterError


def model_from_dict(d: dict):
    """Rebuild a model from ``model.to_dict()`` (the ``kind`` key selects the class).

    Returns ``(model, offset)``; ``offset`` is ``d.get("offset", 0.0)`` (saved by fits).
    """
    from piezokit.hysteresis import (BoucWenCompensator, BoucWenParams, CreepParams, LogCreepParams,
                                     MPIInverseParams, MPIParams, PIParams, PreisachParams,
                                     RDPIInverseParams, RDPIParams)

    if not isinstance(d, dict) or "kind" not in d:
        raise ParameterError("model: expected a JSON object with a 'kind' key")
    d = dict(d)
    kind = d.pop("kind")
    offset = float(d.pop("offset", 0.0))
    classes = {"pi": PIParams, "mpi": MPIParams, "mpi_inverse": MPIInverseParams, "rdpi": RDPIParams,
               "rdpi_inverse": RDPIInverseParams, "preisach": PreisachParams, "creep": CreepParams,
               "log_creep": LogCreepParams, "bouc_wen": BoucWenParams}
    try:
        if kind == "bouc_wen_compensator":
            d.pop("substeps", None)  # written by earlier versions (RK4 sub-steps), now unused
            return BoucWenCompensator(BoucWenParams(**d)), offset
        if kind not in classes:
            raise ParameterError(f"model: unknown kind {kind!r} (expected one of {', '.join(classes)})")
        return classes[kind](**d), offset
    except TypeError as exc:
        raise ParameterError(f"model: fields do not match kind {kind!r} ({exc})") from None


def save_model(path, model, offset: float = 0.0) -> Path:
    """Write ``model.to_dict()`` (plus ``offset``) as JSON; return the path."""
    d = model.to_dict()
    d["offset"] = float(offset)
    path = Path(path)
    path.write_text(json.dumps(d, indent=2))
    return path


def load_model(path):
    """Read a model JSON written by :func:`save_model` or ``piezokit fit``; ``(model, offset)``."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ParameterError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if isinstance(d, dict) and "params" in d and "kind" not in d:
        d = d["params"]
    return model_from_dict(d)

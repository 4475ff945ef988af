"""JSON round trip of the hysteresis models (``to_dict`` on each dataclass, and back).

The class of each ``kind`` comes from :data:`piezokit.hysteresis.registry.OPERATORS`.

A model file holds the model's fields, its ``kind`` and ``offset``: the output offset fitted
with the model (predictions are ``model(x) + offset``). A model whose own fields include an
``offset`` (Preisach's y_0) has it folded into the saved ``offset`` and reloads with its own
offset 0, so the prediction is unchanged (earlier versions wrote the fit's offset, 0, over the
model's y_0 and lost it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from piezokit.errors import ParameterError


def model_from_dict(d: dict):
    """Rebuild a model from ``model.to_dict()`` (the ``kind`` key selects the class).

    Parameters
    ----------
    d : dict
        ``kind``, the fields of the kind's parameter dataclass and optionally ``offset``.

    Returns
    -------
    tuple
        ``(model, offset)``; ``offset`` is ``d.get("offset", 0.0)`` (saved by fits).
    """
    from piezokit.hysteresis.bouc_wen import BoucWenCompensator, BoucWenParams
    from piezokit.hysteresis.registry import OPERATORS

    if not isinstance(d, dict) or "kind" not in d:
        raise ParameterError("model: expected a JSON object with a 'kind' key")
    d = dict(d)
    kind = d.pop("kind")
    if not isinstance(kind, str):
        raise ParameterError(f"model: kind: expected a string, got {type(kind).__name__} {kind!r:.40}")
    offset = d.pop("offset", 0.0)
    try:
        ok = not isinstance(offset, bool) and isinstance(offset, (int, float)) and math.isfinite(offset)
    except OverflowError:
        ok = False
    if not ok:
        raise ParameterError(f"model: offset: expected a finite number, got {str(offset)[:40]}")
    offset = float(offset)
    if kind not in OPERATORS:
        raise ParameterError(f"model: unknown kind {kind!r} (expected one of {', '.join(OPERATORS)})")
    cls = OPERATORS[kind].params_class
    try:
        if cls is BoucWenCompensator:
            d.pop("substeps", None)  # written by earlier versions (RK4 sub-steps), now unused
            return BoucWenCompensator(BoucWenParams(**d)), offset
        return cls(**d), offset
    except ParameterError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"model: fields do not match kind {kind!r} ({type(exc).__name__}: {exc})") from None


def save_model(path, model, offset: float = 0.0) -> Path:
    """Write ``model.to_dict()`` (plus ``offset``) as JSON; return the path.

    Parameters
    ----------
    path : str or Path
        File to write.
    model : dataclass of piezokit.hysteresis
        A registered model.
    offset : float
        Output offset fitted with the model (output units). A model field named ``offset``
        (Preisach) is added to it, so ``load_model`` gives the same prediction.

    Returns
    -------
    Path
    """
    d = model.to_dict()
    d["offset"] = float(d.get("offset", 0.0)) + float(offset)
    path = Path(path)
    path.write_text(json.dumps(d, indent=2))
    return path


def load_model(path):
    """Read a model JSON written by :func:`save_model` or ``piezokit fit``.

    Every bad file (missing, a folder, not UTF-8 text, not JSON, not a JSON object, fields
    that do not fit the model kind) raises one :class:`ParameterError` naming the file; a
    UTF-8 BOM is accepted.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    tuple
        ``(model, offset)``.
    """
    from piezokit.io.files import read_json

    path = Path(path)
    d = read_json(path, "model file")
    if isinstance(d, dict) and "params" in d and "kind" not in d:
        d = d["params"]
    if not isinstance(d, dict):
        raise ParameterError(f"model file {str(path)!r}: expected a JSON object with a 'kind' key, "
                             f"got a JSON {_json_type(d)}")
    try:
        return model_from_dict(d)
    except ParameterError as exc:
        raise ParameterError(f"model file {str(path)!r}: {exc}") from None


def _json_type(value) -> str:
    return {list: "array", str: "string", int: "number", float: "number", bool: "boolean",
            type(None): "null", dict: "object"}.get(type(value), type(value).__name__)

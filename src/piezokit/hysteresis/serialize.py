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
    try:
        offset = float(d.pop("offset", 0.0))
    except (TypeError, ValueError):
        raise ParameterError("model: 'offset' must be a number") from None
    if not isinstance(kind, str) or kind not in OPERATORS:
        raise ParameterError(f"model: unknown kind {kind!r} (expected one of {', '.join(OPERATORS)})")
    cls = OPERATORS[kind].params_class
    try:
        if cls is BoucWenCompensator:
            d.pop("substeps", None)  # written by earlier versions (RK4 sub-steps), now unused
            return BoucWenCompensator(BoucWenParams(**d)), offset
        return cls(**d), offset
    except TypeError as exc:
        raise ParameterError(f"model: fields do not match kind {kind!r} ({exc})") from None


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

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    tuple
        ``(model, offset)``.
    """
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{path}: is a folder, expected a model JSON file")
    try:
        d = json.loads(path.read_text(encoding="utf-8-sig"))   # a UTF-8 BOM is accepted
    except json.JSONDecodeError as exc:
        raise ParameterError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except UnicodeDecodeError:
        raise ParameterError(f"{path}: not a text file (expected a model JSON file)") from None
    if isinstance(d, dict) and "params" in d and "kind" not in d:
        d = d["params"]
    return model_from_dict(d)

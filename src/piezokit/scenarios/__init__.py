"""Built-in scenarios (TOML files in this package) and the strict scenario loader.

A scenario file names the case model it runs (``model = "single_axis"``) and gives its
sections; :func:`load` checks every key and type against the model's frozen dataclasses and
raises a one-line :class:`~piezokit.errors.ScenarioError` naming the field otherwise.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any

from piezokit.errors import ParameterError, ScenarioError

#: Case model name -> module that defines ``Scenario`` (a frozen dataclass) and ``run``.
MODELS = {
    "single_axis": "piezokit.cases.single_axis",
    "stm": "piezokit.cases.stm.scenario",
    "stm_imaging": "piezokit.cases.stm.imaging",
}

DEFAULT = "stm-imaging"


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (file names without ``.toml``)."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def _looks_like_path(name: str) -> bool:
    """True when ``name`` is meant as a file: a ``.toml`` suffix or a folder separator."""
    return name.lower().endswith(".toml") or "/" in name or "\\" in name


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except (OSError, ValueError):  # a name too long for the file system, a NUL character
        return False


def _read(name_or_path: str) -> tuple[str, dict]:
    """Label and parsed TOML of a built-in scenario name or of a scenario file path.

    A built-in name wins over a file of the same name in the working folder; an argument
    that looks like a path (``.toml`` suffix or a separator) is always a file, and a missing
    file is reported as such, not as an unknown scenario.
    """
    from piezokit.io.files import parse_toml, read_text

    names = builtin_names()
    p = Path(name_or_path)
    if name_or_path in names and not _looks_like_path(name_or_path):
        text = resources.files(__name__).joinpath(name_or_path + ".toml").read_text(encoding="utf-8")
        label, where = name_or_path, f"scenario {name_or_path}"
    elif _looks_like_path(name_or_path) or _exists(p):
        text, label = read_text(p, "scenario file", ScenarioError), p.name
        where = f"scenario file {str(p)!r}"
    else:
        raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in scenarios: {', '.join(names)} "
                            "(or give the path of a .toml file)")
    data = parse_toml(text, where, ScenarioError)
    return label, data


def _type_ok(value: Any, tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, a) for a in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        return isinstance(value, list) and all(_type_ok(v, args[0]) for v in value) if args else isinstance(value, list)
    if isinstance(tp, type):
        return isinstance(value, tp)
    return True


def _tname(tp: Any) -> str:
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def from_dict(cls: type, data: dict, where: str) -> Any:
    """Build the frozen dataclass ``cls`` from a TOML table, checking keys and types.

    Nested dataclass fields are read from sub-tables. Unknown keys, wrong types and values that
    the dataclass's own validation rejects raise :class:`ScenarioError` naming ``where.key``.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{where or 'scenario'}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ScenarioError(f"{where + ': ' if where else ''}unknown key {unknown[0]!r}; "
                            f"valid keys: {', '.join(fields)}")
    kwargs = {}
    for name, value in data.items():
        tp = hints[name]
        key = f"{where}.{name}" if where else name
        if dataclasses.is_dataclass(tp):
            kwargs[name] = from_dict(tp, value, key)
        elif not _type_ok(value, tp):
            raise ScenarioError(f"{key}: expected {_tname(tp)}, got {type(value).__name__} {value!r}")
        elif tp is float:
            try:
                kwargs[name] = float(value)
            except OverflowError:
                raise ScenarioError(f"{key}: number too large for a float ({str(value)[:20]}...)") from None
        else:
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise ScenarioError(f"{where}.{exc}" if where else str(exc)) from None


def load(name_or_path: str):
    """Load a built-in scenario by name, or a scenario file by path.

    Returns
    -------
    (label, scenario) : tuple
        ``label`` is the scenario's name; ``scenario`` the model's ``Scenario`` dataclass.
    """
    import importlib

    label, data = _read(name_or_path)
    model = data.pop("model", None)
    if not isinstance(model, str) or model not in MODELS:
        raise ScenarioError(f"scenario {label}: model: expected one of {', '.join(MODELS)}, got {model!r}")
    mod = importlib.import_module(MODELS[model])
    try:
        return label, from_dict(mod.Scenario, data, "")
    except ScenarioError as exc:
        raise ScenarioError(f"scenario {label}: {exc}") from None

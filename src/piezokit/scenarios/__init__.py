"""Built-in scenarios (TOML files in this package) and the strict scenario loader.

A scenario file names the case model it runs (``model = "single_axis"``) and gives its
sections; :func:`load` checks every key and type against the model's frozen dataclasses and
raises a one-line :class:`~piezokit.errors.ScenarioError` naming the field otherwise.
"""

from __future__ import annotations

import dataclasses
import tomllib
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


def _read(name_or_path: str) -> tuple[str, dict]:
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.exists():
        text, label = p.read_text(), p.name
    else:
        names = builtin_names()
        if name_or_path not in names:
            raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in scenarios: {', '.join(names)} "
                                "(or give the path of a .toml file)")
        text = resources.files(__name__).joinpath(name_or_path + ".toml").read_text()
        label = name_or_path
    try:
        return label, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {label}: not valid TOML ({exc})") from None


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
        raise ScenarioError(f"{where}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(fields)}")
    kwargs = {}
    for name, value in data.items():
        tp = hints[name]
        key = f"{where}.{name}" if where else name
        if dataclasses.is_dataclass(tp):
            kwargs[name] = from_dict(tp, value, key)
        elif not _type_ok(value, tp):
            raise ScenarioError(f"{key}: expected {_tname(tp)}, got {type(value).__name__} {value!r}")
        else:
            kwargs[name] = float(value) if tp is float else value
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
    if model not in MODELS:
        raise ScenarioError(f"scenario {label}: model: expected one of {', '.join(MODELS)}, got {model!r}")
    mod = importlib.import_module(MODELS[model])
    try:
        return label, from_dict(mod.Scenario, data, "")
    except ScenarioError as exc:
        raise ScenarioError(f"scenario {label}: {exc}") from None

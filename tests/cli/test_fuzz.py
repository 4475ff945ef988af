"""Fuzz test: random bytes and mutated valid files into every loader and every file-reading command.

A case passes when the loader returns or raises a one-line piezokit error (ScenarioError,
ParameterError, DataError), and when the command exits 0, exits 2 with exactly one
``error:`` line and no traceback, or reaches its long computation. Simulations, syntheses
and fits are replaced by a stub that raises :class:`Reached`, so a mutated file that is
still valid stops there instead of running for minutes; what is fuzzed is reading and
checking the input. Everything runs in-process (``CliRunner``), derandomized (see
``tests/conftest.py``), with a fixed number of examples and no deadline.
"""

from __future__ import annotations

import re
import tempfile
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from piezokit import scenarios
from piezokit.cli.main import app
from piezokit.errors import DataError, ParameterError, ScenarioError

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = 40
FUZZ = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
LOADER_ERRORS = (ScenarioError, ParameterError, DataError)


class Reached(BaseException):
    """Raised by the stubs of long computations: the input got through every check."""


def _reached(*args, **kwargs):
    raise Reached


# ------------------------------------------------------------------------------- seed files

@lru_cache(maxsize=None)
def scenario_seeds() -> tuple[bytes, ...]:
    return tuple(resources.files(scenarios).joinpath(n + ".toml").read_bytes() for n in scenarios.builtin_names())


@lru_cache(maxsize=None)
def design_seeds() -> tuple[bytes, ...]:
    return tuple(p.read_bytes() for p in sorted((ROOT / "examples" / "design").glob("*.toml")))


@lru_cache(maxsize=None)
def model_seeds() -> tuple[bytes, ...]:
    from piezokit.hysteresis import BoucWenParams, PIParams
    from piezokit.hysteresis.serialize import save_model

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, m in enumerate((PIParams(thresholds=(0.0, 0.5, 1.0), weights=(1.0, 0.3, 0.1)),
                               BoucWenParams())):
            out.append(save_model(Path(tmp) / f"m{k}.json", m, 0.1).read_bytes())
    return tuple(out)


def _record(n: int = 60):
    t = np.arange(n) * 1e-3
    u = 2.0 * np.sin(2 * np.pi * 20 * t)
    return t, u, 0.5 * u + 0.1


@lru_cache(maxsize=None)
def data_seeds(suffix: str) -> tuple[bytes, ...]:
    t, u, y = _record()
    if suffix == ".csv":
        rows = "\n".join(f"{a:.6g},{b:.6g},{c:.6g}" for a, b, c in zip(t, u, y))
        return (("time,input,output\n" + rows + "\n").encode(), (rows + "\n").encode())
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / f"r{suffix}"
        if suffix == ".h5":
            import h5py

            with h5py.File(p, "w") as f:
                f["time"], f["input"], f["output"] = t, u, y
                f["meta/label"] = np.array([b"x"] * 3)
        else:
            from nptdms import ChannelObject, GroupObject, TdmsWriter

            with TdmsWriter(p) as w:
                w.write_segment([GroupObject("g"), ChannelObject("g", "time", t), ChannelObject("g", "input", u),
                                 ChannelObject("g", "output", y)])
        return (p.read_bytes(),)


# -------------------------------------------------------------------------------- mutations

#: Replacement tokens for numbers and values in text files: edge values and wrong types.
TOKENS = ("0", "-1", "1e999", "-1e999", "nan", "inf", "1e-320", "9" * 400, "1" * 5000, '"x"', "[]", "{}",
          "true", "[1, 2]", "", "\ufeff", "\x00", "'", "[[", "{\"a\":", "-0")

_NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")


@st.composite
def mutated(draw, seeds: tuple[bytes, ...], text: bool):
    """A seed file with 1 to 4 byte-, line- or token-level mutations."""
    data = bytearray(draw(st.sampled_from(seeds)))
    ops = ["flip", "insert", "delete", "truncate", "duplicate"]
    if text:  # mostly changes that keep the file parseable, so the checks behind the parser run
        ops += ["token"] * 8 + ["line"] * 3 + ["ascii"] * 3
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(ops))
        n = len(data)
        at = draw(st.integers(0, max(n - 1, 0)))
        if op == "flip" and n:
            data[at] ^= draw(st.integers(1, 255))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif op == "truncate":
            del data[at:]
        elif op == "duplicate":
            data[at:at] = data[at:at + draw(st.integers(1, 256))]
        elif op == "ascii":
            data[at:at] = draw(st.text(st.characters(min_codepoint=32, max_codepoint=126), min_size=1,
                                       max_size=8)).encode()
        elif op == "token":
            spans = [m.span() for m in _NUMBER.finditer(bytes(data))]
            if spans:
                a, b = draw(st.sampled_from(spans))
                data[a:b] = draw(st.sampled_from(TOKENS)).encode()
        elif op == "line":
            lines = bytes(data).split(b"\n")
            k = draw(st.integers(0, len(lines) - 1))
            if draw(st.booleans()):
                del lines[k]
            else:
                lines.insert(k, lines[draw(st.integers(0, len(lines) - 1))])
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def files(seeds: tuple[bytes, ...], text: bool):
    """Random bytes, random text, or a mutated seed."""
    return st.one_of(st.binary(max_size=600), st.text(max_size=300).map(str.encode), mutated(seeds, text))


def _write(tmp: str, name: str, raw: bytes) -> Path:
    p = Path(tmp) / name
    p.write_bytes(raw)
    return p


# ----------------------------------------------------------------------------- the checks

def check_loader(load, path: Path) -> None:
    """``load(path)`` returns, or raises a one-line piezokit error."""
    try:
        load(path)
    except LOADER_ERRORS as exc:
        assert "\n" not in str(exc), repr(str(exc))
        assert str(exc), "empty message"


def check_cli(args: list[str], ok_codes=(0,)) -> None:
    """The command exits cleanly, or with code 2 and one ``error:`` line, or reaches its stub."""
    try:
        r = runner.invoke(app, args)
    except Reached:
        return
    assert isinstance(r.exception, SystemExit) or r.exception is None, repr(r.exception)
    assert "Traceback" not in r.output
    if r.exit_code in ok_codes:
        return
    assert r.exit_code == 2, (r.exit_code, r.output)
    assert r.output.startswith("error: ") and r.output.count("\n") == 1, r.output


@pytest.fixture
def stubs(monkeypatch):
    """Replace the long computations behind run, design and fit by :func:`_reached`."""
    import importlib

    from piezokit import scenarios
    import piezokit.design.hinf as hinf
    import piezokit.ident.hysteresis as ident

    for name in scenarios.MODELS.values():   # every case model a scenario can name
        monkeypatch.setattr(importlib.import_module(name), "run", _reached)
    monkeypatch.setattr(hinf, "hinf_synthesis", _reached)
    monkeypatch.setattr(ident, "fit_pi", _reached)


# ------------------------------------------------------------------------- Python loaders

def test_fuzz_scenario_loader():
    @FUZZ
    @given(files(scenario_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            check_loader(lambda p: scenarios.load(str(p)), _write(tmp, "s.toml", raw))

    case()


def test_fuzz_design_file_reader():
    from piezokit.io.files import read_toml

    @FUZZ
    @given(files(design_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            check_loader(lambda p: read_toml(p, "design file"), _write(tmp, "d.toml", raw))

    case()


def test_fuzz_model_loader():
    from piezokit.hysteresis.serialize import load_model

    @FUZZ
    @given(files(model_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            check_loader(load_model, _write(tmp, "m.json", raw))

    case()


@lru_cache(maxsize=None)
def sweep_seeds() -> tuple[bytes, ...]:
    return tuple(p.read_bytes() for p in sorted((ROOT / "examples" / "sweeps").glob("*.toml")))


def test_fuzz_sweep_loader():
    from piezokit.sweep import load, prepare

    @FUZZ
    @given(files(sweep_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            check_loader(lambda p: prepare(load(p)), _write(tmp, "w.toml", raw))

    case()


@pytest.mark.parametrize("suffix", [".csv", ".h5", ".tdms"])
def test_fuzz_data_loaders(suffix):
    from piezokit.io.data import load_data

    @FUZZ
    @given(files(data_seeds(suffix), text=suffix == ".csv"))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            p = _write(tmp, "r" + suffix, raw)
            check_loader(load_data, p)
            check_loader(lambda q: load_data(q, time_col=0, input_col="1", output_col=2), p)

    case()


# ---------------------------------------------------------------------------- commands

def test_fuzz_run_command(stubs):
    @FUZZ
    @given(files(scenario_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            p = _write(tmp, "s.toml", raw)
            check_cli(["run", str(p), "--out", str(Path(tmp) / "out")], ok_codes=())

    case()


def test_fuzz_design_command(stubs):
    @FUZZ
    @given(files(design_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            p = _write(tmp, "d.toml", raw)
            check_cli(["design", str(p), "--out", str(Path(tmp) / "k.json")], ok_codes=())

    case()


def test_fuzz_compensate_model_argument():
    @FUZZ
    @given(files(model_seeds(), text=True))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            m = _write(tmp, "m.json", raw)
            d = _write(tmp, "r.csv", data_seeds(".csv")[0])
            check_cli(["compensate", str(m), "--data", str(d)])
            check_cli(["validate", str(m), "--data", str(d)])

    case()


@pytest.mark.parametrize("suffix", [".csv", ".h5", ".tdms"])
def test_fuzz_fit_and_compensate_data_argument(stubs, suffix):
    @FUZZ
    @given(files(data_seeds(suffix), text=suffix == ".csv"))
    def case(raw):
        with tempfile.TemporaryDirectory() as tmp:
            d = _write(tmp, "r" + suffix, raw)
            m = _write(tmp, "m.json", model_seeds()[0])
            check_cli(["fit", "pi", "--data", str(d), "--out", str(Path(tmp) / "out")], ok_codes=())
            check_cli(["compensate", str(m), "--data", str(d)])
            check_cli(["validate", str(m), "--data", str(d)])

    case()


def test_the_stubs_are_reached_by_valid_files(stubs, tmp_path):
    """The guards work: valid inputs reach the stubs (so the fuzz cases above stop there)."""
    s = _write(str(tmp_path), "s.toml", scenario_seeds()[0])
    with pytest.raises(Reached):
        runner.invoke(app, ["run", str(s), "--out", str(tmp_path / "o")])
    d = _write(str(tmp_path), "d.toml", design_seeds()[0])
    with pytest.raises(Reached):
        runner.invoke(app, ["design", str(d)])
    c = _write(str(tmp_path), "r.csv", data_seeds(".csv")[0])
    with pytest.raises(Reached):
        runner.invoke(app, ["fit", "pi", "--data", str(c), "--out", str(tmp_path / "o")])

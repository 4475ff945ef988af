"""piezokit.io.files and the loaders built on it: scenarios.load and load_model."""

import json

import pytest

from piezokit import scenarios
from piezokit.errors import ParameterError, ScenarioError
from piezokit.hysteresis import PIParams
from piezokit.hysteresis.serialize import load_model, save_model
from piezokit.io.files import read_json, read_text, read_toml

BUILTIN = scenarios.builtin_names()[0]


def test_bom_is_stripped_and_text_returned(tmp_path):
    p = tmp_path / "a.toml"
    p.write_bytes(b"\xef\xbb\xbfx = 1\n")
    assert read_text(p) == "x = 1\n"
    assert read_toml(p) == {"x": 1}
    j = tmp_path / "a.json"
    j.write_bytes(b"\xef\xbb\xbf{\"a\": 2}")
    assert read_json(j) == {"a": 2}


@pytest.mark.parametrize("raw, match", [
    (b"\x00\x01\x02binary", r"not a text file \(NUL byte at offset 0\)"),
    (b"x = '\xe9t\xe9'\n", r"not UTF-8 text \(byte 0xe9 at offset 5\)"),
    (b"\xff\xfex\x00=\x001\x00", r"not a text file"),  # UTF-16
])
def test_binary_and_non_utf8_bytes_are_refused(tmp_path, raw, match):
    p = tmp_path / "f.toml"
    p.write_bytes(raw)
    with pytest.raises(ParameterError, match=match):
        read_toml(p, "design file")


def test_folder_missing_and_syntax(tmp_path):
    with pytest.raises(ParameterError, match=r"design file '.*': is a folder, expected a file"):
        read_toml(tmp_path, "design file")
    with pytest.raises(ParameterError, match="the file does not exist"):
        read_toml(tmp_path / "no.toml")
    p = tmp_path / "bad.toml"
    p.write_text("[a\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        read_toml(p)
    p.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        read_toml(p)
    p.write_text("a = " + "1" * 5000 + "\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        read_toml(p)


@pytest.mark.parametrize("text, match", [
    ("[" * 100000, "nested too deeply"),
    ('{"a": 1e999}', "overflows a float"),
    ('{"a": NaN}', "NaN is not a number in JSON"),
    ('{"a": ' + "9" * 5000 + "}", "not valid JSON"),
    ('{"a": 1', "not valid JSON"),
])
def test_json_edge_cases(tmp_path, text, match):
    p = tmp_path / "m.json"
    p.write_text(text)
    with pytest.raises(ParameterError, match=match):
        read_json(p, "model file")


# --------------------------------------------------------------------------- scenarios.load

def test_scenario_file_with_bom_loads_like_without(tmp_path):
    body = (scenarios.resources.files(scenarios).joinpath(BUILTIN + ".toml")).read_bytes()
    p = tmp_path / "s.toml"
    p.write_bytes(b"\xef\xbb\xbf" + body)
    q = tmp_path / "plain.toml"
    q.write_bytes(body)
    assert scenarios.load(str(p))[1] == scenarios.load(str(q))[1] == scenarios.load(BUILTIN)[1]


@pytest.mark.parametrize("arg, match", [
    ("missing.toml", r"scenario file 'missing.toml': the file does not exist"),
    ("sub/dir/x", r"scenario file 'sub/dir/x': the file does not exist"),
    ("nosuch", r"unknown scenario 'nosuch'"),
])
def test_scenario_missing_path_versus_unknown_name(tmp_path, monkeypatch, arg, match):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError, match=match):
        scenarios.load(arg)


def test_scenario_folder_binary_and_bad_types(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.toml").mkdir()
    with pytest.raises(ScenarioError, match="is a folder, expected a file"):
        scenarios.load("d.toml")
    (tmp_path / "b.toml").write_bytes(bytes(range(256)))
    with pytest.raises(ScenarioError, match=r"scenario file 'b.toml': not a text file"):
        scenarios.load("b.toml")
    (tmp_path / "m.toml").write_text("model = [1, 2]\n")
    with pytest.raises(ScenarioError, match=r"model: expected one of .* got \[1, 2\]"):
        scenarios.load("m.toml")
    (tmp_path / "h.toml").write_text('model = "single_axis"\n[sim]\ndt = ' + "9" * 400 + "\n")
    with pytest.raises(ScenarioError, match=r"sim\.dt: number too large"):
        scenarios.load("h.toml")


def test_builtin_name_wins_over_a_folder_of_the_same_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / BUILTIN).mkdir()
    assert scenarios.load(BUILTIN)[0] == BUILTIN


# ------------------------------------------------------------------------------- load_model

def test_model_json_wrong_types_and_values(tmp_path):
    good = save_model(tmp_path / "pi.json", PIParams(thresholds=(0.0, 1.0), weights=(1.0, 0.5)), 0.25)
    model, offset = load_model(good)
    assert offset == 0.25 and model.to_dict()["kind"] == "pi"
    for text, match in [("[1, 2]", "got a JSON array"), ("3", "got a JSON number"), ('"pi"', "got a JSON string"),
                        ('{"kind": ["pi"]}', r"kind: expected a string"),
                        ('{"kind": "pi", "offset": "x"}', "offset: expected a finite number"),
                        ('{"kind": "nope"}', "unknown kind 'nope'"),
                        ('{"kind": "pi", "thresholds": 1e999}', "overflows a float"),
                        ('{"kind": "pi", "thresholds": [0, 1], "weights": [1]}', r"model file '.*bad.json'")]:
        p = tmp_path / "bad.json"
        p.write_text(text)
        with pytest.raises(ParameterError, match=match):
            load_model(p)
    with pytest.raises(ParameterError, match="is a folder"):
        load_model(tmp_path)
    with pytest.raises(ParameterError, match="does not exist"):
        load_model(tmp_path / "none.json")
    p = tmp_path / "bom.json"
    p.write_bytes(b"\xef\xbb\xbf" + good.read_bytes())
    assert load_model(p)[1] == 0.25
    assert json.loads(good.read_text())["offset"] == 0.25


@pytest.mark.parametrize("body, match", [
    ("[a]\nx = nan\n", r"a\.x: expected a finite number, got nan"),
    ("[a]\nx = [1.0, -inf]\n", r"a\.x\[1\]: expected a finite number, got -inf"),
    ("x = " + "9" * 400 + "\n", r"x: number too large \(400 digits\)"),
])
def test_toml_nan_inf_and_huge_integers_are_refused_naming_the_key(tmp_path, body, match):
    p = tmp_path / "c.toml"
    p.write_text(body)
    with pytest.raises(ParameterError, match=match):
        read_toml(p, "design file")


def test_json_huge_integer_is_refused(tmp_path):
    p = tmp_path / "m.json"
    p.write_text('{"kind": "pi", "offset": ' + "9" * 400 + "}")
    with pytest.raises(ParameterError, match="integer of 400 digits is too large"):
        load_model(p)


def test_unusable_paths_are_one_error(tmp_path):
    with pytest.raises(ParameterError, match="File name too long"):
        read_text(tmp_path / ("a" * 5000))
    with pytest.raises(ParameterError, match="not a valid path"):
        read_text("a\x00b.toml")
    with pytest.raises(ScenarioError, match="unknown scenario"):
        scenarios.load("b" * 5000)

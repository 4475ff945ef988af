"""The README's fit/validate/compensate lines and the docs' scenario examples run as written."""

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from piezokit import scenarios
from piezokit.cli.main import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def _readme_commands(names=("fit", "validate", "compensate")):
    text = (ROOT / "README.md").read_text()
    cmds = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith(".venv/bin/piezokit "):
                args = shlex.split(line)[1:]
                if args[0] in names:
                    cmds.append(args)
    return cmds


def test_readme_fit_validate_compensate_run_as_written(tmp_path, monkeypatch):
    cmds = _readme_commands()
    assert {c[0] for c in cmds} == {"fit", "validate", "compensate"}
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    for args in cmds:
        r = runner.invoke(app, args)
        assert r.exit_code == 0, (args, r.output)
        if args[0] == "fit" and "--json" in args:
            assert '"rms_pct"' in r.stdout
        if args[0] == "validate":
            assert "RMS" in r.stdout
    assert (tmp_path / "runs" / "fit-pi" / "pi.json").exists()


def test_sample_data_is_small_and_fits_its_model(tmp_path):
    for name in ("pi_loop.csv", "pi_loop_validate.csv"):
        assert (ROOT / "examples" / "data" / name).stat().st_size < 200_000
    r = runner.invoke(app, ["fit", "pi", "--data", str(ROOT / "examples" / "data" / "pi_loop.csv"), "--json"])
    import json

    s = json.loads(r.stdout)
    # the sample is a 15-play PI model plus 0.02 um noise on a ~70 um range: RMS ~ 0.03 %
    assert s["rms_pct"] < 0.05 and s["warmup"]["samples"] > 0


@pytest.mark.parametrize("block", re.findall(r"```toml\n(.*?)```", (ROOT / "docs" / "scenarios.md").read_text(),
                                             flags=re.S))
def test_scenario_doc_examples_load(block, tmp_path):
    p = tmp_path / "example.toml"
    p.write_text(block)
    label, sc = scenarios.load(str(p))
    assert label == "example.toml" and sc.title


def test_readme_links_the_scenario_format():
    assert "docs/scenarios.md" in (ROOT / "README.md").read_text()


def _doc_rows(model):
    text = (ROOT / "docs" / "scenarios.md").read_text()
    part = text.split(f'## `model = "{model}"`', 1)[1].split("\n## ", 1)[0]
    for m in re.finditer(r"^\| (`[^|]+`) \| (\w+) \| ([^|]+) \|", part, flags=re.M):
        keys = [k.strip().strip("`") for k in m.group(1).split(",")]
        defaults = [d.strip().strip("`").strip('"') for d in m.group(3).split(",")]
        yield from zip(keys, [m.group(2)] * len(keys), defaults)


@pytest.mark.parametrize("model", ["single_axis", "stm"])
def test_scenario_doc_tables_match_the_dataclasses(model):
    import dataclasses
    import importlib

    scenario = importlib.import_module(scenarios.MODELS[model]).Scenario()
    documented = set()
    for key, typ, default in _doc_rows(model):
        obj = scenario
        for part in key.split("."):
            obj = getattr(obj, part)
        documented.add(key)
        if typ == "string":
            assert obj == default, key
        else:
            assert float(obj) == pytest.approx(float(default)), key
            assert isinstance(obj, int if typ == "integer" else float), key
    every = set()
    for f in dataclasses.fields(scenario):
        sub = getattr(scenario, f.name)
        if dataclasses.is_dataclass(sub):
            every |= {f"{f.name}.{g.name}" for g in dataclasses.fields(sub)}
        elif f.name != "title":
            every.add(f.name)
    assert every == documented

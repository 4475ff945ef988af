"""Bad input on the command line: one ``error:`` line naming the argument, exit code 2."""

import numpy as np
import pytest
from typer.testing import CliRunner

from piezokit.cli.main import app
from piezokit.hysteresis import PIParams
from piezokit.hysteresis.serialize import save_model

runner = CliRunner()

GARBAGE = bytes(range(256)) * 3
NOT_UTF8 = "x = 'caf\u00e9'\n".encode("latin-1")


def assert_one_line_error(r, *fragments, code=2):
    """Exit ``code``, exactly one line starting with ``error:``, no traceback."""
    assert r.exit_code == code, (r.exit_code, r.output, r.exception)
    assert isinstance(r.exception, SystemExit), repr(r.exception)
    assert r.output.startswith("error: ") and r.output.count("\n") == 1, r.output
    assert "Traceback" not in r.output
    for f in fragments:
        assert f in r.output, (f, r.output)


@pytest.fixture
def record(tmp_path):
    t = np.arange(200) * 1e-3
    u = 5 * np.sin(2 * np.pi * 5 * t)
    p = tmp_path / "rec.csv"
    p.write_text("time,input,output\n" + "\n".join(f"{a},{b},{0.1 * b}" for a, b in zip(t, u)) + "\n")
    return p


@pytest.fixture
def model(tmp_path):
    return save_model(tmp_path / "pi.json", PIParams(thresholds=(0.0, 1.0), weights=(1.0, 0.5)))


def write(tmp_path, name, raw):
    p = tmp_path / name
    p.write_bytes(raw)
    return p


@pytest.mark.parametrize("raw, fragment", [(GARBAGE, "not a text file"), (NOT_UTF8, "not UTF-8 text"),
                                           (b"model = \x01\n", "not valid TOML")])
def test_run_bad_bytes(tmp_path, raw, fragment):
    p = write(tmp_path, "s.toml", raw)
    assert_one_line_error(runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o")]),
                          "scenario file", "s.toml", fragment)


@pytest.mark.parametrize("raw, fragment", [(GARBAGE, "not a text file"), (NOT_UTF8, "not UTF-8 text"),
                                           (b"[problem\n", "not valid TOML")])
def test_design_bad_bytes(tmp_path, raw, fragment):
    p = write(tmp_path, "d.toml", raw)
    assert_one_line_error(runner.invoke(app, ["design", str(p)]), "design file", "d.toml", fragment)


@pytest.mark.parametrize("raw, fragment", [(GARBAGE, "not a text file"), (NOT_UTF8, "not UTF-8 text"),
                                           (b"[1, 2, 3]", "got a JSON array"), (b"42", "got a JSON number"),
                                           (b'{"kind": "pi", "thresholds": [1e999]}', "overflows")])
def test_compensate_bad_model_json(tmp_path, record, raw, fragment):
    p = write(tmp_path, "m.json", raw)
    assert_one_line_error(runner.invoke(app, ["compensate", str(p), "--data", str(record)]),
                          "model file", "m.json", fragment)


def test_bom_is_accepted_in_model_json_and_data_csv(tmp_path, record, model):
    m = write(tmp_path, "bom.json", b"\xef\xbb\xbf" + model.read_bytes())
    d = write(tmp_path, "bom.csv", b"\xef\xbb\xbf" + record.read_bytes())
    r = runner.invoke(app, ["compensate", str(m), "--data", str(d), "--json"])
    assert r.exit_code == 0, r.output
    assert '"n_samples": 200' in r.output


def test_bom_design_file_is_parsed(tmp_path):
    # a BOM in front of TOML that is wrong only in its content: the message is about the content
    p = write(tmp_path, "d.toml", b'\xef\xbb\xbf[problem]\nkind = "nope"\n')
    assert_one_line_error(runner.invoke(app, ["design", str(p)]), "[problem] kind", "'nope'")


def test_folder_where_a_file_is_expected(tmp_path, record, model):
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    assert_one_line_error(runner.invoke(app, ["run", str(folder)]), "is a folder")
    assert_one_line_error(runner.invoke(app, ["design", str(folder)]), "is a folder")
    assert_one_line_error(runner.invoke(app, ["compensate", str(folder), "--data", str(record)]), "is a folder")
    csv_dir = tmp_path / "dir.csv"
    csv_dir.mkdir()
    assert_one_line_error(runner.invoke(app, ["compensate", str(model), "--data", str(csv_dir)]), "is a folder")
    assert_one_line_error(runner.invoke(app, ["fit", "pi", "--data", str(csv_dir), "--out", str(tmp_path / "o")]),
                          "is a folder")


@pytest.mark.parametrize("arg", ["missing.toml", "some/where/scenario"])
def test_run_missing_path_says_the_file_does_not_exist(tmp_path, monkeypatch, arg):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(runner.invoke(app, ["run", arg]), f"'{arg}'", "does not exist")


def test_missing_files_for_design_fit_compensate(tmp_path, record, model):
    assert_one_line_error(runner.invoke(app, ["design", str(tmp_path / "no.toml")]), "does not exist")
    assert_one_line_error(runner.invoke(app, ["compensate", str(tmp_path / "no.json"), "--data", str(record)]),
                          "does not exist")
    assert_one_line_error(runner.invoke(app, ["fit", "pi", "--data", str(tmp_path / "no.csv")]), "does not exist")


@pytest.mark.parametrize("name, raw, fragment", [
    ("g.h5", GARBAGE, "not a readable HDF5 file"),
    ("g.tdms", GARBAGE, "not a TDMS file"),
    ("g.tdms", b"TDSm" + GARBAGE, "TDMS file"),
    ("g.csv", GARBAGE, "not a text file"),
    ("g.csv", "time,input,output\n0,1,2\n1,2,\u00b5\n".encode("latin-1"), "not UTF-8"),
])
def test_garbage_data_files(tmp_path, model, name, raw, fragment):
    p = write(tmp_path, name, raw)
    assert_one_line_error(runner.invoke(app, ["compensate", str(model), "--data", str(p)]), name, fragment)
    assert_one_line_error(runner.invoke(app, ["fit", "pi", "--data", str(p), "--out", str(tmp_path / "o")]),
                          name, fragment)


def test_truncated_and_string_hdf5(tmp_path, model):
    import h5py

    full = tmp_path / "full.h5"
    with h5py.File(full, "w") as f:
        f["time"] = np.arange(50000) * 1e-3
        f["input"] = np.sin(np.arange(50000) * 1e-3)
        f["output"] = np.cos(np.arange(50000) * 1e-3)
        f["grp/label"] = np.array([b"a"] * 50000)
    cut = write(tmp_path, "cut.h5", full.read_bytes()[: full.stat().st_size // 3])
    assert_one_line_error(runner.invoke(app, ["compensate", str(model), "--data", str(cut)]), "cut.h5")
    assert_one_line_error(runner.invoke(app, ["compensate", str(model), "--data", str(full), "--input-col", "label"]),
                          "'grp/label' holds strings")
    r = runner.invoke(app, ["compensate", str(model), "--data", str(full), "--json"])
    assert r.exit_code == 0, r.output


def test_headerless_csv_columns_by_index_on_the_command_line(tmp_path, model, record):
    rows = record.read_text().splitlines()[1:]
    p = tmp_path / "nohead.csv"
    p.write_text("\n".join(rows) + "\n")
    assert_one_line_error(runner.invoke(app, ["compensate", str(model), "--data", str(p)]),
                          "no header row", "0-based index")
    r = runner.invoke(app, ["compensate", str(model), "--data", str(p), "--time-col", "0", "--input-col", "1",
                            "--output-col", "2", "--json"])
    assert r.exit_code == 0, r.output
    ref = runner.invoke(app, ["compensate", str(model), "--data", str(record), "--json"])
    assert r.output == ref.output


def test_internal_error_is_one_line_exit_1_and_debug_shows_it(tmp_path, monkeypatch):
    import piezokit.io.files as files

    def broken(*args, **kwargs):
        raise TypeError("boom")

    monkeypatch.setattr(files, "read_toml", broken)
    p = write(tmp_path, "d.toml", b"[problem]\n")
    r = runner.invoke(app, ["design", str(p)])
    assert_one_line_error(r, "internal error (TypeError: boom); rerun with PIEZOKIT_DEBUG=1", code=1)
    r = runner.invoke(app, ["design", str(p)], env={"PIEZOKIT_DEBUG": "1"})
    assert isinstance(r.exception, TypeError) and str(r.exception) == "boom"


def test_os_errors_are_one_line_exit_2(tmp_path, monkeypatch):
    import piezokit.io.files as files

    def denied(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(files, "read_toml", denied)
    p = write(tmp_path, "d.toml", b"[problem]\n")
    assert_one_line_error(runner.invoke(app, ["design", str(p)]), "d.toml: permission denied")


def test_usage_errors_still_exit_2():
    r = runner.invoke(app, ["fit"])
    assert r.exit_code == 2 and "Traceback" not in r.output

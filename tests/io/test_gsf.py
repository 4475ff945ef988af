"""Gwyddion Simple Field files: layout as the Gwyddion user guide specifies, round trip, errors."""

import struct

import numpy as np
import pytest

from piezokit.errors import DataError, ParameterError
from piezokit.io.gsf import load_gsf, save_gsf
from piezokit.io.gwy import load_gwy, save_gwy
from piezokit.scan import ScanImage


def _image(nx=5, ny=3, meta=None):
    data = np.arange(nx * ny, dtype=np.float64).reshape(ny, nx) * 1e-10
    return ScanImage(data, xreal=5e-9, yreal=3e-9, x0=-2e-9, y0=1e-9, meta=meta)


@pytest.mark.parametrize("title", ["H", "Height", "Höhe z", "Height, case III"])
def test_gsf_layout_magic_header_nul_padding_and_little_endian_float32(tmp_path, title):
    img = _image()
    p = save_gsf(tmp_path / "a.gsf", img, title=title, meta={"line_rate_hz": "50"})
    raw = p.read_bytes()
    assert raw.startswith(b"Gwyddion Simple Field 1.0\n")
    end = raw.index(b"\0")
    start = len(raw) - 4 * 15
    assert start % 4 == 0 and 1 <= start - end <= 4 and set(raw[end:start]) == {0}
    header = dict(line.split(" = ", 1) for line in raw[26:end].decode("utf-8").splitlines())
    assert header["XRes"] == "5" and header["YRes"] == "3"
    assert float(header["XReal"]) == 5e-9 and float(header["YOffset"]) == 1e-9
    assert header["XYUnits"] == "m" and header["ZUnits"] == "m" and header["Title"] == title
    assert header["line_rate_hz"] == "50"
    # data: row by row, little-endian float32, row 0 first
    values = struct.unpack("<15f", raw[start:])
    np.testing.assert_allclose(values, img.data.ravel(), rtol=1e-7)


def test_gsf_round_trip_keeps_units_offsets_and_metadata(tmp_path):
    img = _image(meta={"setpoint_A": "5e-10"})
    save_gsf(tmp_path / "b.gsf", img, title="z", meta={"line_rate_hz": "50"})
    back, title = load_gsf(tmp_path / "b.gsf")
    assert title == "z" and back.data.shape == (3, 5)
    np.testing.assert_allclose(back.data, img.data, rtol=1e-7)
    assert (back.xreal, back.yreal, back.x0, back.y0) == (5e-9, 3e-9, -2e-9, 1e-9)
    assert back.meta == {"setpoint_A": "5e-10", "line_rate_hz": "50"}


def test_gsf_errors(tmp_path):
    bad = tmp_path / "bad.gsf"
    bad.write_bytes(b"Gwyddion Simple Field 2.0\nXRes = 1\n\0\0\0")
    with pytest.raises(DataError, match="magic"):
        load_gsf(bad)
    short = tmp_path / "short.gsf"
    short.write_bytes(b"Gwyddion Simple Field 1.0\nXRes = 2\nYRes = 2\n\0\0" + b"\0" * 8)
    with pytest.raises(DataError, match="data bytes"):
        load_gsf(short)
    with pytest.raises(ParameterError, match="meta"):
        save_gsf(tmp_path / "c.gsf", _image(), meta={"XRes": "3"})
    with pytest.raises(ParameterError, match="meta"):
        save_gsf(tmp_path / "c.gsf", _image(), meta={"bad key": "3"})


def test_gwy_stores_scan_metadata(tmp_path):
    save_gwy(tmp_path / "a.gwy", {"Height": _image(meta={"mode": "constant current"})}, meta={"line_rate_hz": "50"})
    back = load_gwy(tmp_path / "a.gwy")["Height"]
    assert back.meta == {"mode": "constant current", "line_rate_hz": "50"}

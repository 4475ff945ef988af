import numpy as np
import pytest

import gwyfile
from piezokit.errors import DataError, ParameterError
from piezokit.io.gwy import load_gwy, save_gwy
from piezokit.scan import ScanImage

rng = np.random.default_rng(2)


def _img(shape=(12, 17), units_z="m", **kw):
    return ScanImage(data=rng.normal(scale=1e-9, size=shape), xreal=1.5e-6, yreal=2e-6, x0=-0.3e-6,
                     y0=0.2e-6, units_z=units_z, **kw)


def test_round_trip_preserves_data_sizes_units_and_titles(tmp_path):
    images = {"Topography": _img(), "z": _img((2, 2)), "Current": _img(units_z="A", coverage=0.75), "Voltage z": _img((5, 3), "V")}
    f = save_gwy(tmp_path / "scan.gwy", images)
    back = load_gwy(f)
    assert list(back) == list(images)
    for name, a in images.items():
        b = back[name]
        np.testing.assert_array_equal(b.data, a.data)
        assert (b.xreal, b.yreal, b.x0, b.y0) == (a.xreal, a.yreal, a.x0, a.y0)
        assert (b.units_xy, b.units_z) == ("m", a.units_z)
        assert b.coverage == a.coverage


def test_file_is_a_plain_gwyddion_container(tmp_path):
    f = save_gwy(str(tmp_path / "one.gwy"), _img(units_z="A"), title="Tunnelling current")
    assert f.read_bytes()[:4] == b"GWYP"
    obj = gwyfile.load(str(f))
    fields = gwyfile.util.get_datafields(obj)
    assert list(fields) == ["Tunnelling current"]
    field = fields["Tunnelling current"]
    assert field.si_unit_xy.unitstr == "m" and field.si_unit_z.unitstr == "A"
    assert field["xres"] == 17 and field["yres"] == 12
    assert field.xreal == pytest.approx(1.5e-6) and field.yoff == pytest.approx(0.2e-6)


def test_empty_cells_round_trip_through_a_mask(tmp_path):
    a = _img(coverage=0.9)
    data = a.data.copy()
    data[3, 4:9] = np.nan
    a = a.with_data(data)
    f = save_gwy(tmp_path / "nan.gwy", {"h": a})
    obj = gwyfile.load(str(f))
    assert np.isfinite(obj["/0/data"].data).all()  # Gwyddion never sees NaN
    assert obj["/0/mask"].data.sum() == 5
    b = load_gwy(f)["h"]
    np.testing.assert_array_equal(np.isnan(b.data), np.isnan(data))
    np.testing.assert_array_equal(b.data[~np.isnan(data)], data[~np.isnan(data)])


def test_bad_files_and_arguments(tmp_path):
    bad = tmp_path / "bad.gwy"
    bad.write_bytes(b"not a gwyddion file")
    with pytest.raises(DataError, match="path: .* not a readable Gwyddion file"):
        load_gwy(bad)
    with pytest.raises(ParameterError, match="path: no such file"):
        load_gwy(tmp_path / "missing.gwy")
    with pytest.raises(ParameterError, match="images"):
        save_gwy(tmp_path / "x.gwy", {})
    with pytest.raises(ParameterError, match=r"images\['a'\]"):
        save_gwy(tmp_path / "x.gwy", {"a": np.zeros((2, 2))})
    with pytest.raises(DataError, match="every cell is NaN"):
        save_gwy(tmp_path / "x.gwy", _img().with_data(np.full((12, 17), np.nan)))

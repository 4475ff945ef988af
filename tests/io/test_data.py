import numpy as np
import pytest

from piezokit.errors import DataError, ParameterError
from piezokit.io.data import load_csv, load_data, load_hdf5, load_tdms


def write_csv(path, header="t;volt;disp", rows=None):
    rows = rows if rows is not None else [(i * 1e3, i * 0.5, i * 2.0) for i in range(5)]
    path.write_text(header + "\n" + "\n".join(";".join(str(x) for x in r) for r in rows) + "\n")
    return path


def test_csv_columns_and_units(tmp_path):
    p = write_csv(tmp_path / "a.csv")
    d = load_csv(p, time_col="t", input_col="volt", output_col="disp", time_unit="ms", output_unit="nm")
    np.testing.assert_allclose(d.time, np.arange(5) * 1.0)
    np.testing.assert_allclose(d.output, np.arange(5) * 2e-3)
    assert d.dt == pytest.approx(1.0)


def test_csv_errors(tmp_path):
    p = write_csv(tmp_path / "a.csv")
    with pytest.raises(DataError, match="missing column 'x'"):
        load_csv(p, time_col="t", input_col="x", output_col="disp")
    bad = write_csv(tmp_path / "b.csv", rows=[(0, 1, 1), (0, 2, 2)])
    with pytest.raises(DataError, match="strictly increasing"):
        load_csv(bad, time_col="t", input_col="volt", output_col="disp")
    nan = write_csv(tmp_path / "c.csv", rows=[(0, 1, 1), (1, "nan", 2)])
    with pytest.raises(DataError, match="NaN"):
        load_csv(nan, time_col="t", input_col="volt", output_col="disp")
    with pytest.raises(ParameterError, match="unknown unit"):
        load_csv(p, time_col="t", input_col="volt", output_col="disp", output_unit="furlong")


def test_hdf5_and_tdms(tmp_path):
    import h5py
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    t = np.arange(50) * 1e-3
    with h5py.File(tmp_path / "r.h5", "w") as f:
        f["g/time"] = t
        f["g/u"] = np.sin(t)
        f["g/y"] = np.cos(t)
    d = load_data(tmp_path / "r.h5", time_col="g/time", input_col="g/u", output_col="g/y")
    np.testing.assert_allclose(d.input, np.sin(t))
    with pytest.raises(DataError, match="missing column"):
        load_hdf5(tmp_path / "r.h5", time_col="g/time", input_col="g/u", output_col="g/z")
    with TdmsWriter(tmp_path / "r.tdms") as w:
        w.write_segment([GroupObject("acq"),
                         ChannelObject("acq", "u", np.sin(t), properties={"wf_increment": 1e-3}),
                         ChannelObject("acq", "y", np.cos(t))])
    d = load_tdms(tmp_path / "r.tdms", time_col="time", input_col="u", output_col="y")
    np.testing.assert_allclose(d.time, t, atol=1e-12)
    with pytest.raises(DataError, match="missing column"):
        load_tdms(tmp_path / "r.tdms", time_col=None, input_col="u", output_col="zz")
    with pytest.raises(ParameterError, match="unknown data format"):
        load_data(tmp_path / "r.xyz")

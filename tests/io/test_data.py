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


# ---------------------------------------------------------------- real files, as they come

def test_headerless_csv_needs_indices_and_reads_them_0_based(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("0.0,1.0,10.0\n0.5,2.0,20.0\n1.0,3.0,30.0\n")
    with pytest.raises(DataError, match=r"no header row .* 0-based index"):
        load_csv(p)
    d = load_csv(p, time_col="0", input_col=1, output_col="2")
    np.testing.assert_array_equal(d.time, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(d.input, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(d.output, [10.0, 20.0, 30.0])
    with pytest.raises(DataError, match=r"no such column .* 3 columns, indices 0 to 2"):
        load_csv(p, time_col=None, input_col=1, output_col=3)


def test_csv_index_selects_columns_of_a_file_with_header_and_blank_separated_txt(tmp_path):
    p = write_csv(tmp_path / "a.csv")
    d = load_csv(p, time_col=None, input_col="2", output_col="1")
    np.testing.assert_allclose(d.input, np.arange(5) * 2.0)
    np.testing.assert_allclose(d.output, np.arange(5) * 0.5)
    t = tmp_path / "b.txt"
    t.write_text("# exported\n  1 5 7\n  2 6 8\n\n  3 7 9\n")
    d = load_data(t, time_col=0, input_col=1, output_col=2)
    np.testing.assert_array_equal(d.output, [7.0, 8.0, 9.0])


def test_csv_duplicate_names_are_an_error_by_name_not_by_index(tmp_path):
    p = write_csv(tmp_path / "d.csv", header="t;u;u")
    with pytest.raises(DataError, match=r"duplicate column names in the header: 'u'"):
        load_csv(p, time_col="t", input_col="u", output_col="u")
    d = load_csv(p, time_col=0, input_col=1, output_col=2)
    np.testing.assert_allclose(d.output, np.arange(5) * 2.0)


def test_csv_with_bom_is_read_and_non_utf8_or_binary_is_refused(tmp_path):
    p = tmp_path / "bom.csv"
    p.write_bytes(b"\xef\xbb\xbftime,input,output\n0,1,2\n1,2,3\n")
    d = load_csv(p)
    np.testing.assert_array_equal(d.input, [1.0, 2.0])
    h = tmp_path / "bomh.csv"
    h.write_bytes(b"\xef\xbb\xbf0,1,2\n1,2,3\n")
    np.testing.assert_array_equal(load_csv(h, time_col=0, input_col=1, output_col=2).time, [0.0, 1.0])
    latin = tmp_path / "l.csv"
    latin.write_bytes("zeit,spannung,weg (\u00b5m)\n0,1,2\n".encode("latin-1"))
    with pytest.raises(DataError, match=r"not UTF-8 text \(byte 0xb5 on line 1\)"):
        load_csv(latin)
    late = tmp_path / "late.csv"
    late.write_bytes(b"time,input,output\n0,1,2\n1,2,\xff3\n")
    with pytest.raises(DataError, match=r"late.csv: (not UTF-8|bad data row)"):
        load_csv(late)
    binary = tmp_path / "bin.csv"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(DataError, match="not a text file"):
        load_csv(binary)


def test_csv_bad_rows_empty_files_folders_and_missing_files(tmp_path):
    short = write_csv(tmp_path / "s.csv", header="t,u,y", rows=[(0, 1, 2), (1, 2)])
    short.write_text(short.read_text().replace(";", ","))
    with pytest.raises(DataError, match="bad data row"):
        load_csv(short, time_col="t", input_col="u", output_col="y")
    text = tmp_path / "x.csv"
    text.write_text("t,u,y\n0,1,2\n1,abc,3\n")
    with pytest.raises(DataError, match=r"bad data row .*'abc'"):
        load_csv(text, time_col="t", input_col="u", output_col="y")
    empty = tmp_path / "e.csv"
    empty.write_text("t,u,y\n")
    with pytest.raises(DataError, match="no data rows after the header"):
        load_csv(empty, time_col="t", input_col="u", output_col="y")
    (tmp_path / "e2.csv").write_text("")
    with pytest.raises(DataError, match="no data rows"):
        load_data(tmp_path / "e2.csv")
    (tmp_path / "folder.csv").mkdir()
    with pytest.raises(DataError, match="is a folder, expected a file"):
        load_data(tmp_path / "folder.csv")
    with pytest.raises(DataError, match="the file does not exist"):
        load_data(tmp_path / "nope.h5")


def test_hdf5_names_without_group_path_listing_and_strings(tmp_path):
    import h5py

    t = np.arange(20) * 1e-3
    p = tmp_path / "r.h5"
    with h5py.File(p, "w") as f:
        f["acq/run1/time"] = t
        f["acq/run1/u"] = np.sin(t)
        f["acq/run1/y"] = np.cos(t)
        f["acq/run2/y"] = np.cos(2 * t)
        f["acq/run1/label"] = np.array([b"a", b"b"])
        f["acq/table"] = np.column_stack([t, np.sin(t), np.cos(t)])
        for k in range(20):
            f[f"extra/d{k:02d}"] = np.zeros(2)
    d = load_hdf5(p, time_col="time", input_col="u", output_col="run1/y")
    np.testing.assert_allclose(d.output, np.cos(t))
    with pytest.raises(DataError, match=r"'y' is ambiguous.*acq/run1/y, acq/run2/y"):
        load_hdf5(p, time_col="time", input_col="u", output_col="y")
    with pytest.raises(DataError, match=r"missing column \(dataset\) 'z'; datasets in the file: .*\(\d+ more\)"):
        load_hdf5(p, time_col="time", input_col="u", output_col="z")
    with pytest.raises(DataError, match=r"dataset 'acq/run1/label' holds strings, expected numbers"):
        load_hdf5(p, time_col=None, input_col="label", output_col="u")
    d = load_hdf5(p, time_col="table[0]", input_col="1", output_col="acq/table[2]")
    np.testing.assert_allclose(d.time, t)
    np.testing.assert_allclose(d.input, np.sin(t))
    with pytest.raises(DataError, match=r"has shape \(20, 3\), expected 1-D"):
        load_hdf5(p, time_col=None, input_col="table", output_col="u")


def test_garbage_and_truncated_hdf5_and_garbage_tdms(tmp_path):
    import h5py

    g = tmp_path / "g.h5"
    g.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(200)))
    with pytest.raises(DataError, match="not a readable HDF5 file"):
        load_data(g)
    full = tmp_path / "full.h5"
    with h5py.File(full, "w") as f:
        f["time"] = np.arange(100000) * 1e-3
        f["input"] = np.ones(100000)
        f["output"] = np.ones(100000)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with pytest.raises(DataError, match=r"cut.h5: (not a readable HDF5 file|damaged|cannot read dataset)"):
        load_data(cut)
    tdms = tmp_path / "g.tdms"
    tdms.write_bytes(b"TDSm" + bytes(range(100)))
    with pytest.raises(DataError, match="damaged or truncated TDMS file"):
        load_data(tdms)
    tdms.write_bytes(b"not tdms at all")
    with pytest.raises(DataError, match="not a TDMS file"):
        load_data(tdms)


def test_tdms_channel_index_and_string_channel(tmp_path):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    t = np.arange(10) * 1e-3
    p = tmp_path / "r.tdms"
    with TdmsWriter(p) as w:
        w.write_segment([GroupObject("acq"), ChannelObject("acq", "t", t), ChannelObject("acq", "u", np.sin(t)),
                         ChannelObject("acq", "y", np.cos(t)), ChannelObject("acq", "note", ["x"] * 10)])
    d = load_tdms(p, time_col="0", input_col=1, output_col=2)
    np.testing.assert_allclose(d.output, np.cos(t))
    with pytest.raises(DataError, match=r"channel 'note' holds strings"):
        load_tdms(p, time_col=None, input_col="note", output_col="y")
    with pytest.raises(DataError, match=r"has 4 channels"):
        load_tdms(p, time_col=None, input_col=7, output_col="y")
    cut = tmp_path / "cut.tdms"
    cut.write_bytes(p.read_bytes()[:-60])
    with pytest.raises(DataError, match=r"cut.tdms: (damaged or truncated|not a readable) TDMS file"):
        load_tdms(cut, time_col="t", input_col="u", output_col="y")


def test_csv_crlf_quoted_header_and_semicolons(tmp_path):
    p = tmp_path / "w.csv"
    p.write_bytes(b'"time";"input";"output"\r\n0;1;2\r\n1;2;4\r\n')
    d = load_csv(p)
    np.testing.assert_array_equal(d.output, [2.0, 4.0])
    np.testing.assert_array_equal(d.time, [0.0, 1.0])

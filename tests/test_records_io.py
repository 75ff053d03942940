"""The readers and writers of measured records (mwa_kernels/io/_records.py): every format gives back what
was written, bit for bit; the CSV delimiters that csv.Sniffer finds; files as MATLAB, netCDF4 and h5py
write them; each bad record's error; the unit tables."""

import math

import h5py
import netCDF4
import numpy as np
import pytest
import scipy.io
from scipy.io.matlab import matfile_version

from mwa_kernels.io import (
    RECORD_FORMATS,
    UNITS,
    read_record_columns,
    record_columns,
    record_format,
    unit_scale,
    write_record_columns,
)

N = 2000
NAMES = ("t", "Fx", "Fy", "Mx")


def _columns() -> dict[str, np.ndarray]:
    """Columns whose values a lossy writer or parser would change: full-precision decimals, magnitudes from
    subnormal to 1e300, -0.0, NaN and infinities."""
    rng = np.random.default_rng(22)
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, 1e300, 0.1, 1 / 3])
    return {
        "t": np.arange(N) / 5000.0,
        "Fx": rng.standard_normal(N) * 10.0 ** rng.integers(-12, 12, N),
        "Fy": np.concatenate([special, rng.standard_normal(N - special.size)]),
        "Mx": rng.integers(-(2**40), 2**40, N).astype(np.float64) * 1e-3,
    }


def _same_bits(got: np.ndarray, want: np.ndarray) -> bool:
    return (
        got.dtype == np.float64
        and got.shape == want.shape
        and np.array_equal(got.view(np.uint64), want.view(np.uint64))
    )


WRITTEN = [
    pytest.param("run.csv", {}, id="csv"),
    pytest.param("run.nc", {}, id="netcdf"),
    pytest.param("run.mat", {"mat_version": "5"}, id="mat-v5"),
    pytest.param("run.mat", {"mat_version": "7.3"}, id="mat-v7.3"),
    pytest.param("run.h5", {}, id="hdf5"),
]


@pytest.mark.parametrize("name, options", WRITTEN)
def test_every_format_reads_back_what_was_written_bit_for_bit(tmp_path, name, options):
    want = _columns()
    path = write_record_columns(tmp_path / name, want, **options)
    assert path == tmp_path / name
    assert sorted(record_columns(path)) == sorted(NAMES)
    got = read_record_columns(path, ["Mx", "t", "Fy", "Fx"])
    assert list(got) == ["Mx", "t", "Fy", "Fx"]
    for column in NAMES:
        assert _same_bits(got[column], want[column]), column
    assert list(read_record_columns(path, ["Fx"])) == ["Fx"]  # a subset: only what was asked


@pytest.mark.parametrize("name, options", [p for p in WRITTEN if p.id != "mat-v7.3"])
def test_the_columns_are_listed_in_the_order_written(tmp_path, name, options):
    path = write_record_columns(tmp_path / name, _columns(), **options)
    assert record_columns(path) == NAMES


def test_the_format_comes_from_the_suffix_unless_given(tmp_path):
    for suffix, fmt in {
        ".csv": "csv",
        ".txt": "csv",
        ".dat": "csv",
        ".CSV": "csv",
        ".nc": "netcdf",
        ".mat": "mat",
        ".h5": "hdf5",
        ".hdf5": "hdf5",
    }.items():
        assert record_format(f"run{suffix}") == fmt
    assert record_format("run.bin", "netcdf") == "netcdf"
    assert RECORD_FORMATS == ("csv", "netcdf", "mat", "hdf5")
    for fmt in RECORD_FORMATS:  # a suffix that names none, the format given
        path = write_record_columns(tmp_path / f"run_{fmt}.bin", {"t": [0.0, 1.0]}, format=fmt)
        assert read_record_columns(path, ["t"], format=fmt)["t"].tolist() == [0.0, 1.0]


def test_matlab_v5_and_v73_are_told_apart_by_the_file_not_its_suffix(tmp_path):
    columns = {"t": np.arange(5.0), "Fx": np.ones(5)}
    v73 = write_record_columns(tmp_path / "v73.dat", columns, format="mat", mat_version="7.3")
    v5 = write_record_columns(tmp_path / "v5.h5", columns, format="mat", mat_version="5")
    assert matfile_version(v73) == (2, 0) and matfile_version(v5) == (1, 0)
    for path in (v73, v5):
        assert read_record_columns(path, ["t", "Fx"], format="mat")["t"].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_the_matlab_v73_file_has_matlab_s_own_layout(tmp_path):
    path = write_record_columns(tmp_path / "run.mat", {"t": np.arange(4.0), "Fx": np.ones(4)}, mat_version="7.3")
    head = path.read_bytes()[:512]
    assert head.startswith(b"MATLAB 7.3 MAT-file, Platform: ")
    assert b"HDF5 schema 1.00 ." in head[:116]
    assert head[116:124] == bytes(8)  # no subsystem data
    assert head[124:128] == b"\x00\x02IM"  # version 0x0200, little-endian
    assert head[128:] == bytes(384)
    with h5py.File(path, "r") as f:
        assert f.userblock_size == 512
        assert set(f) == {"t", "Fx"}
        t = f["t"]
        assert t.shape == (1, 4)  # MATLAB's 4 x 1 column vector, stored transposed
        assert t.dtype == np.float64
        assert t.attrs["MATLAB_class"] == b"double" and t.attrs["MATLAB_class"].dtype == np.dtype("S6")


def test_matlab_files_read_as_matlab_writes_them(tmp_path):
    n = 6
    v5 = tmp_path / "v5.mat"  # row vectors, an integer channel, and a 1 x 1 sample rate beside them
    scipy.io.savemat(v5, {"t": np.arange(n) / 10.0, "Fx": np.arange(n, dtype=np.int16), "fs": 10.0}, oned_as="row")
    assert record_columns(v5) == ("t", "Fx", "fs")
    got = read_record_columns(v5, ["t", "Fx"])
    assert got["t"].tolist() == (np.arange(n) / 10.0).tolist() and got["Fx"].dtype == np.float64
    with pytest.raises(
        ValueError, match=r"^record .*v5\.mat: the columns have different lengths \(t 6, fs 1 samples\)"
    ):
        read_record_columns(v5, ["t", "fs"])
    v73 = tmp_path / "v73.mat"  # a 1 x n row vector is (n, 1) in HDF5; MATLAB compresses by default
    with h5py.File(v73, "w", userblock_size=512) as f:
        f.create_dataset("t", data=np.arange(n, dtype=np.float64).reshape(n, 1), compression="gzip")
        f["t"].attrs["MATLAB_class"] = np.bytes_("double")
        f.create_dataset("Fx", data=np.arange(n, dtype=np.float64).reshape(1, n))
        f["Fx"].attrs["MATLAB_class"] = np.bytes_("double")
        f.create_dataset("note", data=np.frombuffer("abcdef".encode("utf-16-le"), np.uint16).reshape(n, 1))
        f["note"].attrs["MATLAB_class"] = np.bytes_("char")
        f.create_dataset("none", data=np.array([0, 0], np.uint64))
        f["none"].attrs["MATLAB_class"] = np.bytes_("double")
        f["none"].attrs["MATLAB_empty"] = np.uint8(1)
        f.create_group("#refs#")
    with open(v73, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file".ljust(116) + bytes(8) + b"\x00\x02IM")
    assert sorted(record_columns(v73)) == ["Fx", "none", "note", "t"]  # not MATLAB's #refs#
    got = read_record_columns(v73, ["t", "Fx"])
    assert got["t"].tolist() == got["Fx"].tolist() == list(range(n))
    with pytest.raises(ValueError, match=r"^record .*v73\.mat: column 'note' is not numeric \(it holds text\)$"):
        read_record_columns(v73, ["note"])
    with pytest.raises(ValueError, match=r"^record .*v73\.mat: the record holds no samples \(column none is empty\)$"):
        read_record_columns(v73, ["none"])


def test_hdf5_columns_at_the_root_in_one_group_or_by_path(tmp_path):
    one = tmp_path / "one.h5"
    with h5py.File(one, "w") as f:
        f["run/t"] = np.arange(3.0)
        f["run/Fx"] = np.ones(3, np.float32)
    assert sorted(record_columns(one)) == ["Fx", "t"]
    got = read_record_columns(one, ["t", "run/Fx"])
    assert got["t"].tolist() == [0.0, 1.0, 2.0] and got["run/Fx"].tolist() == [1.0, 1.0, 1.0]
    several = tmp_path / "several.h5"
    with h5py.File(several, "w") as f:
        f["a/t"] = np.arange(3.0)
        f["b/t"] = np.arange(3.0) + 1
    assert record_columns(several) == ("a/t", "b/t")
    assert read_record_columns(several, ["b/t"])["b/t"].tolist() == [1.0, 2.0, 3.0]
    nested = write_record_columns(tmp_path / "nested.h5", {"bench/t": [0.0, 1.0], "bench/Fx": [2.0, 3.0]})
    assert read_record_columns(nested, ["Fx"])["Fx"].tolist() == [2.0, 3.0]


def test_netcdf_variables_on_any_one_dimension_read_as_plain_numbers(tmp_path):
    path = tmp_path / "bench.nc"
    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("sample", 3)
        nc.createDimension("k", 2)
        t = nc.createVariable("time", "f8", ("sample",))
        t.units = "seconds since 2024-01-01"  # not decoded to dates
        t[:] = [0.0, 0.5, 1.0]
        nc.createVariable("Fx", "f4", ("sample",), fill_value=-999.0)[:] = np.ma.masked_array([1, 2, 3], [0, 1, 0])
        packed = nc.createVariable("Fy", "i2", ("sample",))
        packed.scale_factor, packed.add_offset = 0.5, 10.0
        packed[:] = [10.0, 11.0, 12.5]
        nc.createVariable("K", "f8", ("k",))[:] = [1.0, 2.0]
        nc.createVariable("M", "f8", ("sample", "k"))[:] = np.ones((3, 2))
        nc.createVariable("label", str, ("sample",))
    assert record_columns(path) == ("time", "Fx", "Fy", "K", "M", "label")
    got = read_record_columns(path, ["time", "Fx", "Fy"])
    assert got["time"].tolist() == [0.0, 0.5, 1.0]
    assert got["Fx"][0] == 1.0 and math.isnan(got["Fx"][1])  # the fill value is a missing sample
    assert got["Fy"].tolist() == [10.0, 11.0, 12.5]
    with pytest.raises(ValueError, match=r"^record .*bench\.nc: the columns are on different dimensions: "):
        read_record_columns(path, ["time", "K"])
    with pytest.raises(ValueError, match=r"column 'M' is not a vector \(dimensions sample 3 x k 2\)"):
        read_record_columns(path, ["M"])
    with pytest.raises(ValueError, match=r"column 'label' is not numeric"):
        read_record_columns(path, ["label"])


CSV = [
    pytest.param("t,Fx,Fy\n0.0,1.5,-2\n0.1,1.75,3e-3\n", id="comma"),
    pytest.param("t;Fx;Fy\n0.0;1.5;-2\n0.1;1.75;3e-3\n", id="semicolon"),
    pytest.param("t;Fx;Fy\n0,0;1,5;-2\n0,1;1,75;3e-3\n", id="semicolon-decimal-comma"),
    pytest.param("t\tFx\tFy\n0.0\t1.5\t-2\n0.1\t1.75\t3e-3\n", id="tab"),
    pytest.param("t Fx Fy\n0.0 1.5 -2\n0.1 1.75 3e-3\n", id="space"),
    pytest.param("    t      Fx     Fy\n  0.0     1.5     -2\n  0.1    1.75   3e-3\n", id="aligned-columns"),
    pytest.param("t, Fx, Fy\n0.0, 1.5, -2\n0.1, 1.75, 3e-3\n", id="comma-space"),
    pytest.param('"t","Fx","Fy"\n0.0,1.5,-2\n0.1,1.75,3e-3\n', id="quoted-header"),
    pytest.param("\ufefft,Fx,Fy\r\n0.0,1.5,-2\r\n0.1,1.75,3e-3\r\n", id="excel-utf8-bom-crlf"),
    pytest.param(
        "# bench 7, Kistler 9253\n#fs = 10 Hz\n\nt,Fx,Fy\n0.0,1.5,-2\n# pause\n\n0.1,1.75,3e-3\n", id="comments"
    ),
    pytest.param("t,Fx,Fy,\n0.0,1.5,-2,\n0.1,1.75,3e-3,\n", id="trailing-delimiter"),
    pytest.param("t,Fx,Fy\n0.0,1.5,-2,\n0.1,1.75,3e-3,\n", id="trailing-delimiter-on-data-only"),
]


@pytest.mark.parametrize("text", CSV)
def test_csv_delimiters_are_sniffed(tmp_path, text):
    path = tmp_path / "run.csv"
    path.write_text(text, encoding="utf-8", newline="")
    assert record_columns(path) == ("t", "Fx", "Fy")
    got = read_record_columns(path, ["t", "Fx", "Fy"])
    assert {name: values.tolist() for name, values in got.items()} == {
        "t": [0.0, 0.1],
        "Fx": [1.5, 1.75],
        "Fy": [-2.0, 3e-3],
    }


def test_a_csv_of_one_column_and_names_with_spaces_or_latin1(tmp_path):
    one = tmp_path / "one.csv"
    one.write_text("Fx [N]\n0.5\n1.25\n", encoding="utf-8")
    assert record_columns(one) == ("Fx [N]",)
    assert read_record_columns(one, ["Fx [N]"])["Fx [N]"].tolist() == [0.5, 1.25]
    latin = tmp_path / "latin.txt"  # a Windows bench's export
    latin.write_bytes("t\tF_x [N] @ 20 °C\n0\t1\n1\t2\n".encode("cp1252"))
    assert record_columns(latin) == ("t", "F_x [N] @ 20 °C")


def test_a_missing_file_or_an_unreadable_one_names_the_record_and_the_format_tried(tmp_path):
    with pytest.raises(ValueError, match=r"^record .*nothere\.csv: no such file$"):
        read_record_columns(tmp_path / "nothere.csv", ["t"])
    with pytest.raises(ValueError, match=r"^record .*: is not a file$"):
        record_columns(tmp_path, format="csv")
    (tmp_path / "empty.nc").write_bytes(b"")
    with pytest.raises(ValueError, match=r"^record .*empty\.nc: the file is empty$"):
        read_record_columns(tmp_path / "empty.nc", ["t"])
    tried = {
        "junk.csv": r"CSV \(format from the suffix \.csv\): a binary file, not text",
        "junk.nc": r"NetCDF \(format from the suffix \.nc\): ",
        "junk.mat": r"a MATLAB v5 \.mat file \(format from the suffix \.mat\): ",
        "junk.h5": r"HDF5 \(format from the suffix \.h5\): ",
        "junk.bin": r"HDF5 \(format 'hdf5'\): ",
    }
    for name, said in tried.items():
        (tmp_path / name).write_bytes(b"\x00\x01 not a record " * 40)
        with pytest.raises(ValueError, match=rf"^record .*{name}: cannot be read as {said}"):
            read_record_columns(tmp_path / name, ["t"], format="hdf5" if name.endswith(".bin") else None)
    with pytest.raises(
        ValueError, match=r"^record run\.xls: the suffix '\.xls' names no record format: give the format"
    ):
        record_format("run.xls")
    with pytest.raises(ValueError, match=r"^format = 'xls' is not valid: must be one of csv, netcdf, mat, hdf5$"):
        record_format("run.csv", "xls")


def test_a_missing_column_is_named_with_the_columns_the_record_holds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run_1500rpm.csv").write_text("t,Fy,Fz\n0,1,2\n1,2,3\n", encoding="utf-8")
    with pytest.raises(ValueError) as raised:
        read_record_columns("run_1500rpm.csv", ["t", "Fx"])
    assert str(raised.value) == "record run_1500rpm.csv: column 'Fx' is missing (it holds: t, Fy, Fz)"
    path = write_record_columns("run.h5", {"t": [0.0, 1.0], "Fy": [1.0, 2.0]})
    with pytest.raises(ValueError) as raised:
        read_record_columns(path, ["Fx", "t", "Mx"])
    assert str(raised.value) == "record run.h5: columns 'Fx', 'Mx' are missing (it holds: t, Fy)"


def test_a_non_numeric_column_is_named(tmp_path):
    csv_path = tmp_path / "bad.csv"
    csv_path.write_text("# bench\nt,Fx\n0,1\n\n1,overload\n2,3\n", encoding="utf-8")
    with pytest.raises(
        ValueError, match=r"^record .*bad\.csv: column 'Fx' is not numeric \(line 5 holds 'overload'\)$"
    ):
        read_record_columns(csv_path, ["t", "Fx"])
    assert read_record_columns(csv_path, ["t"])["t"].tolist() == [0.0, 1.0, 2.0]  # the other columns read
    h5_path = tmp_path / "bad.h5"
    with h5py.File(h5_path, "w") as f:
        f["t"] = np.arange(2.0)
        f["Fx"] = np.array([b"a", b"b"])
        f["Fy"] = np.array([1 + 1j, 2])
    with pytest.raises(ValueError, match=r"^record .*bad\.h5: column 'Fx' is not numeric \(it holds text\)$"):
        read_record_columns(h5_path, ["t", "Fx"])
    with pytest.raises(ValueError, match=r"column 'Fy' is not numeric \(it holds complex numbers\)$"):
        read_record_columns(h5_path, ["Fy"])
    mat_path = tmp_path / "bad.mat"
    scipy.io.savemat(mat_path, {"t": np.arange(2.0), "label": "run 7", "s": {"a": 1.0}})
    with pytest.raises(ValueError, match=r"^record .*bad\.mat: column 'label' is not numeric \(it holds text\)$"):
        read_record_columns(mat_path, ["label"])
    with pytest.raises(ValueError, match=r"column 's' is not numeric \(it holds a structure\)$"):
        read_record_columns(mat_path, ["s"])


def test_columns_of_different_lengths_a_matrix_and_an_empty_record_are_refused(tmp_path):
    path = tmp_path / "run.h5"
    with h5py.File(path, "w") as f:
        f["t"] = np.arange(4.0)
        f["Fx"] = np.arange(3.0)
        f["M"] = np.ones((4, 2))
        f["none"] = np.empty(0)
        f["fs"] = 5000.0
    with pytest.raises(ValueError) as raised:
        read_record_columns(path, ["t", "Fx"])
    assert str(raised.value) == f"record {path}: the columns have different lengths (t 4, Fx 3 samples): must be equal"
    with pytest.raises(ValueError, match=r"column 'M' is not a vector \(shape 4 x 2\): must be one column of samples$"):
        read_record_columns(path, ["M"])
    with pytest.raises(ValueError, match=r"column 'fs' holds a single value, not a column of samples$"):
        read_record_columns(path, ["fs"])
    with pytest.raises(ValueError, match=r"the record holds no samples \(column none is empty\)$"):
        read_record_columns(path, ["none"])
    header_only = tmp_path / "header.csv"
    header_only.write_text("# bench\nt,Fx\n", encoding="utf-8")
    with pytest.raises(
        ValueError, match=r"^record .*header\.csv: the record holds no samples \(columns t, Fx are empty\)$"
    ):
        read_record_columns(header_only, ["t", "Fx"])
    comments = tmp_path / "comments.csv"
    comments.write_text("# bench\n\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"^record .*comments\.csv: the file holds no header row"):
        record_columns(comments)


def test_a_malformed_csv_is_refused(tmp_path):
    cases = {
        "t,Fx,Fx\n0,1,2\n": r"the header names column 'Fx' twice \(columns 2 and 3\)$",
        "t,Fx\n0,1\n1,2,3,4\n": r"cannot be read as CSV \(format from the suffix \.csv\): .*Expected 2 fields in line 3, saw 4",
        "t,Fx,Fy\n0,1\n1,2\n": r"the header has 3 fields but the first data line 2: must match$",
        "t,Fx\n0;1\n1;2\n": r"cannot tell the delimiter of the CSV \(comma, semicolon, tab or space\)",
    }
    for k, (text, said) in enumerate(cases.items()):
        path = tmp_path / f"bad{k}.csv"
        path.write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match=rf"^record .*bad{k}\.csv: {said}"):
            read_record_columns(path, ["t", "Fx"])


def test_the_columns_asked_for_are_checked(tmp_path):
    path = write_record_columns(tmp_path / "run.csv", {"t": [0.0, 1.0]})
    for columns in ("t", [], None, ["t", 3]):
        with pytest.raises(ValueError, match=r"^columns = .* is not valid: must be a non-empty sequence"):
            read_record_columns(path, columns)
    assert list(read_record_columns(path, ["t", "t"])) == ["t"]


def test_what_a_format_cannot_hold_is_refused_before_writing(tmp_path):
    good = [0.0, 1.0]
    cases = [
        ("run.csv", {"F,x": good}, {}, r"column name 'F,x' is not valid in a csv record: must have no comma"),
        ("run.csv", {"#t": good}, {}, r"column name '#t' is not valid in a csv record"),
        ("run.nc", {"a/b": good}, {}, r"column name 'a/b' is not valid in a netcdf record: must have no /"),
        ("run.mat", {"2t": good}, {}, r"column name '2t' is not valid in a mat record: must have a MATLAB variable"),
        ("run.mat", {"F x": good}, {"mat_version": "7.3"}, r"column name 'F x' is not valid in a mat record"),
        ("run.h5", {"a//b": good}, {}, r"column name 'a//b' is not valid in a hdf5 record"),
        ("run.h5", {" t": good}, {}, r"column name ' t' is not valid: must be a non-empty str without surrounding"),
        ("run.h5", {"t": [[0.0, 1.0]]}, {}, r"column 't' has shape \(1, 2\): must be 1-D with at least one sample"),
        ("run.h5", {"t": []}, {}, r"column 't' has shape \(0,\): must be 1-D with at least one sample"),
        ("run.h5", {"t": [1j, 2]}, {}, r"column 't' holds complex128: must be real numbers"),
        (
            "run.h5",
            {"t": good, "Fx": [1.0]},
            {},
            r"columns have different lengths \(t 2, Fx 1 samples\): must be equal",
        ),
        ("run.h5", {}, {}, r"columns is a dict: must be a non-empty mapping"),
        ("run.mat", {"t": good}, {"mat_version": "7"}, r"mat_version = '7' is not valid: must be one of 5, 7\.3$"),
        ("run.xlsx", {"t": good}, {}, r"record .*run\.xlsx: the suffix '\.xlsx' names no record format"),
    ]
    for name, columns, options, said in cases:
        with pytest.raises(ValueError, match=rf"^{said}"):
            write_record_columns(tmp_path / name, columns, **options)
    assert list(tmp_path.iterdir()) == []  # nothing was written


@pytest.mark.parametrize(
    "kind, unit, factor",
    [
        ("time", "s", 1.0),
        ("time", "ms", 1e-3),
        ("force", "N", 1.0),
        ("force", "mN", 1e-3),
        ("force", "kN", 1e3),
        ("moment", "N m", 1.0),
        ("moment", "N mm", 1e-3),
        ("moment", "mN m", 1e-3),
        ("speed", "rpm", 1.0),
        ("speed", "Hz", 60.0),
        ("speed", "rad/s", 60.0 / (2.0 * math.pi)),
    ],
)
def test_unit_scale_of_every_unit(kind, unit, factor):
    assert unit_scale(kind, unit, name="unit") == factor


def test_the_unit_table_holds_exactly_the_units_tested():
    assert {kind: tuple(units) for kind, units in UNITS.items()} == {
        "time": ("s", "ms"),
        "force": ("N", "mN", "kN"),
        "moment": ("N m", "N mm", "mN m"),
        "speed": ("rpm", "Hz", "rad/s"),
    }
    # one revolution a second, three ways
    assert 1.0 * unit_scale("speed", "Hz", name="u") == pytest.approx(
        2 * math.pi * unit_scale("speed", "rad/s", name="u")
    )


def test_an_unknown_unit_or_kind_is_named():
    with pytest.raises(ValueError) as raised:
        unit_scale("moment", "Nm", name="campaign.channels.interface_Mx.unit")
    assert (
        str(raised.value) == "campaign.channels.interface_Mx.unit = 'Nm' is not valid: must be one of N m, N mm, mN m"
    )
    with pytest.raises(
        ValueError, match=r"^kind = 'pressure' is not valid: must be one of time, force, moment, speed$"
    ):
        unit_scale("pressure", "Pa", name="unit")

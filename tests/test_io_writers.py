"""The one registry of output writers (io/_writers.py): a path's suffix or a format's name picks the
writer, each writes what it says it writes, and a new format is one entry."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from matplotlib.figure import Figure

from mwa_kernels import io
from mwa_kernels.io import _writers, read_dataset, read_table, register_writer, write, writer, writer_for


def test_the_suffix_picks_the_writer_case_insensitively():
    assert writer_for("a/b.nc") is writer("netcdf") and writer_for("B.NC4") is writer("netcdf")
    assert writer_for("t.CSV") is writer("csv")
    assert writer_for("f.png") is writer("figure") and writer_for("f.pdf") is writer("figure")
    assert writer_for("x.toml") is None and writer_for(".nc") is None  # a hidden file has no suffix
    assert {w.name for w in io.writers()} >= {"netcdf", "csv", "figure"}


def test_write_writes_each_format_that_reads_back(tmp_path):
    ds = xr.Dataset({"x": ("config", np.arange(3.0), {"units": "m"})}, coords={"config": [0, 1, 2]})
    assert write(ds, tmp_path / "d.nc") == tmp_path / "d.nc"
    np.testing.assert_array_equal(read_dataset(tmp_path / "d.nc").x.values, ds.x.values)
    table = pd.DataFrame({"a": [1.5, np.nan], "b": ["x", ""]})
    write(table, tmp_path / "t.csv")
    pd.testing.assert_frame_equal(read_table(tmp_path / "t.csv"), table)
    fig = Figure()
    fig.subplots().plot([0, 1], [1, 0])
    write(fig, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    write(fig, tmp_path / "figure", format="figure")  # by name, no suffix: matplotlib's default format, PNG
    assert (tmp_path / "figure").read_bytes()[:4] == b"\x89PNG"


def test_write_refuses_what_its_writer_does_not_write(tmp_path):
    with pytest.raises(ValueError, match=r"d\.nc: the netcdf writer writes an xarray\.Dataset, not a DataFrame"):
        write(pd.DataFrame({"a": [1]}), tmp_path / "d.nc")
    with pytest.raises(ValueError, match=r"no output format has the suffix '\.toml': use one of netcdf \(\.nc"):
        write(pd.DataFrame({"a": [1]}), tmp_path / "t.toml")
    with pytest.raises(ValueError, match=r"format = 'nastran' is not an output format: must be one of"):
        write(pd.DataFrame({"a": [1]}), tmp_path / "t.csv", format="nastran")
    with pytest.raises(ValueError, match=r"the basilisk writer writes an export source .*, not a DataFrame"):
        write(pd.DataFrame({"a": [1]}), tmp_path / "t.json", format="basilisk")
    assert not list(tmp_path.iterdir())


def test_the_layers_above_io_register_their_writers_through_the_entry_points():
    # nothing of the export or report layers imported by hand: the registry finds them (pyproject's
    # mwa_kernels.writers entry points), in a fresh interpreter where nothing else could have imported them
    import subprocess
    import sys

    code = (
        "import sys; from mwa_kernels import io; names = [w.name for w in io.writers()]; "
        "print(' '.join(names)); print('mwa_kernels.export' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert set(out[0].split()) >= {"netcdf", "csv", "figure", "basilisk", "s2e", "42", "ross", "html"}
    assert out[1] == "True"


def test_a_table_comment_block_is_written_before_the_header_and_read_back(tmp_path):
    table = pd.DataFrame({"C [kg m]": [2e-6, np.nan], "line": ["Omega", ""]})
    table.attrs["comments"] = ["what: a table", "", "units: kg m"]
    write(table, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text().splitlines()[:4] == [
        "# what: a table",
        "#",
        "# units: kg m",
        "C [kg m],line",
    ]
    back = read_table(tmp_path / "t.csv")
    pd.testing.assert_frame_equal(back, table)
    assert back.attrs["comments"] == table.attrs["comments"]
    table.attrs["comments"] = ["two\nlines"]
    with pytest.raises(ValueError, match="line break"):
        write(table, tmp_path / "u.csv")


def test_a_new_format_is_one_entry(tmp_path, monkeypatch):
    monkeypatch.setattr(_writers, "_WRITERS", dict(_writers._WRITERS))

    def write_lines(table, path: Path) -> Path:
        path.write_text("\n".join(f"{k} {v}" for k, v in zip(table.a, table.b)))
        return path

    register_writer(
        "lines",
        suffixes=(".lines.csv",),
        accepts=("a pandas.DataFrame", lambda obj: isinstance(obj, pd.DataFrame)),
        write=write_lines,
    )
    # the compound suffix before its last part's writer, which keeps the rest of its paths
    assert writer_for("x.lines.csv") is writer("lines") and writer_for("x.csv") is writer("csv")
    write(pd.DataFrame({"a": [1, 2], "b": ["p", "q"]}), tmp_path / "x.lines.csv")
    assert (tmp_path / "x.lines.csv").read_text() == "1 p\n2 q"
    with pytest.raises(ValueError, match=r"writer 'other': suffix '\.nc' is the 'netcdf' writer's already"):
        register_writer("other", suffixes=(".nc",), accepts=("anything", lambda obj: True), write=write_lines)
    with pytest.raises(ValueError, match="writer 'lines' is registered already"):
        register_writer("lines", suffixes=(), accepts=("anything", lambda obj: True), write=write_lines)
    with pytest.raises(ValueError, match="must start with a dot"):
        register_writer("dotless", suffixes=("json",), accepts=("anything", lambda obj: True), write=write_lines)

"""NetCDF export: compressed, atomic, and read back identical."""

import os

import numpy as np
import pytest
import xarray as xr

from mwa_kernels.io import dataset_summary, read_dataset, write_dataset


def _result(n=5):
    rng = np.random.default_rng(1)
    return xr.Dataset(
        {
            "spectrum": (
                ("config", "frequency", "channel"),
                rng.random((n, 64, 2)),
                {"units": "N, N m", "long_name": "x"},
            ),
            "peak_amplitude": (("config", "peak", "channel"), rng.random((n, 3, 2)), {"units": "N, N m"}),
            "peak_resolved": (("config", "peak"), rng.random((n, 3)) > 0.5),
            "peak_unresolved_with": (("config", "peak"), np.array([["", "IF_2", ""]] * n, dtype=object)),
            "status": (("config",), np.array([0, 0, 4, 0, 0], np.int32)),
            "status_message": (
                ("config",),
                np.array(
                    ["converged", "converged", "non-finite value in the solution", "converged", "converged"],
                    dtype=object,
                ),
            ),
        },
        coords={
            "config": np.arange(n),
            "frequency": ("frequency", np.arange(64) * 0.5, {"units": "Hz"}),
            "channel": ["bearing_Fy", "bearing_Mx"],
            "channel_unit": ("channel", ["N", "N m"]),
            "peak": ["Omega", "IF_2", "OF_3"],
            "peak_kind": ("peak", ["rotation", "inner", "outer"]),
            "speed_rpm": ("config", np.linspace(1000, 5000, n), {"units": "rpm"}),
            "formulation": ("config", np.array(["consistent", "paper"] * 2 + ["paper"])),
        },
        attrs={"title": "mwa_kernels study t", "design": "grid", "seed": 3, "study_file": '[study]\nname = "t"\n'},
    )


def test_round_trip_gives_an_identical_dataset(tmp_path):
    ds = _result()
    path = write_dataset(ds, tmp_path / "sub" / "out.nc")
    back = read_dataset(path)
    xr.testing.assert_identical(back, ds)
    assert back.peak_resolved.dtype == bool and back.attrs["study_file"] == ds.attrs["study_file"]
    assert [f for f in os.listdir(path.parent)] == ["out.nc"]  # no temporary left behind


def test_numeric_variables_are_compressed(tmp_path):
    ds = xr.Dataset({"spectrum": (("config", "frequency"), np.zeros((200, 2000)))})
    size = os.path.getsize(write_dataset(ds, tmp_path / "z.nc"))
    assert size < 0.05 * ds.spectrum.nbytes
    with pytest.raises(ValueError, match="compression = 12 is out of range"):
        write_dataset(ds, tmp_path / "z.nc", compression=12)


def test_a_failed_write_leaves_no_partial_file(tmp_path):
    ds = xr.Dataset({"x": ("a", [1.0])}, attrs={"bad": {"nested": 1}})  # attrs netCDF cannot store
    with pytest.raises(Exception):
        write_dataset(ds, tmp_path / "bad.nc")
    assert os.listdir(tmp_path) == []


def test_summary_names_the_inputs_and_failures():
    text = dataset_summary(_result())
    assert "input speed_rpm [rpm]: 1000 .. 5000" in text and "configurations: 5, failed: 1" in text
    assert "1 x non-finite value in the solution" in text and "largest median peaks (bearing_Fy)" in text
    with pytest.raises(FileNotFoundError, match="no such dataset"):
        read_dataset("/nonexistent/x.nc")


def test_text_variables_whose_names_hold_digits_round_trip(tmp_path):
    """xarray reads the last number of a char dimension's name as the text width: record_sha256's must be it."""
    ds = xr.Dataset({"record_sha256": ("config", ["ab" * 32, "cd" * 32]), "unit2_label": ("config", ["x", "yy"])})
    path = write_dataset(ds, tmp_path / "digits.nc")  # warnings are errors: a naming mismatch fails here
    back = read_dataset(path)
    assert list(back.record_sha256.values) == ["ab" * 32, "cd" * 32]
    assert list(back.unit2_label.values) == ["x", "yy"]

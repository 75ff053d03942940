"""A study end to end: design -> batched runs in chunks -> spectra and peaks -> labelled Dataset ->
NetCDF, through the library and the command line."""

import numpy as np
import pytest
import xarray as xr
from conftest import study_toml

from mwa_kernels.cli import main
from mwa_kernels.io import read_dataset, write_dataset
from mwa_kernels.study import parse_study, run_study

STUDY = """
[study]
name = "small"
wheel = "paper"
chunk_size = {chunk}
[simulation]
t_end = 0.25
settle = 0.05
[spectrum]
max_frequency = 600.0
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = [3000.0, 5000.0]
[[design.input]]
name = "inner_amplitude"
path = "waviness.inner_radial.amplitude"
values = [1e-7, 2e-7]
"""


@pytest.fixture(scope="module")
def result():
    return run_study(parse_study(STUDY.format(chunk=3)))


def test_the_dataset_is_labelled_by_its_inputs(result):
    ds = result
    assert ds.sizes["config"] == 4 and list(ds.status.values) == [0] * 4
    assert list(ds.speed_rpm.values) == [3000.0, 3000.0, 5000.0, 5000.0]
    assert ds.inner_amplitude.attrs["units"] == "m" and ds.speed_rpm.attrs["units"] == "rpm"
    assert ds.spectrum.dims == ("config", "frequency", "channel") and ds.frequency.attrs["units"] == "Hz"
    assert ds.peak_amplitude.dims == ("config", "peak", "channel")
    one = ds.sel(config=(ds.speed_rpm == 5000.0) & (ds.inner_amplitude == 2e-7))  # selection by input
    assert one.sizes["config"] == 1
    # the paper case's strongest Y-force line (IF_4 near the forward rocking mode) grows with the inner waviness
    if4 = ds.peak_amplitude.sel(peak="IF_4", channel="bearing_Fy").where(ds.speed_rpm == 5000.0, drop=True)
    assert float(if4[1] / if4[0]) > 1.5
    # the found frequency is the catalogue's line within a fraction of a bin
    found = ds.peak_frequency.sel(peak="IF_4", channel="bearing_Fy").values[2:]
    assert np.all(np.abs(found - ds.line_frequency.sel(peak="IF_4").values[2:]) < 0.5 * ds.spectrum.attrs["bin_hz"])
    for key in ("package_version", "git_commit", "study_file", "seed", "formulation", "design"):
        assert key in ds.attrs
    assert "waviness.inner_radial.amplitude" in ds.attrs["study_file"]


def test_the_result_does_not_depend_on_the_chunking(result):
    other = run_study(parse_study(STUDY.format(chunk=1)))
    for name in ("spectrum", "peak_amplitude", "peak_frequency", "rms"):
        np.testing.assert_array_equal(other[name].values, result[name].values)


def test_netcdf_round_trip_is_identical(result, tmp_path):
    back = read_dataset(write_dataset(result, tmp_path / "small.nc"))
    xr.testing.assert_identical(back, result)


def test_the_command_line_runs_summarises_and_plots_a_study(tmp_path, capsys, write_study):
    study = write_study(STUDY.format(chunk=4), "small.toml")
    out = tmp_path / "small.nc"
    assert main(["run", str(study), "-o", str(out), "--no-progress"]) == 0
    assert "wrote" in capsys.readouterr().out and out.is_file()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "input speed_rpm [rpm]: 3000 .. 5000" in text and "failed: 0" in text
    for kind, extra in (
        ("spectrum", []),
        ("waterfall", []),
        ("effect", ["--by", "inner_amplitude"]),
        ("map", ["--x", "speed_rpm", "--y", "inner_amplitude", "--peak", "IF_4"]),
    ):
        fig = tmp_path / f"{kind}.png"
        assert main(["plot", str(out), "--kind", kind, "-o", str(fig), *extra]) == 0
        assert fig.stat().st_size > 10_000
    capsys.readouterr()
    assert main(["plot", str(out), "--kind", "map", "--x", "speed_rpm"]) == 2
    assert "--kind map needs --y" in capsys.readouterr().err
    assert main(["plot", str(out), "--kind", "campbell"]) == 2
    assert "does not fit this dataset" in capsys.readouterr().err
    study.write_text(STUDY.format(chunk=4).replace("t_end = 0.25", "t_end = -1.0"))
    assert main(["run", str(study), "-o", str(out)]) == 2
    assert "simulation.t_end = -1 is out of range" in capsys.readouterr().err


def test_a_campbell_study(tmp_path, capsys, write_study):
    study = write_study(study_toml("campbell_study"), "c.toml")
    out = tmp_path / "c.nc"
    assert main(["run", str(study), "-o", str(out), "--no-progress"]) == 0
    ds = read_dataset(out)
    assert ds.frequency_hz.dims == ("speed", "mode") and ds.sizes["mode"] == 5
    assert 35 < float(ds.frequency_hz.sel(speed=2).min()) < 45  # the backward rocking mode at 5000 rpm
    assert main(["plot", str(out), "--kind", "campbell", "-o", str(tmp_path / "c.png")]) == 0
    capsys.readouterr()
    assert main(["run", str(study), "--n", "5"]) == 2
    assert "only random, sobol and morris designs take a sample size" in capsys.readouterr().err

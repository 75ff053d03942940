"""The exports' common part (mwa_kernels.export): what a source gathers from a run-up, a disturbance dataset
or a parameter file, the ``csv`` format read back as pandas and MATLAB read it, and ``mwa export``'s
arguments. Each tool's format has its own test file (tests/test_export_<format>.py)."""

import numpy as np
import pandas as pd
import pytest
from test_disturbance import EXPECTED

from mwa_kernels import Parameters
from mwa_kernels._cli_export import FORMAT_NAMES
from mwa_kernels.export import FORMATS, MARK, export
from mwa_kernels.export import export_source as make_source
from mwa_kernels.io import read_dataset, write_dataset


@pytest.fixture(scope="module")
def runup_file(export_runup, tmp_path_factory):
    return write_dataset(export_runup, tmp_path_factory.mktemp("export") / "runup.nc")


def test_a_runup_source_holds_its_wheel_model_speeds_and_provenance(export_source, export_runup):
    source = export_source
    assert source.params == Parameters.paper().with_values("operation", speed_rpm=500.0)  # the study's first config
    table = source.model.table()
    for (family, line), c in EXPECTED.items():
        fitted = table[(table.family == family) & (table.line == line)].C.item()
        assert fitted == pytest.approx(c, rel=0.01), (family, line)
    np.testing.assert_array_equal(source.speeds_rpm, np.unique(export_runup.speed_rpm.values))
    p = source.provenance
    assert p["wheel"] == "study runup_disturbance (wheel paper)" and p["speeds"] == "40 speeds, 500 to 5000 rpm"
    assert p["model_version"] == "mwa_kernels 0.0.test" and p["git_commit"] == export_runup.attrs["git_commit"]
    assert p["exported_by"].startswith("mwa_kernels ") and len(p["parameters_sha256"]) == 64
    # the one line amplified across a resonance (x4 at 2400-2800 rpm) is flagged, and only it
    assert list(source.resonance_flags()) == [("radial_force", "Omega+IF_2")]
    assert [k for k, _ in source.header()].count("warning") == 2


def test_a_disturbance_dataset_gives_the_same_source_as_its_runup(export_source, runup_file, tmp_path):
    runup_source = export_source
    from mwa_kernels.disturbance import fit_disturbance_model

    model_file = write_dataset(fit_disturbance_model(read_dataset(runup_file)).dataset, tmp_path / "d.nc")
    source = make_source(model_file)
    pd.testing.assert_frame_equal(source.model.table(), runup_source.model.table())
    assert source.params == runup_source.params  # the run-up's study file travels with its model
    assert source.provenance["study_name"] == "runup_disturbance" and source.provenance["result"] == str(model_file)


def test_a_parameter_file_with_speeds_is_a_source_for_the_bearing_formats(tmp_path):
    from mwa_kernels import dump_parameters

    path = tmp_path / "wheel.toml"
    dump_parameters(Parameters.paper(), path)
    source = make_source(path, speeds_rpm=[3000.0, 1000.0, 3000.0])
    assert source.model is None and source.params == Parameters.paper()
    np.testing.assert_array_equal(source.speeds_rpm, [1000.0, 3000.0])
    with pytest.raises(ValueError, match="--to csv writes the harmonic disturbance model: give a run-up result"):
        source.need_model("csv")
    with pytest.raises(ValueError, match=r"parameter file: give the speeds"):
        make_source(path)
    with pytest.raises(ValueError, match="is a parameter file already: drop --config"):
        make_source(path, speeds_rpm=[1000.0], config=path)


def test_bad_sources_are_refused_before_anything_is_written(export_runup):
    import xarray as xr

    with pytest.raises(ValueError, match="its speeds are its own"):
        make_source(export_runup, speeds_rpm=[1000.0])
    with pytest.raises(ValueError, match="neither a run-up result"):
        make_source(xr.Dataset({"x": ("t", [1.0])}))
    two = xr.concat([export_runup, export_runup.assign_coords(config=export_runup.config + 40)], "config")
    two = two.assign_coords(static_imbalance=("config", np.repeat([5e-6, 1e-5], 40), {"units": "kg m"}))
    with pytest.raises(ValueError, match=r"holds 2 wheels: name the one to export \(--wheel 0 \.\. 1\)"):
        make_source(two)
    with pytest.raises(ValueError, match=r"--wheel = 2 is out of range"):
        make_source(two, wheel=2)
    second = make_source(two, wheel=1)
    assert second.model.n_wheels == 1 and "wheel 1 of 2" in second.provenance["wheel"]
    with pytest.raises(ValueError, match=r"speeds_rpm = \[-1\.\] is not valid: must be finite speeds >= 0 rpm"):
        type(second)(None, None, np.array([-1.0]), {})
    with pytest.raises(
        ValueError, match=r"^speeds_rpm = \[ 0\., +1\., +2\., \.\.\., 98\., 99\., nan\] is not valid"
    ):  # one line
        type(second)(None, None, np.r_[np.arange(100.0), np.nan], {})


def test_the_csv_table_reads_back_with_its_units_as_pandas_and_matlab_read_it(export_source, tmp_path):
    (path,) = export(export_source, "csv", tmp_path / "lines.csv")
    text = path.read_text()
    assert MARK in text.splitlines()[0]
    # pandas as a user would read it, and MATLAB's readtable(f, "CommentStyle", "#") skips the same lines
    table = pd.read_csv(path, comment="#")
    assert list(table.columns)[3:6] == ["h [1]", "C_force [kg m]", "C_moment [kg m^2]"]
    model = export_source.model.table()
    assert len(table) == len(model)
    for row, expect in zip(table.itertuples(index=False), model.itertuples(index=False)):
        force, moment = row[4], row[5]
        assert (row.family, row.line, row[3]) == (expect.family, expect.line, expect.h)
        c = moment if expect.family == "radial_moment" else force
        assert c == expect.C and np.isnan(force if expect.family == "radial_moment" else moment)
    flagged = table[table.fitted_across_resonance]
    assert list(zip(flagged.family, flagged.line)) == [("radial_force", "Omega+IF_2")]
    comments = [line for line in text.splitlines() if line.startswith("#")]
    assert any("A_i = C_i Omega^2" in c and "rad/s" in c for c in comments)
    assert "# wheel: study runup_disturbance (wheel paper)" in comments
    assert any(c.startswith("# warning: radial_force Omega+IF_2 (h = 2.2): amplified") for c in comments)
    for name in table.columns:  # every column explained
        assert any(c.startswith(f"#   {name}: ") for c in comments), name


def test_the_formats_of_the_command_are_the_export_layers(tmp_path):
    assert FORMAT_NAMES == tuple(FORMATS)
    from mwa_kernels import io

    for name in FORMATS:  # every format is an entry of the one writer registry
        assert io.writer(name).accepts(make_source(Parameters.paper(), speeds_rpm=[1000.0]))


def test_mwa_export_writes_the_file_and_warns_of_the_resonance(runup_file, tmp_path, mwa):
    code, out, err = mwa("export", str(runup_file), "--to", "csv", "-o", str(tmp_path / "t.csv"))
    assert code == 0, err
    assert (
        "warning: 1 of the 8 fitted lines' C_i were fitted across a resonance, where A = C_i Omega^2 misleads: "
        "radial_force Omega+IF_2 (the file lists each" in err
    )
    assert f"wrote {tmp_path / 't.csv'}" in err
    assert len(pd.read_csv(tmp_path / "t.csv", comment="#")) == 8


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--to", "csv", "-o", "RUNUP"], "an input of this command: name another file"),
        (["--to", "csv", "-o", "x.csv", "--speeds", "1000"], "a result's speeds are its own"),
        (["--to", "nastran", "-o", "x.csv"], "invalid choice: 'nastran'"),
        (["--to", "csv", "-o", "x.csv", "--wheel", "3"], r"--wheel = 3 is out of range: must be 0 \.\. 0"),
    ],
)
def test_mwa_export_bad_input_is_one_line_and_exit_2(runup_file, tmp_path, mwa, extra, message):
    import re

    extra = [str(runup_file) if x == "RUNUP" else (str(tmp_path / x) if x.endswith(".csv") else x) for x in extra]
    code, out, err = mwa("export", str(runup_file), *extra)
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(message, err), err
    assert not (tmp_path / "x.csv").exists()


def test_mwa_export_of_a_parameter_file_needs_speeds_and_a_bearing_format(tmp_path, mwa):
    from mwa_kernels import dump_parameters

    path = tmp_path / "wheel.toml"
    dump_parameters(Parameters.paper(), path)
    code, _, err = mwa("export", str(path), "--to", "ross", "-o", str(tmp_path / "b.toml"))
    assert code == 2 and "give the speeds to export it at (--speeds A:B:N)" in err
    code, _, err = mwa("export", str(path), "--to", "csv", "--speeds", "1000", "-o", str(tmp_path / "b.csv"))
    assert code == 2 and "--to csv writes the harmonic disturbance model" in err

"""CF-1.8 files (io/_cf.py): what `mwa run`, `mwa simulate -o` and `mwa disturbance` write passes the
CF checker (cfchecker, on Debian's libudunits2) with no error, carries the standard attributes, and
reads back to the dataset that was written (mixed-unit variables merged, booleans and text restored)."""

import json
import os

import netCDF4
import numpy as np
import pytest
import xarray as xr
from conftest import study_toml

from mwa_kernels import Status
from mwa_kernels.cli import main
from mwa_kernels.io import append_dataset, append_file, read_dataset, write_dataset
from mwa_kernels.io._cf import CONVENTIONS, RECORD, REFERENCES
from mwa_kernels.study import parse_study, run_study

# the small study's three speeds (a run-up for mwa disturbance), one invalid preload per speed (a status
# message longer than "converged" in the parts), the time series and the PSD kept: every kind of variable a
# study writes
STUDY = study_toml(
    "small_grid_study",
    {
        "study.name": "cf",
        "simulation.keep_time_series": True,
        "spectrum.psd": True,
        "design.input": [
            {"path": "operation.speed_rpm", "values": [3000.0, 4000.0, 5000.0]},
            {"path": "operation.preload", "values": [82.8, -5.0]},
        ],
    },
)


def _checker():
    try:
        from cfchecker.cfchecks import CFChecker, CFVersion
    except (ImportError, OSError) as exc:  # OSError: cfunits finds no libudunits2
        reason = (
            f"the CF checker cannot run here ({type(exc).__name__}: {exc}): it needs cfchecker (the test "
            "extra) and Debian's libudunits2-0 (.ci/run installs both)"
        )
        if os.environ.get("CI"):  # CI installs it: a missing checker there is a failure, not a skip
            pytest.fail(reason)
        pytest.skip(reason)
    return CFChecker, CFVersion


@pytest.fixture(scope="module")
def cf_messages(tmp_path_factory):
    """``cf_messages(path)``: {category: ["variable: message", ...]} of the CF checker on ``path``."""
    checker_class, version = _checker()
    # the checker reads the standard-name, area-type and region tables from cfconventions.org unless
    # given files; the package's files use none of them, so empty tables keep the check offline
    folder = tmp_path_factory.mktemp("cf_tables")
    tables = {}
    for key, root, date in (
        ("cfStandardNamesXML", "standard_name_table", "last_modified"),
        ("cfAreaTypesXML", "area_type_table", "date"),
        ("cfRegionNamesXML", "standardized_region_list", "date"),
    ):
        path = folder / f"{root}.xml"
        path.write_text(
            f'<?xml version="1.0"?>\n<{root}><version_number>0</version_number><{date}>-</{date}></{root}>\n'
        )
        tables[key] = str(path)

    def check(path):
        checker = checker_class(silent=True, version=version((1, 8)), **tables)
        results = checker.checker(str(path))
        out = {}
        for category in ("FATAL", "ERROR", "WARN", "INFO"):
            out[category] = [f"(global): {m}" for m in results["global"][category]]
            out[category] += [f"{v}: {m}" for v, r in results["variables"].items() for m in r[category]]
        return out

    return check


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """{kind: path} of a study (`mwa run`), `mwa simulate -o`, `mwa disturbance` and a campbell study."""
    folder = tmp_path_factory.mktemp("cf")
    study = folder / "cf.toml"
    study.write_text(STUDY)
    out = {"study": folder / "cf.nc", "simulate": folder / "sim.nc", "campbell": folder / "c.nc"}
    assert main(["run", str(study), "-o", str(out["study"]), "--no-progress", "--skip-invalid"]) == 3
    assert main(["disturbance", str(out["study"]), "-o", str(folder / "d.csv"), "--dataset", str(folder / "d.nc")]) == 0
    out["disturbance"] = folder / "d.nc"
    simulate = ["simulate", "--paper", "--speed", "3000,5000", "--t-end", "0.02", "--settle", "0.005", "--psd"]
    assert main([*simulate, "-o", str(out["simulate"])]) == 0
    campbell = folder / "c.toml"
    campbell.write_text(study_toml("campbell_study"))
    assert main(["run", str(campbell), "-o", str(out["campbell"]), "--no-progress"]) == 0
    return out


@pytest.mark.parametrize("kind", ["study", "simulate", "disturbance", "campbell"])
def test_the_files_pass_the_cf_checker_and_carry_the_standard_attributes(outputs, cf_messages, kind, capsys):
    messages = cf_messages(outputs[kind])
    assert not messages["FATAL"] + messages["ERROR"], messages
    with capsys.disabled():  # warnings are allowed: say them
        for line in messages["WARN"]:
            print(f"\nCF warning ({kind}): {line}")
    with netCDF4.Dataset(outputs[kind]) as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        assert attrs["Conventions"] == CONVENTIONS and attrs["references"].startswith(REFERENCES)
        assert attrs["source"].startswith("mwa_kernels ") and attrs["title"]
        command = {"study": "mwa run", "simulate": "mwa simulate", "disturbance": "mwa disturbance"}
        assert command.get(kind, "mwa run") in attrs["history"] and attrs["history"][:2] == "20"
        for name, var in nc.variables.items():
            assert "long_name" in var.ncattrs(), name
            assert var.dtype != np.dtype(bool) and not isinstance(var.datatype, netCDF4.VLType), name
            if "units" in var.ncattrs():
                assert "see" not in var.units and "," not in var.units, (name, var.units)


#: ACDD-1.3's highly recommended global attributes, and the recommended ones that apply to a model's output
#: (not the geospatial and time-coverage ones, which a wheel's vibration has not)
ACDD_HIGHLY_RECOMMENDED = ("title", "summary", "keywords", "Conventions")
ACDD_RECOMMENDED = ("history", "source", "processing_level", "license", "date_created", "references")


@pytest.mark.parametrize("kind", ["study", "simulate", "disturbance", "campbell"])
def test_the_files_carry_the_acdd_discovery_attributes(outputs, kind):
    with netCDF4.Dataset(outputs[kind]) as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    assert "ACDD-1.3" in [c.strip() for c in attrs["Conventions"].split(",")]
    for key in ACDD_HIGHLY_RECOMMENDED + ACDD_RECOMMENDED + ("product_version",):
        assert isinstance(attrs.get(key), str) and attrs[key].strip(), key
    assert attrs["summary"] != attrs["title"] and len(attrs["summary"]) > len(attrs["title"])  # a sentence of its own
    assert "reaction wheel" in attrs["keywords"] and attrs["license"]
    import datetime

    datetime.datetime.fromisoformat(attrs["date_created"].replace("Z", "+00:00"))  # ISO 8601
    assert "creator_name" not in attrs  # none configured here: none invented


def test_the_creator_is_stated_where_configured_and_reading_back_drops_what_the_writer_added(tmp_path, monkeypatch):
    monkeypatch.setenv("MWA_CREATOR_NAME", "A. Engineer")
    monkeypatch.setenv("MWA_CREATOR_INSTITUTION", "Wheel Lab")
    monkeypatch.setenv("MWA_LICENSE", "CC-BY-4.0")
    ds = xr.Dataset({"x": ("config", np.arange(2.0), {"units": "m"})}, attrs={"title": "t", "summary": "own words"})
    path = write_dataset(ds, tmp_path / "x.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc.creator_name == "A. Engineer" and nc.institution == "Wheel Lab" == nc.creator_institution
        assert nc.license == "CC-BY-4.0" and nc.summary == "own words"  # the dataset's own summary kept
    assert read_dataset(path).attrs == ds.attrs


def test_a_study_file_splits_the_mixed_variables_by_unit(outputs):
    with netCDF4.Dataset(outputs["study"]) as nc:
        v = nc.variables
        for name in ("spectrum", "peak_amplitude", "peak_floor", "rms", "psd", "cumulative_rms", "channels"):
            assert name not in v
            assert "force_channel" in v[f"{name}_force"].dimensions and "channel" not in v[f"{name}_force"].dimensions
            assert "moment_channel" in v[f"{name}_moment"].dimensions
            assert v[f"{name}_force"].part_of_variable == name == v[f"{name}_moment"].part_of_variable
        assert v["peak_amplitude_force"].units == "N" and v["peak_amplitude_moment"].units == "N m"
        assert v["psd_force"].units == "N2 Hz-1" and v["psd_moment"].units == "N2 m2 Hz-1"
        assert "channel" not in v and v["channel_label"].label_of_dimension == "channel"
        # text is a char array (netCDF4 joins it by its _Encoding)
        assert v["channel_label"].dtype == np.dtype("S1") and len(v["channel_label"][:]) == 10
        assert all("_F" in c for c in v["force_channel_label"][:]) and all(
            "_M" in c for c in v["moment_channel_label"][:]
        )
        assert v["peak_found"].dtype == np.int8 and v["peak_found"].flag_meanings == "false true"
        assert list(v["peak_found"].flag_values) == [0, 1]
        for name in ("ball_failures", "balls_lost_contact", "status"):
            assert v[name].units == "1"
        for name in ("channel_label", "status_message", "config", "speed_rpm", "preload", "formulation"):
            assert v[name].long_name, name
        status = v["status"]
        assert list(status.flag_values) == sorted(Status)
        for code in Status:  # the description covers every code
            assert f"{int(code)} {code.flag_name}: {code.message}" in status.comment
        messages = list(v["status_message"][:])  # longer in a later part than in the first
        assert messages[0] == "converged" and messages[-1].startswith(
            "invalid configuration, skipped: operation.preload"
        )


def test_a_study_file_reads_back_as_the_study_in_memory(outputs, without_created):
    back = read_dataset(outputs["study"])
    for name in ("spectrum", "peak_amplitude", "rms", "psd", "cumulative_rms", "channels"):
        assert back[name].dims[-1] == "channel" and "units" not in back[name].attrs
    assert back.peak_amplitude.attrs["units_by_channel"] == "channel_unit"
    assert back.psd.attrs["units_by_channel"] == "psd_unit" and back.peak_found.dtype == bool
    assert "history" not in back.attrs and RECORD not in back.attrs  # what the writer added is undone
    from mwa_kernels.study import prepare_design

    spec = parse_study(STUDY)
    memory = run_study(spec, design=prepare_design(spec, skip_invalid=True))
    xr.testing.assert_identical(without_created(back), without_created(memory))
    # and a file written from what was read reads back the same
    again = read_dataset(write_dataset(back, outputs["study"].with_name("again.nc")))
    xr.testing.assert_identical(again, back)


def test_a_simulate_file_reads_back_with_its_booleans_and_units(outputs):
    back = read_dataset(outputs["simulate"])
    assert back.channels.attrs["units_by_channel"] == "channel_unit" and back.contact_lost.dtype == bool
    assert back.q_static.attrs["units_by_dof"] == "dof_unit" and list(back.dof_unit.values[:4]) == ["m"] * 3 + ["rad"]
    with netCDF4.Dataset(outputs["simulate"]) as nc:
        assert nc.variables["q_static_length"].units == "m" and nc.variables["q_static_angle"].units == "rad"
        assert nc.variables["channels_moment"].units == "N m"


def _mixed(n=3, messages=("converged", "converged", "non-finite value in the solution")):
    rng = np.random.default_rng(4)
    return xr.Dataset(
        {
            "peak_amplitude": (
                ("config", "peak", "channel"),
                rng.random((n, 2, 3)),
                {"units_by_channel": "channel_unit", "long_name": "line amplitude"},
            ),
            "q": (("config", "dof"), rng.random((n, 3)), {"units_by_dof": "dof_unit"}),
            "peak_found": (("config", "peak"), rng.random((n, 2)) > 0.5, {"units": "1"}),
            "status_message": ("config", np.array(messages[:n], dtype=object)),
            "note": (("config", "peak"), np.array([["", "µm ±"]] * n, dtype=object)),
        },
        coords={
            "config": np.arange(n),
            "peak": ["Omega", "IF_2"],
            "channel": ["bearing_Fx", "bearing_Mx", "interface_Fy"],
            "channel_unit": ("channel", ["N", "N m", "N"]),
            "dof": ["u", "theta_u", "w"],
            "dof_unit": ("dof", ["m", "rad", "m"]),
        },
        # a one-element list attribute reads back as a number from netCDF: restored as the list
        attrs={"title": "t", "history": "2020-01-01 someone made it", "speeds_rpm": [3000.0]},
    )


def test_a_round_trip_of_mixed_units_booleans_and_text_is_identical(tmp_path):
    ds = _mixed()
    path = write_dataset(ds, tmp_path / "m.nc", history="a test")
    xr.testing.assert_identical(read_dataset(path), ds)
    with netCDF4.Dataset(path) as nc:
        v = nc.variables
        assert list(v["force_channel"][:]) == [0, 2] and list(v["moment_channel"][:]) == [1]
        assert v["q_length"].units == "m" and v["q_angle"].units == "rad"
        history = nc.getncattr("history").splitlines()
        assert history[0] == "2020-01-01 someone made it" and history[1].endswith("a test (mwa_kernels 0.1.0)")
        assert json.loads(nc.getncattr(RECORD))[""]["history"] == "2020-01-01 someone made it"


def test_appended_parts_keep_text_longer_than_the_first_parts(tmp_path):
    first = _mixed(2).isel(config=slice(0, 2))
    second = _mixed(3).isel(config=slice(2, 3))
    whole = xr.concat([first, second], "config")
    path = tmp_path / "parts.nc"
    with pytest.raises(ValueError, match="string_widths"):  # the first part's width is too short
        write_dataset(first, path, unlimited="config")
        append_dataset(second, path, "config")
    widths = {"status_message": len("non-finite value in the solution"), "note": 8}
    write_dataset(first, path, unlimited="config", string_widths=widths)
    append_dataset(second, path, "config")
    xr.testing.assert_identical(read_dataset(path), whole)


def test_a_file_appended_as_stored_reads_back_as_the_appended_dataset(tmp_path):
    """append_file copies the stored (encoded) variables of a file: booleans, split units, text padded to
    the file's width, NaN; the appended file has chunks of many configurations, not one each."""
    first = _mixed(2).isel(config=slice(0, 2))
    second = _mixed(3, messages=("é, non-ASCII", "ok", "a much longer message, non-finite")).isel(config=[1, 2])
    second = second.assign_coords(config=[2, 3]).copy(deep=True)
    second.peak_amplitude.values[0, 1, :] = np.nan  # as stored, fill values and all
    source = write_dataset(second, tmp_path / "second.nc", compression=1)
    path = tmp_path / "whole.nc"
    with pytest.raises(ValueError, match="string_widths"):  # the first part's width is too short
        write_dataset(first, path, unlimited="config")
        append_file(source, path, "config")
    widths = {"status_message": len("a much longer message, non-finite"), "note": 8}
    write_dataset(first, path, unlimited="config", string_widths=widths)
    append_file(source, path, "config")
    xr.testing.assert_identical(read_dataset(path), xr.concat([first, second], "config"))
    with netCDF4.Dataset(path) as nc:
        assert nc.variables["status_message"].chunking()[0] > 1


def test_the_writer_refuses_a_file_layout_it_would_garble(tmp_path):
    raw = xr.Dataset({"x": ("a", [1.0])}, attrs={RECORD: "{}"})  # a file opened without read_dataset
    with pytest.raises(ValueError, match="read_dataset"):
        write_dataset(raw, tmp_path / "raw.nc")
    bad = xr.Dataset({"x": ("channel", [1.0], {"units_by_channel": "nowhere"})}, coords={"channel": ["a"]})
    with pytest.raises(ValueError, match="must name a coordinate along 'channel'"):
        write_dataset(bad, tmp_path / "bad.nc")


def _utf8_one_by_one(values) -> np.ndarray:
    """The encoding as it was written before it was vectorised (one str.encode per value): the reference."""
    values = np.asarray(values)
    raw = [v.encode("utf-8") for v in values.ravel().tolist()]
    return np.array(raw, dtype=f"S{max(1, max(map(len, raw), default=1))}").reshape(values.shape)


def _sparse_text(names, shape=(40, 19), fraction=0.05, seed=0) -> np.ndarray:
    """A (config, peak)-like object array of text: mostly empty, ``fraction`` of it ``names``."""
    rng = np.random.default_rng(seed)
    out = np.full(shape, "", dtype=object)
    chosen = rng.random(shape) < fraction
    out[chosen] = [names[i] for i in rng.integers(0, len(names), chosen.sum())]
    return out


@pytest.mark.parametrize(
    "values",
    [
        _sparse_text(["bearing_Fx_2x", "interface_Fz", "cage_1x"]),  # a study's peak_*_with: mostly empty
        np.full((30, 7), "", dtype=object),  # all empty: width 1
        _sparse_text(["é", "ω_mode_3", "日本語", "𝄞 clef", "plain"], fraction=0.3),  # 2, 3 and 4 byte characters
        _sparse_text(["ascii", "ü"], fraction=1.0),  # none empty
        np.array(["a\x00", "\x00", "b\x00c", "", "cd\x00\x00"], dtype=object),  # NULs kept, trailing ones too
        np.array(["converged", "non-finite: ∞", "a\x00"]),  # numpy str (its trailing NULs are not the value's)
        np.array([], dtype=object).reshape(0, 3),
        np.array("ü", dtype=object),  # 0-d
    ],
    ids=["sparse", "empty", "non-ascii", "dense", "nul-object", "numpy-str", "size-0", "0-d"],
)
def test_text_is_encoded_as_one_encode_per_value_would(values):
    from mwa_kernels.io._cf import _utf8, string_widths

    expected = _utf8_one_by_one(values)
    got = _utf8(values)
    assert got.dtype == expected.dtype and got.shape == expected.shape
    assert got.tobytes() == expected.tobytes()  # the bytes the file gets, padding and all
    ds = xr.Dataset({"text": (tuple(f"d{i}" for i in range(values.ndim)), values)})
    assert string_widths(ds) == {"text": expected.dtype.itemsize}


def test_text_that_is_not_utf8_or_not_text_is_refused_as_before():
    from mwa_kernels.io._cf import _utf8, string_widths

    with pytest.raises(UnicodeEncodeError):  # a lone surrogate has no UTF-8
        _utf8(np.array(["ok", "\ud800"], dtype=object))
    # None, NaN or bytes among the values: not text, so no width (as before: the writer does not encode them)
    for odd in (None, np.nan, b"bytes"):
        ds = xr.Dataset({"text": ("x", np.array(["a", odd, ""], dtype=object)), "name": ("x", ["a", "bé", ""])})
        assert string_widths(ds) == {"name": 3}

    class Name(str):
        pass

    text = np.array([Name("ab"), np.str_("é"), ""], dtype=object)  # str subclasses are text
    assert string_widths(xr.Dataset({"text": ("x", text)})) == {"text": 2}


def test_a_file_holds_the_text_bytes_of_one_encode_per_value(tmp_path):
    values = _sparse_text(["bearing_Fx_2x", "é ω 日本 𝄞", "x\x00y"], fraction=0.2)
    ds = xr.Dataset({"with": (("config", "peak"), values)}, coords={"config": np.arange(values.shape[0])})
    path = write_dataset(ds, tmp_path / "text.nc", compression=1, string_widths={"with": 20})
    expected = _utf8_one_by_one(values).astype("S20")
    with netCDF4.Dataset(path) as nc:
        var = nc.variables["with"]
        var.set_auto_chartostring(False)
        chars = var[:]
        assert var.dimensions == ("config", "peak", "with_strlen") and chars.shape[-1] == 20
    assert np.ascontiguousarray(chars).tobytes() == expected.tobytes()
    xr.testing.assert_identical(read_dataset(path), ds)

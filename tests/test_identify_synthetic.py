"""Synthetic campaigns (identify/_synthetic.py): make_campaign writes a campaign that read_campaign reads, with
the errors asked for (noise, offsets, speed error, units, formats, no time column), records whose 1x line is
the truth's imbalance response, the same campaign from the same seed; its arguments checked before any work;
the shipped example (datasets/campaign_example/) reads and holds its truth.

The campaigns are tiny (2 speeds, 1.2 s at 1 kHz, 0.3 s settled) and their wheel has no waviness, so that the
start state (the static equilibrium plus the steady imbalance response) is settled already and the records'
1x line is exactly the linear imbalance response."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import mwa_kernels as mk
from mwa_kernels.identify._campaign import read_campaign
from mwa_kernels.identify._synthetic import (
    CAMPAIGN_FILE,
    DEFAULT_SPEED_ERROR,
    MIN_SETTLE_S,
    TRUTH_FILE,
    TRUTH_RECORDS_FILE,
    WHEEL_FILE,
    example_wheels,
    make_campaign,
    settling_time,
)
from mwa_kernels.io import read_table
from mwa_kernels.io._records import read_record_columns, record_columns
from mwa_kernels.spectra import fit_lines
from mwa_kernels.steady import first_order_gains, wheel_first_order_lines
from mwa_kernels.system import INTERFACE_CHANNELS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "datasets" / "campaign_example"
SPEEDS = (1500.0, 2400.0)
TINY = dict(duration_s=1.2, sample_rate_hz=1000.0, settle_s=0.3, seed=7)


@pytest.fixture(scope="module")
def wheels():
    """(truth, drawing): the example's built wheel without its waviness, and its drawing."""
    truth, drawing = example_wheels()
    return truth.replace(waviness=mk.Waviness()), drawing


@pytest.fixture(scope="module")
def clean(tmp_path_factory, wheels):
    """A campaign without noise, offsets or rounding, in SI units: the simulated loads as they are."""
    folder = tmp_path_factory.mktemp("clean")
    make_campaign(
        folder, *wheels, SPEEDS, noise=0.0, zero_offset=0.0, significant_digits=None, units={"moment": "N m"}, **TINY
    )
    return folder


@pytest.fixture(scope="module")
def real(tmp_path_factory, wheels):
    """The same campaign (same seed: same true speeds and starts) with the default errors, as CSV and NetCDF."""
    folder = tmp_path_factory.mktemp("real")
    make_campaign(folder, *wheels, SPEEDS, formats=["csv", "netcdf"], **TINY)
    return folder


def _records(folder):
    campaign = read_campaign(folder / CAMPAIGN_FILE)
    return campaign, read_table(folder / TRUTH_RECORDS_FILE)


def test_campaign_reads_back_with_its_wheel_and_truth(real, wheels):
    truth, drawing = wheels
    campaign, table = _records(real)
    assert campaign.channels == INTERFACE_CHANNELS
    assert [r.speed_rpm for r in campaign.records] == list(SPEEDS)
    assert [r.path.suffix for r in campaign.records] == [".csv", ".nc"]
    assert all(r.time_s.size == 1200 and r.sample_rate_hz == pytest.approx(1000.0, rel=1e-12) for r in campaign.records)
    assert campaign.wheel_path == real / WHEEL_FILE and campaign.params == drawing
    assert mk.load_parameters(real / TRUTH_FILE) == truth
    assert list(table.record) == [r.name for r in campaign.records]
    text = tomllib.loads((real / CAMPAIGN_FILE).read_text())
    assert text["campaign"]["channels"]["interface_Mx"] == {"column": "Mx", "unit": "N mm"}
    assert "format" not in text["campaign"]  # a mix: each record's suffix says its format


def test_noise_offsets_and_units_as_asked(clean, real):
    ideal, _ = _records(clean)
    measured, table = _records(real)
    for k, (a, b) in enumerate(zip(ideal.records, measured.records)):
        assert np.array_equal(a.time_s, b.time_s)
        for c in INTERFACE_CHANNELS:
            x = a.channels[c]
            error = b.channels[c] - x  # read back in SI: the N mm of the moments undone
            sigma, offset = table[f"noise_{c}"][k], table[f"zero_offset_{c}"][k]
            assert sigma == pytest.approx(0.01 * np.std(x), rel=1e-12)
            assert 0.025 * np.std(x) <= abs(offset) <= 0.05 * np.std(x)
            assert np.mean(error) == pytest.approx(offset, abs=4 * sigma / np.sqrt(x.size))
            assert np.std(error) == pytest.approx(sigma, rel=0.1)  # 1200 samples: 2 % standard error
    mx = read_record_columns(real / measured.records[0].name, ["Mx"])["Mx"]
    assert np.allclose(mx * 1e-3, measured.records[0].channels["interface_Mx"], rtol=1e-12)
    weight = np.mean(ideal.records[0].channels["interface_Fz"])
    assert weight == pytest.approx(-80.44, abs=0.01)  # the weight on the platform: the Fz offset a test sees


def test_records_run_at_the_true_speed_off_the_stated_one(clean):
    campaign, table = _records(clean)
    error = table.speed_rpm_true / table.speed_rpm_stated - 1
    assert np.all((np.abs(error) >= DEFAULT_SPEED_ERROR / 2) & (np.abs(error) <= DEFAULT_SPEED_ERROR))
    for record, true, stated in zip(campaign.records, table.speed_rpm_true, table.speed_rpm_stated):
        x = xr.DataArray(record.channels["interface_Fx"], dims="time", coords={"time": record.time_s})
        halves = [x.isel(time=slice(0, 600)), x.isel(time=slice(600, None))]

        def phase_drift(rpm, halves=halves):
            f = xr.DataArray([rpm / 60.0], dims="peak", coords={"peak": ["Omega"]})
            first, second = (float(fit_lines(h, f).line_phase.squeeze()) for h in halves)
            return abs(np.angle(np.exp(1j * (second - first))))

        assert phase_drift(true) < 1e-6  # the 1x line keeps its phase at the true speed: it runs there
        assert phase_drift(stated) > 0.05


def test_1x_line_is_the_truths_imbalance_response(clean, wheels):
    truth, _ = wheels
    campaign, table = _records(clean)
    true = table.speed_rpm_true.values
    gains = first_order_gains(
        truth, true, surfaces=("outer_radial",), orders=[1], channels=list(INTERFACE_CHANNELS), lines=["Omega"]
    )
    expected = np.abs(wheel_first_order_lines(truth, gains).sel(peak="Omega").values)  # (speed, channel)
    for k, record in enumerate(campaign.records):
        signal = xr.DataArray(
            np.stack([record.channels[c] for c in INTERFACE_CHANNELS], -1),
            dims=("time", "channel"),
            coords={"time": record.time_s},
        )
        f = xr.DataArray([true[k] / 60.0], dims="peak", coords={"peak": ["Omega"]})
        amplitude = fit_lines(signal, f).line_amplitude.squeeze("peak").values
        assert np.allclose(amplitude, expected[k], rtol=1e-6)


def test_formats_units_channels_and_no_time_column(tmp_path, clean, wheels):
    make_campaign(
        tmp_path,
        *wheels,
        SPEEDS,
        formats=("mat", "hdf5"),
        mat_version="7.3",
        time_column=False,
        units={"force": "mN", "moment": "N m"},
        channels=("interface_My", "interface_Fx"),
        noise=0.0,
        zero_offset=0.0,
        significant_digits=None,
        **TINY,
    )
    data = tomllib.loads((tmp_path / CAMPAIGN_FILE).read_text())["campaign"]
    assert data["sample_rate_hz"] == 1000.0 and "time" not in data["channels"]
    campaign, _ = _records(tmp_path)
    ideal, _ = _records(clean)
    assert campaign.channels == ("interface_Fx", "interface_My")
    assert set(record_columns(campaign.records[1].path)) == {"Fx", "My"}
    assert campaign.records[0].path.read_bytes()[:10] == b"MATLAB 7.3"
    for a, b in zip(ideal.records, campaign.records):
        assert np.allclose(a.channels["interface_Fx"], b.channels["interface_Fx"], rtol=1e-12)
        assert np.array_equal(a.channels["interface_My"], b.channels["interface_My"])


def test_same_seed_same_campaign(tmp_path, wheels, real):
    make_campaign(tmp_path / "again", *wheels, SPEEDS, formats=["csv", "netcdf"], **TINY)
    make_campaign(tmp_path / "other", *wheels, SPEEDS[:1], **{**TINY, "seed": 8})
    same = [
        read_record_columns(p, ["Fx", "Mx"])
        for p in (real / "run_01_1500rpm.csv", tmp_path / "again" / "run_01_1500rpm.csv")
    ]
    assert all(np.array_equal(same[0][c], same[1][c]) for c in ("Fx", "Mx"))
    assert read_table(real / TRUTH_RECORDS_FILE).equals(read_table(tmp_path / "again" / TRUTH_RECORDS_FILE))
    other = read_record_columns(tmp_path / "other" / "run_01_1500rpm.csv", ["Fx"])["Fx"]
    assert not np.allclose(other, same[0]["Fx"], atol=0.01)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"speeds_rpm": [1500.0, -10.0]}, "speeds_rpm[1] = -10 rpm is out of range"),
        ({"duration_s": 0.5}, "duration_s = 0.5 s is out of range: a record needs at least 1 s"),
        ({"sample_rate_hz": 3000.0}, "sample_rate_hz = 3000.0 Hz must divide 1/dt"),
        ({"sample_rate_hz": 50.0, "duration_s": 2.0}, "sample_rate_hz = 50 Hz is out of range: the 1x line"),
        ({"noise": 2.0}, "noise = 2 is out of range: must be in [0, 1]"),
        ({"speed_error": 0.1}, "speed_error = 0.1 is out of range: must be in [0, 0.05]"),
        ({"formats": ["csv", "xls"]}, "formats[1] = 'xls' is not valid: must be one of csv, netcdf, mat, hdf5"),
        ({"units": {"moment": "kN m"}}, "units['moment'] = 'kN m' is not valid: must be one of N m, N mm, mN m"),
        ({"units": {"length": "m"}}, "units (a kind) = 'length' is not valid"),
        ({"channels": ["interface_Fz", "bearing_Fx"]}, "channels[1] = 'bearing_Fx' is not valid"),
        ({"truth": "wheel.toml"}, "truth is a str: must be mwa_kernels.Parameters"),
        ({"seed": -1}, "seed = -1 is not valid"),
        ({"significant_digits": 2}, "significant_digits = 2 is out of range: must be an integer in [3, 17]"),
        ({"inner_solves": "exact"}, "inner_solves = 'exact' is not valid: must be one of one-step, converged"),
    ],
)
def test_bad_arguments_are_refused_before_any_work(tmp_path, change, message):
    truth, drawing = example_wheels()
    args = {"truth": truth, "drawing": drawing, "speeds_rpm": [1500.0], **TINY, **change}
    with pytest.raises(mk.InputError) as info:
        make_campaign(tmp_path / "c", **args)
    assert message in str(info.value)
    assert not (tmp_path / "c").exists()


def test_an_existing_campaign_is_kept_unless_overwrite(real, wheels):
    with pytest.raises(mk.InputError, match="holds a campaign already"):
        make_campaign(real, *wheels, SPEEDS, **TINY)


def test_example_wheels_differ_from_the_drawing_in_waviness_imbalance_and_preload():
    built, drawing = example_wheels()
    assert drawing == mk.Parameters()
    assert built.operation.preload == pytest.approx(1.15 * drawing.operation.preload)
    assert built.wheel.static_imbalance == pytest.approx(1.5 * drawing.wheel.static_imbalance)
    assert built.wheel.dynamic_imbalance == pytest.approx(0.7 * drawing.wheel.dynamic_imbalance)
    for surface in ("inner_radial", "outer_radial"):
        harmonics = getattr(built.waviness, surface)
        assert len(harmonics) == 3 and all(0.05e-6 <= h.amplitude <= 0.3e-6 for h in harmonics)
    assert built.smooth_key()[:3] == drawing.smooth_key()[:3]  # same bearing, material, lubricant


def test_settling_time_is_four_decay_times_of_the_backward_whirl():
    p = mk.Parameters()
    # the flywheel's backward tilt whirl decays with 1 / |Re lambda| = 0.459 s at 1500 rpm, 0.967 s at 4800
    assert settling_time(p, [1500.0]) == pytest.approx(4 * 0.459, rel=2e-3)
    assert settling_time(p, [1500.0, 4800.0]) == pytest.approx(4 * 0.967, rel=2e-3)
    assert settling_time(p.with_values("wheel", damping_coefficient=2e-4), [1500.0]) == MIN_SETTLE_S


def test_shipped_example_reads_and_holds_its_truth():
    campaign = read_campaign(EXAMPLE / CAMPAIGN_FILE)
    built, drawing = example_wheels()
    assert campaign.params == drawing
    assert mk.load_parameters(EXAMPLE / TRUTH_FILE) == built
    assert {r.path.suffix for r in campaign.records} == {".csv", ".nc", ".mat", ".h5"}
    table = read_table(EXAMPLE / TRUTH_RECORDS_FILE)
    assert list(table.record) == [r.name for r in campaign.records]
    assert sum(p.stat().st_size for p in EXAMPLE.iterdir()) < 5e6
    assert "truth" in (EXAMPLE / "README.md").read_text()


def test_inner_solves_reach_the_integrator(tmp_path, wheels):
    """``inner_solves = "converged"`` runs the integrator with its ball and film solves to tolerance: the same
    campaign (seed, noise) as the one-step default, its samples a little different (the one-step solves'
    error, well under the 1 % noise)."""
    speeds = SPEEDS[:1]
    one = make_campaign(tmp_path / "one", *wheels, speeds, **{**TINY, "noise": 0.0, "zero_offset": 0.0})
    exact = make_campaign(
        tmp_path / "exact", *wheels, speeds, inner_solves="converged", **{**TINY, "noise": 0.0, "zero_offset": 0.0}
    )
    name = "run_01_1500rpm.csv"
    a = read_record_columns(one.parent / name, ["Fz"])["Fz"]
    b = read_record_columns(exact.parent / name, ["Fz"])["Fz"]
    vibration = np.std(a)
    assert not np.array_equal(a, b)
    assert np.max(np.abs(a - b)) < 1e-2 * vibration

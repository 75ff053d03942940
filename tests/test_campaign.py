"""The campaign file (identify/_campaign.py, docs/campaign.md): its keys checked with key paths, its records
read in every format with paths relative to the file, converted to SI, and every bad record refused with
an error naming the record and the problem."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from mwa_kernels._config_io import dump_parameters
from mwa_kernels._errors import InputError
from mwa_kernels._params import Parameters
from mwa_kernels.identify._campaign import (
    CAMPAIGN_KEYS,
    CHANNEL_ENTRY_KEYS,
    CHANNEL_KEYS,
    RECORD_KEYS,
    TOP_KEYS,
    read_campaign,
)
from mwa_kernels.io._records import write_record_columns
from mwa_kernels.system import INTERFACE_CHANNELS

ROOT = Path(__file__).resolve().parents[1]
FS = 1000.0  # [Hz]
SPEED = 3000.0  # [rpm]: 1.2 s is 60 revolutions
#: model channel -> (column, unit) of the records the tests write (the moments in N mm, as benches give them)
CHANNELS = {
    "time": ("t", "s"),
    "interface_Fx": ("Fx", "N"),
    "interface_Fy": ("Fy", "N"),
    "interface_Fz": ("Fz", "N"),
    "interface_Mx": ("Mx", "N mm"),
    "interface_My": ("My", "N mm"),
    "speed": ("tacho", "rpm"),
}


def loads(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Interface loads in SI [N, N m] (a 1x line and noise; no two samples equal) and a tachometer [rpm]."""
    rng = np.random.default_rng(seed)
    phase = 2 * np.pi * SPEED / 60.0 * np.arange(n) / FS
    out = {
        name: a * np.cos(phase + k) + 0.05 * a * rng.standard_normal(n)
        for k, (name, a) in enumerate(zip(INTERFACE_CHANNELS, (0.3, 0.4, 0.1, 0.02, 0.03)))
    }
    out["speed"] = SPEED + 0.5 * rng.standard_normal(n)
    return out


def columns(si: dict[str, np.ndarray], t: np.ndarray | None, units: dict[str, str] | None = None) -> dict:
    """The record's columns: ``si`` in the units of CHANNELS (or ``units``), under CHANNELS' column names."""
    scale = {"s": 1.0, "ms": 1e3, "N": 1.0, "mN": 1e3, "kN": 1e-3, "N m": 1.0, "N mm": 1e3, "mN m": 1e3}
    scale |= {"rpm": 1.0, "Hz": 1 / 60.0, "rad/s": 2 * np.pi / 60.0}
    units = {name: unit for name, (_, unit) in CHANNELS.items()} | (units or {})
    out = {CHANNELS[name][0]: x * scale[units[name]] for name, x in si.items()}
    if t is not None:
        out["t"] = t * scale[units["time"]]
    return out


def write(folder: Path, name: str, n: int = 1200, t0: float = 0.0, seed: int = 0, **kwargs) -> dict:
    """A record of ``n`` samples at FS written to folder/name (write_record_columns ``kwargs``); its SI loads."""
    si = loads(n, seed)
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    write_record_columns(path, columns(si, t0 + np.arange(n) / FS), **kwargs)
    return si


def toml(value) -> str:
    return json.dumps(value) if isinstance(value, str) else repr(value)


def campaign_file(folder: Path, records, *, campaign=None, channels=None, name="campaign.toml", extra="") -> Path:
    """A campaign file in ``folder``: ``records`` as (path, speed_rpm[, {key: value}]) and the CHANNELS."""
    lines = ["[campaign]", 'name = "test campaign"', *(f"{k} = {toml(v)}" for k, v in (campaign or {}).items())]
    lines.append("[campaign.channels]")
    for ch, (column, unit) in (CHANNELS if channels is None else channels).items():
        lines.append(f"{ch} = {{ column = {toml(column)}, unit = {toml(unit)} }}")
    for path, speed, *more in records:
        lines += ["[[record]]", f"path = {toml(path)}", f"speed_rpm = {toml(speed)}"]
        lines += [f"{k} = {toml(v)}" for k, v in (more[0] if more else {}).items()]
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n" + extra, encoding="utf-8")
    return path


def refused(path: Path, *parts: str) -> str:
    """The message of read_campaign(path)'s InputError, after checking that it contains every part."""
    with pytest.raises(InputError) as info:
        read_campaign(path)
    message = str(info.value)
    for part in parts:
        assert part in message, (part, message)
    return message


def assert_loads(record, si, rtol=1e-12):
    for name in INTERFACE_CHANNELS:
        np.testing.assert_allclose(record.channels[name], si[name], rtol=rtol, atol=0)
    np.testing.assert_allclose(record.tacho_rpm, si["speed"], rtol=rtol, atol=0)


# --- valid campaigns ---------------------------------------------------------------------------------------


FORMATS = [
    ("run.csv", {}),
    ("run.nc", {}),
    ("run_v5.mat", {"mat_version": "5"}),
    ("run_v73.mat", {"mat_version": "7.3"}),
    ("run.h5", {}),
]


def test_a_campaign_reads_a_record_in_each_format(tmp_path):
    si = [write(tmp_path / "data", name, seed=k, **kw) for k, (name, kw) in enumerate(FORMATS)]
    path = campaign_file(tmp_path, [(f"data/{name}", SPEED + k) for k, (name, _) in enumerate(FORMATS)])
    campaign = read_campaign(path)
    assert campaign.name == "test campaign"
    assert campaign.path == path and campaign.text == path.read_text()
    assert campaign.channels == INTERFACE_CHANNELS
    assert [r.name for r in campaign.records] == [f"data/{name}" for name, _ in FORMATS]
    for k, (record, expected) in enumerate(zip(campaign.records, si)):
        assert record.path == tmp_path / "data" / FORMATS[k][0]
        assert record.speed_rpm == SPEED + k
        assert record.sample_rate_hz == pytest.approx(FS, rel=1e-12)
        np.testing.assert_allclose(record.time_s, np.arange(1200) / FS, rtol=0, atol=1e-12)
        assert record.duration_s == pytest.approx(1.2)
        assert record.sha256 == hashlib.sha256(record.path.read_bytes()).hexdigest()
        assert_loads(record, expected)
        assert not record.time_s.flags.writeable and not record.channels["interface_Fx"].flags.writeable


def test_the_format_key_overrides_the_suffix_per_campaign_and_per_record(tmp_path):
    si_csv = write(tmp_path, "run_a.log", format="csv")
    si_h5 = write(tmp_path, "run_b.bin", seed=1, format="hdf5")
    records = [("run_a.log", SPEED), ("run_b.bin", SPEED, {"format": "hdf5"})]
    campaign = read_campaign(campaign_file(tmp_path, records, campaign={"format": "csv"}))
    assert_loads(campaign.records[0], si_csv)
    assert_loads(campaign.records[1], si_h5)


def test_paths_are_relative_to_the_campaign_file_not_the_current_folder(tmp_path, monkeypatch):
    si = write(tmp_path / "bench" / "records", "run.csv")
    dump_parameters(Parameters().with_values("operation", preload=95.0), tmp_path / "wheels" / "wheel.toml")
    campaign_file(
        tmp_path / "bench",
        [("records/run.csv", SPEED)],
        campaign={"wheel": "../wheels/wheel.toml"},
        name="campaign.toml",
    )
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    campaign = read_campaign("../bench/campaign.toml")
    assert campaign.path == tmp_path / "bench" / "campaign.toml"
    assert campaign.records[0].path == tmp_path / "bench" / "records" / "run.csv"
    assert campaign.wheel_path == tmp_path / "wheels" / "wheel.toml"
    assert campaign.params.operation.preload == 95.0
    assert_loads(campaign.records[0], si)


def test_the_default_wheel_with_the_campaigns_reference_height(tmp_path):
    write(tmp_path, "run.csv")
    campaign = read_campaign(campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"reference_height": 0.125}))
    assert campaign.wheel_path is None
    assert campaign.reference_height_m == 0.125
    assert campaign.params == Parameters().with_values("wheel", interface_reference_height=0.125)
    plain = read_campaign(campaign_file(tmp_path, [("run.csv", SPEED)], name="plain.toml"))
    assert plain.params == Parameters() and plain.reference_height_m == 0.0


def test_a_wheel_file_with_the_campaigns_reference_height(tmp_path):
    write(tmp_path, "run.csv")
    wheel = Parameters().with_values("wheel", static_imbalance=2e-6, interface_reference_height=0.04)
    dump_parameters(wheel, tmp_path / "wheel.toml")
    given = read_campaign(
        campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"wheel": "wheel.toml", "reference_height": -0.02})
    )
    assert given.wheel_path == tmp_path / "wheel.toml"
    assert given.params == wheel.with_values("wheel", interface_reference_height=-0.02)
    assert given.reference_height_m == -0.02
    # without reference_height the wheel file's own stands
    kept = read_campaign(campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"wheel": "wheel.toml"}, name="k.toml"))
    assert kept.params == wheel and kept.reference_height_m == 0.04


@pytest.mark.parametrize(
    "units",
    [
        {"interface_Fx": "mN", "interface_Fy": "kN", "interface_Mx": "N mm", "interface_My": "mN m"},
        {"interface_Fz": "mN", "interface_Mx": "N m", "interface_My": "N mm", "time": "ms", "speed": "Hz"},
        {"speed": "rad/s", "interface_Mx": "mN m"},
    ],
    ids=["mN-kN-Nmm-mNm", "ms-Hz", "rad/s"],
)
def test_units_are_converted_to_si(tmp_path, units):
    si = loads(1500)
    t = 7.25 + np.arange(1500) / FS
    write_record_columns(tmp_path / "run.csv", columns(si, t, units))
    channels = {name: (column, units.get(name, unit)) for name, (column, unit) in CHANNELS.items()}
    record = read_campaign(campaign_file(tmp_path, [("run.csv", SPEED)], channels=channels)).records[0]
    assert_loads(record, si)
    assert record.sample_rate_hz == pytest.approx(FS, rel=1e-9)
    # the record starts where the bench's clock started it
    np.testing.assert_allclose(record.time_s, t, rtol=0, atol=1e-9)


def test_a_sample_rate_in_place_of_a_time_column_and_a_subset_of_channels(tmp_path):
    si = loads(2000)
    write_record_columns(tmp_path / "run.nc", {"Fy": si["interface_Fy"], "Mx": si["interface_Mx"] * 1e3})
    channels = {"interface_Mx": ("Mx", "N mm"), "interface_Fy": ("Fy", "N")}
    campaign = read_campaign(
        campaign_file(tmp_path, [("run.nc", SPEED)], channels=channels, campaign={"sample_rate_hz": 2000.0})
    )
    record = campaign.records[0]
    assert campaign.channels == ("interface_Fy", "interface_Mx")  # INTERFACE_CHANNELS order
    assert set(record.channels) == {"interface_Fy", "interface_Mx"} and record.tacho_rpm is None
    assert record.sample_rate_hz == 2000.0 and record.duration_s == 1.0
    np.testing.assert_array_equal(record.time_s, np.arange(2000) / 2000.0)
    np.testing.assert_allclose(record.channels["interface_Mx"], si["interface_Mx"], rtol=1e-12)


# --- bad records: each error names the record and the problem ----------------------------------------------


def one_record(tmp_path, cols, speed=SPEED, channels=None, campaign=None):
    write_record_columns(tmp_path / "run.csv", cols)
    return campaign_file(tmp_path, [("run.csv", speed)], channels=channels, campaign=campaign)


def good_columns(n=1200):
    return columns(loads(n), np.arange(n) / FS)


def test_a_missing_column(tmp_path):
    cols = good_columns()
    del cols["My"]
    refused(one_record(tmp_path, cols), "record[0] (run.csv): ", "My")


def test_a_missing_file(tmp_path):
    path = campaign_file(tmp_path, [("nothere.csv", SPEED)])
    refused(path, "record[0] (nothere.csv): no such file", str(tmp_path / "nothere.csv"))


def test_an_unknown_suffix_without_a_format(tmp_path):
    write(tmp_path, "run.bin", format="csv")
    refused(campaign_file(tmp_path, [("run.bin", SPEED)]), "record[0] (run.bin): ", "run.bin")


def test_an_unknown_unit(tmp_path):
    channels = CHANNELS | {"interface_Mx": ("Mx", "Nmm")}
    refused(one_record(tmp_path, good_columns(), channels=channels), "campaign.channels.interface_Mx.unit", "Nmm")


def test_no_time_column_and_no_sample_rate(tmp_path):
    channels = {k: v for k, v in CHANNELS.items() if k != "time"}
    refused(one_record(tmp_path, good_columns(), channels=channels), "campaign.channels.time", "sample_rate_hz")


def test_a_time_column_and_a_sample_rate(tmp_path):
    path = one_record(tmp_path, good_columns(), campaign={"sample_rate_hz": FS})
    refused(path, "campaign.channels.time", "campaign.sample_rate_hz", "not both")


def test_a_record_shorter_than_a_second(tmp_path):
    refused(one_record(tmp_path, good_columns(500)), "record[0] (run.csv): is 0.5 s long", "at least 1 s")


def test_a_record_of_too_few_revolutions(tmp_path):
    # 1.5 s at 600 rpm: 15 revolutions, 2 s needed
    path = one_record(tmp_path, good_columns(1500), speed=600.0)
    refused(path, "record[0] (run.csv): is 1.5 s long", "15 revolutions at the stated 600 rpm", "2 s at this speed")


def test_a_time_column_that_goes_back(tmp_path):
    cols = good_columns()
    cols["t"][[300, 301]] = cols["t"][[301, 300]]
    refused(
        one_record(tmp_path, cols), "record[0] (run.csv): time does not increase at index 301", "time[300] = 0.301 s"
    )


def test_an_uneven_time_column(tmp_path):
    cols = good_columns()
    cols["t"][600:] += 1.0 / FS  # a dropped sample: every later time a step late
    message = refused(one_record(tmp_path, cols), "record[0] (run.csv): time is not uniform", "off the uniform grid")
    assert "of a step off" in message and "dropped or doubled sample" in message, message


def test_a_rounded_time_column_is_taken(tmp_path):
    cols = good_columns()
    cols["t"] = np.round(cols["t"] + 0.3 / FS, 5)  # written with 5 decimals: each time off by up to 0.5 % of a step
    record = read_campaign(one_record(tmp_path, cols)).records[0]
    assert record.sample_rate_hz == pytest.approx(FS, rel=1e-6)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_nan_or_infinite_sample(tmp_path, bad):
    cols = good_columns()
    cols["Fy"][[37, 90]] = bad
    path = one_record(tmp_path, cols)
    refused(path, "record[0] (run.csv): channel interface_Fy (column 'Fy') has 2 NaN or infinite samples", "index 37")


def test_a_channel_flat_topped_for_a_run_of_samples(tmp_path):
    cols = good_columns()
    cols["Fz"][100:104] = cols["Fz"].max() + 1.0
    path = one_record(tmp_path, cols)
    refused(path, "record[0] (run.csv): channel interface_Fz (column 'Fz') is clipped", "maximum", "4 of them in a row")


def test_a_channel_at_its_minimum_too_often(tmp_path):
    cols = good_columns(5000)  # 0.1 %: 5 samples; here 5, none beside another
    cols["My"][[10, 500, 1500, 2500, 4000]] = cols["My"].min() - 1.0
    path = one_record(tmp_path, cols)
    refused(
        path,
        "record[0] (run.csv): channel interface_My (column 'My') is clipped",
        "5 samples at its minimum",
        "1 of them in a row",
    )


def test_a_few_samples_sharing_a_peak_are_not_a_clip(tmp_path):
    cols = good_columns()  # 1200 samples: 3 at the maximum, 2 of them in a row (a quantised signal's peak)
    cols["Fx"][[10, 11, 700]] = cols["Fx"].max() + 0.5
    assert read_campaign(one_record(tmp_path, cols)).records[0].channels["interface_Fx"][10] == cols["Fx"][10]


def test_a_constant_channel(tmp_path):
    cols = good_columns()
    cols["Mx"][:] = 0.0
    refused(one_record(tmp_path, cols), "record[0] (run.csv): channel interface_Mx (column 'Mx') is constant")


@pytest.mark.parametrize("speed, text", [(0.0, "0 rpm"), (-100.0, "-100 rpm"), (2e5, "200000 rpm")])
def test_a_stated_speed_out_of_range(tmp_path, speed, text):
    path = one_record(tmp_path, good_columns(), speed=speed)
    refused(path, f"record[0] (run.csv): speed_rpm = {text} is out of range: must be in (0, 100000] rpm")


def test_a_speed_above_the_nyquist_frequency(tmp_path):
    path = one_record(tmp_path, good_columns(), speed=40000.0)
    refused(path, "record[0] (run.csv): the 1x line", "Nyquist frequency 500 Hz")


def test_the_error_names_the_record_at_fault(tmp_path):
    write(tmp_path, "good.csv")
    write(tmp_path, "short.csv", n=400)
    path = campaign_file(tmp_path, [("good.csv", SPEED), ("short.csv", SPEED)])
    message = refused(path, "record[1] (short.csv): is 0.4 s long")
    assert message.startswith(f"{path}: ")


def test_the_same_file_twice(tmp_path):
    write(tmp_path, "run.csv")
    refused(
        campaign_file(tmp_path, [("run.csv", SPEED), ("./run.csv", 2 * SPEED)]),
        "record[1] (./run.csv): the same file as record[0] (run.csv)",
    )


def test_two_channels_on_one_column(tmp_path):
    channels = CHANNELS | {"interface_Fy": ("Fx", "N")}
    refused(
        one_record(tmp_path, good_columns(), channels=channels),
        "campaign.channels.interface_Fy.column = 'Fx'",
        "interface_Fx",
    )


def test_no_interface_channel(tmp_path):
    channels = {"time": ("t", "s"), "speed": ("tacho", "rpm")}
    refused(one_record(tmp_path, good_columns(), channels=channels), "campaign.channels: gives no interface channel")


def test_no_record(tmp_path):
    path = campaign_file(tmp_path, [])
    refused(path, "record: is required: a campaign needs its records")
    path.write_text("record = []\n" + path.read_text())
    refused(path, "record = [] is not valid: a campaign needs its records")


def test_a_missing_or_bad_wheel_file(tmp_path):
    write(tmp_path, "run.csv")
    refused(
        campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"wheel": "nowheel.toml"}),
        "campaign.wheel = 'nowheel.toml': no such file",
    )
    (tmp_path / "bad.toml").write_text("[wheel]\nflywheel_mas = 5.0\n")
    path = campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"wheel": "bad.toml"}, name="b.toml")
    refused(path, "campaign.wheel: ", "bad.toml", "wheel.flywheel_mas")


def test_a_reference_height_out_of_range(tmp_path):
    write(tmp_path, "run.csv")
    path = campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"reference_height": 25.0})
    refused(path, "campaign.reference_height = 25 m is out of range: must be in [-1, 1] m")


def test_a_bad_value(tmp_path):
    write(tmp_path, "run.csv")
    refused(
        campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"format": "xls"}),
        "campaign.format = 'xls' is not valid",
    )
    path = campaign_file(tmp_path, [("run.csv", SPEED)], campaign={"sample_rate_hz": -5.0}, name="r.toml")
    refused(path, "campaign.sample_rate_hz = -5 is out of range")
    path = campaign_file(tmp_path, [("run.csv", "3000")], name="s.toml")
    refused(path, "record[0] (run.csv): speed_rpm = '3000' has the wrong type str")
    path = campaign_file(tmp_path, [("run.csv", SPEED, {"format": "xlsx"})], name="f.toml")
    refused(path, "record[0] (run.csv): format = 'xlsx' is not valid: must be one of csv, netcdf, mat, hdf5")


def test_invalid_toml(tmp_path):
    (tmp_path / "c.toml").write_text("[campaign\n")
    refused(tmp_path / "c.toml", "not valid TOML")


@pytest.mark.parametrize(
    "extra, where, valid",
    [
        ("[extra]\nx = 1\n", "extra: unknown key", TOP_KEYS),
        ("", "campaign.nmae: unknown key, did you mean 'campaign.name'?", CAMPAIGN_KEYS),
        ("", "campaign.channels.interface_Mz: unknown key", CHANNEL_KEYS),
        (
            "",
            "campaign.channels.interface_Fx.units: unknown key, did you mean 'campaign.channels.interface_Fx.unit'?",
            CHANNEL_ENTRY_KEYS,
        ),
        ("", "record[0].speed: unknown key", RECORD_KEYS),
    ],
    ids=["top", "campaign", "channels", "channel", "record"],
)
def test_an_unknown_key_names_its_key_path_and_the_valid_keys(tmp_path, extra, where, valid):
    write(tmp_path, "run.csv")
    text = campaign_file(tmp_path, [("run.csv", SPEED)], extra=extra).read_text()
    if "nmae" in where:
        text = text.replace('name = "test campaign"', 'name = "test campaign"\nnmae = "x"')
    if "interface_Mz" in where:
        text = text.replace(
            "[campaign.channels]", '[campaign.channels]\ninterface_Mz = { column = "Mz", unit = "N m" }'
        )
    if "units" in where:
        text = text.replace(
            'interface_Fx = { column = "Fx", unit = "N" }', 'interface_Fx = { column = "Fx", units = "N" }'
        )
    if "speed:" in where:
        text = text.replace("speed_rpm = 3000.0", "speed_rpm = 3000.0\nspeed = 3000.0")
    (tmp_path / "campaign.toml").write_text(text)
    refused(tmp_path / "campaign.toml", where, f"(valid: {', '.join(valid)})")


def test_the_key_reference_names_every_key():
    text = (ROOT / "docs" / "campaign.md").read_text(encoding="utf-8")
    keys = [*CAMPAIGN_KEYS, *CHANNEL_KEYS, *CHANNEL_ENTRY_KEYS, *RECORD_KEYS]
    missing = [key for key in keys if f"`{key}`" not in text]
    assert not missing, missing

"""The campaign file (docs/campaign.md): a TOML file naming the wheel as designed, the channels of the
interface loads measured on a force platform, and one time record per steady speed; every path is
relative to the campaign file's folder.

``read_campaign`` checks every key (an unknown key, a wrong type or an impossible value is an InputError
naming its key path, as for a study file: _toml_checks.py), then reads every record (io/_records.py) and
checks it, before any analysis runs: each problem of a record is an InputError
``<campaign file>: record[<k>] (<path as written>): <problem>``. The records come back in SI units (s,
N, N m; the tachometer in rpm), as measured otherwise: no offset removed, no filter applied.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import RULES, as_number, check_range, fmt
from .._config_io import load_parameters, read_toml_text
from .._errors import InputError
from .._params import MAX_SPEED_RPM, Parameters, Wheel
from .._toml_checks import choice as _choice
from .._toml_checks import fail as _fail
from .._toml_checks import number as _number
from .._toml_checks import parse_toml
from .._toml_checks import table_keys as _keys
from ..io import file_sha256
from ..io._records import RECORD_FORMATS, read_record_columns, record_format, unit_scale
from ..system import CHANNEL_UNITS, CHANNELS, INTERFACE_CHANNELS

__all__ = ["Campaign", "Record", "read_campaign"]

#: The keys of each table of a campaign file (docs/campaign.md), and the required ones.
TOP_KEYS = ("campaign", "record")
CAMPAIGN_KEYS = ("name", "wheel", "reference_height", "format", "sample_rate_hz", "channels")
CAMPAIGN_REQUIRED = ("name", "channels")
CHANNEL_KEYS = ("time", *INTERFACE_CHANNELS, "speed")
CHANNEL_ENTRY_KEYS = ("column", "unit")
RECORD_KEYS = ("path", "speed_rpm", "format")
RECORD_REQUIRED = ("path", "speed_rpm")

#: The unit table (io/_records.py UNITS) of each channel, and the unit its values come back in: the
#: interface channels' from the system's own channel units (N a force, N m a moment).
_KIND_OF_UNIT = {"N": "force", "N m": "moment"}
CHANNEL_KIND = {
    "time": "time",
    **{c: _KIND_OF_UNIT[CHANNEL_UNITS[CHANNELS.index(c)]] for c in INTERFACE_CHANNELS},
    "speed": "speed",
}
SI_UNIT = {"time": "s", "force": "N", "moment": "N m", "speed": "rpm"}

#: A record is at least this long [s] and holds at least this many revolutions at its stated speed: the
#: line fit separates lines 1 / duration apart, and the 1x line needs some periods to fix its frequency.
MIN_DURATION_S = 1.0
MIN_REVOLUTIONS = 20.0
#: Largest deviation of a sample's time from the uniform grid fitted to the time column, as a fraction of
#: the step: the records are analysed as uniformly sampled, and a timing error dt shifts a line at f by
#: 2 pi f dt in phase (at 1 % of a 5 kHz step, 0.013 rad at 1 kHz: negligible), while a dropped or doubled
#: sample moves every later one by a whole step. Time columns written with a few decimals, or as float32,
#: round each time by far less than this.
MAX_TIME_JITTER = 1e-2
#: A channel is clipped (flat-topped: a saturated amplifier or converter) where it holds its maximum or its
#: minimum for CLIP_RUN consecutive samples, or at CLIP_FRACTION of its samples (and at least CLIP_RUN of them:
#: a peak that a few samples share is a quantised signal's, not a clip).
CLIP_RUN = 4
CLIP_FRACTION = 1e-3


@dataclass(frozen=True, eq=False)
class Record:
    """One record of a campaign: the interface loads at one steady speed, in SI units, checked.

    ``name`` is the path as written in the campaign file, ``path`` the file it names (absolute).
    ``speed_rpm`` is the stated speed [rpm] (the true one is estimated from the data: measured_lines).
    ``time_s`` [s] is uniform (``time_s[0] + k / sample_rate_hz``) and starts where the record starts:
    the time column's first value (the bench's clock, any value), or 0 where the campaign gives
    ``sample_rate_hz`` instead of a time column. The analysis fits each line's amplitude and phase over the
    record's own samples, phases relative to the record's first sample, so the start value changes nothing.
    ``channels`` maps each interface channel given (INTERFACE_CHANNELS names) to its samples [N, N m], as
    measured (offsets kept); ``tacho_rpm`` the tachometer [rpm], or None; ``sha256`` the file's checksum
    (hex), for the provenance of what is made from it. The arrays are read-only.
    """

    name: str
    path: Path
    speed_rpm: float
    time_s: np.ndarray
    sample_rate_hz: float
    channels: dict[str, np.ndarray]
    tacho_rpm: np.ndarray | None
    sha256: str

    @property
    def duration_s(self) -> float:
        """The record's length [s]: its samples over the sample rate."""
        return self.time_s.size / self.sample_rate_hz


@dataclass(frozen=True, eq=False)
class Campaign:
    """A campaign file read and checked (``read_campaign``).

    ``name`` is campaign.name, ``path`` the campaign file (absolute), ``text`` its TOML text (for
    provenance). ``wheel_path`` is the wheel's parameter file (absolute), or None for the default wheel
    (``Parameters()``: the paper's Tables 1-2, smooth races and balls); ``params`` that wheel with
    ``wheel.interface_reference_height`` = ``reference_height_m`` [m], the height of the measured moments'
    reference point above the mounting plane. ``channels`` are the interface channels given, in
    INTERFACE_CHANNELS order; ``records`` the records in the file's order.
    """

    name: str
    path: Path
    text: str
    wheel_path: Path | None
    params: Parameters
    reference_height_m: float
    channels: tuple[str, ...]
    records: tuple[Record, ...]


@dataclass(frozen=True)
class _Channel:
    """A channel of [campaign.channels]: the record's ``column`` and the factor from its unit to SI."""

    name: str
    column: str
    unit: str
    scale: float


@dataclass(frozen=True)
class _RecordEntry:
    """A [[record]] table, checked: ``index``, the path as written, the file, the stated speed, the format."""

    index: int
    name: str
    path: Path
    speed_rpm: float
    format: str | None


def _text(path: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(path, f"= {value!r} is not valid: must be a non-empty string")
    return value


def _file(folder: Path, written: str) -> Path:
    """The file ``written`` names: relative paths from the campaign file's ``folder``."""
    return Path(os.path.abspath(folder / os.path.expanduser(written)))


def _channels(table: Any) -> dict[str, _Channel]:
    table = _keys("campaign.channels", table, CHANNEL_KEYS)
    out: dict[str, _Channel] = {}
    for name in CHANNEL_KEYS:  # in this order: a second channel on one column names the first
        if name not in table:
            continue
        path = f"campaign.channels.{name}"
        entry = _keys(path, table[name], CHANNEL_ENTRY_KEYS, CHANNEL_ENTRY_KEYS)
        column = _text(f"{path}.column", entry["column"])
        unit = entry["unit"]
        if not isinstance(unit, str):
            raise _fail(f"{path}.unit", f"= {unit!r} is not valid: must be a unit name (a string)")
        scale = unit_scale(CHANNEL_KIND[name], unit, name=f"{path}.unit")
        for other in out.values():
            if other.column == column:
                raise _fail(
                    f"{path}.column",
                    f"= {column!r} is also campaign.channels.{other.name}.column: each channel needs a column of its own",
                )
        out[name] = _Channel(name, column, unit, scale)
    if not any(name in out for name in INTERFACE_CHANNELS):
        raise _fail(
            "campaign.channels", f"gives no interface channel: give at least one of {', '.join(INTERFACE_CHANNELS)}"
        )
    return out


def _record_entry(index: int, table: Any, folder: Path) -> _RecordEntry:
    where = f"record[{index}]"
    table = _keys(where, table, RECORD_KEYS, RECORD_REQUIRED)
    name = _text(f"{where}.path", table["path"])
    try:
        speed = as_number("speed_rpm", table["speed_rpm"], "rpm")
        check_range("speed_rpm", speed, "rpm", {"min_exclusive": 0.0, "max": MAX_SPEED_RPM})
        form = _choice("format", table["format"], RECORD_FORMATS) if "format" in table else None
    except InputError as exc:
        raise InputError(f"{where} ({name}): {exc}") from None
    return _RecordEntry(index, name, _file(folder, name), speed, form)


def _reference_height(value: Any) -> float:
    """campaign.reference_height [m], in the range of wheel.interface_reference_height (one definition)."""
    meta = next(f.metadata for f in dataclasses.fields(Wheel) if f.name == "interface_reference_height")
    height = as_number("campaign.reference_height", value, "m")
    check_range("campaign.reference_height", height, "m", {k: meta[k] for k in RULES if k in meta})
    return height


def _time_base(t: np.ndarray) -> tuple[float, float]:
    """(start [s], sample rate [Hz]) of the time column ``t`` [s], after checking that it increases
    uniformly (a problem as text, raised by the caller as InputError)."""
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"time does not increase at index {i + 1}: time[{i}] = {float(t[i])!r} s, time[{i + 1}] = "
            f"{float(t[i + 1])!r} s ({bad.size} of its {step.size} steps do not increase): the samples must be in order"
        )
    index = np.arange(t.size, dtype=float)
    slope, start = np.polyfit(index, t, 1)  # the uniform grid t0 + k dt closest to the column
    deviation = np.abs(t - (start + slope * index)) / slope
    i = int(np.argmax(deviation))
    if deviation[i] > MAX_TIME_JITTER:
        raise InputError(
            f"time is not uniform: time[{i}] = {float(t[i])!r} s lies {deviation[i]:.3g} of a step off the uniform "
            f"grid of step {slope:.10g} s fitted to the column (at most {fmt(MAX_TIME_JITTER)} of a step is taken; "
            "a dropped or doubled sample moves every later one by a whole step): the records are analysed as "
            "uniformly sampled (resample the record, or give campaign.sample_rate_hz in place of its time column)"
        )
    return float(start), 1.0 / float(slope)


def _finite(label: str, x: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise InputError(
            f"{label} has {bad.size} NaN or infinite samples, the first at index {int(bad[0])} (= {float(x[bad[0]])!r})"
        )


def _longest_run(mask: np.ndarray) -> int:
    """The longest run of consecutive True values in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((stops - starts).max()) if starts.size else 0


def _check_clipping(label: str, x: np.ndarray, unit: str) -> None:
    """Raise where the channel ``x`` (as stored, in ``unit``) is flat at its maximum or its minimum."""
    high, low = float(x.max()), float(x.min())
    if high == low:
        raise InputError(
            f"{label} is constant (every sample = {fmt(high)} {unit}): a dead or disconnected channel "
            "(leave it out of campaign.channels where it was not measured)"
        )
    limit = max(CLIP_RUN, int(np.ceil(CLIP_FRACTION * x.size)))
    for which, value in (("maximum", high), ("minimum", low)):
        at = x == value
        count, run = int(at.sum()), _longest_run(at)
        if run >= CLIP_RUN or count >= limit:
            raise InputError(
                f"{label} is clipped (flat-topped): {count} samples at its {which} {fmt(value)} {unit}, "
                f"{run} of them in a row (the limit: {CLIP_RUN} in a row, or {limit} in all: "
                f"{fmt(100 * CLIP_FRACTION)} % of the {x.size} samples, at least {CLIP_RUN}): a saturated amplifier or "
                "converter range"
            )


def _read_record(entry: _RecordEntry, channels: dict[str, _Channel], campaign_format: str | None, rate: float | None):
    """The checked Record of ``entry`` (each problem an InputError naming the record)."""
    try:
        if not entry.path.is_file():
            raise InputError(f"no such file: {entry.path}")
        form = record_format(entry.path, entry.format or campaign_format)
        columns = read_record_columns(entry.path, [c.column for c in channels.values()], format=form)
        return _checked_record(entry, channels, columns, rate)
    except (InputError, OSError) as exc:  # OSError: a file that cannot be opened is the user's input too
        # the reader names the record by its file ("record <path>: ..."); here it is named as the campaign does
        message = str(exc).removeprefix(f"record {entry.path}: ")
        raise InputError(f"record[{entry.index}] ({entry.name}): {message}") from None


def _checked_record(
    entry: _RecordEntry, channels: dict[str, _Channel], columns: Mapping[str, np.ndarray], rate: float | None
) -> Record:
    stored = {name: np.asarray(columns[c.column], dtype=np.float64) for name, c in channels.items()}
    n = next(iter(stored.values())).size
    if n < 2:
        raise InputError(f"has {n} samples: a record needs at least {fmt(MIN_DURATION_S)} s of them")
    for name, c in channels.items():
        _finite(f"channel {name} (column {c.column!r})", stored[name])
    if "time" in channels:
        start, rate = _time_base(stored["time"] * channels["time"].scale)
    else:
        start = 0.0
    assert rate is not None  # _parse asks for the time column or the sample rate
    duration, revolutions = n / rate, n / rate * entry.speed_rpm / 60.0
    needed = max(MIN_DURATION_S, MIN_REVOLUTIONS * 60.0 / entry.speed_rpm)
    if duration < needed:
        raise InputError(
            f"is {duration:.4g} s long ({n} samples at {rate:.6g} Hz: {revolutions:.3g} revolutions at the stated "
            f"{fmt(entry.speed_rpm)} rpm): a record needs at least {fmt(MIN_DURATION_S)} s and "
            f"{fmt(MIN_REVOLUTIONS)} revolutions, {needed:.4g} s at this speed"
        )
    if entry.speed_rpm / 60.0 >= rate / 2.0:
        raise InputError(
            f"the 1x line of the stated {fmt(entry.speed_rpm)} rpm ({entry.speed_rpm / 60.0:.6g} Hz) is at or above "
            f"the Nyquist frequency {rate / 2.0:.6g} Hz of the sample rate {rate:.6g} Hz"
        )
    loads = {}
    for name in INTERFACE_CHANNELS:
        if name in channels:
            c = channels[name]
            _check_clipping(f"channel {name} (column {c.column!r})", stored[name], c.unit)
            loads[name] = _frozen(stored[name] * c.scale)
    tacho = _frozen(stored["speed"] * channels["speed"].scale) if "speed" in channels else None
    return Record(
        name=entry.name,
        path=entry.path,
        speed_rpm=entry.speed_rpm,
        time_s=_frozen(start + np.arange(n) / rate),
        sample_rate_hz=float(rate),
        channels=loads,
        tacho_rpm=tacho,
        sha256=file_sha256(entry.path),
    )


def _frozen(x: np.ndarray) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float64)
    x.setflags(write=False)
    return x


def _parse(data: Mapping[str, Any], folder: Path):
    """The checked keys of a campaign file: (campaign table, channels, records, wheel file or None)."""
    _keys("", data, TOP_KEYS, ("campaign",))
    campaign = _keys("campaign", data["campaign"], CAMPAIGN_KEYS, CAMPAIGN_REQUIRED)
    name = _text("campaign.name", campaign["name"])
    wheel = _file(folder, _text("campaign.wheel", campaign["wheel"])) if "wheel" in campaign else None
    if wheel is not None and not wheel.is_file():
        raise _fail("campaign.wheel", f"= {campaign['wheel']!r}: no such file: {wheel}")
    height = _reference_height(campaign["reference_height"]) if "reference_height" in campaign else None
    form = _choice("campaign.format", campaign["format"], RECORD_FORMATS) if "format" in campaign else None
    rate = (
        _number("campaign.sample_rate_hz", campaign["sample_rate_hz"], low=0.0, low_open=True)
        if "sample_rate_hz" in campaign
        else None
    )
    channels = _channels(campaign["channels"])
    if ("time" in channels) == (rate is not None):
        raise _fail(
            "campaign",
            "give the records' time base once: a time column (campaign.channels.time) or campaign.sample_rate_hz"
            + (", not both" if rate is not None else ""),
        )
    tables = data.get("record")
    if not isinstance(tables, list) or not tables:
        said = "is required" if tables is None else f"= {tables!r} is not valid"
        raise _fail("record", f"{said}: a campaign needs its records, one [[record]] table (path, speed_rpm) per speed")
    entries = [_record_entry(k, t, folder) for k, t in enumerate(tables)]
    first: dict[Path, _RecordEntry] = {}
    for e in entries:
        if e.path in first:
            f = first[e.path]
            raise InputError(f"record[{e.index}] ({e.name}): the same file as record[{f.index}] ({f.name})")
        first[e.path] = e
    return name, wheel, height, form, rate, channels, entries


def read_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read and check a campaign file (docs/campaign.md) and every record it names.

    The keys are checked first (key paths, as for a study file), then each record is read
    (io/_records.py: CSV, NetCDF, MATLAB v5 and v7.3, HDF5) and checked: its columns, its time base
    (increasing and uniform, or the campaign's sample rate), its length (at least MIN_DURATION_S s and
    MIN_REVOLUTIONS revolutions at the stated speed), finite samples, no clipped interface channel.

    Parameters
    ----------
    path : str or os.PathLike
        the campaign file (TOML, UTF-8); the paths in it are relative to its folder.

    Returns
    -------
    Campaign
        the campaign: its wheel (``params``, with the campaign's reference height) and its records in SI
        units (s, N, N m, the tachometer in rpm).

    Raises
    ------
    InputError
        invalid TOML; an unknown key (its key path and the valid keys), a missing or wrong value; a
        wheel file that does not load; a record that cannot be read or fails a check, as
        ``record[<k>] (<path as written>): <problem>``; each naming the campaign file.
    FileNotFoundError
        no campaign file at ``path``.
    """
    source = os.fspath(path)
    file = Path(os.path.abspath(source))
    text = read_toml_text(file)
    data = parse_toml(text, source)
    try:
        name, wheel, height, form, rate, channels, entries = _parse(data, file.parent)
        try:
            params = load_parameters(wheel) if wheel is not None else Parameters()
        except InputError as exc:
            raise InputError(f"campaign.wheel: {exc}") from None
        if height is not None:
            params = params.with_values("wheel", interface_reference_height=height)
        records = tuple(_read_record(e, channels, form, rate) for e in entries)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    return Campaign(
        name=name,
        path=file,
        text=text,
        wheel_path=wheel,
        params=params,
        reference_height_m=params.wheel.interface_reference_height,
        channels=tuple(c for c in INTERFACE_CHANNELS if c in channels),
        records=records,
    )

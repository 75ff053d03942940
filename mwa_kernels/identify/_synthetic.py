"""Synthetic test campaigns (docs/campaign.md): the records a force-platform campaign on a built wheel would
give, made by the package's integrator (dynamics.simulate), with the errors of real records, written as a
campaign file that ``read_campaign`` reads; for the tests, the benchmark and the shipped example of the
identification (datasets/campaign_example/).

The wheel that runs is the *truth* (the built wheel: its waviness, imbalances and preload); the campaign's
wheel file is the *drawing* (what the designer's parameter file says). ``make_campaign`` writes, in one
folder: ``campaign.toml`` (the section-1 shape of the issue: [campaign], [campaign.channels], one
[[record]] per speed), the records, ``wheel.toml`` (the drawing, as ``mwa config --dump`` writes it),
``truth.toml`` (the truth, a parameter file too) and ``truth_records.csv`` (each record's true speed,
start, noise and offsets: what an identification must not be told, and a test checks against).

The errors of a real record, each set by a keyword with a documented default:

- white noise of ``noise`` (default 1 %) times each channel's AC RMS in that record (seeded);
- a DC offset on every channel: the weight of the wheel on Fz is in the simulated load already (the
  platform measures it), and a zero offset of ``zero_offset`` (default 5 %) times the channel's AC RMS,
  random sign, is added to each channel (a charge amplifier's zero);
- the stated speed (``speeds_rpm``, the set points written in the campaign file) off the true one: the
  wheel runs at ``stated * (1 + e)``, |e| drawn uniformly in [speed_error / 2, speed_error] (default 0.3 %),
  random sign;
- moments in N mm and forces in N by default (``units``), quantised to ``significant_digits`` significant
  digits of the channel's largest deviation from its mean (a 24-bit converter's resolution on the vibration;
  it keeps the CSV files small);
- each record starting at an arbitrary rotor angle, after a settling time: the integration starts from the
  static equilibrium plus the linear steady imbalance response (dynamics/_start.py), and the waviness
  excites the modes from there; their free vibration decays as exp(-t / tau) with tau = 1 / |Re lambda| of
  the slowest mode: the flywheel's backward tilt whirl, 0.46 s at 1500 rpm to 0.97 s at 4800 rpm for the
  paper's damping (varsigma = 2e-5 s; it falls with speed, the mode's frequency falling). Measured on the
  benchmark's wheel at 1500 rpm (the worst speed: its moment lines are the weakest), the line amplitudes
  fitted in 0.5 s windows change by 21 % of the strongest moment line in the first 0.25 s, 3.3 % after
  1 s, 0.36 % after 1.75 s (3.8 tau) and 0.1 % after 3 s. ``settle_s`` (default ``settling_time``:
  SETTLE_DECAY_TIMES = 4 decay times of the slowest mode at the campaign's speeds, at least MIN_SETTLE_S)
  is dropped, then a random fraction of a revolution more, so the record starts at a random rotor angle;
- the records in the formats asked (``formats``: one, or one per record in turn), the time column written
  (or, with ``time_column=False``, ``campaign.sample_rate_hz`` in its place).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import as_number, check_choice, check_range, fmt
from .._config_io import _toml_value, dump_parameters
from .._errors import InputError
from .._params import MAX_SPEED_RPM, Harmonic, Parameters, Waviness
from .._version import __version__
from ..io import atomic_output, write_table
from ..io._records import RECORD_FORMATS, unit_scale, write_record_columns
from ..system import INTERFACE_CHANNELS
from ._campaign import CHANNEL_KIND, MIN_DURATION_S, MIN_REVOLUTIONS

__all__ = [
    "ACCURACY_SPEEDS_RPM",
    "example_wheels",
    "make_campaign",
    "settling_time",
]

#: White noise on each channel [1]: its standard deviation as a fraction of the channel's AC RMS.
DEFAULT_NOISE = 0.01
#: Largest relative error of a stated speed [1]: |true / stated - 1| is drawn in [1/2, 1] of it.
DEFAULT_SPEED_ERROR = 3e-3
#: Zero offset of each channel [1], as a fraction of its AC RMS (random sign).
DEFAULT_ZERO_OFFSET = 0.05
#: Significant digits of the written samples, of each channel's largest deviation from its mean (a 24-bit
#: converter resolves 6e-8 of its range: 7 digits).
DEFAULT_SIGNIFICANT_DIGITS = 7
#: The settling time is this many decay times 1 / |Re lambda| of the slowest mode (exp(-4) = 1.8 %).
SETTLE_DECAY_TIMES = 4.0
#: The shortest settling time [s] ``settling_time`` gives.
MIN_SETTLE_S = 0.5
#: Largest ``speed_error`` [1] make_campaign takes (a stated speed 5 % off is a wrong set point).
MAX_SPEED_ERROR = 0.05
#: Largest ``noise`` [1] make_campaign takes.
MAX_NOISE = 1.0

#: The column of each channel in the records (the issue's names).
COLUMNS = {
    "time": "t",
    "interface_Fx": "Fx",
    "interface_Fy": "Fy",
    "interface_Fz": "Fz",
    "interface_Mx": "Mx",
    "interface_My": "My",
}
#: The units the records are written in by default, per kind (io/_records.py UNITS).
DEFAULT_UNITS = {"time": "s", "force": "N", "moment": "N mm"}
#: The suffix of a record of each format.
SUFFIXES = {"csv": ".csv", "netcdf": ".nc", "mat": ".mat", "hdf5": ".h5"}
CAMPAIGN_FILE = "campaign.toml"
WHEEL_FILE = "wheel.toml"
TRUTH_FILE = "truth.toml"
TRUTH_RECORDS_FILE = "truth_records.csv"

#: The issue's accuracy campaign (section 5): 11 steady speeds from 1500 to 4800 rpm [rpm].
ACCURACY_SPEEDS_RPM = tuple(float(s) for s in np.linspace(1500.0, 4800.0, 11))


def example_wheels() -> tuple[Parameters, Parameters]:
    """(built, drawing): the wheel of the issue's accuracy campaign and its drawing.

    The drawing is the default wheel (``Parameters()``: the paper's Tables 1-2, preload 82.8 N, smooth
    races). The built wheel is that wheel with 3 radial waviness harmonics on each race, of 0.05-0.3 um on
    orders that make lines at first order (geometric convention, 12 balls: inner 12, 23, 24 on IF_12 and
    IF_24; outer 11, 24, 25 on Omega-OF_12, OF_24 and Omega+OF_24); a preload 15 % above the drawing's; the
    static imbalance 1.5 times and the dynamic imbalance 0.7 times the drawing's, at phases 0.6 and 2.2 rad.
    Inner 23 shares IF_24 with order 25, on the same channels (the geometric convention's N_b - 1 / N_b + 1
    pair), the others are each told apart by their line or channels. The amplitudes are chosen so that no
    line at a campaign speed sits on a resonance peak of more than ~30 N (a larger one makes the response
    nonlinear: 0.3 um on outer 11 gives 112 N at 3900 rpm and moves other lines by up to 20 %).

    Returns
    -------
    tuple of Parameters
        (built wheel, drawing).
    """
    drawing = Parameters()
    um = 1e-6
    waviness = Waviness(
        inner_radial=(Harmonic(12, 0.05 * um, 0.3), Harmonic(23, 0.1 * um, 1.1), Harmonic(24, 0.15 * um, 2.0)),
        outer_radial=(Harmonic(11, 0.08 * um, 0.7), Harmonic(24, 0.05 * um, 2.5), Harmonic(25, 0.3 * um, 4.0)),
    )
    w = drawing.wheel
    built = drawing.replace(
        waviness=waviness,
        wheel=dataclasses.replace(
            w,
            static_imbalance=1.5 * w.static_imbalance,
            dynamic_imbalance=0.7 * w.dynamic_imbalance,
            static_imbalance_phase=0.6,
            dynamic_imbalance_phase=2.2,
        ),
    ).with_values("operation", preload=1.15 * drawing.operation.preload)
    return built, drawing


def settling_time(params: Parameters, speeds_rpm: Sequence[float]) -> float:
    """The time [s] after which the free vibration that starts a time response has died out:
    SETTLE_DECAY_TIMES decay times 1 / |Re lambda| of the slowest eigenvalue of the wheel linearised at
    any of ``speeds_rpm`` (the quadratic eigenproblem of linear.modal_analysis, with C1 + Omega G; an
    overdamped mode's slow real root counts too), and at least MIN_SETTLE_S.

    Parameters
    ----------
    params : Parameters
        the wheel (its damping, stiffness and preload set the decay).
    speeds_rpm : sequence of float
        the speeds [rpm] the wheel runs at.

    Returns
    -------
    float
        the settling time [s].

    Raises
    ------
    ValueError
        (InputError) a speed out of range.
    """
    from ..linear import linearize, quadratic_eigen

    linear = linearize(params, _speeds(speeds_rpm))
    system = linear.system
    damping = system.damping[None] + linear.speeds_rad_s[:, None, None] * system.gyroscopic[None]
    eigenvalues, _ = quadratic_eigen(system.mass, damping, linear.stiffness)
    slowest = float(np.min(np.abs(eigenvalues.real)))
    return max(MIN_SETTLE_S, SETTLE_DECAY_TIMES / slowest)


def _speeds(speeds_rpm: Any) -> np.ndarray:
    try:
        speeds = np.asarray(speeds_rpm, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"speeds_rpm = {speeds_rpm!r} is not valid: must be a sequence of speeds [rpm]") from None
    if speeds.ndim != 1 or speeds.size == 0:
        raise InputError(f"speeds_rpm = {speeds_rpm!r} is not valid: must be a non-empty 1-D sequence of speeds [rpm]")
    for k, s in enumerate(speeds):
        check_range(f"speeds_rpm[{k}]", float(s), "rpm", {"min_exclusive": 0.0, "max": MAX_SPEED_RPM})
    return speeds


def _fraction(name: str, value: Any, high: float) -> float:
    value = as_number(name, value)
    check_range(name, value, "-", {"min": 0.0, "max": high})
    return value


def _formats(formats: Any, n: int) -> list[str]:
    """The format of each of the ``n`` records: one for all, or a sequence taken in turn."""
    given = [formats] if isinstance(formats, str) else formats
    if not isinstance(given, Sequence) or not given:
        raise InputError(
            f"formats = {formats!r} is not valid: must be one of {', '.join(RECORD_FORMATS)} or a sequence of them"
        )
    chosen = [check_choice(f"formats[{k}]", f, RECORD_FORMATS) for k, f in enumerate(given)]
    return [chosen[k % len(chosen)] for k in range(n)]


def _units(units: Any) -> dict[str, str]:
    """The unit of each kind (time, force, moment), the defaults where ``units`` is silent."""
    if units is None:
        return dict(DEFAULT_UNITS)
    if not isinstance(units, Mapping):
        raise InputError(f"units = {units!r} is not valid: must be a mapping of kind (time, force, moment) to unit")
    out = dict(DEFAULT_UNITS)
    for kind, unit in units.items():
        check_choice("units (a kind)", kind, tuple(DEFAULT_UNITS))
        unit_scale(kind, unit, name=f"units[{kind!r}]")
        out[kind] = unit
    return out


def _channels(channels: Any) -> tuple[str, ...]:
    if isinstance(channels, str) or not isinstance(channels, Sequence) or not channels:
        raise InputError(
            f"channels = {channels!r} is not valid: must be a non-empty sequence of {', '.join(INTERFACE_CHANNELS)}"
        )
    for k, c in enumerate(channels):
        check_choice(f"channels[{k}]", c, INTERFACE_CHANNELS)
    return tuple(c for c in INTERFACE_CHANNELS if c in channels)


def _quantised(x: np.ndarray, digits: int | None) -> np.ndarray:
    """``x`` rounded to ``digits`` significant digits of its largest deviation from its mean (None: as it
    is): of its AC part, so that a channel whose static load dwarfs its vibration (the weight on Fz of a wheel
    without waviness) keeps its vibration rather than steps of 1e-7 of the weight, which read as clipped."""
    peak = float(np.max(np.abs(x - np.mean(x))))
    if digits is None or peak == 0.0:
        return x
    decimals = digits - 1 - math.floor(math.log10(peak))
    return np.round(x, decimals)


@dataclasses.dataclass(frozen=True)
class _Settings:
    """make_campaign's arguments, checked."""

    folder: Path
    stated_rpm: np.ndarray
    n_samples: int
    sample_rate_hz: float
    noise: float
    speed_error: float
    zero_offset: float
    formats: list[str]
    units: dict[str, str]
    time_column: bool
    channels: tuple[str, ...]
    significant_digits: int | None
    name: str


def _check(
    folder,
    truth,
    drawing,
    speeds_rpm,
    *,
    duration_s,
    sample_rate_hz,
    noise,
    speed_error,
    zero_offset,
    seed,
    formats,
    units,
    time_column,
    settle_s,
    channels,
    mat_version,
    significant_digits,
    name,
    overwrite,
    dt,
    inner_solves,
):
    """Every argument of make_campaign checked, before any work."""
    from ..dynamics._settings import check_time_settings
    from ..dynamics._simulate import INNER_SOLVES

    for label, p in (("truth", truth), ("drawing", drawing)):
        if not isinstance(p, Parameters):
            raise InputError(f"{label} is a {type(p).__name__}: must be mwa_kernels.Parameters")
    if not isinstance(folder, (str, os.PathLike)):
        raise InputError(f"folder = {folder!r} is not valid: must be a path")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"folder = {os.fspath(folder)!r} is not a folder")
    if (folder / CAMPAIGN_FILE).exists() and not overwrite:
        raise InputError(
            f"folder = {os.fspath(folder)!r} holds a campaign already ({CAMPAIGN_FILE}): give overwrite=True to replace it"
        )
    stated = _speeds(speeds_rpm)
    sample_rate_hz = as_number("sample_rate_hz", sample_rate_hz, "Hz")
    check_range("sample_rate_hz", sample_rate_hz, "Hz", {"min_exclusive": 0.0})
    duration_s = as_number("duration_s", duration_s, "s")
    n_samples = int(round(duration_s * sample_rate_hz))
    needed = max(MIN_DURATION_S, MIN_REVOLUTIONS * 60.0 / float(stated.min()))
    if n_samples / sample_rate_hz < needed:
        raise InputError(
            f"duration_s = {fmt(duration_s)} s is out of range: a record needs at least {fmt(MIN_DURATION_S)} s and "
            f"{fmt(MIN_REVOLUTIONS)} revolutions (read_campaign), {needed:.4g} s at {fmt(float(stated.min()))} rpm"
        )
    speed_error = _fraction("speed_error", speed_error, MAX_SPEED_ERROR)
    top = float(stated.max()) * (1.0 + speed_error) / 60.0
    if top >= sample_rate_hz / 2.0:
        raise InputError(
            f"sample_rate_hz = {fmt(sample_rate_hz)} Hz is out of range: the 1x line of {fmt(float(stated.max()))} rpm "
            f"({top:.4g} Hz with the speed error) must lie below the Nyquist frequency"
        )
    if settle_s is not None:
        settle_s = as_number("settle_s", settle_s, "s")
        check_range("settle_s", settle_s, "s", {"min": 0.0})
    longest = (settle_s or 0.0) + 60.0 / float(stated.min()) + duration_s
    check_time_settings(
        longest,
        dt,
        sample_rate_hz,
        n_configs=stated.size,
        names={"t_end": "settle_s + duration_s", "sample_rate": "sample_rate_hz"},
    )
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise InputError(f"seed = {seed!r} is not valid: must be an integer >= 0 or None")
    if significant_digits is not None:
        significant_digits = as_number("significant_digits", significant_digits, integer=True)
        check_range("significant_digits", significant_digits, "-", {"min": 3, "max": 17}, integer=True)
    if not isinstance(time_column, bool):
        raise InputError(f"time_column = {time_column!r} is not valid: must be True or False")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"name = {name!r} is not valid: must be a non-empty string")
    check_choice("mat_version", mat_version, ("5", "7.3"))
    check_choice("inner_solves", inner_solves, INNER_SOLVES)
    return _Settings(
        folder=folder,
        stated_rpm=stated,
        n_samples=n_samples,
        sample_rate_hz=sample_rate_hz,
        noise=_fraction("noise", noise, MAX_NOISE),
        speed_error=speed_error,
        zero_offset=_fraction("zero_offset", zero_offset, MAX_NOISE),
        formats=_formats(formats, stated.size),
        units=_units(units),
        time_column=time_column,
        channels=_channels(channels),
        significant_digits=significant_digits,
        name=name,
    ), settle_s


def make_campaign(
    folder: str | os.PathLike,
    truth: Parameters,
    drawing: Parameters,
    speeds_rpm: Sequence[float],
    *,
    duration_s: float = 3.0,
    sample_rate_hz: float = 5000.0,
    noise: float = DEFAULT_NOISE,
    speed_error: float = DEFAULT_SPEED_ERROR,
    zero_offset: float = DEFAULT_ZERO_OFFSET,
    seed: int | None = 0,
    formats: str | Sequence[str] = "csv",
    units: Mapping[str, str] | None = None,
    time_column: bool = True,
    settle_s: float | None = None,
    channels: Sequence[str] = INTERFACE_CHANNELS,
    mat_version: str = "5",
    significant_digits: int | None = DEFAULT_SIGNIFICANT_DIGITS,
    name: str = "synthetic campaign",
    overwrite: bool = False,
    dt: float | None = None,
    inner_solves: str = "one-step",
    progress: bool = False,
) -> Path:
    """Simulate a force-platform test campaign on the built wheel ``truth`` and write it, with the errors
    of real records (module docstring), as a campaign file whose wheel is ``drawing``.

    All speeds run as one batch of ``dynamics.simulate`` for settle_s + one revolution + duration_s; each
    record is a window of ``duration_s`` starting a random fraction of a revolution after ``settle_s``.
    Written in ``folder`` (made if missing): ``campaign.toml``, the records ``run_<k>_<speed>rpm.<suffix>``,
    ``wheel.toml`` (the drawing), ``truth.toml`` (the truth) and ``truth_records.csv``: per record
    ``record`` (its path as written), ``format``, ``speed_rpm_stated`` and ``speed_rpm_true`` [rpm],
    ``start_time_s`` (simulated time of its first sample) [s], ``rotor_angle_rad`` (the rotor angle there,
    mod 2 pi) [rad], and per channel ``noise_<channel>`` (the noise's standard deviation) and
    ``zero_offset_<channel>`` (the offset added; the weight on Fz not included) in N or N m.
    ``campaign.reference_height`` is the truth's ``wheel.interface_reference_height``. The campaign file is
    written last: a folder with one holds a whole campaign. The channels are the integrator's state at each
    sample, not filtered: a line above the Nyquist frequency folds back into the record (choose a sample
    rate above twice the highest line that matters, as a bench's anti-aliasing filter would).

    Parameters
    ----------
    folder : str or os.PathLike
        where the campaign goes.
    truth : Parameters
        the built wheel that runs (its waviness, imbalances, preload; the phase convention of its
        ``model.waviness_phase``).
    drawing : Parameters
        the campaign's wheel file (what the identification starts from).
    speeds_rpm : sequence of float
        the stated speeds [rpm], one record each (the wheel runs ``speed_error`` off them).
    duration_s : float
        each record's length [s]: at least 1 s and 20 revolutions (read_campaign's minimum).
    sample_rate_hz : float
        the records' sample rate [Hz], a divisor of 1 / dt (5000, 4000, 2500, 2000, 1000, ...).
    noise : float
        white noise [1], as a fraction of each channel's AC RMS, in [0, 1].
    speed_error : float
        largest relative error of a stated speed [1], in [0, 0.05]; 0: the stated speeds are true.
    zero_offset : float
        each channel's zero offset [1], as a fraction of its AC RMS, in [0, 1].
    seed : int or None
        the seed of every random draw (None: a fresh one each call).
    formats : str or sequence of str
        the record format (csv, netcdf, mat, hdf5), or one per record in turn (e.g. all four).
    units : mapping, optional
        the unit of each kind written: ``{"time": "s", "force": "N", "moment": "N mm"}`` by default; any of
        the io/_records.py units (force N, mN, kN; moment N m, N mm, mN m; time s, ms).
    time_column : bool
        write the time column ``t``; False: none, ``campaign.sample_rate_hz`` instead.
    settle_s : float, optional
        the simulated time [s] dropped before the records; default ``settling_time(truth, speeds)``.
    channels : sequence of str
        the interface channels recorded (default all five).
    mat_version : str
        the MATLAB file version of the mat records, "5" or "7.3".
    significant_digits : int or None
        the samples' significant digits of each channel's largest deviation from its mean, in [3, 17];
        None: exact.
    name : str
        campaign.name.
    overwrite : bool
        replace a campaign already in ``folder`` (else an error).
    dt : float, optional
        the integrator's step [s] (default dynamics.DEFAULT_DT).
    inner_solves : str
        the integrator's ball and film solves (dynamics.simulate): "one-step" (default, as simulate) or
        "converged". The defaults leave the strong lines of a record about 1e-3 off the model's steady state:
        on the accuracy campaign of benchmarks/identify_campaign.py IF_12 on its resonance (3141 rpm, Fz)
        -0.083 % (-0.017 % of it the step, the rest the one-step solves) and IF_24 near 1 kHz (4787 rpm, Fy)
        +0.15 % (the step), against the harmonic balance; with dt = 2.5e-5 and "converged" -0.003 % and
        +0.01 % (the simulation about 2.5 times longer). A campaign with 1 % noise over a few seconds measures
        the strong lines to about 1e-4: a reference for an identification's accuracy needs the latter.
    progress : bool
        a progress bar of the simulation on stderr.

    Returns
    -------
    pathlib.Path
        the campaign file.

    Raises
    ------
    ValueError
        (InputError) an argument out of range (named, with its valid range), before any work; a speed at
        which the truth fails to run (its status message).
    """
    from ..dynamics import DEFAULT_DT, simulate

    dt = DEFAULT_DT if dt is None else dt
    s, settle_s = _check(
        folder,
        truth,
        drawing,
        speeds_rpm,
        duration_s=duration_s,
        sample_rate_hz=sample_rate_hz,
        noise=noise,
        speed_error=speed_error,
        zero_offset=zero_offset,
        seed=seed,
        formats=formats,
        units=units,
        time_column=time_column,
        settle_s=settle_s,
        channels=channels,
        mat_version=mat_version,
        significant_digits=significant_digits,
        name=name,
        overwrite=overwrite,
        dt=dt,
        inner_solves=inner_solves,
    )
    rng = np.random.default_rng(seed)
    n = s.stated_rpm.size
    errors = s.speed_error * rng.uniform(0.5, 1.0, n) * rng.choice([-1.0, 1.0], n)
    true_rpm = s.stated_rpm * (1.0 + errors)
    if settle_s is None:
        settle_s = settling_time(truth, true_rpm)
    rate = s.sample_rate_hz
    starts = np.round((settle_s + rng.uniform(0.0, 1.0, n) * 60.0 / true_rpm) * rate).astype(int)
    total = int(starts.max()) + s.n_samples
    ds = simulate(
        truth,
        speed_rpm=true_rpm,
        t_end=total / rate,
        dt=dt,
        sample_rate=rate,
        inner_solves=inner_solves,
        progress=progress,
    )
    failed = np.flatnonzero(ds.status.values != 0)
    if failed.size:
        said = "; ".join(f"{true_rpm[k]:.6g} rpm: {ds.status_message.values[k]}" for k in failed)
        raise InputError(f"truth: the built wheel does not run at every speed of the campaign ({said})")
    s.folder.mkdir(parents=True, exist_ok=True)
    loads = ds.channels.sel(channel=list(s.channels)).values  # (config, time, channel) [N, N m]
    time_s = ds.time.values
    scales = {
        c: unit_scale(CHANNEL_KIND[c], s.units[CHANNEL_KIND[c]], name=f"units[{CHANNEL_KIND[c]!r}]") for c in s.channels
    }
    truth_rows, entries = [], []
    for k in range(n):
        window = slice(starts[k], starts[k] + s.n_samples)
        written = f"run_{k + 1:02d}_{s.stated_rpm[k]:.0f}rpm{SUFFIXES[s.formats[k]]}"
        columns: dict[str, np.ndarray] = {}
        if s.time_column:
            columns[COLUMNS["time"]] = (
                np.arange(s.n_samples) / rate / unit_scale("time", s.units["time"], name="units['time']")
            )
        row: dict[str, Any] = {
            "record": written,
            "format": s.formats[k],
            "speed_rpm_stated": float(s.stated_rpm[k]),
            "speed_rpm_true": float(true_rpm[k]),
            "start_time_s": float(time_s[starts[k]]),
            "rotor_angle_rad": float((2 * math.pi * true_rpm[k] / 60.0 * time_s[starts[k]]) % (2 * math.pi)),
        }
        for j, c in enumerate(s.channels):
            clean = loads[k, window, j]
            ac_rms = float(np.std(clean))
            offset = s.zero_offset * ac_rms * rng.uniform(0.5, 1.0) * rng.choice([-1.0, 1.0])
            sigma = s.noise * ac_rms
            measured = clean + offset + sigma * rng.standard_normal(clean.size)
            columns[COLUMNS[c]] = _quantised(measured / scales[c], s.significant_digits)
            row[f"noise_{c}"], row[f"zero_offset_{c}"] = sigma, offset
        write_record_columns(s.folder / written, columns, format=s.formats[k], mat_version=mat_version)
        truth_rows.append(row)
        entries.append((written, float(s.stated_rpm[k])))
    import pandas as pd

    dump_parameters(drawing, s.folder / WHEEL_FILE)
    dump_parameters(truth, s.folder / TRUTH_FILE)
    write_table(pd.DataFrame(truth_rows), s.folder / TRUTH_RECORDS_FILE)
    text = _campaign_text(s, truth, entries, settle_s, seed)
    path = s.folder / CAMPAIGN_FILE
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def _campaign_text(s: _Settings, truth: Parameters, entries: list[tuple[str, float]], settle_s: float, seed) -> str:
    """The campaign file (the issue's section-1 shape)."""
    single = len(set(s.formats)) == 1
    lines = [
        f"# A synthetic campaign made by mwa_kernels {__version__} (identify.make_campaign): the built wheel of",
        f"# {TRUTH_FILE} simulated by the integrator, {settle_s:.3g} s settled, with {fmt(100 * s.noise)} % noise, "
        f"{fmt(100 * s.zero_offset)} % zero offsets,",
        f"# stated speeds up to {fmt(100 * s.speed_error)} % off the true ones (seed {seed}); the truth of each record: "
        f"{TRUTH_RECORDS_FILE}.",
        "[campaign]",
        f"name = {_toml_value(s.name)}",
        f'wheel = "{WHEEL_FILE}"          # the wheel as designed (the drawing)',
        f"reference_height = {_toml_value(float(truth.wheel.interface_reference_height))}        # [m] moment reference "
        "point above the mounting plane",
    ]
    if single:
        lines.append(f"format = {_toml_value(s.formats[0])}")
    if not s.time_column:
        lines.append(f"sample_rate_hz = {_toml_value(float(s.sample_rate_hz))}")
    lines += ["", "[campaign.channels]"]
    named = (("time",) if s.time_column else ()) + s.channels
    for c in named:
        unit = s.units[CHANNEL_KIND[c]]
        lines.append(f"{c} = {{ column = {_toml_value(COLUMNS[c])}, unit = {_toml_value(unit)} }}")
    for written, speed in entries:
        lines += ["", "[[record]]", f"path = {_toml_value(written)}", f"speed_rpm = {_toml_value(speed)}"]
    return "\n".join(lines) + "\n"

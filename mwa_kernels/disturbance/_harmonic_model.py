"""The empirical harmonic disturbance model of a reaction wheel, fitted to a simulated run-up.

Masterson, Miller and Grogan, "Development and validation of reaction wheel disturbance models:
empirical model", J. Sound Vib. 249(3), 2002: every disturbance line i of a wheel is a fixed multiple
h_i of the wheel speed f_Omega = speed_rpm / 60 [Hz] whose amplitude grows with the square of the
speed, A_i = C_i Omega^2 (Omega in rad/s; C_i in kg m for a force, kg m2 for a moment), one set of
(h_i, C_i) per load family: radial force, axial force, radial moment. docs/model.md section
"Disturbance model" (and docs/disturbance.md) describes the model and how it is read off a run-up here.

The run-up is a study result with one configuration per speed (``config`` dim), or several wheels at
their speeds (a speed x imbalance grid), each fitted on its own (a ``wheel`` dimension): the lines'
single-sided amplitudes ``peak_amplitude`` (config, peak, channel) and phases ``peak_phase`` (the line
is A cos(2 pi f t + phi)) in the interface channels, the loads the wheel puts into the spacecraft.
Pure numpy/xarray; no file I/O (mwa_kernels.io writes the results).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
import xarray as xr

from .._errors import InputError
from .._status import Status

# family -> (kind, interface channels): a radial family's amplitude is read off its two channels'
# ellipse, the axial one off its single channel
FAMILIES = {
    "radial_force": ("force", ("interface_Fx", "interface_Fy")),
    "axial_force": ("force", ("interface_Fz",)),
    "radial_moment": ("moment", ("interface_Mx", "interface_My")),
}
COEFFICIENT_UNITS = {"force": "kg m", "moment": "kg m2"}
AMPLITUDE_UNITS = {"force": "N", "moment": "N m"}
# line_frequency / f_Omega of a kinematic line is constant up to float round-off (1e-15); 1e-6 still
# tells a line tied to the speed from one that is not (a natural frequency drifts by percents)
RATIO_RTOL = 1e-6
REQUIRED = ("speed_rpm", "line_frequency", "peak_amplitude", "peak_phase", "peak_kind")
TABLE_COLUMNS = (
    "family",
    "line",
    "h",
    "C",
    "unit",
    "fit_residual",
    "speed_min_rpm",
    "speed_max_rpm",
    "n_speeds",
    "amplified_ranges",
    "attenuated_ranges",
    "aliases",
    "structure_crossings",
)
#: The run-up's attributes its model keeps: the mounting structure the lines were computed on, and the
#: provenance an export of the model states (which study, which wheel, which model version).
RUNUP_ATTRS = (
    "structure_kind",
    "structure_mode_frequency_hz",
    "study_name",
    "study_file",
    "package_version",
    "git_commit",
    "formulation",
)
_SOURCE = (
    "Masterson, Miller and Grogan, J. Sound Vib. 249(3), 2002 (empirical model); docs/model.md section "
    "'Disturbance model'"
)


# ----------------------------------------------------------------------------- checks


def _check_families(families) -> tuple[str, ...]:
    if isinstance(families, str):
        families = (families,)
    try:
        families = tuple(families)
    except TypeError:
        raise InputError(f"families = {families!r} is not a sequence: must be names among {list(FAMILIES)}") from None
    bad = [f for f in families if f not in FAMILIES]
    if not families or bad or len(set(families)) != len(families):
        raise InputError(
            f"families = {list(families)} is not valid: must be distinct names among {list(FAMILIES)}"
            + (f" (unknown: {bad})" if bad else "")
        )
    return families


def _check_settings(amplification_factor, min_speeds, min_above_floor) -> None:
    if (
        isinstance(min_above_floor, bool)
        or not isinstance(min_above_floor, (int, float, np.integer, np.floating))
        or not (np.isfinite(min_above_floor) and min_above_floor >= 0)
    ):
        raise InputError(f"min_above_floor = {min_above_floor!r} is out of range: must be a finite number >= 0")
    if (
        isinstance(amplification_factor, bool)
        or not isinstance(amplification_factor, (int, float, np.integer, np.floating))
        or not (np.isfinite(amplification_factor) and amplification_factor > 1)
    ):
        raise InputError(
            f"amplification_factor = {amplification_factor!r} is out of range: must be a finite number > 1"
        )
    if isinstance(min_speeds, bool) or not isinstance(min_speeds, (int, np.integer)) or min_speeds < 2:
        raise InputError(f"min_speeds = {min_speeds!r} is out of range: must be an integer >= 2")


def _check_runup(runup, families, min_speeds) -> None:
    if not isinstance(runup, xr.Dataset):
        raise InputError(f"runup is a {type(runup).__name__}: must be an xarray.Dataset (a run-up study result)")
    missing = [n for n in REQUIRED if n not in runup.variables]
    if missing:
        raise InputError(
            f"runup lacks {missing}: not a run-up study result with a peak catalogue (needs {list(REQUIRED)})"
        )
    if "config" not in runup.dims or runup["speed_rpm"].dims != ("config",):
        raise InputError(
            f"runup speed_rpm dims = {runup['speed_rpm'].dims}: not a run-up, must be one speed per "
            f"configuration along ('config',)"
        )
    if not np.issubdtype(runup["speed_rpm"].dtype, np.number):
        raise InputError(f"runup speed_rpm dtype = {runup['speed_rpm'].dtype}: must be numeric [rpm]")
    expected = {
        "line_frequency": {"config", "peak"},
        "peak_amplitude": {"config", "peak", "channel"},
        "peak_phase": {"config", "peak", "channel"},
        "peak_separable": {"config", "peak"},
        "status": {"config"},
    }
    for name, dims in expected.items():
        if name in runup.variables and set(runup[name].dims) != dims:
            raise InputError(f"runup {name} dims = {runup[name].dims}: must be {tuple(sorted(dims))}")
    if runup["peak_kind"].dims != ("peak",):
        raise InputError(f"runup peak_kind dims = {runup['peak_kind'].dims}: must be ('peak',)")
    speed = np.asarray(runup["speed_rpm"].values, dtype=float)
    distinct = np.unique(speed[np.isfinite(speed) & (speed > 0)])
    if distinct.size < min_speeds:
        raise InputError(
            f"runup has {distinct.size} distinct positive speeds in {speed.size} configurations: not a "
            f"run-up, must have >= min_speeds = {min_speeds}"
        )
    channels = [str(c) for c in runup["channel"].values] if "channel" in runup.coords else []
    for family in families:
        absent = [c for c in FAMILIES[family][1] if c not in channels]
        if absent:
            raise InputError(
                f"runup has no interface channel(s) {absent} for family {family!r}: channels are "
                f"{channels} (the run-up must record the interface loads)"
            )


# ----------------------------------------------------------------------------- wheels

#: The dimension of a run-up's design variables that are not along ``config`` alone: the drawn waviness
#: (``<surface>_harmonic``, study/_run.py) and the balls' phases and sizes (``ball``).
_INPUT_DIMS = ("ball",)


def _wheels(runup: xr.Dataset) -> tuple[np.ndarray, list[str]]:
    """(wheel (config,) int, the inputs that tell the wheels apart): configurations are one wheel where
    every input but the speed is the same. Inputs: the coordinates along config (a study labels each
    configuration by its inputs and the parameters it records, study/_run.py) and the drawn waviness and
    ball variables (along config and a ``*_harmonic`` or ``ball`` dimension); not the speed, under
    any name. Wheels are numbered in the order of their first configuration."""
    speed = np.asarray(runup["speed_rpm"].values)
    n = speed.size
    keys: list[list] = [[] for _ in range(n)]
    varying = []
    for name, var in runup.variables.items():
        if name in ("config", "speed_rpm") or not var.dims or var.dims[0] != "config":
            continue
        if name in runup.data_vars and not (
            len(var.dims) == 2 and (var.dims[1].endswith("_harmonic") or var.dims[1] in _INPUT_DIMS)
        ):
            continue  # an output of the run
        values = np.asarray(var.values).reshape(n, -1)
        if var.dims == ("config",) and values.dtype.kind in "fiu" and np.array_equal(values[:, 0], speed):
            continue  # the speed under the design's name for it
        rows = [tuple(str(x) for x in row) if values.dtype.kind in "OUS" else row.tobytes() for row in values]
        for key, row in zip(keys, rows):
            key.append(row)
        if len(set(rows)) > 1:
            varying.append(name)
    first: dict[tuple, int] = {}
    wheel = np.array([first.setdefault(tuple(key), len(first)) for key in keys], np.int64)
    return wheel, varying


def _wheel_label(runup: xr.Dataset, inputs: list[str], config: int) -> str:
    """'static_imbalance = 2e-05 kg m' for the wheel of configuration ``config`` (its 1-D inputs that
    vary between the wheels; the others, drawn waviness, by name)."""
    parts = []
    for name in inputs:
        var = runup[name]
        if var.dims == ("config",):
            unit = var.attrs.get("units", "")
            value = var.values[config]
            text = f"{value:.4g}" if np.asarray(value).dtype.kind in "fiu" else str(value)
            parts.append(f"{name} = {text}" + (f" {unit}" if unit and unit != "1" else ""))
        else:
            parts.append(f"its own {name}")
    return ", ".join(parts) or "(no input varies)"


def _check_wheel_speeds(runup: xr.Dataset, wheel: np.ndarray, inputs: list[str], min_speeds: int) -> None:
    """A ValueError when a wheel of ``runup`` has fewer than ``min_speeds`` distinct positive speeds: the
    model is one wheel's, fitted over its speeds (pooling wheels would average their coefficients)."""
    speed = np.asarray(runup["speed_rpm"].values, dtype=float)
    short = []
    for k in range(int(wheel.max()) + 1):
        mine = speed[wheel == k]
        distinct = np.unique(mine[np.isfinite(mine) & (mine > 0)])
        if distinct.size < min_speeds:
            short.append((k, distinct))
    if not short:
        return
    k, distinct = short[0]
    count = int(wheel.max()) + 1
    listed = ", ".join(f"{v:g}" for v in distinct[:6]) + (", ..." if distinct.size > 6 else "")
    raise InputError(
        f"runup holds {count} wheels (configurations that differ in {', '.join(inputs)}, not only in the speed) "
        f"and the model is fitted per wheel: wheel {k} ({_wheel_label(runup, inputs, int(np.argmax(wheel == k)))}) "
        f"has {distinct.size} distinct positive speed{'s' if distinct.size != 1 else ''} ({listed or 'none'} rpm)"
        + (f", as do {len(short) - 1} other wheels" if len(short) > 1 else "")
        + f": must have >= min_speeds = {min_speeds} (a run-up of each wheel)"
    )


def _joined(parts: list[xr.Dataset], rows: list[np.ndarray], wheel: np.ndarray, inputs: list[str], runup) -> xr.Dataset:
    """The wheels' datasets ``parts`` (``_fit_wheel`` of the configurations ``rows`` each) as one: what is
    along config once, in the run-up's order; everything else along a new ``wheel`` dimension, with the
    wheels' inputs as coordinates along it and ``config_wheel`` (config) the wheel of each configuration."""
    order = np.argsort(np.concatenate(rows), kind="stable")
    data = {}
    for name in parts[0].data_vars:
        if "config" in parts[0][name].dims:
            data[name] = xr.concat([p[name] for p in parts], "config").isel(config=order)
        else:
            data[name] = xr.concat([p[name] for p in parts], "wheel")
    out = xr.Dataset(data, attrs=parts[0].attrs)
    firsts = [int(r[0]) for r in rows]
    coords = {
        "wheel": ("wheel", np.arange(len(parts)), {"long_name": "wheel: configurations alike but for the speed"}),
        "wheel_label": ("wheel", [_wheel_label(runup, inputs, c) for c in firsts], {"long_name": "the wheel's inputs"}),
        "config_wheel": ("config", wheel, {"long_name": "the wheel of each configuration"}),
    }
    for name in inputs:
        if runup[name].dims == ("config",):
            coords[name] = ("wheel", np.asarray(runup[name].values)[firsts], dict(runup[name].attrs))
    out.attrs["wheel_inputs"] = ", ".join(inputs)
    return out.assign_coords(coords)


def _distinct_speeds(speed: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """(line,) the distinct speeds among the usable configurations (config, line) of each line: a speed
    repeated counts once toward min_speeds."""
    return np.array([np.unique(speed[usable[:, k]]).size for k in range(usable.shape[1])], np.int64)


# ----------------------------------------------------------------------------- fit


def _fmt_ratio(q: float) -> str:
    return f"{q:.0f}" if q >= 10 else f"{q:.2g}"


def _ranges(speed: np.ndarray, ratio: np.ndarray, flag: np.ndarray, largest: bool) -> str:
    """Contiguous runs of flagged configurations in speed order, "2400-2600 rpm (x3.1)", joined by ", ";
    the ratio shown is the run's largest (``largest``) or smallest."""
    order = np.argsort(speed, kind="stable")
    s, q, f = speed[order], ratio[order], flag[order]
    runs, i = [], 0
    while i < s.size:
        if not f[i]:
            i += 1
            continue
        j = i
        while j + 1 < s.size and f[j + 1]:
            j += 1
        peak = float(q[i : j + 1].max() if largest else q[i : j + 1].min())
        span = f"{s[i]:.0f}" if s[i] == s[j] else f"{s[i]:.0f}-{s[j]:.0f}"
        runs.append(f"{span} rpm (x{_fmt_ratio(peak)})")
        i = j + 1
    return ", ".join(runs)


def _family_amplitudes(amp, phase):
    """(A, forward, backward) over (config, line) from the family's channels; forward and backward are
    None for an axial family. For two channels X = A_x e^{i phi_x}, Y = A_y e^{i phi_y} the line traces
    an ellipse x + i y = a+ e^{i w t} + conj(a-) e^{-i w t}, a+- = (X +- iY) / 2: a circle |a+| turning
    from +x to +y (forward) plus one |a-| turning back; the semi-major axis |a+| + |a-| is the largest
    radial load of the line over a period, the conservative amplitude."""
    if amp.shape[-1] == 1:
        return amp[..., 0], None, None
    x = amp[..., 0] * np.exp(1j * phase[..., 0])
    y = amp[..., 1] * np.exp(1j * phase[..., 1])
    forward, backward = 0.5 * np.abs(x + 1j * y), 0.5 * np.abs(x - 1j * y)
    return forward + backward, forward, backward


def _coincident_aliases(runup, names, keep) -> dict[str, str]:
    """Lines that are one line under several names (``peak_coincident_with``, e.g. IF_1 and Omega-OF_1:
    the same lattice point): every name but the first in catalogue order is dropped from ``keep`` (in
    place) and listed as an alias of the first, {first: "other, ..."}."""
    if "peak_coincident_with" not in runup.variables:
        return {}
    index = {str(n): k for k, n in enumerate(names)}
    text = np.asarray(runup["peak_coincident_with"].transpose("config", "peak").values).astype(str)
    aliases: dict[str, list[str]] = {}
    for k, name in enumerate(names):
        if not keep[k]:
            continue
        partners = {p for row in text[:, k] for p in row.split(",") if p and p in index}
        first = min([index[p] for p in partners] + [k])
        if first < k and keep[first]:
            keep[k] = False
            aliases.setdefault(str(names[first]), []).append(str(name))
    return {k: ", ".join(v) for k, v in aliases.items()}


class _Settings(NamedTuple):
    """fit_disturbance_model's checked settings."""

    families: tuple[str, ...]
    amplification_factor: float
    min_speeds: int
    min_above_floor: float


class _Lines(NamedTuple):
    """The run-up's lines to fit (every kind but natural), the same for every wheel."""

    names: np.ndarray  # (line,) catalogue names
    kinds: np.ndarray  # (line,) peak kinds
    peaks: np.ndarray  # (line,) their positions along the run-up's peak dimension
    ignored: list[str]  # the natural lines, left out
    aliases: dict[str, str]  # first name -> the other names of the same line


def _speed_tied_lines(runup: xr.Dataset) -> _Lines:
    """The lines of the run-up's catalogue the model can hold: not the natural ones (a mode does not follow
    the speed), and each coincident line once (``_coincident_aliases``)."""
    names = np.asarray(
        runup.indexes["peak"] if "peak" in runup.indexes else [f"peak_{p}" for p in range(runup.sizes["peak"])]
    ).astype(str)
    kinds = np.asarray(runup["peak_kind"].values).astype(str)
    keep = kinds != "natural"
    ignored = names[~keep].tolist()
    aliases = _coincident_aliases(runup, names, keep)  # over every wheel: the same lines in each
    return _Lines(names[keep], kinds[keep], np.nonzero(keep)[0], ignored, aliases)


def fit_disturbance_model(
    runup: xr.Dataset,
    *,
    families=("radial_force", "axial_force", "radial_moment"),
    amplification_factor: float = 2.0,
    min_speeds: int = 3,
    min_above_floor: float = 10.0,
) -> DisturbanceModel:
    """Fit the empirical model A_i(Omega) = C_i Omega^2 (Masterson et al. 2002) to every speed-tied line
    of a run-up, for each family of ``families`` (radial_force: interface_Fx, interface_Fy;
    axial_force: interface_Fz; radial_moment: interface_Mx, interface_My).

    runup: Dataset with ``speed_rpm`` (config) [rpm], ``line_frequency`` (config, peak) [Hz, NaN where
    absent], ``peak_amplitude`` and ``peak_phase`` (config, peak, channel) [N or N m; rad], ``peak_kind``
    (peak); optional ``peak_separable`` (config, peak) bool (default all True) and ``status`` (config)
    int, 0 = ok (default all 0).

    Lines: every kind but "natural" (a mode does not follow the speed). h_i = line_frequency / f_Omega
    where the line is present (finite, > 0 Hz); a line whose ratio varies by more than RATIO_RTOL
    relative, or that is never present, is skipped (``skip_reason``; h NaN).
    Amplitude per configuration: axial, the channel's amplitude; radial, the semi-major axis
    |a+| + |a-| of the line's ellipse in the two channels (the largest radial load over a period), with
    the forward and backward whirl parts |a+|, |a-| kept (forward: turning from +x to +y).
    Fit: over the usable configurations (status 0, line present, separable, finite amplitude, speed
    > 0, and at least ``min_above_floor`` times its floor, ``peak_above_floor``, in one of the family's
    channels where the run-up has it: a line at the floor is no disturbance to model), least squares C = sum(A Omega^2) / sum(Omega^4); a line with fewer than ``min_speeds`` of them
    is skipped (a speed repeated counts once). fit_residual = ||A - C Omega^2|| / ||A|| over them. The
    usable configurations sorted by
    speed where A / (C Omega^2) > amplification_factor form the amplified ranges (resonances the model
    misses), those below 1 / amplification_factor the attenuated ones, each written
    "2400-2600 rpm (x3.1)" with its extreme ratio; a configuration that is not usable neither joins nor
    splits a run.

    Wheels: configurations alike in every input but the speed (the coordinates along config and the
    drawn waviness, ``_wheels``) are one wheel, and each wheel is fitted on its own: a speed x imbalance
    grid gives one C_i table per imbalance (the result's ``wheel`` dimension, its inputs as coordinates
    along it; ``DisturbanceModel.wheel(k)`` one wheel's model), never an average of wheels. Every wheel
    needs ``min_speeds`` distinct positive speeds.

    Returns a DisturbanceModel; ValueError for input that is not a run-up with interface channels.

    Parameters
    ----------
    runup : xarray.Dataset
        a run-up study result (one configuration per speed) with the interface channels.
    families : sequence of str
        among radial_force, axial_force, radial_moment.
    amplification_factor : float
        departure from C Omega^2 that makes an amplified or attenuated range, > 1.
    min_speeds : int
        usable speeds a line needs, >= 2.
    min_above_floor : float
        the amplitude over floor a usable configuration needs, >= 0.

    Returns
    -------
    DisturbanceModel
        the fitted model (``.dataset``, ``.table()``, ``.plot()``).

    Raises
    ------
    ValueError
        input that is not a run-up with interface channels, a wheel with fewer than ``min_speeds``
        distinct speeds, or bad settings.
    """
    settings = _Settings(_check_families(families), amplification_factor, min_speeds, min_above_floor)
    _check_settings(amplification_factor, min_speeds, min_above_floor)
    _check_runup(runup, settings.families, min_speeds)
    wheel, inputs = _wheels(runup)
    _check_wheel_speeds(runup, wheel, inputs, min_speeds)
    lines = _speed_tied_lines(runup)
    if wheel.max() == 0:
        return DisturbanceModel(_fit_wheel(runup, settings, lines))
    if "config" not in runup.indexes:
        runup = runup.assign_coords(config=np.arange(runup.sizes["config"]))
    rows = [np.flatnonzero(wheel == k) for k in range(int(wheel.max()) + 1)]
    parts = [_fit_wheel(runup.isel(config=r), settings, lines) for r in rows]
    return DisturbanceModel(_joined(parts, rows, wheel, inputs, runup))


def _fit_wheel(runup: xr.Dataset, settings: _Settings, lines: _Lines) -> xr.Dataset:
    """The model's dataset (fit_disturbance_model) of one wheel's configurations ``runup``: each line's
    harmonic number, the configurations every family may use, each family's fit, gathered in one dataset."""
    speed_rpm = np.asarray(runup["speed_rpm"].values, dtype=float)
    harmonic, line_reason, present = _harmonic_numbers(runup, lines.peaks, speed_rpm)
    usable = _usable_configurations(runup, lines.peaks, present & np.isfinite(harmonic)[None, :])
    fits = [
        _fit_family(runup, family, lines.peaks, speed_rpm, usable, harmonic, line_reason, settings)
        for family in settings.families
    ]
    return _model_dataset(runup, settings, lines, speed_rpm, harmonic, fits)


def _speed_omega(speed_rpm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f_Omega [Hz], Omega [rad/s], valid: a finite positive speed) of each configuration; Omega in rad/s
    is the unit the empirical coefficients are defined in."""
    f_omega = speed_rpm / 60.0
    return f_omega, 2.0 * np.pi * f_omega, np.isfinite(f_omega) & (f_omega > 0)


def _harmonic_numbers(runup: xr.Dataset, peaks: np.ndarray, speed_rpm: np.ndarray):
    """(harmonic (line,) h_i, NaN where the line is not a fixed multiple of the speed; the reason (line,)
    why not, '' where it is; present (config, line): the line is in the configuration's spectrum)."""
    f_omega, _, valid_speed = _speed_omega(speed_rpm)
    line_hz = np.asarray(runup["line_frequency"].transpose("config", "peak").values, dtype=float)[:, peaks]
    present = np.isfinite(line_hz) & (line_hz > 0) & valid_speed[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(present, line_hz / np.where(valid_speed, f_omega, 1.0)[:, None], np.nan)
    n_line = peaks.size
    harmonic = np.full(n_line, np.nan)
    line_reason = np.full(n_line, "", dtype=object)
    for k in range(n_line):
        r = ratio[present[:, k], k]
        if r.size == 0:
            line_reason[k] = "absent at every speed"
            continue
        h = float(np.median(r))
        spread = float(np.max(np.abs(r - h)) / h)
        if spread > RATIO_RTOL:
            line_reason[k] = (
                f"not a fixed multiple of the speed (line_frequency / f_Omega varies by {spread:.2g} "
                f"relative, more than {RATIO_RTOL:g})"
            )
        else:
            harmonic[k] = h
    return harmonic, line_reason, present


def _usable_configurations(runup: xr.Dataset, peaks: np.ndarray, tied: np.ndarray) -> np.ndarray:
    """(config, line) where any family may use the line: the run converged, the line is present and tied
    to the speed (``tied``) and its peak is separable."""
    n_config, n_line = tied.shape
    status_ok = (
        (np.asarray(runup["status"].values) == Status.CONVERGED)
        if "status" in runup.variables
        else np.ones(n_config, bool)
    )
    if "peak_separable" in runup.variables:
        separable = np.asarray(runup["peak_separable"].transpose("config", "peak").values, dtype=bool)[:, peaks]
    else:
        separable = np.ones((n_config, n_line), bool)
    return status_ok[:, None] & tied & separable


@dataclass(frozen=True)
class _FamilyFit:
    """One family's fit over one wheel's configurations (_fit_family): (line,) unless said."""

    amplitude: np.ndarray  # (config, line) A [N or N m]
    forward: np.ndarray | None  # (config, line) |a+|, None for an axial family
    backward: np.ndarray | None  # (config, line) |a-|
    coefficient: np.ndarray  # C, NaN where not fitted
    residual: np.ndarray
    forward_fraction: np.ndarray
    speed_min_rpm: np.ndarray
    speed_max_rpm: np.ndarray
    n_speeds: np.ndarray
    amplified: np.ndarray  # str ranges
    attenuated: np.ndarray
    reason: np.ndarray  # why not fitted, '' if fitted
    usable: np.ndarray  # (config, line)
    model_ratio: np.ndarray  # (config, line) A / (C Omega^2)


def _channel_values(runup: xr.Dataset, name: str, channels, peaks: np.ndarray) -> np.ndarray:
    """(config, line, channel) of the run-up variable ``name`` in the family's ``channels``."""
    values = runup[name].sel(channel=list(channels)).transpose("config", "peak", "channel").values
    return np.asarray(values, dtype=float)[:, peaks]


def _fit_family(runup, family, peaks, speed_rpm, base_usable, harmonic, line_reason, settings: _Settings):
    """One family's fit (_FamilyFit) over one wheel's configurations: its amplitudes, the configurations
    it uses, the least-squares coefficients and each line's summary."""
    channels = FAMILIES[family][1]
    a, forward, backward = _family_amplitudes(
        _channel_values(runup, "peak_amplitude", channels, peaks), _channel_values(runup, "peak_phase", channels, peaks)
    )
    usable = base_usable & np.isfinite(a)
    if "peak_above_floor" in runup.variables:
        above = _channel_values(runup, "peak_above_floor", channels, peaks)
        usable &= np.nanmax(np.where(np.isfinite(above), above, -np.inf), axis=-1) >= settings.min_above_floor
    if forward is not None:
        usable &= np.isfinite(forward) & np.isfinite(backward)
    n_speeds = _distinct_speeds(speed_rpm, usable)
    c, fit, residual, forward_fraction, model_ratio = _least_squares(
        speed_rpm, a, forward, usable, n_speeds >= settings.min_speeds
    )
    summary = _line_summaries(
        speed_rpm, usable, model_ratio, c, fit, n_speeds, np.isfinite(harmonic), line_reason, settings
    )
    return _FamilyFit(
        amplitude=a,
        forward=forward,
        backward=backward,
        coefficient=np.where(fit, c, np.nan),
        residual=np.where(fit, residual, np.nan),
        forward_fraction=forward_fraction,
        n_speeds=n_speeds,
        usable=usable,
        model_ratio=model_ratio,
        **summary,
    )


def _least_squares(speed_rpm, a, forward, usable, fit):
    """(c (line,) C = sum(A Omega^2) / sum(Omega^4) over the usable configurations, fit (line,) where it
    was fitted: ``fit`` and a finite C; residual ||A - C Omega^2|| / ||A||; forward_fraction C+ / C of a
    radial line, NaN for an axial one; model_ratio (config, line) A / (C Omega^2), NaN where C <= 0)."""
    _, omega, valid_speed = _speed_omega(speed_rpm)
    n_line = a.shape[1]
    w = np.where(valid_speed, omega, 0.0)[:, None] ** 2  # Omega^2, (config, 1)
    au = np.where(usable, a, 0.0)
    wu = np.where(usable, w, 0.0)
    num, den = (au * wu).sum(axis=0), (wu * wu).sum(axis=0)
    c = np.full(n_line, np.nan)
    np.divide(num, den, out=c, where=fit & (den > 0))
    fit = fit & np.isfinite(c)
    dev = np.sqrt((np.where(usable, a - np.nan_to_num(c) * w, 0.0) ** 2).sum(axis=0))
    norm = np.sqrt((au**2).sum(axis=0))
    residual = np.where(norm > 0, dev / np.where(norm > 0, norm, 1.0), 0.0)  # all-zero amplitudes: C = 0, exact
    forward_fraction = np.full(n_line, np.nan)
    if forward is not None:
        num_f = (np.where(usable, forward, 0.0) * wu).sum(axis=0)
        np.divide(num_f, num, out=forward_fraction, where=fit & (num > 0))
    with np.errstate(invalid="ignore", divide="ignore"):
        model_ratio = a / (np.where(fit & (c > 0), c, np.nan)[None, :] * np.where(valid_speed[:, None], w, np.nan))
    return c, fit, residual, forward_fraction, model_ratio


def _line_summaries(speed_rpm, usable, model_ratio, c, fit, n_speeds, tied, line_reason, settings: _Settings) -> dict:
    """Each line's speed span, amplified and attenuated ranges (``_ranges``) and, for a line not fitted,
    the reason: _FamilyFit's speed_min_rpm, speed_max_rpm, amplified, attenuated, reason."""
    n_line = c.size
    out = {
        "speed_min_rpm": np.full(n_line, np.nan),
        "speed_max_rpm": np.full(n_line, np.nan),
        "amplified": np.full(n_line, "", dtype=object),
        "attenuated": np.full(n_line, "", dtype=object),
        "reason": np.full(n_line, "", dtype=object),
    }
    factor = settings.amplification_factor
    for k in range(n_line):
        if not tied[k]:
            out["reason"][k] = line_reason[k]
            continue
        if not fit[k]:
            out["reason"][k] = (
                f"too few usable speeds ({int(n_speeds[k])} < min_speeds = {settings.min_speeds}; usable: status 0, "
                f"line present, separable, finite amplitude, >= {settings.min_above_floor:g} x floor)"
            )
            continue
        s = speed_rpm[usable[:, k]]
        out["speed_min_rpm"][k], out["speed_max_rpm"][k] = float(s.min()), float(s.max())
        if c[k] > 0:
            q = model_ratio[usable[:, k], k]
            out["amplified"][k] = _ranges(s, q, q > factor, largest=True)
            out["attenuated"][k] = _ranges(s, q, q < 1.0 / factor, largest=False)
    return out


def _model_dataset(runup, settings: _Settings, lines: _Lines, speed_rpm, harmonic, fits: list[_FamilyFit]):
    """The model's dataset of one wheel: the harmonic numbers, the families' fits ``fits`` (in the order of
    settings.families) and their amplitudes, with the lines and the speeds as coordinates."""
    families, amplification_factor = settings.families, settings.amplification_factor

    def stacked(field):  # (family, line) from each family's (line,)
        return np.stack([getattr(f, field) for f in fits])

    coefficient, residual, forward_fraction = stacked("coefficient"), stacked("residual"), stacked("forward_fraction")
    speed_min, speed_max, n_speeds = stacked("speed_min_rpm"), stacked("speed_max_rpm"), stacked("n_speeds")
    amplified, attenuated, reason = stacked("amplified"), stacked("attenuated"), stacked("reason")
    usable_all = np.stack([f.usable.T for f in fits])  # (family, line, config)
    model_ratio = np.stack([f.model_ratio.T for f in fits])
    per_family = {family: (f.amplitude, f.forward, f.backward) for family, f in zip(families, fits)}
    fam_kind = [FAMILIES[f][0] for f in families]
    dims2 = ("family", "line")
    data = {
        "harmonic_number": (
            "line",
            harmonic,
            {"units": "1", "long_name": "line frequency over the wheel speed frequency f_Omega = speed_rpm / 60"},
        ),
        "structure_crossings": (
            "line",
            _structure_crossings(runup, harmonic, speed_rpm),
            {
                "long_name": "speeds at which the line crosses a mode of the mounting structure (docs/model.md "
                "section 17): '<f> Hz at <speed> rpm'; '' without one in the run-up's speed range"
            },
        ),
    }
    for kind in ("force", "moment"):
        if kind in fam_kind:
            mask = np.array([k == kind for k in fam_kind])[:, None]
            data[f"{kind}_coefficient"] = (
                dims2,
                np.where(mask, coefficient, np.nan),
                {
                    "units": COEFFICIENT_UNITS[kind],
                    "long_name": f"{kind} coefficient C_i of the empirical model A_i = C_i Omega^2 (Omega in rad/s); "
                    f"NaN for the {'moment' if kind == 'force' else 'force'} families",
                },
            )
    data.update(
        {
            "fit_residual": (
                dims2,
                residual,
                {"units": "1", "long_name": "relative residual ||A - C Omega^2|| / ||A||"},
            ),
            "forward_fraction": (
                dims2,
                forward_fraction,
                {
                    "units": "1",
                    "long_name": "forward-whirl share C+ / C of a radial line (1 forward circle, 0 backward, "
                    "0.5 straight-line); NaN for the axial family",
                },
            ),
            "speed_min_rpm": (dims2, speed_min, {"units": "rpm", "long_name": "lowest speed used in the fit"}),
            "speed_max_rpm": (dims2, speed_max, {"units": "rpm", "long_name": "highest speed used in the fit"}),
            "n_speeds": (dims2, n_speeds, {"units": "1", "long_name": "distinct speeds used in the fit"}),
            "amplified_ranges": (
                dims2,
                amplified.astype(str),
                {"long_name": f"speed ranges where A / (C Omega^2) > {amplification_factor:g}, with the largest ratio"},
            ),
            "attenuated_ranges": (
                dims2,
                attenuated.astype(str),
                {
                    "long_name": f"speed ranges where A / (C Omega^2) < 1/{amplification_factor:g}, with the smallest ratio"
                },
            ),
            "skip_reason": (dims2, reason.astype(str), {"long_name": "why the line was not fitted ('' if fitted)"}),
            "model_ratio": (
                ("family", "line", "config"),
                model_ratio,
                {"units": "1", "long_name": "amplitude over the fitted model, A / (C Omega^2)"},
            ),
            "usable": (
                ("family", "line", "config"),
                usable_all,
                {"long_name": "configuration used in the fit (status 0, line present, separable, finite amplitude)"},
            ),
        }
    )
    data.update(_amplitude_variables(families, per_family))
    attrs = _attributes(settings, lines)
    attrs.update({k: str(runup.attrs[k]) for k in RUNUP_ATTRS if k in runup.attrs})
    return xr.Dataset(data, coords=_coordinates(runup, families, lines, speed_rpm), attrs=attrs)


def _structure_modes(runup: xr.Dataset) -> np.ndarray:
    """The run-up's structure modes [Hz] (its ``structure_mode_frequency_hz`` attribute, system.structure_attrs)."""
    text = str(runup.attrs.get("structure_mode_frequency_hz", "")).strip()
    return np.array([float(x) for x in text.split(",") if x.strip()]) if text else np.zeros(0)


def _structure_crossings(runup: xr.Dataset, harmonic: np.ndarray, speed_rpm: np.ndarray) -> np.ndarray:
    """(line,) str: where each line (harmonic number h: frequency h speed / 60) crosses a structure mode f
    inside the run-up's speeds, "60 Hz at 3600 rpm; ...". There a line fitted as C Omega^2 is the coupled
    wheel's, amplified by the mode: the table says so beside its amplified ranges."""
    modes = _structure_modes(runup)
    finite = speed_rpm[np.isfinite(speed_rpm) & (speed_rpm > 0)]
    out = np.full(len(harmonic), "", dtype=object)
    if modes.size == 0 or finite.size == 0:
        return out.astype(str)
    low, high = finite.min(), finite.max()
    for k, h in enumerate(harmonic):
        if np.isfinite(h) and h > 0:
            crossing = 60.0 * modes / h
            inside = (crossing >= low) & (crossing <= high)
            out[k] = "; ".join(f"{f:g} Hz at {c:.0f} rpm" for f, c in zip(modes[inside], crossing[inside]))
    return out.astype(str)


def _amplitude_variables(families, per_family) -> dict:
    """The families' amplitudes (line, config) the fit saw: ``<family>_amplitude`` and, for a radial family,
    its whirl parts ``<family>_forward``, ``<family>_backward``."""
    data = {}
    for family in families:
        kind = FAMILIES[family][0]
        a, forward, backward = per_family[family]
        unit = AMPLITUDE_UNITS[kind]
        label = family.replace("_", " ")
        data[f"{family}_amplitude"] = (
            ("line", "config"),
            a.T,
            {
                "units": unit,
                "long_name": f"{label} amplitude of the line"
                + (" (semi-major axis |a+| + |a-| of its ellipse)" if forward is not None else ""),
            },
        )
        if forward is not None:
            data[f"{family}_forward"] = (
                ("line", "config"),
                forward.T,
                {"units": unit, "long_name": f"forward whirl {label} amplitude |a+| (turning from +x to +y)"},
            )
            data[f"{family}_backward"] = (
                ("line", "config"),
                backward.T,
                {"units": unit, "long_name": f"backward whirl {label} amplitude |a-|"},
            )
    return data


def _coordinates(runup, families, lines: _Lines, speed_rpm) -> dict:
    """The model dataset's coordinates: the families and their units, the lines, their kinds and aliases, the speeds."""
    names, kinds, aliases = lines.names, lines.kinds, lines.aliases
    fam_kind = [FAMILIES[f][0] for f in families]
    coords = {
        "family": ("family", list(families)),
        "line": ("line", names.tolist()),
        "line_kind": ("line", kinds.tolist()),
        "line_aliases": (
            "line",
            [aliases.get(str(n), "") for n in names],
            {"long_name": "other catalogue names of the same line (same frequency at every speed)"},
        ),
        "coefficient_unit": ("family", [COEFFICIENT_UNITS[k] for k in fam_kind]),
        "amplitude_unit": ("family", [AMPLITUDE_UNITS[k] for k in fam_kind]),
        "speed_rpm": ("config", speed_rpm, {"units": "rpm", "long_name": "wheel speed"}),
    }
    if "config" in runup.indexes:
        coords["config"] = ("config", np.asarray(runup.indexes["config"]))
    return coords


def _attributes(settings: _Settings, lines: _Lines) -> dict:
    """The model dataset's attributes: its source and the settings it was fitted with."""
    families, amplification_factor, min_speeds, min_above_floor = settings
    ignored = lines.ignored
    attrs = {
        "title": "empirical harmonic disturbance model A_i = C_i Omega^2",
        "summary": "the empirical harmonic disturbance model of a reaction wheel (Masterson et al. 2002) fitted to a "
        "run-up: per load family and line the harmonic number h_i and the coefficient C_i of A_i = C_i Omega^2 "
        "(Omega in rad/s), with the fits' residuals and the speed ranges where the lines leave the model",
        "source": _SOURCE,
        "amplification_factor": float(amplification_factor),
        "min_speeds": int(min_speeds),
        "min_above_floor": float(min_above_floor),
        "ratio_rtol": RATIO_RTOL,
        "ignored_lines": ", ".join(ignored),
        "ignored_reason": "natural-frequency lines: their frequency does not follow the speed",
        "radial_amplitude": "semi-major axis |a+| + |a-| of the line's ellipse, a+- = (X +- iY) / 2 with "
        "X = A_x e^(i phi_x), Y = A_y e^(i phi_y): the largest radial load over a period",
    }
    return attrs


# ----------------------------------------------------------------------------- result


def is_disturbance_model(ds) -> bool:
    """Whether ``ds`` is a disturbance model's dataset (fit_disturbance_model's, or one read back from
    ``mwa disturbance --dataset``): dims family and line, with harmonic_number and fit_residual. The one
    test of it: DisturbanceModel, the exports and the report ask it.

    Parameters
    ----------
    ds : Any
        what to test.

    Returns
    -------
    bool
        True for a disturbance model's dataset.
    """
    return (
        isinstance(ds, xr.Dataset)
        and {"family", "line"} <= set(ds.dims)
        and "harmonic_number" in ds
        and "fit_residual" in ds
    )


@dataclass(frozen=True, eq=False)
class DisturbanceModel:
    """The fitted empirical model (fit_disturbance_model). ``dataset`` (dims family, line; config for
    the per-configuration amplitudes) holds everything and round-trips through NetCDF:
    DisturbanceModel(read_dataset(path)) is the same model."""

    dataset: xr.Dataset

    def __post_init__(self):
        if not is_disturbance_model(self.dataset):
            raise InputError(
                "dataset is not a disturbance model: must have dims family, line and harmonic_number, "
                "fit_residual (from fit_disturbance_model)"
            )

    @property
    def families(self) -> tuple[str, ...]:
        return tuple(str(f) for f in self.dataset["family"].values)

    @property
    def n_wheels(self) -> int:
        """How many wheels the model holds: 1, or the size of its ``wheel`` dimension (a run-up of several
        wheels, e.g. a speed x imbalance grid, is fitted per wheel)."""
        return int(self.dataset.sizes.get("wheel", 1))

    def wheel(self, index: int) -> DisturbanceModel:
        """The model of wheel ``index`` alone (its coefficients and its configurations), as a run-up of
        that wheel alone would give it; the model itself when it holds one wheel.

        Parameters
        ----------
        index : int
            the wheel, 0 .. n_wheels - 1 (``wheel_label`` says what each is).

        Returns
        -------
        DisturbanceModel
            the wheel's model (its inputs in the attribute ``wheel``).

        Raises
        ------
        ValueError
            an index out of range.
        """
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.n_wheels:
            raise InputError(f"wheel = {index!r} is out of range: must be an integer in [0, {self.n_wheels - 1}]")
        ds = self.dataset
        if "wheel" not in ds.dims:
            return self
        inputs = [n for n in str(ds.attrs.get("wheel_inputs", "")).split(", ") if n in ds.coords]
        one = ds.isel(wheel=int(index)).isel(config=np.flatnonzero(ds["config_wheel"].values == index))
        label = str(one["wheel_label"].values)
        one = one.drop_vars(["wheel", "wheel_label", "config_wheel", *inputs])
        one.attrs = {k: v for k, v in one.attrs.items() if k != "wheel_inputs"}
        one.attrs["wheel"] = f"wheel {int(index)} of {self.n_wheels}: {label}"
        return DisturbanceModel(one)

    def _wheel_columns(self, index: int) -> dict:
        """The columns that name wheel ``index`` in a table of several wheels: its number and its inputs
        (``name [unit]``)."""
        ds = self.dataset
        columns = {"wheel": int(index)}
        for name in str(ds.attrs.get("wheel_inputs", "")).split(", "):
            if name in ds.coords and ds[name].dims == ("wheel",):
                unit = ds[name].attrs.get("units", "")
                value = ds[name].values[index]
                columns[f"{name} [{unit}]" if unit and unit != "1" else name] = (
                    value.item() if hasattr(value, "item") else value
                )
        return columns

    def _family(self, family) -> str:
        if family not in self.families:
            raise InputError(f"family = {family!r} is not in this model: must be one of {list(self.families)}")
        return family

    @property
    def coefficient(self) -> xr.DataArray:
        """C_i (family, line), force families in kg m and moment families in kg m2 (coordinate
        ``coefficient_unit``; no units attribute, the array mixes two)."""
        ds = self.dataset
        c = xr.full_like(ds["fit_residual"], np.nan)
        for kind in ("force", "moment"):
            if f"{kind}_coefficient" in ds:
                c = c.fillna(ds[f"{kind}_coefficient"])
        c.attrs = {"long_name": "coefficient C_i of A_i = C_i Omega^2 (unit: coefficient_unit)"}
        return c.assign_coords(coefficient_unit=ds["coefficient_unit"]).rename("coefficient")

    def _stack(self, variables, families, long_name) -> xr.DataArray:
        ds = self.dataset
        values = np.stack([np.asarray(ds[v].transpose("line", "config").values, dtype=float) for v in variables])
        coords = {
            "family": list(families),
            "line": ds["line"],
            "config": ds["config"],
            "speed_rpm": ds["speed_rpm"],
            "amplitude_unit": ("family", [str(ds["amplitude_unit"].sel(family=f).values) for f in families]),
        }
        return xr.DataArray(
            values,
            dims=("family", "line", "config"),
            coords=coords,
            attrs={"long_name": f"{long_name} (unit: amplitude_unit)"},
        )

    @property
    def amplitudes(self) -> xr.DataArray:
        """The amplitudes A (family, line, config) the fit saw, N or N m by family (coordinate
        ``amplitude_unit``; no units attribute, the array may mix two), with coordinates speed_rpm
        (config) and usable (family, line, config: used in the fit)."""
        a = self._stack(
            [f"{f}_amplitude" for f in self.families],
            self.families,
            "line amplitude (radial: semi-major axis of the ellipse)",
        )
        return a.assign_coords(usable=self.dataset["usable"].transpose("family", "line", "config")).rename("amplitude")

    @property
    def whirl(self) -> xr.Dataset:
        """Forward and backward whirl amplitudes |a+|, |a-| (family, line, config) of the radial families
        (their sum is the amplitude; forward turns from +x to +y), coordinate ``amplitude_unit``."""
        radial = [f for f in self.families if f"{f}_forward" in self.dataset]
        if not radial:
            raise InputError(f"the model has no radial family (families: {list(self.families)}): no whirl split")
        return xr.Dataset(
            {
                part: self._stack([f"{f}_{part}" for f in radial], radial, f"{part} whirl amplitude")
                for part in ("forward", "backward")
            }
        )

    def table(self, family: str | None = None) -> pd.DataFrame:
        """The fitted lines as a DataFrame (TABLE_COLUMNS): family, line, h, C, unit, fit_residual,
        speed_min_rpm, speed_max_rpm, n_speeds, amplified_ranges, attenuated_ranges; the families in
        the model's order, then C descending. ``family``: only that one. A model of several wheels: each
        wheel's table in turn, its rows led by the columns ``wheel`` and the wheel's inputs
        (``static_imbalance [kg m]``, ...)."""
        if self.n_wheels > 1:
            return self._per_wheel(lambda model: model.table(family))
        families = self.families if family is None else (self._family(family),)
        ds, coefficient = self.dataset, self.coefficient
        rows = []
        for f in families:
            c = np.asarray(coefficient.sel(family=f).values, dtype=float)
            one = ds.sel(family=f)
            for k in np.argsort(-np.where(np.isfinite(c), c, -np.inf), kind="stable"):
                if not np.isfinite(c[k]):
                    continue
                rows.append(
                    {
                        "family": f,
                        "line": str(ds["line"].values[k]),
                        "h": float(ds["harmonic_number"].values[k]),
                        "C": float(c[k]),
                        "unit": str(one["coefficient_unit"].values),
                        "fit_residual": float(one["fit_residual"].values[k]),
                        "speed_min_rpm": float(one["speed_min_rpm"].values[k]),
                        "speed_max_rpm": float(one["speed_max_rpm"].values[k]),
                        "n_speeds": int(one["n_speeds"].values[k]),
                        "amplified_ranges": str(one["amplified_ranges"].values[k]),
                        "attenuated_ranges": str(one["attenuated_ranges"].values[k]),
                        "aliases": str(ds["line_aliases"].values[k]) if "line_aliases" in ds else "",
                        "structure_crossings": str(ds["structure_crossings"].values[k])
                        if "structure_crossings" in ds
                        else "",
                    }
                )
        return pd.DataFrame(rows, columns=list(TABLE_COLUMNS))

    def skipped(self, family: str | None = None) -> pd.DataFrame:
        """The lines not fitted: columns family, line, reason (natural lines are listed in
        dataset.attrs['ignored_lines'] instead); with several wheels led by the wheel's columns, as ``table``."""
        if self.n_wheels > 1:
            return self._per_wheel(lambda model: model.skipped(family))
        families = self.families if family is None else (self._family(family),)
        reason = self.dataset["skip_reason"]
        rows = [
            {"family": f, "line": str(line), "reason": str(r)}
            for f in families
            for line, r in zip(self.dataset["line"].values, reason.sel(family=f).values)
            if str(r)
        ]
        return pd.DataFrame(rows, columns=["family", "line", "reason"])

    def _per_wheel(self, table) -> pd.DataFrame:
        """``table(model)`` of each wheel's model, led by its wheel columns, one after the other."""
        frames = []
        for k in range(self.n_wheels):
            frame = table(self.wheel(k))
            for position, (name, value) in enumerate(self._wheel_columns(k).items()):
                frame.insert(position, name, [value] * len(frame))
            frames.append(frame)
        return pd.concat(frames, ignore_index=True)

    def plot(self, *, family: str = "radial_force", top: int = 6, axes=None, wheel: int | None = None):
        """plot_disturbance_model(self, ...): C_i against h_i and the ``top`` largest lines over speed, of
        ``wheel`` (needed when the model holds several: ``n_wheels``)."""
        from ..plotting import plot_disturbance_model

        if wheel is None and self.n_wheels > 1:
            raise InputError(
                f"the model holds {self.n_wheels} wheels: name the one to plot (wheel = 0 .. {self.n_wheels - 1})"
            )
        return plot_disturbance_model(self.wheel(wheel or 0), family=family, top=top, axes=axes)

"""The speed of a record from its 1x line, with its standard uncertainty and the drift check (identify/_lines.py,
step 1 of its docstring)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from .._errors import InputError
from ._record_signal import CLEAR_ABOVE_FLOOR, _cleaned, _fit_frequency, _floor_factor, _number, _signal, _Spectrum

#: The 1x line's search range about the stated speed, relative (a stated speed may be off by ~1 %).
SPEED_SEARCH = 0.02
#: Sub-windows of the drift check.
DRIFT_WINDOWS = 4
#: The channels of the 1x line (the imbalance's radial force and moment).
RADIAL_CHANNELS = ("interface_Fx", "interface_Fy", "interface_Mx", "interface_My")


# ----------------------------------------------------------------------------- speed


@dataclasses.dataclass(frozen=True)
class SpeedEstimate:
    """A record's speed (``estimate_speed``): ``speed_rpm`` [rpm] and its ``standard_uncertainty_rpm``;
    ``speed_rpm_stated``; ``window_speeds_rpm`` and ``window_uncertainties_rpm`` the same fit in each
    sub-window [rpm]; ``drift`` (max - min) / speed of the window speeds [1]; ``omega_above_floor`` the 1x
    line's amplitude over its floor (largest channel) [1]; ``source`` "1x line" or "tacho" (the 1x line
    at the floor, the tachometer's mean)."""

    speed_rpm: float
    standard_uncertainty_rpm: float
    speed_rpm_stated: float
    window_speeds_rpm: np.ndarray
    window_uncertainties_rpm: np.ndarray
    drift: float
    omega_above_floor: float
    source: str


def estimate_speed(
    time_s,
    channels: Mapping[str, np.ndarray],
    speed_rpm_stated: float,
    *,
    tacho_rpm=None,
    line_ratios: Sequence[float] = (),
    search: float = SPEED_SEARCH,
    n_windows: int = DRIFT_WINDOWS,
    max_drift: float | None = 2e-3,
    record: str = "the record",
) -> SpeedEstimate:
    """The true speed of a record from its 1x line (module docstring, step 1), with its uncertainty and
    the drift check.

    Parameters
    ----------
    time_s : array_like
        (N,) uniform sample times [s] (any start).
    channels : mapping
        model channel name -> (N,) samples [N, N m]; the radial interface channels present are fitted
        jointly (all channels where none is).
    speed_rpm_stated : float
        the stated speed [rpm], > 0: the search starts there (or at the tacho's mean).
    tacho_rpm : array_like, optional
        (N,) the tachometer [rpm]: its mean starts the search, and is the speed where the 1x line is not
        clear of the floor.
    line_ratios : sequence of float
        the other catalogue lines as multiples of the speed, fitted out of the record before the 1x line's
        frequency is (their leakage would bias it).
    search : float
        the search range about the start, relative, in (0, 0.2].
    n_windows : int
        sub-windows of the drift check, >= 2.
    max_drift : float or None
        the largest speed drift over the record, relative (None: no check).
    record : str
        the record's name, for the errors.

    Returns
    -------
    SpeedEstimate
        the speed [rpm], its standard uncertainty, the sub-window speeds and the drift.

    Raises
    ------
    ValueError
        bad input; a 1x line at the floor without a tacho; a speed that drifts by more than ``max_drift``
        (beyond three standard uncertainties of the spread).
    """
    t, names, x = _signal(time_s, channels, record)
    stated = _number(speed_rpm_stated, "speed_rpm_stated", 0.0, record=record)
    search = _number(search, "search", 0.0, 0.2, record=record)
    if isinstance(n_windows, bool) or not isinstance(n_windows, (int, np.integer)) or n_windows < 2:
        raise InputError(f"record {record}: n_windows = {n_windows!r} is out of range: must be an integer >= 2")
    if max_drift is not None:
        max_drift = _number(max_drift, "max_drift", 0.0, 1.0, record=record)
    tacho = None
    if tacho_rpm is not None:
        tacho = np.asarray(tacho_rpm, float)
        if tacho.shape != t.shape or not np.all(np.isfinite(tacho)) or not tacho.mean() > 0:
            raise InputError(
                f"record {record}: tacho_rpm (shape {tacho.shape}) must be {t.size} finite samples, mean > 0 rpm"
            )
    ratios = np.asarray(list(line_ratios), float).ravel()
    use = [k for k, c in enumerate(names) if c in RADIAL_CHANNELS] or list(range(len(names)))
    xs = x[:, use]
    start = (tacho.mean() if tacho is not None else stated) / 60.0
    spectrum = _Spectrum.of(t, xs)
    nyquist = 0.5 / (t[-1] / (t.size - 1))
    lo, hi = start * (1 - search), min(start * (1 + search), 0.95 * nyquist)
    if not lo < hi:
        raise InputError(
            f"record {record}: the stated speed {stated:g} rpm puts the 1x line above the Nyquist frequency"
        )
    swept = np.arange(lo, hi + spectrum.bin_hz, spectrum.bin_hz)
    others = ratios[np.abs(ratios - 1.0) > 1e-9] * start
    sigma2 = spectrum.noise([start], np.r_[swept, others])[0]
    grid = np.arange(lo, hi, spectrum.df)
    snr2 = spectrum.at(grid) / (sigma2 * spectrum.sum_w2)  # (grid, C): line power over noise power
    f0 = float(grid[np.argmax(snr2.sum(axis=1))])
    hz = np.r_[f0, others * f0 / start]
    hz = np.where((hz > 0) & (hz < nyquist), hz, np.nan)
    clean, fit = _cleaned(t, xs, hz, 0)
    residual = fit["residual"].values
    sigma2 = _Spectrum.of(t, residual).noise([f0], hz)[0]
    amplitude = fit["line_amplitude"].values[0, 0]
    floor = math.sqrt(2.0) * _floor_factor(spectrum) * np.sqrt(sigma2 * fit["line_variance_inflation"].values[0, 0])
    above = float(np.max(np.where(floor > 0, amplitude / np.where(floor > 0, floor, 1.0), np.inf)))
    n_win = t.size // n_windows
    if above < CLEAR_ABOVE_FLOOR:
        if tacho is None:
            raise InputError(
                f"record {record}: the 1x line (about {60 * f0:.6g} rpm) is only {above:.3g} times its noise floor "
                f"in {', '.join(names[k] for k in use)} (needs >= {CLEAR_ABOVE_FLOOR:g}): the speed cannot be "
                "estimated from it; give a tachometer channel (campaign.channels.speed)"
            )
        parts = [tacho[k * n_win : (k + 1) * n_win] for k in range(n_windows)]
        window = np.array([p.mean() for p in parts])
        window_u = np.array([p.std(ddof=1) / math.sqrt(p.size) for p in parts])
        speed, u_speed = float(tacho.mean()), float(tacho.std(ddof=1) / math.sqrt(tacho.size))
        source = "tacho"
    else:
        f, u = _fit_frequency(t, clean, f0, sigma2)
        window, window_u = np.empty(n_windows), np.empty(n_windows)
        for k in range(n_windows):
            part = slice(k * n_win, (k + 1) * n_win)
            tk = t[part] - t[part][0]
            window[k], window_u[k] = _fit_frequency(tk, clean[part], f, sigma2)
        speed, u_speed, window, window_u = 60 * f, 60 * u, 60 * window, 60 * window_u
        source = "1x line"
    i, j = int(np.argmax(window)), int(np.argmin(window))
    spread = float(window[i] - window[j])
    if max_drift is not None and spread - 3.0 * math.hypot(window_u[i], window_u[j]) > max_drift * speed:
        listed = ", ".join(f"{v:.6g}" for v in window)
        raise InputError(
            f"record {record}: the speed drifts by {spread / speed:.3g} relative over the record (the 1x line in "
            f"{n_windows} windows: {listed} rpm), more than max_drift = {max_drift:g}: not a steady speed"
        )
    return SpeedEstimate(speed, u_speed, stated, window, window_u, spread / speed, above, source)

"""One-sided power spectral densities (Welch's method) of simulated force/moment records, and the
cumulative RMS over frequency.

The amplitude spectrum (_spectrum.py) reads discrete lines; a density is what microvibration budgets
are written in (broadband floors, random-vibration specifications) and what integrates to the signal's
variance, which the cumulative RMS shows frequency by frequency.
"""

from __future__ import annotations

import re

import numpy as np
import xarray as xr
from scipy.signal import get_window, welch

from .._errors import InputError
from ._spectrum import _time_step

PSD_WINDOWS = ("hann", "hamming", "blackman", "blackmanharris", "flattop", "boxcar")
PSD_DIM = "psd_frequency"  # not "frequency": a dataset may also hold an amplitude spectrum on that dim
MIN_SEGMENT = 4  # samples: the shortest segment whose window is not all zeros at both ends

_PREFIX = "one-sided power spectral density of "
_PER_CHANNEL = " (in each channel's channel_unit squared per Hz, see psd_unit)"
_FACTOR = re.compile(r"^([A-Za-z_%][A-Za-z_%]*)(?:\^?([+-]?\d+))?$")


def _unit_power(unit: str, power: int, extra: dict[str, int] | None = None) -> str:
    """UDUNITS product string of ``unit`` raised to ``power`` times the ``extra`` factors
    ({"Hz": -1} for a per-Hz density): "N m" -> "N2 m2 Hz-1". Factors may be separated by spaces, "."
    or "*", carry an integer exponent ("m2", "m^2", "s-1") and one "/" divides; anything else is
    kept whole in parentheses, "(unit)2 Hz-1", which UDUNITS also reads."""
    exponents: dict[str, int] = {}
    text = unit.strip()
    parsed = True
    if text not in ("", "1", "-"):
        parts = text.split("/")
        if len(parts) > 2:
            parsed = False
        for sign, part in zip((1, -1), parts):
            factors = [f for f in re.split(r"[\s.*]+", part.strip()) if f]
            if not factors:
                parsed = False
            for factor in factors:
                match = _FACTOR.match(factor)
                if match is None:
                    parsed = False
                    break
                name, exponent = match.group(1), int(match.group(2) or 1)
                exponents[name] = exponents.get(name, 0) + sign * exponent * power
    if not parsed:
        exponents = {f"({text})": power}
    for name, exponent in (extra or {}).items():
        exponents[name] = exponents.get(name, 0) + exponent
    terms = [name if e == 1 else f"{name}{e}" for name, e in exponents.items() if e != 0]
    return " ".join(terms) if terms else "1"


def _check_window(window) -> None:
    if window not in PSD_WINDOWS:
        raise InputError(f"window = {window!r} is not supported: must be one of {list(PSD_WINDOWS)}")


def power_spectral_density(
    x: xr.DataArray, *, dim: str = "time", segment_s: float | None = None, window: str = "hann", overlap: float = 0.5
) -> xr.DataArray:
    """One-sided power spectral density of ``x`` along ``dim`` (time in s, uniform, >= 16 samples) by
    Welch's method (scipy.signal.welch: segments of nperseg samples overlapping by noverlap, each with
    its mean removed (detrend "constant") and windowed, their periodograms averaged; scaling "density").

    segment_s [s]: segment length, nperseg = round(segment_s / dt) in [4, record length]; default a
    quarter of the record rounded to the nearest power of two samples (about 7 segments at 50 %
    overlap: a variance-resolution compromise). window: one of PSD_WINDOWS (periodic form).
    overlap: fraction of a segment shared with the next, in [0, 1); noverlap = round(overlap * nperseg).

    Returns ``x`` with ``dim`` replaced by ``psd_frequency`` [Hz] (0 .. Nyquist, spacing fs / nperseg),
    other dims and the coordinates not along ``dim`` kept. units: the signal's unit squared per Hz in
    UDUNITS form ("N" -> "N2 Hz-1", "N m" -> "N2 m2 Hz-1"); if ``x`` has a per-channel
    ``channel_unit`` coordinate (channels of different units), that coordinate is kept, a
    ``psd_unit`` coordinate along channel holds each channel's density unit, and the density has no
    units attribute but units_by_channel = "psd_unit" (io/_cf.py writes it split by unit). The rectangle-rule integral sum(psd) * bin_hz is the window-weighted mean square of
    the mean-free segments, averaged: the record's variance for a stationary signal (Parseval).

    A record (one index of the other dims) with any non-finite value, e.g. a failed configuration,
    gives NaN at every frequency; the other records are unaffected.
    attrs: units, long_name, method, window, nperseg, noverlap, n_segments, segment_s, overlap,
    detrend, scaling, sample_rate_hz, bin_hz (the frequency resolution fs / nperseg), enbw_hz (the
    window's equivalent noise bandwidth fs sum(w^2) / sum(w)^2), duration_s, signal_units.

    Parameters
    ----------
    x : xarray.DataArray
        the record, with a uniform time coordinate [s] along ``dim``.
    dim : str
        the time dimension.
    segment_s : float, optional
        Welch segment length [s].
    window : str
        one of PSD_WINDOWS.
    overlap : float
        fraction of a segment shared with the next, in [0, 1).

    Returns
    -------
    xarray.DataArray
        the density, ``dim`` replaced by ``psd_frequency`` [Hz].

    Raises
    ------
    ValueError
        not a DataArray, a bad time coordinate, a segment out of range, an unknown window or an
        overlap out of range.
    """
    if not isinstance(x, xr.DataArray):
        raise InputError(f"x is a {type(x).__name__}: must be an xarray.DataArray")
    _check_window(window)
    dt, n = _time_step(x, dim)
    if (
        isinstance(overlap, bool)
        or not isinstance(overlap, (int, float, np.integer, np.floating))
        or not (np.isfinite(overlap) and 0.0 <= overlap < 1.0)
    ):
        raise InputError(f"overlap = {overlap!r} is out of range: must be a fraction in [0, 1)")
    if segment_s is None:
        # a quarter of the record, to the nearest power of two: >= 4 since the record has >= 16 samples
        nperseg = int(2 ** round(np.log2(n / 4)))
    else:
        if (
            isinstance(segment_s, bool)
            or not isinstance(segment_s, (int, float, np.integer, np.floating))
            or not np.isfinite(segment_s)
        ):
            raise InputError(f"segment_s = {segment_s!r} is not a finite number of seconds")
        nperseg = int(round(float(segment_s) / dt))
        if not MIN_SEGMENT <= nperseg <= n:
            raise InputError(
                f"segment_s = {segment_s!r} s gives {nperseg} samples: must be in [{MIN_SEGMENT}, {n}] "
                f"samples, i.e. [{MIN_SEGMENT * dt:.6g}, {n * dt:.6g}] s at dt = {dt:.6g} s"
            )
    noverlap = int(round(overlap * nperseg))
    if noverlap >= nperseg:
        raise InputError(
            f"overlap = {overlap!r} gives noverlap = {noverlap} of nperseg = {nperseg} samples: "
            f"must leave a step of >= 1 sample (a smaller overlap)"
        )

    others = [d for d in x.dims if d != dim]
    values = np.asarray(x.transpose(*others, dim).values)
    if np.iscomplexobj(values) or not np.issubdtype(values.dtype, np.number) or values.dtype == bool:
        raise InputError(f"x dtype = {values.dtype} is not supported: must be real")
    records = values.astype(float).reshape(-1, n)
    fs = 1.0 / dt
    freq = np.fft.rfftfreq(nperseg, dt)  # what welch returns for a real, one-sided record
    density = np.full((records.shape[0], freq.size), np.nan)
    ok = np.all(np.isfinite(records), axis=1)
    if ok.any():
        f_w, p = welch(
            records[ok],
            fs=fs,
            window=window,
            nperseg=nperseg,
            noverlap=noverlap,
            detrend="constant",
            return_onesided=True,
            scaling="density",
            axis=-1,
        )
        density[ok] = p
        freq = f_w
    w = get_window(window, nperseg)
    enbw_hz = fs * float(np.sum(w**2)) / float(np.sum(w)) ** 2
    bin_hz = fs / nperseg

    coords = {k: v for k, v in x.coords.items() if dim not in v.dims}
    coords[PSD_DIM] = xr.DataArray(freq, dims=PSD_DIM, attrs={"units": "Hz", "long_name": "frequency"})
    name = x.attrs.get("long_name", x.name if x.name is not None else "the signal")
    attrs = {"long_name": f"{_PREFIX}{name}"}
    signal_units = x.attrs.get("units")
    channel_unit = coords.get("channel_unit")
    if channel_unit is not None and channel_unit.dims == ("channel",):
        coords["psd_unit"] = (
            "channel",
            [_unit_power(str(u), 2, {"Hz": -1}) for u in channel_unit.values],
            {"long_name": "unit of the density: channel_unit squared per Hz"},
        )
        attrs["units_by_channel"] = "psd_unit"  # no one valid unit for all channels (io/_cf.py)
        attrs["long_name"] += _PER_CHANNEL
    elif signal_units is not None:
        attrs["units"] = _unit_power(str(signal_units), 2, {"Hz": -1})
    attrs.update(
        {
            "method": "welch",
            "window": window,
            "nperseg": nperseg,
            "noverlap": noverlap,
            "n_segments": 1 + (n - nperseg) // (nperseg - noverlap),
            "segment_s": nperseg * dt,
            "overlap": float(overlap),
            "detrend": "constant",
            "scaling": "density",
            "sample_rate_hz": fs,
            "bin_hz": bin_hz,
            "enbw_hz": enbw_hz,
            "duration_s": n * dt,
        }
    )
    if signal_units is not None:
        attrs["signal_units"] = str(signal_units)
    out = xr.DataArray(
        density.reshape(*[x.sizes[d] for d in others], freq.size),
        dims=(*others, PSD_DIM),
        coords=coords,
        attrs=attrs,
        name=x.name,
    )
    return out.transpose(*[(PSD_DIM if d == dim else d) for d in x.dims])


def cumulative_rms(psd: xr.DataArray) -> xr.DataArray:
    """RMS of the signal from 0 Hz up to each frequency: sqrt(cumsum(psd) * bin_hz) along
    ``psd_frequency``, the rectangle rule of Welch's own normalisation, so the last value squared is
    the density's integral sum(psd) * bin_hz (the record's variance). ``psd`` is a
    power_spectral_density output; a NaN record (failed configuration) stays NaN.

    units: the signal's (attrs signal_units); with a ``channel_unit`` coordinate none but
    units_by_channel = "channel_unit" (psd_unit is dropped). Welch attrs are carried.

    Parameters
    ----------
    psd : xarray.DataArray
        a power_spectral_density output.

    Returns
    -------
    xarray.DataArray
        the cumulative RMS along ``psd_frequency``, in the signal's unit.

    Raises
    ------
    ValueError
        not a power_spectral_density output (no uniform ``psd_frequency``).
    """
    if not isinstance(psd, xr.DataArray):
        raise InputError(f"psd is a {type(psd).__name__}: must be an xarray.DataArray")
    if PSD_DIM not in psd.dims or PSD_DIM not in psd.coords:
        raise InputError(
            f"psd dims = {list(psd.dims)} lack {PSD_DIM!r} with a coordinate: pass a power_spectral_density output"
        )
    freq = np.asarray(psd[PSD_DIM].values, dtype=float)
    if freq.size < 2:
        raise InputError(f"psd has {freq.size} frequencies: must have >= 2")
    step = np.diff(freq)
    bin_hz = float(step[0])
    if not (bin_hz > 0 and np.allclose(step, bin_hz, rtol=1e-9, atol=0)):
        raise InputError(f"psd frequency spacing = {bin_hz} Hz: must be uniform and increasing")
    if "bin_hz" in psd.attrs and not np.isclose(float(psd.attrs["bin_hz"]), bin_hz, rtol=1e-9):
        raise InputError(
            f"psd attrs bin_hz = {psd.attrs['bin_hz']} Hz disagrees with the coordinate spacing "
            f"{bin_hz} Hz: must be the same"
        )
    axis = psd.dims.index(PSD_DIM)
    values = np.asarray(psd.values, dtype=float)
    # numpy's cumsum, not xarray's: xarray skips NaN, which would turn a failed record into zeros
    rms = np.sqrt(np.cumsum(values, axis=axis) * bin_hz)
    attrs = {k: v for k, v in psd.attrs.items() if k not in ("units", "long_name") and not k.startswith("units_by_")}
    name = str(psd.attrs.get("long_name", ""))
    name = name.replace(_PER_CHANNEL, "")[len(_PREFIX) :] if name.startswith(_PREFIX) else "the signal"
    attrs["long_name"] = f"cumulative RMS from 0 Hz of {name}"
    coords = {k: v for k, v in psd.coords.items() if k != "psd_unit"}
    if "channel_unit" in psd.coords and psd["channel_unit"].dims == ("channel",):
        attrs = {"units_by_channel": "channel_unit", **attrs}
    elif "signal_units" in psd.attrs:
        attrs = {"units": str(psd.attrs["signal_units"]), **attrs}
    return xr.DataArray(rms, dims=psd.dims, coords=coords, attrs=attrs, name=psd.name)

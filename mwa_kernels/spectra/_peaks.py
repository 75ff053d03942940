"""Reading the catalogued lines off amplitude spectra: amplitude, refined frequency, local floor and
whether the line is resolved from its neighbours in the catalogue (docs/model.md section 8: the paper's
Figs. 15-23 compare these line amplitudes across speeds, imbalance and waviness)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from .._errors import InputError
from ._spectrum import interpolation_table, window_info

_CHUNK_ELEMENTS = 4_000_000  # gathered floor samples held at once; bounds memory, keeps numpy calls large


def _check_inputs(spectrum, lines):
    if not isinstance(spectrum, xr.DataArray):
        raise InputError(f"spectrum is a {type(spectrum).__name__}: must be an xarray.DataArray")
    if not isinstance(lines, xr.Dataset) or "line_frequency" not in lines:
        raise InputError("lines must be an xarray.Dataset with 'line_frequency' (from line_catalogue)")
    if "frequency" not in spectrum.dims or spectrum.sizes["frequency"] < 3:
        raise InputError(f"spectrum dims = {dict(spectrum.sizes)}: must have 'frequency' with >= 3 bins")
    window = spectrum.attrs.get("window")
    if window is None:
        raise InputError("spectrum.attrs['window'] is missing: pass a spectrum from amplitude_spectrum")
    info = window_info(window)
    n_lines = lines.sizes.get("config", 1)
    if "config" not in spectrum.dims:
        if n_lines != 1:
            raise InputError(f"spectrum has no 'config' dim but lines have config = {n_lines}: must match")
        spectrum = spectrum.expand_dims("config")
    if spectrum.sizes["config"] != n_lines:
        raise InputError(
            f"spectrum config = {spectrum.sizes['config']} does not match lines config = "
            f"{n_lines}: must be the same configurations"
        )
    if (
        "config" in spectrum.indexes
        and "config" in lines.indexes
        and not np.array_equal(spectrum.indexes["config"], lines.indexes["config"])
    ):
        raise InputError("spectrum and lines have different 'config' coordinate values: must be the same")
    freq = np.asarray(spectrum["frequency"].values, dtype=float)
    bin_hz = float(freq[1] - freq[0])
    if not (bin_hz > 0 and np.allclose(np.diff(freq), bin_hz, rtol=1e-9, atol=0)):
        raise InputError(f"spectrum frequency spacing = {bin_hz} Hz: must be uniform and increasing")
    return spectrum, info, freq, bin_hz


def _gather(x, index):
    """x (C, F, M) at bins index (C, P, S) -> (C, P, S, M)."""
    c, p, s = index.shape
    return np.take_along_axis(x, index.reshape(c, p * s, 1), axis=1).reshape(c, p, s, x.shape[2])


def _median_valid(values, valid):
    """Median over axis 2 of values (C, P, L, M) where valid (C, P, L); NaN where nothing is valid.
    Sorting with NaN last avoids nanmedian's all-NaN warning and handles a varying count per line."""
    s = np.sort(np.where(valid[..., None], values, np.nan), axis=2)
    n = valid.sum(axis=2)[:, :, None, None]
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    med = 0.5 * (np.take_along_axis(s, lo, axis=2) + np.take_along_axis(s, hi, axis=2))[:, :, 0]
    return np.where(n[:, :, 0] > 0, med, np.nan)


def _unresolved(freq_hz, found, names, resolution_hz):
    """peak_resolved (C, P), the name of the nearest other found line within resolution_hz ("" if
    none) and how many found lines lie within it. Only the nearest is named: a list of every partner
    grows with the catalogue and the record's shortness, and a study stores one per (config, peak)."""
    distance = np.abs(freq_hz[:, :, None] - freq_hz[:, None, :])
    close = (distance < resolution_hz) & found[:, :, None] & found[:, None, :]
    close &= ~np.eye(len(names), dtype=bool)
    resolved = ~close.any(axis=2)
    nearest = np.argmin(np.where(close, distance, np.inf), axis=2)
    text = np.where(resolved, "", np.asarray(names)[nearest])
    return resolved, text.astype(str), close.sum(axis=2).astype(np.int16)


def identify_peaks(
    spectrum: xr.DataArray, lines: xr.Dataset, *, search_bins: float | None = None, floor_bins: int = 25
) -> xr.Dataset:
    """Measure every catalogue line in ``spectrum`` (from amplitude_spectrum; dims config, frequency and
    any others, e.g. channel) for each config and other index.

    Within +-search_bins [bins] of the expected frequency (default: half the window's resolution, at
    least 1.5 bins) the largest bin gives ``peak_amplitude`` (spectrum units); ``peak_frequency`` [Hz] is
    the three-bin parabola vertex around it, corrected for the window's main-lobe shape
    (interpolation_table). ``peak_floor`` is the median over +-floor_bins [bins] around the line, outside
    the search band and without the DC bin (~0 after mean removal): the local noise/leakage floor;
    ``peak_above_floor`` = amplitude / floor [-]. Lines at <= 0 Hz, NaN, or outside the spectrum's
    frequency range are ``peak_found`` False with NaN values.

    Found lines closer than the spectrum's resolution_hz to another found line share one peak: they are
    reported (the shared peak) but ``peak_resolved`` is False, ``peak_unresolved_with`` names the nearest
    other line ("" if resolved) and ``peak_unresolved_count`` counts them. Lines not found count as
    resolved (no conflict).

    Parameters
    ----------
    spectrum : xarray.DataArray
        an amplitude_spectrum output (dims config, frequency, ...).
    lines : xarray.Dataset
        the catalogue with ``line_frequency`` (config, peak).
    search_bins : float, optional
        half-width of the search band [bins].
    floor_bins : int
        half-width of the floor band [bins], >= 3.

    Returns
    -------
    xarray.Dataset
        peak amplitudes, frequencies, floors and flags over (config, peak, ...).

    Raises
    ------
    ValueError
        inputs of the wrong type, dims or configurations, or bands out of range.
    """
    spectrum, info, freq, bin_hz = _check_inputs(spectrum, lines)
    resolution_hz = float(spectrum.attrs.get("resolution_hz", info.resolution_bins * bin_hz))
    if search_bins is None:
        search_bins = max(1.5, 0.5 * resolution_hz / bin_hz)
    if isinstance(floor_bins, bool) or not isinstance(floor_bins, (int, np.integer)) or floor_bins < 3:
        raise InputError(f"floor_bins = {floor_bins!r} is out of range: must be an integer >= 3")
    if not (np.isfinite(search_bins) and 0.5 <= search_bins <= floor_bins - 1):
        raise InputError(
            f"search_bins = {search_bins!r} is out of range: must be in [0.5, floor_bins - 1 = {floor_bins - 1}] bins"
        )
    others = [d for d in spectrum.dims if d not in ("config", "frequency")]
    arr = spectrum.transpose("config", "frequency", *others)
    x = np.asarray(arr.values, dtype=float).reshape(arr.sizes["config"], freq.size, -1)
    line_hz = np.asarray(lines["line_frequency"].transpose("config", "peak").values, dtype=float)
    n_config, n_peak = line_hz.shape
    n_bins, n_other = freq.size, x.shape[2]
    tol = 1e-9 * bin_hz
    found = np.isfinite(line_hz) & (line_hz > 0) & (line_hz >= freq[0] - tol) & (line_hz <= freq[-1] + tol)
    position = np.where(found, (np.where(found, line_hz, 0.0) - freq[0]) / bin_hz, 0.0)  # [bins]
    centre = np.rint(position).astype(np.int64)
    half = int(np.ceil(search_bins)) + 1
    search = centre[..., None] + np.arange(-half, half + 1)
    in_search = (np.abs(search - position[..., None]) <= search_bins) & (search >= 0) & (search < n_bins)
    around = centre[..., None] + np.arange(-floor_bins, floor_bins + 1)
    in_floor = (np.abs(around - position[..., None]) > search_bins) & (around < n_bins)
    in_floor &= (around >= 1) if freq[0] == 0 else (around >= 0)
    search, around = np.clip(search, 0, n_bins - 1), np.clip(around, 0, n_bins - 1)
    table_raw, table_true = interpolation_table(info.name)

    amp = np.empty((n_config, n_peak, n_other))
    floor, k_best, delta = np.empty_like(amp), np.empty(amp.shape, np.int64), np.empty_like(amp)
    step = max(1, _CHUNK_ELEMENTS // max(1, n_peak * around.shape[2] * n_other))
    for c0 in range(0, n_config, step):
        sl = slice(c0, c0 + step)
        xc = x[sl]
        vals = np.where(in_search[sl][..., None], _gather(xc, search[sl]), -np.inf)
        i = np.argmax(vals, axis=2)  # (c, P, M)
        k = np.take_along_axis(search[sl][..., None], i[:, :, None], axis=2)[:, :, 0]  # broadcasts over M
        b = np.take_along_axis(vals, i[:, :, None], axis=2)[:, :, 0]
        a = np.take_along_axis(xc, np.clip(k - 1, 0, n_bins - 1), axis=1)
        c = np.take_along_axis(xc, np.clip(k + 1, 0, n_bins - 1), axis=1)
        curvature = a - 2 * b + c
        ok = (k >= 1) & (k <= n_bins - 2) & (curvature < 0)  # a true interior maximum to fit
        raw = np.where(ok, 0.5 * (a - c) / np.where(ok, curvature, -1.0), 0.0)
        delta[sl] = np.interp(np.clip(raw, -0.5, 0.5), table_raw, table_true)
        amp[sl], k_best[sl] = b, k
        floor[sl] = _median_valid(_gather(xc, around[sl]), in_floor[sl])

    miss = ~found[..., None]
    amp[np.broadcast_to(miss, amp.shape)] = np.nan
    floor[np.broadcast_to(miss, amp.shape)] = np.nan
    peak_hz = np.where(miss, np.nan, freq[0] + (k_best + delta) * bin_hz)
    ratio = np.full_like(amp, np.nan)
    np.divide(amp, floor, out=ratio, where=floor > 0)
    ratio[(floor == 0) & (amp > 0)] = np.inf
    names = (
        np.asarray(lines.indexes["peak"]).astype(str)
        if "peak" in lines.indexes
        else np.array([f"peak_{p}" for p in range(n_peak)])
    )
    resolved, partners, n_close = _unresolved(np.where(found, line_hz, np.nan), found, names, resolution_hz)

    shape = (n_config, n_peak, *[arr.sizes[d] for d in others])
    dims = ("config", "peak", *others)
    # the spectrum's unit, or its pointer to per-channel units (units_by_channel, io/_cf.py)
    amp_attrs = {k: v for k, v in spectrum.attrs.items() if k == "units" or k.startswith("units_by_")}

    def var(values, long_name, **attrs):
        return xr.Variable(dims, values.reshape(shape), {**attrs, "long_name": long_name})

    data = {
        "peak_amplitude": var(amp, "largest spectrum value within the search band", **amp_attrs),
        "peak_frequency": var(peak_hz, "frequency of the peak, interpolated between bins", units="Hz"),
        "peak_floor": var(floor, "local floor: median spectrum around the line outside the search band", **amp_attrs),
        "peak_above_floor": var(ratio, "peak amplitude over local floor", units="1"),
        "line_frequency": xr.Variable(
            ("config", "peak"), line_hz, {"units": "Hz", "long_name": "expected line frequency"}
        ),
        "peak_found": xr.Variable(
            ("config", "peak"), found, {"units": "1", "long_name": "line lies in (0 Hz, top of the spectrum]"}
        ),
        "peak_resolved": xr.Variable(
            ("config", "peak"), resolved, {"units": "1", "long_name": "no other found line within resolution_hz"}
        ),
        "peak_unresolved_with": xr.Variable(
            ("config", "peak"), partners, {"long_name": "nearest other line within resolution_hz"}
        ),
        "peak_unresolved_count": xr.Variable(
            ("config", "peak"), n_close, {"units": "1", "long_name": "other lines within resolution_hz"}
        ),
    }
    coords = {k: v for k, v in spectrum.coords.items() if "frequency" not in v.dims}
    coords.update(
        {k: v for k, v in lines.coords.items() if v.dims == ("peak",) or (v.dims == ("config",) and k not in coords)}
    )
    attrs = {
        "window": info.name,
        "resolution_hz": resolution_hz,
        "bin_hz": bin_hz,
        "search_bins": float(search_bins),
        "floor_bins": int(floor_bins),
        "long_name": f"catalogue lines read off {spectrum.attrs.get('long_name', 'a spectrum')}",
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)

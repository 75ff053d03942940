"""Single-sided amplitude spectra of simulated force/moment records, and speed waterfalls.

The paper reads line amplitudes off spectra of the bearing-pair force and moment (docs/model.md section 8,
Figs. 15-23), so the spectrum here is a peak-AMPLITUDE spectrum (a tone A cos(2 pi f t) reads A, in the
signal's own unit) rather than a power density.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.signal import windows as _windows

from .._errors import InputError

MIN_SAMPLES = 16
_UNIFORM_RTOL = 1e-6  # float round-off of t = k dt stays far below this; a dropped sample does not


@dataclass(frozen=True)
class WindowInfo:
    """A supported analysis window: ``resolution_bins`` [bins] is the smallest separation of two equal
    tones that still shows two maxima; ``scalloping`` the worst-case amplitude loss of a tone between
    bins [-]."""

    name: str
    resolution_bins: float
    scalloping: float


# Measured once (N = 256 and 2048, same result): two equal tones f1 and f1 + s, f1 on a 40-point grid
# across one bin, relative phase on a 36-point grid over 2 pi; s raised in 0.01-bin steps until every
# case shows two local maxima in the bin spectrum, each >= half the largest, with a dip of >= 1 % between
# them. First s that passed: flattop 4.59, hann 2.25 bins (rounded up to 0.05 bin). Scalloping measured
# over 50 tone offsets across a bin: flattop 0.11 %, hann 15.1 % (at half a bin).
WINDOWS = {
    "flattop": WindowInfo("flattop", resolution_bins=4.6, scalloping=0.0012),
    "hann": WindowInfo("hann", resolution_bins=2.25, scalloping=0.151),
}


def window_info(window: str) -> WindowInfo:
    """The WindowInfo of ``window``; ValueError for an unknown name.

    Parameters
    ----------
    window : str
        'flattop' or 'hann'.

    Returns
    -------
    WindowInfo
        its resolution [bins] and scalloping.

    Raises
    ------
    ValueError
        an unknown window.
    """
    if window not in WINDOWS:
        raise InputError(f"window = {window!r} is not supported: must be one of {sorted(WINDOWS)}")
    return WINDOWS[window]


@functools.lru_cache(maxsize=None)
def interpolation_table(window: str, n_samples: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(parabolic estimate, true offset) [bins], both on [-0.5, 0.5], for the three-bin parabola through
    the maximum of ``window``'s magnitude spectrum.

    A parabola is a poor model of a flat-top main lobe (raw bias up to 0.14 bin for flattop, 0.05 for
    hann), so the raw vertex is mapped back through this table, built from the window's own transform at
    n_samples; the residual is O(1/N) (2e-3 bin at N = 64, 7e-5 at N = 2048 for flattop).
    """
    w = _window(window, n_samples)
    true = np.linspace(-0.5, 0.5, 401)
    nu = np.arange(-1, 2)[None, :] - true[:, None]  # bins k-1, k, k+1 seen from a tone at k + true
    mag = np.abs(np.exp(-2j * np.pi * nu[..., None] * np.arange(n_samples) / n_samples) @ w)
    a, b, c = mag[:, 0], mag[:, 1], mag[:, 2]
    return 0.5 * (a - c) / (a - 2 * b + c), true


def _window(window: str, n: int) -> np.ndarray:
    window_info(window)
    # periodic (sym=False): the DFT treats the record as one period, and the periodic form is what
    # makes the cosine-sum coefficients give exact bin-spaced zeros and the tabulated scalloping
    return getattr(_windows, window)(n, sym=False)


def _time_step(signal: xr.DataArray, dim: str) -> tuple[float, int]:
    if dim not in signal.dims:
        raise InputError(f"dim = {dim!r} is not a dimension of the signal: must be one of {list(signal.dims)}")
    n = signal.sizes[dim]
    if n < MIN_SAMPLES:
        raise InputError(f"signal length along {dim!r} = {n} samples is too short: must be >= {MIN_SAMPLES}")
    if dim not in signal.coords:
        raise InputError(f"dim = {dim!r} has no coordinate: the signal needs sample times in s along it")
    t = np.asarray(signal[dim].values, dtype=float)
    step = np.diff(t)
    dt = float(np.median(step))
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"time step along {dim!r} = {dt} s is out of range: times must increase")
    worst = float(np.max(np.abs(step - dt)))
    if not worst <= _UNIFORM_RTOL * dt:
        raise InputError(
            f"time along {dim!r} is not uniformly sampled: step deviates by {worst:.3g} s from "
            f"{dt:.6g} s, must be within {_UNIFORM_RTOL:g} of the step"
        )
    return dt, n


def amplitude_spectrum(signal: xr.DataArray, *, dim: str = "time", window: str = "flattop") -> xr.DataArray:
    """Single-sided peak-amplitude spectrum of ``signal`` along ``dim`` (time in s, uniform, >= 16 samples).

    Returns the signal with ``dim`` replaced by ``frequency`` [Hz] (0 .. Nyquist, spacing bin_hz = 1/T with
    T = N dt the record length); every other dim and every coordinate not along ``dim`` is kept. Values are
    |rfft(window * (x - mean))| / (sum(window) / 2), in the signal's unit, so a tone of amplitude A reads A
    at its bin. The mean (window-weighted) is removed before windowing: a static offset (preload,
    gravity) would otherwise leak over the low-frequency lines; the DC bin then holds ~0, not the mean.

    window: "flattop" (default; a tone anywhere between bins reads within 0.12 % of its amplitude, at the
    price of a 4.6-bin resolution) or "hann" (2.25-bin resolution, but up to 15 % low between bins).
    attrs: units (copied), long_name, window, bin_hz, resolution_hz, duration_s.

    Parameters
    ----------
    signal : xarray.DataArray
        the record, with a uniform time coordinate [s] along ``dim``.
    dim : str
        the time dimension.
    window : str
        'flattop' or 'hann'.

    Returns
    -------
    xarray.DataArray
        the single-sided peak-amplitude spectrum, ``dim`` replaced by ``frequency`` [Hz].

    Raises
    ------
    ValueError
        not a DataArray, fewer than 16 samples, a non-uniform or missing time coordinate, non-finite
        or complex values, an unknown window.
    """
    if not isinstance(signal, xr.DataArray):
        raise InputError(f"signal is a {type(signal).__name__}: must be an xarray.DataArray")
    info = window_info(window)
    dt, n = _time_step(signal, dim)
    others = [d for d in signal.dims if d != dim]
    x = np.asarray(signal.transpose(*others, dim).values)
    if np.iscomplexobj(x) or not np.issubdtype(x.dtype, np.number):
        raise InputError(f"signal dtype = {x.dtype} is not supported: must be real")
    x = x.astype(float)
    if not np.all(np.isfinite(x)):
        raise InputError(f"signal has {int(np.sum(~np.isfinite(x)))} non-finite values: must be all finite")
    w = _window(window, n)
    # the window-weighted mean, not the plain one: a tone over a non-integer number of periods biases the
    # plain mean by ~A / (2 pi cycles), which would reappear at DC and in the low bins; the weighted mean
    # carries only the window's sidelobe leakage (-93 dB for flattop) and makes the DC bin exactly 0
    x = x - (x @ w)[..., None] / w.sum()
    amplitude = np.abs(np.fft.rfft(x * w, axis=-1)) / (w.sum() / 2.0)  # coherent gain: tone A reads A
    duration_s = n * dt
    bin_hz = 1.0 / duration_s
    frequency = xr.DataArray(np.fft.rfftfreq(n, dt), dims="frequency", attrs={"units": "Hz", "long_name": "frequency"})
    coords = {k: v for k, v in signal.coords.items() if dim not in v.dims}
    coords["frequency"] = frequency
    name = signal.attrs.get("long_name", signal.name if signal.name is not None else "the signal")
    attrs = {
        "long_name": f"single-sided amplitude spectrum of {name}",
        "window": window,
        "bin_hz": bin_hz,
        "resolution_hz": info.resolution_bins * bin_hz,
        "duration_s": duration_s,
    }
    # the signal's unit, or its pointer to per-channel units (units_by_channel, io/_cf.py)
    attrs = {**{k: v for k, v in signal.attrs.items() if k == "units" or k.startswith("units_by_")}, **attrs}
    out = xr.DataArray(amplitude, dims=(*others, "frequency"), coords=coords, attrs=attrs, name=signal.name)
    return out.transpose(*[("frequency" if d == dim else d) for d in signal.dims])


def waterfall(spectrum: xr.DataArray, by: str = "speed_rpm") -> xr.DataArray:
    """``spectrum`` with dim ``config`` replaced by its 1-D coordinate ``by`` (e.g. speed_rpm, rpm) and
    sorted ascending by it: a frequency x speed map. Works for a Dataset of peaks as well.

    Parameters
    ----------
    spectrum : xarray.DataArray or xarray.Dataset
        with a ``config`` dimension.
    by : str
        a 1-D coordinate along ``config`` (default speed_rpm).

    Returns
    -------
    xarray.DataArray or xarray.Dataset
        the same, indexed and sorted by ``by``.

    Raises
    ------
    ValueError
        no ``config`` dimension, or ``by`` not a 1-D coordinate along it.
    """
    if "config" not in spectrum.dims:
        raise InputError(f"spectrum dims = {list(spectrum.dims)} lack 'config': nothing to order by {by!r}")
    if by not in spectrum.coords:
        raise InputError(f"by = {by!r} is not a coordinate of the spectrum: must be one of {list(spectrum.coords)}")
    if spectrum[by].dims != ("config",):
        raise InputError(f"by = {by!r} has dims {spectrum[by].dims}: must be a 1-D coordinate along ('config',)")
    return spectrum.swap_dims({"config": by}).sortby(by)

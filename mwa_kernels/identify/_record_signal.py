"""The signal-processing pieces of the measured lines (identify/_lines.py, whose docstring says the method):
a record's samples checked, its zero-padded Hann spectrum, the local noise floor about a line, the
least-squares frequency fit of one line and the joint line fit."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import xarray as xr
from scipy.signal import get_window

from .._errors import InputError
from ..spectra import fit_lines
from ..system import CHANNELS

#: Zero padding of the coarse searches' spectra: their grid is 1 / (PAD T), an eighth of a bin.
PAD = 8
#: Half-width of the noise band about a line [bins of 1 / T].
FLOOR_BINS = 50
#: Bins about each catalogue line (the Hann main lobe, +-2 bins, and one more) left out of a noise band.
EXCLUDE_BINS = 3
#: A line stands clear of the floor (its frequency can be fitted) at this amplitude over its floor.
CLEAR_ABOVE_FLOOR = 10.0
_WINDOW = "hann"
_SEPARATION = 1.0


# ----------------------------------------------------------------------------- inputs


def _signal(time_s, channels, record: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(t [s] from 0 at the first sample, channel names, samples (N, C)) of a record, checked."""
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 64 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise InputError(
            f"record {record}: time_s (shape {t.shape}) is not valid: must be >= 64 finite increasing sample times [s]"
        )
    if not isinstance(channels, Mapping) or not channels:
        raise InputError(f"record {record}: channels must be a non-empty mapping of channel name -> samples")
    names = [str(c) for c in channels]
    bad = [c for c in names if c not in CHANNELS]
    if bad:
        raise InputError(f"record {record}: channels {bad} are not valid: must be among {', '.join(CHANNELS)}")
    x = np.empty((t.size, len(names)))
    for k, c in enumerate(names):
        v = np.asarray(channels[c], dtype=float)
        if v.shape != t.shape or not np.all(np.isfinite(v)):
            raise InputError(
                f"record {record}: channel {c} (shape {v.shape}) is not valid: must be {t.size} finite samples"
            )
        x[:, k] = v
    return t - t[0], names, x


def _number(value, name: str, low: float, high: float = math.inf, *, record: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not (np.isfinite(value) and low < value <= high)
    ):
        raise InputError(
            f"record {record}: {name} = {value!r} is out of range: must be a finite number in ({low:g}, {high:g}]"
        )
    return float(value)


# ----------------------------------------------------------------------------- spectra and noise


@dataclasses.dataclass(frozen=True)
class _Spectrum:
    """The Hann-weighted periodogram |sum_n w_n (x_n - mean) e^{-2 pi i f t_n}|^2 of each channel on a
    grid PAD times finer than the bins 1 / T."""

    power: np.ndarray  # (K, C)
    df: float  # grid step [Hz]
    bin_hz: float  # 1 / T [Hz]
    sum_w: float
    sum_w2: float

    @classmethod
    def of(cls, t: np.ndarray, x: np.ndarray) -> _Spectrum:
        n = t.size
        dt = t[-1] / (n - 1)
        w = get_window(_WINDOW, n, fftbins=False)  # fit_lines' weight
        spectrum = np.fft.rfft((x - x.mean(axis=0)) * w[:, None], n=PAD * n, axis=0)
        return cls(np.abs(spectrum) ** 2, 1.0 / (PAD * n * dt), 1.0 / (n * dt), float(w.sum()), float(w @ w))

    def at(self, hz) -> np.ndarray:
        """(..., C) the periodogram at ``hz`` (...) [Hz], linearly interpolated on the fine grid."""
        pos = np.clip(np.asarray(hz, float) / self.df, 0, self.power.shape[0] - 1.000001)
        k = np.floor(pos).astype(np.int64)
        frac = (pos - k)[..., None]
        return (1 - frac) * self.power[k] + frac * self.power[k + 1]

    def noise(self, centres_hz, lines_hz) -> np.ndarray:
        """(m, C) sigma^2: the white-noise variance per sample of the local noise about each centre
        (module docstring: the median periodogram of the band / ln 2 / sum w^2), the band without the bins
        within EXCLUDE_BINS of ``lines_hz`` and of 0 Hz; a band with too few bins left is widened."""
        centres = np.atleast_1d(np.asarray(centres_hz, float))
        lines = np.asarray(lines_hz, float).ravel()
        lines = lines[np.isfinite(lines)]
        coarse = self.power[::PAD]  # the bins 1 / T: independent values
        n_bins = coarse.shape[0]
        out = np.full((centres.size, coarse.shape[1]), np.nan)
        for half in (FLOOR_BINS, 2 * FLOOR_BINS, 4 * FLOOR_BINS, n_bins):
            todo = np.flatnonzero(np.isnan(out[:, 0]) & np.isfinite(centres))
            if todo.size == 0:
                break
            k = np.rint(centres[todo] / self.bin_hz).astype(np.int64)[:, None] + np.arange(-half, half + 1)
            keep = (k >= EXCLUDE_BINS) & (k < n_bins)
            if lines.size:
                near = np.abs(k[..., None] * self.bin_hz - lines).min(axis=-1) < EXCLUDE_BINS * self.bin_hz
                keep &= ~near
            count = keep.sum(axis=1)
            values = np.where(keep[..., None], coarse[np.clip(k, 0, n_bins - 1)], np.nan)
            values = np.sort(values, axis=1)  # NaN last
            for row, (i, c) in enumerate(zip(todo, count)):
                if c >= 8 or (half == n_bins and c > 0):
                    v = values[row, :c]
                    out[i] = np.median(v, axis=0) / math.log(2.0) / self.sum_w2
        return out


def _floor_factor(spectrum: _Spectrum) -> float:
    """u / sigma of a fitted cosine or sine coefficient (variance inflation 1): sqrt(2 sum w^2) / sum w."""
    return math.sqrt(2.0 * spectrum.sum_w2) / spectrum.sum_w


def _weights(sigma2: np.ndarray) -> np.ndarray:
    """1 / sigma^2 per channel, a channel without noise (an exact synthetic record) given the largest
    weight of the others rather than infinity."""
    sigma2 = np.asarray(sigma2, float)
    top = np.nanmax(sigma2) if np.any(sigma2 > 0) else 1.0
    return 1.0 / np.maximum(np.nan_to_num(sigma2, nan=top), 1e-12 * top)


def _fit_frequency(t: np.ndarray, x: np.ndarray, f0: float, sigma2: np.ndarray) -> tuple[float, float]:
    """(f, its standard uncertainty) [Hz] of one sinusoid common to the channels x (N, C), each with its
    own offset, cosine and sine: Hann-weighted least squares, channels weighted 1 / sigma^2 (their local
    noise variance per sample), Gauss-Newton on f from ``f0`` with the linear parameters projected out.
    The uncertainty is the sandwich of the weighted fit under white noise of sigma^2."""
    n = t.size
    w = get_window(_WINDOW, n, fftbins=False)
    tc = t - t.mean()  # the frequency decorrelated from the phase
    lam = _weights(sigma2)
    f, bin_hz = float(f0), 1.0 / (n * t[-1] / (n - 1))
    u = math.inf
    for _ in range(40):
        phase = 2 * math.pi * f * tc
        design = np.stack([np.ones(n), np.cos(phase), np.sin(phase)], axis=1)
        gram = design.T @ (w[:, None] * design)
        coef = np.linalg.solve(gram, design.T @ (w[:, None] * x))  # (3, C)
        resid = x - design @ coef
        jac = 2 * math.pi * tc[:, None] * (-np.sin(phase)[:, None] * coef[1] + np.cos(phase)[:, None] * coef[2])
        jac -= design @ np.linalg.solve(gram, design.T @ (w[:, None] * jac))  # W-orthogonal to the design
        info = lam @ (w @ jac**2)
        if not info > 0:
            return f, math.inf
        step = float(lam @ (w @ (jac * resid))) / info
        step = max(-0.25 * bin_hz, min(0.25 * bin_hz, step))  # within the main lobe
        f += step
        u = math.sqrt(float((lam**2 * sigma2) @ ((w**2) @ jac**2))) / info if np.all(sigma2 > 0) else 0.0
        if abs(step) < 1e-3 * u or abs(step) < 1e-12 * f:
            break
    return f, u


def _cleaned(t, x, hz: np.ndarray, keep: int) -> tuple[np.ndarray, xr.Dataset]:
    """(the record with every line of ``hz`` but line ``keep`` fitted out (fit_lines), the fit)."""
    fit = _line_fit(t, x, hz)
    a = fit["line_amplitude"].values[0, keep]
    ph = fit["line_phase"].values[0, keep]
    residual = fit["residual"].values  # (time, channel)
    if not np.isfinite(hz[keep]) or not np.all(np.isfinite(a)):
        return residual, fit
    return residual + a * np.cos(2 * math.pi * hz[keep] * t[:, None] + ph), fit


def _line_fit(t, x, hz) -> xr.Dataset:
    """spectra.fit_lines of x (N, C) at the frequencies ``hz`` (m,) [Hz] (NaN: absent), with the residual."""
    signal = xr.DataArray(x, dims=("time", "channel"), coords={"time": t})
    frequency = xr.DataArray(np.asarray(hz, float)[None], dims=("config", "peak"))
    fit = fit_lines(signal, frequency, window=_WINDOW, separation=_SEPARATION, return_residual=True)
    return fit.assign(residual=fit["residual"].transpose("time", "channel")).transpose("config", "peak", ...)

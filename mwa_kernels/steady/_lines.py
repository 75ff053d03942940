"""Catalogue lines from the harmonic-balance harmonics, in the layout of the study's ``response`` analysis.

A kinematic line sits at the lattice point (p, q, s) of its catalogue entry, frequency
|p f_c + q f_o + s f_s| (spectra/_lines.py): the torus harmonic (a, b, s) = (p, q, s) (docs/model.md
section 14; s = 0 on the 2-torus of a configuration without ball waviness, which has no line with a spin
order). A real channel x(t) = sum X_abs e^{i w_abs t} carries at that line x = 2 |X| cos(2 pi f t + arg X)
for w_abs > 0 (the conjugate X_{-a,-b,-s} where w_abs < 0), the convention of spectra.analyse_lines:
single-sided peak amplitude, phase at the simulation time t = 0 (the torus angles are zero at t = 0, as
the integrator's waviness clock).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..system import CHANNEL_UNITS, CHANNELS
from ._balance import SteadyState


def line_harmonics(state: SteadyState, lines: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(complex amplitudes (config, peak, channel) of the positive-frequency lines, A e^{i phase} with
    A the single-sided peak; kept (config, peak): the line has a lattice point (p, q, s) within the
    harmonics the configuration kept (|p|, |q| <= its H, |s| <= its S), and a finite line_frequency).

    Parameters
    ----------
    state : SteadyState
        the harmonic-balance solution (``harmonic_balance``).
    lines : xarray.Dataset
        the line catalogue of the same configurations (``spectra.wheel_line_catalogue``):
        peak_cage_order, peak_outer_order, peak_spin_order, peak_kind, line_frequency (config, peak).

    Returns
    -------
    tuple of (numpy.ndarray, numpy.ndarray)
        (amplitudes (config, peak, channel) complex in the channels' units [N or N m], NaN where not
        kept; kept (config, peak) bool).
    """
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], axis=1)
    kinds = lines["peak_kind"].values
    frequency = lines["line_frequency"].transpose("config", "peak").values
    n, m = frequency.shape
    h, k_spin = state.harmonics, state.spin_harmonics
    on = (
        np.isin(kinds, ("natural", "extra"), invert=True)
        & (np.abs(lattice[:, :2]) <= h).all(axis=1)
        & (np.abs(lattice[:, 2]) <= k_spin)
        & (np.abs(lattice).sum(axis=1) > 0)
    )
    channels = np.concatenate([state.bearing, state.interface], axis=2)  # (n, K, 10)
    out = np.full((n, m, channels.shape[2]), np.nan, complex)
    kept = np.zeros((n, m), bool)
    for k in np.flatnonzero(on):
        p, q, s = (int(x) for x in lattice[k])
        plus, minus = state.index(p, q, s), state.index(-p, -q, -s)
        positive = state.frequency[:, plus] > 0
        out[:, k] = 2 * np.where(positive[:, None], channels[:, plus], channels[:, minus])
        kept[:, k] = state.kept(p, q, s)
    kept &= np.isfinite(frequency)
    out[~kept] = np.nan
    return out, kept


def steady_lines(state: SteadyState, lines: xr.Dataset, *, max_frequency_hz: float | None = None) -> xr.Dataset:
    """The ``response`` analysis's line variables from a harmonic balance (study/_window.py ``settled_lines``).

    Parameters
    ----------
    state : SteadyState
        ``harmonic_balance`` of the configurations of ``lines``.
    lines : xr.Dataset
        Their catalogue (spectra.wheel_line_catalogue), (config, peak).
    max_frequency_hz : float, optional
        Lines above it [Hz] are not reported (as the response analysis's fit).

    Returns
    -------
    xr.Dataset
        ``peak_amplitude`` (single-sided peak [N, N m]), ``peak_phase`` [rad] (x = A cos(2 pi f t + phase)),
        ``peak_frequency`` [Hz], ``peak_floor`` (the harmonic balance's convergence floor of the channel:
        the largest change of any harmonic in the last Newton iteration, plus 1e-12 of its largest line),
        ``peak_above_floor``, ``line_frequency``, ``peak_found`` (a kept lattice line), ``peak_separable``
        and ``peak_resolved`` (True: the harmonic balance separates every line exactly),
        ``peak_unresolved_with``, ``peak_coincident_with`` (""), ``peak_window_needed`` (0 s),
        ``peak_variance_inflation`` (1); ``hb_iterations``, ``hb_change``; attributes ``hb_harmonics``,
        ``hb_grid``, ``hb_spin_harmonics``, ``hb_spin_grid`` (the batch's largest H, N, S, N_s).
    """
    amp, kept = line_harmonics(state, lines)
    out = lines_dataset(amp, kept, state.floor, lines, max_frequency_hz=max_frequency_hz)
    out["hb_iterations"] = (("config",), state.iterations, {"long_name": "harmonic-balance Newton iterations"})
    out["hb_change"] = (("config",), state.change, {"units": "1", "long_name": "last max |dQ| / max |Q|"})
    out.attrs = {
        "hb_harmonics": int(state.harmonics),
        "hb_grid": int(state.grid),
        "hb_spin_harmonics": int(state.spin_harmonics),
        "hb_spin_grid": int(state.spin_grid),
    }
    return out


def lines_dataset(
    amp: np.ndarray, kept: np.ndarray, floor: np.ndarray, lines: xr.Dataset, *, max_frequency_hz: float | None = None
) -> xr.Dataset:
    """The response analysis's line variables from complex line amplitudes ``amp`` (config, peak, channel)
    (A e^{i phase}), where ``kept`` (config, peak), with a per-channel ``floor`` (config, channel)
    (``steady_lines`` says what each variable holds)."""
    amp, kept = amp.copy(), kept.copy()
    frequency = lines["line_frequency"].transpose("config", "peak")
    if max_frequency_hz is not None:
        kept &= ~(frequency.values > max_frequency_hz)
    amp[~kept] = np.nan
    n, m, c = amp.shape
    dims = ("config", "peak", "channel")
    coords = {"channel": list(CHANNELS), "channel_unit": ("channel", list(CHANNEL_UNITS))}
    floor = np.broadcast_to(floor[:, None, :], amp.shape).copy()
    floor[~kept] = np.nan
    magnitude = np.abs(amp)
    found = xr.DataArray(
        kept,
        dims=("config", "peak"),
        attrs={"units": "1", "long_name": "line present in the harmonic balance (a kept lattice harmonic)"},
    )
    out = xr.Dataset(
        {
            "peak_amplitude": (
                dims,
                magnitude,
                {
                    "long_name": "line amplitude, single-sided peak (harmonic balance)",
                    "units_by_channel": "channel_unit",  # N or N m by channel (io/_cf.py)
                },
            ),
            "peak_phase": (
                dims,
                np.angle(amp),
                {"units": "rad", "long_name": "line phase: the line is A cos(2 pi f t + phase), t the simulation time"},
            ),
            "peak_frequency": (
                dims,
                np.where(kept[..., None], frequency.values[..., None], np.nan) + 0 * magnitude,
                {"units": "Hz", "long_name": "line frequency (kinematics)"},
            ),
            "peak_floor": (
                dims,
                floor,
                {
                    "long_name": "harmonic-balance convergence floor of the channel (largest change "
                    "of a harmonic in the last Newton iteration + 1e-12 of its largest line)",
                    "units_by_channel": "channel_unit",
                },
            ),
            "peak_above_floor": (
                dims,
                np.where(floor > 0, magnitude / np.where(floor > 0, floor, 1.0), np.nan),
                {"units": "1", "long_name": "line amplitude over the convergence floor"},
            ),
            "line_frequency": frequency,
            "peak_found": found,
            "peak_separable": found.copy().assign_attrs(long_name="line separable (always, in a harmonic balance)"),
            "peak_resolved": found.copy().assign_attrs(long_name="same as peak_separable"),
            "peak_unresolved_with": (("config", "peak"), np.full((n, m), "", object)),
            "peak_coincident_with": (("config", "peak"), np.full((n, m), "", object)),
            "peak_window_needed": (("config", "peak"), np.where(kept, 0.0, np.nan), {"units": "s"}),
            "peak_variance_inflation": (("config", "peak"), np.where(kept, 1.0, np.nan), {"units": "1"}),
        },
        coords=coords,
    )
    out["peak_separable"] = out["peak_separable"].where(kept, False)
    return out.assign_coords({k: v for k, v in lines.coords.items() if k != "config"})

"""The cage ratio of a record's lines fitted to the cage-tied lines clear of the floor (identify/_lines.py,
step 2 of its docstring)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from .._params import BearingGeometry, Parameters
from ..bearing import ball_kinematics, lattice_frequency
from ..steady import lines_named
from ._record_signal import CLEAR_ABOVE_FLOOR, EXCLUDE_BINS, _fit_frequency, _line_fit, _number, _signal, _Spectrum

#: The cage ratio's search range about the model's, relative (a built wheel's contact angle: ~0.1 %).
CAGE_RATIO_SEARCH = 5e-3


# ----------------------------------------------------------------------------- kinematics


def _bearing_at_cage_ratio(bearing: BearingGeometry, ratio: float) -> BearingGeometry:
    """The bearing with the contact angle whose kinematics give the cage ratio ``ratio`` [-] =
    (1 + gamma) / 2, gamma = d_b cos(beta) / d_e: bearing.cage_speed_ratio inverted (docs/model.md section 1,
    Kinematics, Eqs. 47-48; section 16, measured lines)."""
    cos_beta = (2.0 * ratio - 1.0) * bearing.pitch_diameter / bearing.ball_diameter
    return dataclasses.replace(
        bearing, contact_angle_deg=math.degrees(math.acos(min(cos_beta, 1.0))), diametral_clearance=None
    )


def _multiples(params: Parameters, lattice: np.ndarray, ratio: float | None = None) -> np.ndarray:
    """(m,) each lattice point's frequency over f_Omega at the model's cage ratio (None) or ``ratio``:
    ball_kinematics at 60 rpm (f_Omega = 1 Hz) and bearing.lattice_frequency, as first_order_gains' line
    frequencies (steady/_first_order.py: w = p omega_c + q (Omega - omega_c) + s omega_s)."""
    bearing = params.bearing if ratio is None else _bearing_at_cage_ratio(params.bearing, ratio)
    kin = ball_kinematics(bearing, params.material, 60.0)
    hz = 1.0 / (2.0 * math.pi)
    cage, outer, spin = (
        kin.cage_speed_rad_s * hz,
        (kin.speed_rad_s - kin.cage_speed_rad_s) * hz,
        kin.spin_speed_rad_s * hz,
    )
    lattice = np.asarray(lattice, int).reshape(-1, 3)
    return np.asarray(lattice_frequency(tuple(lattice.T), cage, outer, spin), float)


def _model_ratio(params: Parameters) -> float:
    kin = ball_kinematics(params.bearing, params.material, 60.0)
    return kin.cage_speed_rad_s / kin.speed_rad_s


@dataclasses.dataclass(frozen=True)
class CageRatioFit:
    """A record's cage ratio f_c / f_Omega (``fit_cage_ratio``): ``fitted`` and its
    ``standard_uncertainty`` [1] (NaN where no cage-tied line stands clear of the floor), ``model`` the
    parameter file's, ``lines`` the names of the lines it was fitted to, ``consistency`` the chi^2 per
    degree of freedom of their ratios about the fitted one [1] (NaN with fewer than two lines)."""

    fitted: float
    standard_uncertainty: float
    model: float
    lines: tuple[str, ...]
    consistency: float


def fit_cage_ratio(
    time_s,
    channels: Mapping[str, np.ndarray],
    speed_rpm: float,
    params: Parameters,
    lattice,
    *,
    names: Sequence[str] | None = None,
    search: float = CAGE_RATIO_SEARCH,
    record: str = "the record",
) -> CageRatioFit:
    """The cage ratio of a record from its cage-tied lines (module docstring, step 2).

    Parameters
    ----------
    time_s : array_like
        (N,) uniform sample times [s].
    channels : mapping
        model channel name -> (N,) samples [N, N m].
    speed_rpm : float
        the record's speed [rpm] (estimate_speed).
    params : Parameters
        the wheel (its bearing's kinematics: the model's ratio and the spin ratio at another).
    lattice : array_like
        (m, 3) the catalogue's lattice points (p, q, s).
    names : sequence of str, optional
        the lines' names (default lines_named of the lattice).
    search : float
        the search range about the model's ratio, relative, in (0, 0.05].
    record : str
        the record's name, for the errors.

    Returns
    -------
    CageRatioFit
        the fitted ratio (NaN where no line is clear of the floor) and the model's.

    Raises
    ------
    ValueError
        bad input.
    """
    t, _, x = _signal(time_s, channels, record)
    speed = _number(speed_rpm, "speed_rpm", 0.0, record=record)
    search = _number(search, "search", 0.0, 0.05, record=record)
    lattice = np.asarray(lattice, int).reshape(-1, 3)
    names = list(lines_named(lattice) if names is None else names)
    model = _model_ratio(params)
    none = CageRatioFit(math.nan, math.nan, model, (), math.nan)
    f, nyquist = speed / 60.0, 0.5 / (t[-1] / (t.size - 1))
    eps = 1e-7 * model
    slope = (_multiples(params, lattice, model + eps) - _multiples(params, lattice, model - eps)) / (2 * eps)
    # the largest ratio a contact angle gives: cos(beta) = 1
    r_lo, r_hi = (
        model * (1 - search),
        min(model * (1 + search), 0.5 * (1 + params.bearing.ball_diameter / params.bearing.pitch_diameter)),
    )
    h_model = _multiples(params, lattice)
    h_lo, h_hi = _multiples(params, lattice, r_lo), _multiples(params, lattice, r_hi)
    tied = np.abs(slope) > 1e-6
    spectrum = _Spectrum.of(t, x)
    bin_hz = spectrum.bin_hz
    low, high = f * np.minimum(h_lo, h_hi), f * np.maximum(h_lo, h_hi)
    fixed = f * h_model[~tied]
    clash = np.array([np.any(np.abs(fixed - np.clip(fixed, a, b)) < EXCLUDE_BINS * bin_hz) for a, b in zip(low, high)])
    usable = tied & ~clash & (low > EXCLUDE_BINS * bin_hz) & (high < 0.98 * nyquist)
    if not usable.any() or not r_lo < r_hi:
        return none
    swept = np.concatenate([np.arange(a, b + bin_hz, bin_hz) for a, b in zip(low[usable], high[usable])])
    sigma2 = spectrum.noise(f * h_model[usable], np.r_[swept, fixed])  # (u, C)
    step = spectrum.df / (f * np.abs(slope[usable]).max())
    grid = np.arange(r_lo, r_hi + step, step)
    h_grid = np.array([_multiples(params, lattice[usable], r) for r in grid])  # (grid, u)
    snr2 = spectrum.at(f * h_grid) / (sigma2 * spectrum.sum_w2)  # (grid, u, C)
    best = int(np.argmax(snr2.sum(axis=(1, 2))))
    if best in (0, grid.size - 1):  # no maximum inside the range: no line found
        return none
    r0 = float(grid[best])
    # amplitude over floor of each line at r0: sqrt(power / noise power) / sqrt(2) (floor = sqrt(2) u)
    above = np.sqrt(snr2[best].max(axis=1) / 2.0)
    chosen = np.flatnonzero(usable)[above >= CLEAR_ABOVE_FLOOR]
    if chosen.size == 0:
        return none
    hz_all = f * _multiples(params, lattice, r0)
    hz_all = np.where((hz_all > 0) & (hz_all < nyquist), hz_all, np.nan)
    fit = _line_fit(t, x, hz_all)
    residual = fit["residual"].values
    noise = _Spectrum.of(t, residual).noise(hz_all[chosen], hz_all)
    ratios, weights, used = [], [], []
    for row, k in enumerate(chosen):
        if not fit["line_separable"].values[0, k] or fit["line_window_needed"].values[0, k] > t[-1] / EXCLUDE_BINS:
            continue
        a, ph = fit["line_amplitude"].values[0, k], fit["line_phase"].values[0, k]
        clean = residual + a * np.cos(2 * math.pi * hz_all[k] * t[:, None] + ph)
        f_k, u_k = _fit_frequency(t, clean, hz_all[k], noise[row])
        r_k = r0
        for _ in range(2):  # Newton on f h_k(r) = f_k
            h_k = _multiples(params, lattice[k : k + 1], r_k)[0]
            d_k = (
                _multiples(params, lattice[k : k + 1], r_k + eps)[0]
                - _multiples(params, lattice[k : k + 1], r_k - eps)[0]
            ) / (2 * eps)
            r_k += (f_k / f - h_k) / d_k
        ratios.append(r_k)
        weights.append((f * d_k / u_k) ** 2 if u_k > 0 else 1e300)
        used.append(names[k])
    if not ratios:
        return none
    ratios, weights = np.array(ratios), np.array(weights)
    fitted = float(weights @ ratios / weights.sum())
    u = float(1.0 / math.sqrt(weights.sum()))
    chi2 = float(weights @ (ratios - fitted) ** 2 / (ratios.size - 1)) if ratios.size > 1 else math.nan
    return CageRatioFit(fitted, u, model, tuple(used), chi2)

"""The line analysis of a settled response: every catalogue line's amplitude and phase by the joint
least-squares fit at its frequency (``fit_lines``), the flat-top spectrum for plots, and a floor from the
spectrum of what the lines do not explain (docs/lines.md, What an amplitude means). One place for it:
studies and ``mwa simulate`` use it."""

from __future__ import annotations

import xarray as xr

from ._fit import fit_lines
from ._peaks import identify_peaks
from ._spectrum import amplitude_spectrum


def analyse_lines(
    settled: xr.DataArray,
    lines: xr.Dataset,
    *,
    window: str = "flattop",
    fit_window: str = "hann",
    separation: float = 1.0,
    max_frequency_hz: float | None = None,
) -> xr.Dataset:
    """Line amplitudes of ``settled`` (config, time, channel; the window after the settling interval,
    finite: mask failed configurations before and after) for the catalogue ``lines`` (config, peak).

    Every line below ``max_frequency_hz`` [Hz] is fitted jointly (``fit_lines``, weight ``fit_window``, lines
    closer than ``separation`` / T not separable). The kinematic lines are the steady response; the
    natural-frequency lines (``mode_p``, at the linear model's frequencies) take up what is left of the
    start transient, which would otherwise leak into the lines near a lightly damped mode, and their
    amplitude is that ringing's. Returns: ``spectrum`` (config, frequency, channel) up to
    ``max_frequency_hz``, from the ``window`` FFT (for plots); per (config, peak, channel)
    ``peak_amplitude`` (single-sided peak, the signal's unit), ``peak_phase`` [rad] (the line is
    A cos(2 pi f t + phase), t the simulation time), ``peak_frequency`` [Hz], ``peak_floor`` (median of the
    spectrum of the fit's residual around the line, outside its search band), ``peak_above_floor`` [1];
    per (config, peak) ``line_frequency``, ``peak_found`` (fitted), ``peak_separable`` (= ``peak_resolved``),
    ``peak_unresolved_with`` (the nearest line it cannot be separated from), ``peak_coincident_with``,
    ``peak_window_needed`` [s] (the record that separates it from its nearest neighbour),
    ``peak_variance_inflation`` [1]; ``fit_condition_number`` (config).

    Parameters
    ----------
    settled : xarray.DataArray
        (config, time, channel) the settled record, finite.
    lines : xarray.Dataset
        the catalogue (config, peak) with ``line_frequency`` (wheel_line_catalogue).
    window : str
        window of the amplitude spectrum ('flattop' or 'hann').
    fit_window : str
        weight of the line fit ('hann' or 'boxcar').
    separation : float
        lines closer than separation / T are not separable.
    max_frequency_hz : float, optional
        top of the fit and of the stored spectrum [Hz].

    Returns
    -------
    xarray.Dataset
        the spectrum, the fitted line amplitudes, phases, floors and flags (above).
    """
    spectrum = amplitude_spectrum(settled, dim="time", window=window)
    frequency = lines["line_frequency"].transpose("config", "peak")
    fitted_hz = frequency if max_frequency_hz is None else frequency.where(frequency <= max_frequency_hz)
    fit = fit_lines(settled, fitted_hz, dim="time", window=fit_window, separation=separation, return_residual=True)
    residual = amplitude_spectrum(fit["residual"], dim="time", window=window)
    if max_frequency_hz is not None:
        spectrum = spectrum.sel(frequency=slice(None, max_frequency_hz))
        residual = residual.sel(frequency=slice(None, max_frequency_hz))
    floor = identify_peaks(residual, lines.assign(line_frequency=fitted_hz))["peak_floor"]
    amplitude = fit["line_amplitude"]
    # the signal's unit, or its pointer to per-channel units (units_by_channel, io/_cf.py)
    unit_attrs = {k: v for k, v in settled.attrs.items() if k == "units" or k.startswith("units_by_")}
    separable = fit["line_separable"]
    out = xr.Dataset(
        {
            "spectrum": spectrum,
            "peak_amplitude": amplitude.assign_attrs(
                long_name="line amplitude, single-sided peak (joint least-squares fit at the line frequency)",
                **unit_attrs,
            ),
            "peak_phase": fit["line_phase"].assign_attrs(
                units="rad", long_name="line phase: the line is A cos(2 pi f t + phase), t the simulation time"
            ),
            # the amplitude's shape, not its attrs (its per-channel units pointer is not a frequency's)
            "peak_frequency": (fit["line_frequency"] + 0 * amplitude.drop_attrs(deep=False))
            .where(fit["line_fitted"])
            .assign_attrs(
                units="Hz", long_name="line frequency (kinematics, or the linear model for natural frequencies)"
            ),
            "peak_floor": floor.assign_attrs(
                long_name="local floor: median of the spectrum of what the lines do not "
                "explain, around the line outside its search band",
                **unit_attrs,
            ),
            "peak_above_floor": (amplitude / floor)
            .where(floor > 0)
            .drop_attrs(deep=False)  # a ratio: not the amplitude's per-channel units pointer
            .assign_attrs(units="1", long_name="line amplitude over local floor"),
            "line_frequency": frequency,
            "peak_found": fit["line_fitted"].assign_attrs(units="1", long_name="line present and fitted"),
            "peak_separable": separable.assign_attrs(
                units="1", long_name="line separable from every other line in this window (docs/lines.md)"
            ),
            "peak_resolved": separable.copy().assign_attrs(units="1", long_name="same as peak_separable"),
            "peak_unresolved_with": fit["line_neighbour"].assign_attrs(
                long_name='nearest other line it cannot be separated from ("" if separable)'
            ),
            "peak_coincident_with": fit["line_coincident_with"].assign_attrs(
                long_name="other lines at exactly the same frequency (one line, several names)"
            ),
            "peak_window_needed": fit["line_window_needed"].assign_attrs(
                units="s", long_name="record length that separates the line from its nearest neighbour"
            ),
            "peak_variance_inflation": fit["line_variance_inflation"].assign_attrs(
                units="1", long_name="fit conditioning: variance inflation by correlated neighbours (1 if orthogonal)"
            ),
            "fit_condition_number": fit["fit_condition_number"].assign_attrs(
                units="1", long_name="condition number of the weighted line-fit design matrix"
            ),
        }
    )
    out = out.transpose("config", "peak", ...)
    out.attrs = {
        "fit_window": fit_window,
        "separation": float(separation),
        "window": window,
        "record_length_s": float(fit.attrs.get("record_length_s", float("nan"))),
        "resolution_hz": float(spectrum.attrs["resolution_hz"]),
    }
    return out

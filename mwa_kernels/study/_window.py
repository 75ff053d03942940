"""The record a line analysis needs, and the analysis of it (docs/lines.md, Separating lines and The start
transient): the window that separates the lines (``simulation.window = "separate"`` sets t_end = settle +
the longest window any configuration needs; a fixed window too short for some configuration is reported
before the run), the linear model's modes and the settling time their start transient needs, and the
line analysis of the settled window that study response chunks and ``mwa simulate`` share."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._status import Status
from ._design import Design
from ._keys import MAX_SEPARATING_WINDOW
from ._spec import StudySpec


def needed_window(spec: StudySpec, design: Design) -> tuple[float, int | None]:
    """(window [s], configuration) : the longest record that any valid configuration of ``design`` needs
    so that ``fit_lines`` separates every pair of its possible lines below spectrum.max_frequency
    (separation / smallest distance between two distinct lines); (nan, None) if no configuration has two.

    Parameters
    ----------
    spec : StudySpec
        the study.
    design : Design
        its configurations.

    Returns
    -------
    tuple
        (window [s], configuration index), or (nan, None).
    """
    from ..spectra import separating_window
    from ._analyses import analysis_of
    from ._run import study_catalogue

    sp = spec.spectrum
    valid = [c for c in range(len(design.params)) if c not in design.invalid]
    if not valid or not analysis_of(spec).windowed:
        return math.nan, None
    worst, where = -math.inf, None
    for first in range(0, len(valid), 1024):  # bounded memory for large designs
        block = valid[first : first + 1024]
        lines = study_catalogue(spec, [design.params[c] for c in block], natural=False)
        frequency = lines.line_frequency.where(lines.line_frequency <= sp["max_frequency"])
        window = separating_window(frequency, separation=sp["separation"]).values
        if np.isfinite(window).any() and np.nanmax(window) > worst:
            k = int(np.nanargmax(window))
            worst, where = float(window[k]), block[k]
    return (worst, where) if where is not None else (math.nan, None)


def resolve_window(spec: StudySpec, design: Design) -> tuple[StudySpec, list[str]]:
    """``spec`` with simulation.window = "separate" replaced by the window the design needs (t_end =
    settle + window), and warnings for a window that cannot separate every configuration's lines.
    ValueError when the separating window would exceed MAX_SEPARATING_WINDOW.

    Parameters
    ----------
    spec : StudySpec
        the study.
    design : Design
        its configurations.

    Returns
    -------
    tuple
        (the study with its window resolved, warnings).

    Raises
    ------
    ValueError
        a separating window longer than MAX_SEPARATING_WINDOW.
    """
    from ._analyses import analysis_of
    from ._run import resolve_catalogue

    sim = spec.simulation
    if not analysis_of(spec).windowed:  # no time window to fit
        return spec, []

    window, config = needed_window(resolve_catalogue(spec, design), design)
    settle = sim["settle"]
    if sim["window"] == "separate":
        if not math.isfinite(window):
            window = sim["t_end"] - settle if sim["t_end"] > settle else 1.0
        if window > MAX_SEPARATING_WINDOW:
            raise InputError(
                f"simulation.window = 'separate': configuration {config} needs a {window:.3g} s window "
                f"to separate its lines, more than {MAX_SEPARATING_WINDOW:g} s: give a fixed "
                f"simulation.window, lower spectrum.max_frequency or leave out low speeds"
            )
        # whole samples: the record is a whole number of sample intervals
        window = math.ceil(window * sim["sample_rate"]) / sim["sample_rate"]
        simulation = {**sim, "window": window, "t_end": settle + window}
        return dataclasses.replace(spec, simulation=simulation), []
    have = sim["t_end"] - settle
    if math.isfinite(window) and window > have * (1 + 1e-9):
        return spec, [
            f"{spec.name}: the {have:g} s window after settling cannot separate every line of "
            f"configuration {config}: it needs {window:.3g} s (t_end = {settle + window:.3g} s, or "
            f'simulation.window = "separate"); its close lines are flagged peak_separable = false'
        ]
    return spec, []


_NOT_KINEMATIC = ("natural", "extra")  # peak kinds without a lattice point (spectra.PEAK_KINDS)


def linear_modes(params: list[Parameters], speeds_rpm: np.ndarray, modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``modes`` modes of the linearised wheel at each configuration's speed: (config, mode) damped
    natural frequencies Im(lambda) / 2 pi [Hz] and decay rates -Re(lambda) [1/s] (a mode's free response
    falls as exp(-rate t); the damping C1 = varsigma K1 is stiffness-proportional, so the rate is about
    zeta omega = varsigma omega^2 / 2 and the low modes ring longest). Computed once per distinct linear
    model (waviness and imbalance do not enter it); NaN where the linearisation fails.

    Parameters
    ----------
    params : list of Parameters
        the configurations.
    speeds_rpm : numpy.ndarray
        (config,) their speeds [rpm].
    modes : int
        modes per configuration (NaN beyond the model's).

    Returns
    -------
    tuple of numpy.ndarray
        (frequency [Hz], decay rate [1/s]), each (config, mode).
    """
    from ..linear import linearize, modal_analysis

    frequency, rate = np.full((len(params), modes), np.nan), np.full((len(params), modes), np.nan)
    cache: dict = {}
    for c, (p, speed) in enumerate(zip(params, speeds_rpm)):
        key = (
            p.replace(
                waviness=dataclasses.replace(
                    p.waviness,
                    inner_radial=(),
                    inner_axial=(),
                    outer_radial=(),
                    outer_axial=(),
                    ball=(),
                    ball_phase_offsets=(),
                ),
                wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0),
            ),
            float(speed),
        )
        if key not in cache:
            try:
                ds = modal_analysis(linearize(key[0], [speed])).dataset
                f, r = ds.frequency_hz.values[0][:modes], -ds.eigenvalue_real.values[0][:modes]
                pad = (0, max(0, modes - f.size))
                cache[key] = np.pad(f, pad, constant_values=np.nan), np.pad(r, pad, constant_values=np.nan)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                cache[key] = np.full(modes, np.nan), np.full(modes, np.nan)
        frequency[c], rate[c] = cache[key]
    return frequency, rate


#: The transient counts on a line down to its floor, or to this share of the line where that is higher: 60 dB
#: down, below the lines' own accuracy (the one-step inner solves move the paper case's channels by up to
#: 4.6e-4 N; the harmonic balance and 12 s integrations agree within 0.5 % on the lines >= 60 dB above the
#: floor, docs/validation.md). A smooth run's floor is 1e-12 of its Omega line: a ringing far below anything
#: the result can show would otherwise hold every line back.
SETTLED_SHARE = 1e-3

#: What the steady start leaves ringing of the Omega line: under 1 % (its linear response is the start
#: state; docs/validation.md, steady start, tests/test_dynamics.py)
START_SHARE = 1e-2


def _leakage(t: np.ndarray, hz: np.ndarray, modes: list[tuple[int, float]], fit_window: str, separation: float):
    """(peak, mode) the amplitude that a unit ringing of each mode, starting at t[0] and decaying at its rate,
    leaves on every line of a fit at the frequencies ``hz`` (peak,) [Hz] over the record ``t`` [s]: the fit
    is linear, so this is what the start transient adds to each fitted line. ``modes``: (line index, decay
    rate [1/s]); the largest over the ringing's phase."""
    from ..spectra import fit_lines

    tau = t - t[0]
    columns = []
    for j, rate in modes:
        envelope = np.exp(-rate * tau)
        phase = 2 * np.pi * hz[j] * t
        columns += [envelope * np.cos(phase), envelope * np.sin(phase)]
    signal = xr.DataArray(
        np.stack(columns, axis=1)[None], dims=("config", "time", "ringing"), coords={"time": t}, attrs={"units": "1"}
    )
    fit = fit_lines(signal, xr.DataArray(hz[None], dims=("config", "peak")), window=fit_window, separation=separation)
    coefficient = (fit.line_amplitude * np.exp(1j * fit.line_phase)).isel(config=0).transpose("peak", "ringing").values
    coefficient = np.nan_to_num(coefficient).reshape(hz.size, len(modes), 2)
    # the largest |c_cos cos(phi) + c_sin sin(phi)| over phi: the larger singular value of the 2 x 2 real map
    a, b, c, d = coefficient[..., 0].real, coefficient[..., 1].real, coefficient[..., 0].imag, coefficient[..., 1].imag
    s1, s2 = a * a + b * b + c * c + d * d, (a * d - b * c) ** 2
    return np.sqrt(0.5 * (s1 + np.sqrt(np.maximum(s1 * s1 - 4 * s2, 0.0))))


def settling_time(
    analysis: xr.Dataset,
    decay_rate: np.ndarray,
    *,
    settle: float,
    time: np.ndarray,
    fit_window: str = "hann",
    separation: float = 1.0,
) -> xr.DataArray:
    """(config, peak) the settling time [s] each kinematic line needs: the time from the start after which
    the start transient has fallen below the line's floor on it (docs/lines.md, The start transient).

    The start rings the modes, mode p decaying as exp(-r_p t) (``linear_modes``). Its ringing at the window
    start, R_p, is what its natural-frequency line ``mode_p`` measured (``analysis``, fitted over the window
    that starts at ``settle``) over what a unit ringing leaves on that line, at most what the start can
    ring: the sum of the lines it starts (START_SHARE of the Omega line, whose linear response is the start
    state), each times max(1, its frequency / the mode's), decayed by exp(-r_p settle). The fit is linear,
    so a unit ringing fitted over the record ``time`` leaves on line j its share L_jp, and the ringing adds
    R_p L_jp to line j. That falls below the line's floor F_j (or SETTLED_SHARE of the line A_j, where
    higher) at settle + ln(R_p L_jp / max(F_j, SETTLED_SHARE A_j)) / r_p, the largest over the channels and
    the modes that ring above their own floor; 0 where nothing rings near the line, NaN where it was not
    fitted or is not kinematic. ``time`` may be a longer record than the analysed one (the same start): the
    settling time that record needs, the ringing measured in this one.

    Parameters
    ----------
    analysis : xarray.Dataset
        the line analysis (config, peak, channel) of ``settled_analysis`` (or spectra.analyse_lines), with
        the natural-frequency lines ``mode_p`` (peak_kind ``natural``).
    decay_rate : numpy.ndarray
        (config, mode) the modes' decay rates [1/s] (``linear_modes``), mode_p in column p - 1.
    settle : float
        start of the analysed window [s].
    time : numpy.ndarray
        sample times [s] of the record to judge, from ``settle`` on.
    fit_window : str
        the line fit's weight ('hann' or 'boxcar').
    separation : float
        as in spectra.fit_lines.

    Returns
    -------
    xarray.DataArray
        (config, peak) the settling time [s].

    Raises
    ------
    ValueError
        a record of fewer than 16 samples, or a fit setting fit_lines refuses.
    """
    t = np.asarray(time, float)
    if t.ndim != 1 or t.size < 16:
        raise InputError(f"time has {t.size} samples: the record to judge needs at least 16")
    names = [str(n) for n in analysis.peak.values]
    kind = analysis.peak_kind.values if "peak_kind" in analysis.coords else np.full(len(names), "")
    kinematic = ~np.isin(kind, _NOT_KINEMATIC)
    natural = [(j, int(n.rsplit("_", 1)[1]) - 1) for j, n in enumerate(names) if kind[j] == "natural"]
    fitted = analysis.peak_found.transpose("config", "peak").values.astype(bool)
    hz = np.where(fitted, analysis.line_frequency.transpose("config", "peak").values, np.nan)
    shape = (hz.shape[0], hz.shape[1], -1)
    amplitude = analysis.peak_amplitude.transpose("config", "peak", ...).values.reshape(shape)
    floor = analysis.peak_floor.transpose("config", "peak", ...).values.reshape(shape)
    out = np.where(fitted & kinematic, 0.0, np.nan)
    for c in range(hz.shape[0]):
        rates = np.asarray(decay_rate[c], float)
        # the modes that ring: fitted, above their own floor in some channel
        modes = [
            (j, float(rates[p]))
            for j, p in natural
            if p < rates.size
            and fitted[c, j]
            and np.isfinite(rates[p])
            and rates[p] > 0
            and np.any(np.nan_to_num(amplitude[c, j]) > np.nan_to_num(floor[c, j], nan=np.inf))
        ]
        if not modes or not (fitted[c] & kinematic).any():
            continue
        leak = _leakage(t, np.nan_to_num(hz[c], nan=-1.0), modes, fit_window, separation)  # (peak, mode)
        lines = fitted[c] & kinematic
        share = np.where(np.array(names) == "Omega", START_SHARE, 1.0)[lines]
        for m, (j, rate) in enumerate(modes):
            own = leak[j, m]
            if not own > 0:
                continue
            # at most what the start can ring (a forcing switched on rings a mode as much as the line it
            # drives, more where the line is faster than the mode), decayed to the window start: it caps the
            # measurement where that is inflated (a mode line merged with its neighbours, a fast mode long gone)
            weight = share * np.maximum(1.0, hz[c, lines] / hz[c, j])
            bound = (weight[:, None] * np.nan_to_num(amplitude[c, lines])).sum(axis=0) * math.exp(-rate * settle)
            ringing = np.minimum(np.nan_to_num(amplitude[c, j]) / own, bound)  # (channel,) at the window start
            bias = leak[:, m, None] * ringing[None, :]  # (peak, channel)
            limit = np.fmax(floor[c], SETTLED_SHARE * np.abs(amplitude[c]))
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(np.isfinite(limit) & (limit > 0), bias / limit, 0.0)
                needed = settle + np.log(ratio.max(axis=1)) / rate
            out[c, lines] = np.maximum(out[c, lines], np.nan_to_num(needed[lines], nan=0.0, neginf=0.0))
    return xr.DataArray(
        out,
        dims=("config", "peak"),
        coords={"config": analysis.config.values, "peak": analysis.peak.values},
        attrs={
            "units": "s",
            "long_name": "settling time the start transient on the line needs to fall below its floor",
        },
    )


def line_catalogue(
    params: list[Parameters],
    spectrum: Mapping[str, Any],
    *,
    waviness: bool = True,
    natural_hz: np.ndarray | None = None,
) -> xr.Dataset:
    """The lines the sources of the configurations ``params`` can make under the spectrum settings
    ``spectrum`` (a study's [spectrum] table: inner_orders, outer_orders, spin_orders, combinations), with
    the natural-frequency lines ``natural_hz`` (config, mode) [Hz] where given: spectra.wheel_line_catalogue.

    Parameters
    ----------
    params : list of Parameters
        the configurations.
    spectrum : Mapping
        the [spectrum] settings.
    waviness : bool
        the waviness lines (False: the smooth wheel's).
    natural_hz : numpy.ndarray, optional
        (config, mode) natural frequencies [Hz] to add as ``mode_p`` lines.

    Returns
    -------
    xarray.Dataset
        the catalogue (config, peak).
    """
    from ..spectra import wheel_line_catalogue

    return wheel_line_catalogue(
        params,
        waviness=waviness,
        inner_orders=spectrum["inner_orders"],
        outer_orders=spectrum["outer_orders"],
        spin_orders=spectrum["spin_orders"],
        combinations=spectrum["combinations"],
        natural_hz=natural_hz,
    )


def settled_lines(
    response: xr.Dataset,
    params: list[Parameters],
    spectrum: Mapping[str, Any],
    *,
    settle: float,
    modes: int,
    waviness: bool = True,
    psd_max_frequency_hz: float | None = None,
    linear: tuple[np.ndarray, np.ndarray] | None = None,
) -> xr.Dataset:
    """The settled-window line analysis of the time responses ``response`` of the configurations ``params``
    under the spectrum settings ``spectrum`` (a study's [spectrum] table): the catalogue of their sources'
    lines (``line_catalogue``) with, where spectrum.natural_frequencies asks for them, the linear model's
    first ``modes`` natural-frequency lines (``linear_modes``), analysed over the record from ``settle`` [s]
    on (``settled_analysis``), and the start transient that record still holds: ``peak_settle_needed``
    (config, peak) [s] (``settling_time``) and ``peak_settled``, false for a line the transient biases above
    its floor at ``settle``. The one line analysis of a study's response chunks and of ``mwa simulate``.

    Parameters
    ----------
    response : xarray.Dataset
        dynamics.simulate's result (config, time, channel).
    params : list of Parameters
        its configurations, in order.
    spectrum : Mapping
        the [spectrum] settings (window, fit_window, separation, max_frequency, the orders, combinations,
        natural_frequencies, psd, psd_segment [s], 0 for the default).
    settle : float
        start of the analysed window [s].
    modes : int
        natural-frequency lines per configuration (campbell.modes).
    waviness : bool
        the waviness lines in the catalogue.
    psd_max_frequency_hz : float, optional
        top of the stored PSD [Hz] (default: Nyquist).
    linear : tuple of numpy.ndarray, optional
        the configurations' ``linear_modes`` (frequency [Hz], decay rate [1/s]), each (config, mode),
        where the caller has them already.

    Returns
    -------
    xarray.Dataset
        ``settled_analysis``'s variables and, with the natural-frequency lines, ``peak_settle_needed`` and
        ``peak_settled``.
    """
    mode_hz = decay = None
    if spectrum["natural_frequencies"]:
        speeds = np.array([p.operation.speed_rpm for p in params])
        mode_hz, decay = linear if linear is not None else linear_modes(params, speeds, int(modes))
    out = settled_analysis(
        response,
        line_catalogue(params, spectrum, waviness=waviness, natural_hz=mode_hz),
        settle,
        window=spectrum["window"],
        fit_window=spectrum["fit_window"],
        separation=spectrum["separation"],
        max_frequency_hz=spectrum["max_frequency"],
        psd=spectrum["psd"],
        psd_segment=spectrum["psd_segment"] or None,
        psd_max_frequency_hz=psd_max_frequency_hz,
    )
    if decay is not None:
        # the start transient the window still holds (the fitted mode_p lines measure it): a line it biases
        # above the line's floor is flagged, not only said
        time = response.time.values
        needed = settling_time(
            out,
            decay,
            settle=settle,
            time=time[time >= settle - 1e-12],
            fit_window=spectrum["fit_window"],
            separation=spectrum["separation"],
        )
        out["peak_settle_needed"] = needed
        out["peak_settled"] = (
            ("config", "peak"),
            (needed.values <= settle * (1 + 1e-9)) & np.isfinite(needed.values),
            {"units": "1", "long_name": "the start transient has fallen below the line's floor by simulation.settle"},
        )
    return out


def settled_analysis(
    response: xr.Dataset,
    lines: xr.Dataset,
    settle: float,
    *,
    window: str = "flattop",
    fit_window: str = "hann",
    separation: float = 1.0,
    max_frequency_hz: float | None = None,
    psd: bool = False,
    psd_segment: float | None = None,
    psd_max_frequency_hz: float | None = None,
) -> xr.Dataset:
    """The line analysis of the settled window of a time response (``response`` of dynamics.simulate): the
    record from ``settle`` [s] on, analysed by spectra.analyse_lines for the catalogue ``lines`` (config,
    peak), with its RMS (mean removed), ``line_possible``, the status variables and, with ``psd``, the
    power spectral densities (Welch segment ``psd_segment`` [s], up to ``psd_max_frequency_hz`` [Hz]) and
    their cumulative RMS. Configurations that did not converge are fitted as zeros and masked (NaN)
    after. The analysis of ``settled_lines``, which adds the catalogue and the start transient's check.

    Parameters
    ----------
    response : xarray.Dataset
        dynamics.simulate's result (config, time, channel) with its status variables.
    lines : xarray.Dataset
        the catalogue (config, peak), e.g. spectra.wheel_line_catalogue.
    settle : float
        start of the analysed window [s].
    window : str
        window of the amplitude spectrum ('flattop' or 'hann').
    fit_window : str
        weight of the line fit ('hann' or 'boxcar').
    separation : float
        lines closer than separation / T are not separable.
    max_frequency_hz : float, optional
        top of the fit and of the stored spectrum [Hz].
    psd : bool
        add ``psd`` and ``cumulative_rms``.
    psd_segment : float, optional
        Welch segment length [s] (default spectra.power_spectral_density's).
    psd_max_frequency_hz : float, optional
        top of the stored PSD [Hz] (default: Nyquist).

    Returns
    -------
    xarray.Dataset
        the line analysis with ``rms``, ``line_possible``, ``status``, ``status_message``,
        ``ball_failures``, ``balls_lost_contact`` and the fit's settings as ``line_fit_*`` attributes.
    """
    from ..spectra import analyse_lines, cumulative_rms, power_spectral_density

    ok = response.status.values == Status.CONVERGED
    settled = response.channels.sel(time=slice(settle - 1e-12, None))
    # failed (frozen) configurations are masked after the analysis, not fed to it as NaN
    settled = settled.where(xr.DataArray(ok, dims="config"), 0.0)
    settled.attrs = response.channels.attrs
    lines = lines.assign_coords(config=response.config.values)
    analysis = analyse_lines(
        settled, lines, window=window, fit_window=fit_window, separation=separation, max_frequency_hz=max_frequency_hz
    )
    rms = settled.std("time")
    out = analysis.assign(rms=rms, line_possible=lines["line_possible"])
    out.attrs = {}
    masked = ["spectrum", "rms", "peak_amplitude", "peak_phase", "peak_frequency", "peak_floor", "peak_above_floor"]
    if psd:
        density = power_spectral_density(settled, dim="time", segment_s=psd_segment)
        if psd_max_frequency_hz is not None:
            density = density.sel(psd_frequency=slice(None, psd_max_frequency_hz))
        out["psd"], out["cumulative_rms"] = density, cumulative_rms(density)
        masked += ["psd", "cumulative_rms"]
    keep = ["status", "status_message", "ball_failures", "balls_lost_contact"]
    out = out.assign({k: response[k] for k in keep})
    mask = xr.DataArray(ok, dims="config", coords={"config": response.config.values})
    for name in masked:
        attrs = out[name].attrs
        out[name] = out[name].where(mask)
        out[name].attrs = attrs
    out["rms"].attrs = {
        "long_name": "RMS of the settled window (mean removed)",
        # the channels' unit, or their pointer to per-channel units (units_by_channel, io/_cf.py)
        **{k: v for k, v in response.channels.attrs.items() if k == "units" or k.startswith("units_by_")},
    }
    out.attrs.update({f"line_fit_{k}": v for k, v in analysis.attrs.items()})
    return out

"""The study's ``analysis = "lines"``: each chunk's catalogue lines from the steady-state solvers
(mwa_kernels.steady: the harmonic balance, or the first-order gains), in the output layout of the
``response`` analysis (study/_analyses.py), and the check of a few configurations against the time
integrator (``[harmonic_balance] verify``). Each method is an entry of study/_analyses.py: its own solve
(``harmonic_balance_chunk``, ``first_order_chunk``), the one reduction (``reduce_lines_chunk``)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import xarray as xr

from .._params import Parameters
from .._status import Status, status_attrs
from ..system import CHANNELS


def _line_spectrum(out: xr.Dataset, max_frequency_hz: float, resolution: float) -> xr.DataArray:
    """A line spectrum (config, frequency, channel) for plots: each line's amplitude in the bin nearest its
    frequency (the largest where lines share a bin), zero elsewhere."""
    bins = np.arange(0.0, max_frequency_hz + resolution / 2, resolution)
    amp = np.nan_to_num(out.peak_amplitude.transpose("config", "peak", "channel").values)
    hz = out.line_frequency.transpose("config", "peak").values
    spectrum = np.zeros((amp.shape[0] * bins.size, amp.shape[2]))
    config, peak = np.nonzero(np.isfinite(hz) & (hz <= bins[-1] + resolution / 2))
    index = np.clip(np.round(hz[config, peak] / resolution).astype(int), 0, bins.size - 1)
    flat = config * bins.size + index
    # the largest line per bin: sorted by bin, one maximum.reduceat (ufunc.at is ~100 ns per element)
    order = np.argsort(flat, kind="stable")
    flat = flat[order]
    first = np.flatnonzero(np.r_[True, flat[1:] != flat[:-1]]) if flat.size else np.zeros(0, int)
    if flat.size:
        spectrum[flat[first]] = np.maximum.reduceat(amp[config, peak][order], first, axis=0)
    spectrum = spectrum.reshape(amp.shape[0], bins.size, amp.shape[2])
    return xr.DataArray(
        spectrum,
        dims=("config", "frequency", "channel"),
        coords={"frequency": ("frequency", bins, {"units": "Hz"})},
        attrs={
            "long_name": "line spectrum: each line's amplitude in the bin nearest its frequency "
            "(steady-state lines, no floor)",
            "resolution_hz": resolution,
            "units_by_channel": "channel_unit",  # N or N m by channel (io/_cf.py)
        },
    )


def _solved(spec, params: list[Parameters], lines: xr.Dataset) -> tuple[list[Parameters], np.ndarray]:
    """The configurations as the steady solvers take them (smooth where simulation.waviness is off) and
    the lattice points (m, 3: cage, outer, spin orders) of the catalogue ``lines`` they are asked for:
    present in some configuration, no natural or extra line, spin lines only where a configuration has
    ball waviness (they are harmonics of the 3-torus there, steady/_lattice.py)."""
    if not spec.simulation["waviness"]:
        params = [p.replace(waviness=type(p.waviness)()) for p in params]
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], axis=1)
    spin = any(p.waviness.ball or any(p.waviness.balls) for p in params)
    on = np.isin(lines["peak_kind"].values, ("natural", "extra"), invert=True) & (
        (lines["peak_spin_order"].values == 0) | spin
    )
    present = np.isfinite(lines["line_frequency"].values).any(axis=0) & on
    return params, lattice[present]


def check_lines_settings(spec, design) -> None:
    """The [harmonic_balance] settings of every chunk of a lines study (steady ``balance_plan``: a given
    harmonics against the extent of the chunk's lines and sources, the 3-torus size, the memory of a
    batch), before anything runs: a chunk refused at run time would stop the study there.

    Parameters
    ----------
    spec : StudySpec
        a lines study.
    design : Design
        its configurations (study/_design.py).

    Returns
    -------
    None

    Raises
    ------
    ValueError
        a chunk the harmonic balance refuses, naming [harmonic_balance], the setting, its value, the valid
        range (or the memory it would need) and the chunk's configurations.
    """
    from .._errors import InputError
    from ..steady._balance import balance_plan
    from ._run import chunk_members, study_catalogue

    hb = spec.harmonic_balance
    for members in chunk_members(spec, design):
        params = [design.params[c] for c in members]
        params, asked = _solved(spec, params, study_catalogue(spec, params, natural=False))
        try:
            balance_plan(params, harmonics=hb["harmonics"] or None, grid=hb["grid"] or None, lattice=asked)
        except ValueError as exc:
            where = f"configuration {members[0]}" if len(members) == 1 else f"configurations {members[0]}-{members[-1]}"
            what = str(exc).removeprefix("harmonic balance: ")  # the table says it
            raise InputError(f"{spec.name}: [harmonic_balance] {what} ({where}); nothing was run") from None


class SteadyChunk(NamedTuple):
    """What a steady solver made of a chunk of a lines study, before it is laid out (``reduce_lines_chunk``)."""

    #: the chunk's catalogue (config, peak): the response analysis's own (study_catalogue)
    lines: xr.Dataset
    #: the configurations as the solver took them (``_solved``)
    params: list[Parameters]
    #: the lines in steady.steady_lines' layout (config, peak, channel)
    out: xr.Dataset
    #: (config,) int status codes (kernels/_layout.py)
    status: np.ndarray
    #: further (config,) variables the solver reports (balls_lost_contact)
    extra: dict


def harmonic_balance_chunk(spec, params: list[Parameters], indices: list[int]) -> SteadyChunk:
    """The catalogue lines of the chunk ``params`` (study indices ``indices``) from the harmonic balance
    under the study's [harmonic_balance] settings (``method = "harmonic_balance"``).

    Parameters
    ----------
    spec : StudySpec
        a lines study.
    params : list of Parameters
        the chunk's configurations.
    indices : list of int
        their study indices.

    Returns
    -------
    SteadyChunk
        the solved lines, for ``reduce_lines_chunk``.
    """
    from ..steady import harmonic_balance, steady_lines
    from ._run import study_catalogue  # the response analysis's own catalogue

    hb = spec.harmonic_balance
    lines = study_catalogue(spec, params)
    params, asked = _solved(spec, params, lines)
    state = harmonic_balance(
        params,
        harmonics=hb["harmonics"] or None,
        grid=hb["grid"] or None,
        lattice=asked,
        tolerance=hb["tolerance"],
        max_iterations=hb["max_iterations"],
    )
    out = steady_lines(state, lines, max_frequency_hz=spec.spectrum["max_frequency"])
    return SteadyChunk(lines, params, out, state.status, {"balls_lost_contact": state.balls_lost_contact})


def first_order_chunk(spec, params: list[Parameters], indices: list[int]) -> SteadyChunk:
    """The catalogue lines of the chunk ``params`` (study indices ``indices``) from the first-order gains
    (``method = "first_order"``: steady.first_order_study_lines).

    Parameters
    ----------
    spec : StudySpec
        a lines study.
    params : list of Parameters
        the chunk's configurations.
    indices : list of int
        their study indices.

    Returns
    -------
    SteadyChunk
        the solved lines, for ``reduce_lines_chunk``.
    """
    from ..steady import first_order_study_lines
    from ._run import study_catalogue

    lines = study_catalogue(spec, params)
    params, _ = _solved(spec, params, lines)
    out, status, extra = first_order_study_lines(params, lines, max_frequency_hz=spec.spectrum["max_frequency"])
    return SteadyChunk(lines, params, out, status, extra)


def reduce_lines_chunk(chunk: SteadyChunk, spec, params: list[Parameters], indices: list[int]) -> xr.Dataset:
    """A chunk of a lines study (``chunk``, a steady solver's) laid out as a response chunk: its lines, a
    line spectrum for plots, the RMS of its lines, the status variables and the configurations' coordinates.

    Parameters
    ----------
    chunk : SteadyChunk
        the solver's lines (``harmonic_balance_chunk``, ``first_order_chunk``).
    spec : StudySpec
        a lines study.
    params : list of Parameters
        the chunk's configurations (as the study gave them).
    indices : list of int
        their study indices.

    Returns
    -------
    xarray.Dataset
        the chunk's result along ``config``.
    """
    hb, sp = spec.harmonic_balance, spec.spectrum
    lines, params, out, status, extra = chunk
    out = out.assign_coords(config=np.array(indices))
    ok = status == Status.CONVERGED
    window = spec.simulation["t_end"] - spec.simulation["settle"] if spec.simulation["t_end"] else 1.0
    out["spectrum"] = _line_spectrum(out, sp["max_frequency"], 1.0 / window).assign_coords(config=out.config)
    two_sided = out.peak_amplitude.fillna(0.0) ** 2 / 2  # a line A cos(...) has mean square A^2 / 2
    out["rms"] = np.sqrt(two_sided.sum("peak")).where(xr.DataArray(ok, dims="config", coords={"config": out.config}))
    out["rms"].attrs = {
        "long_name": "RMS of the catalogue lines (steady state, mean removed)",
        "units_by_channel": "channel_unit",
    }
    out["line_possible"] = lines["line_possible"].assign_coords(config=out.config)
    out["status"] = ("config", status.astype(np.int32), status_attrs())
    out["status_message"] = ("config", np.array(Status.messages(status), dtype=object))
    out["ball_failures"] = ("config", (status == Status.BALL_FAILED).astype(np.int64))
    out["balls_lost_contact"] = ("config", np.asarray(extra.get("balls_lost_contact", np.zeros(len(params))), np.int64))
    speeds = np.array([p.operation.speed_rpm for p in params])
    out = out.assign_coords(
        speed_rpm=("config", speeds, {"units": "rpm"}),
        preload=("config", [p.operation.preload for p in params], {"units": "N"}),
        formulation=("config", [p.model.formulation for p in params]),
        waviness_phase=("config", [p.model.waviness_phase for p in params]),
    )
    out.attrs = {
        "analysis_method": hb["method"],
        **{k: v for k, v in out.attrs.items() if isinstance(v, (int, float, str))},
    }
    return out


def verify_lines(ds: xr.Dataset, spec, design) -> xr.Dataset:
    """``ds`` (a finished lines study) with ``verify`` configurations re-run by the time integrator and
    reduced by the response analysis (study/_analyses.py): random ones drawn with the study's seed plus the
    converged one with the most Newton iterations. Adds ``verify_config`` (verify), ``verify_deviation``
    (verify, peak, channel) = lines / integrator - 1 for the lines at least 20 dB above the integrator's
    floor and separable in its window (NaN otherwise), ``verify_max_deviation`` (peak) [1] over those, and
    the attributes ``verify_max_deviation`` (all of them) and ``verify_max_deviation_60dB`` (the lines 60 dB
    above the floor)."""
    from ._analyses import analysis

    count = int(spec.harmonic_balance["verify"])
    ok = np.flatnonzero(ds.status.values == Status.CONVERGED)
    if count == 0 or ok.size == 0:
        return ds
    rng = np.random.default_rng(spec.seed)
    worst = ok[np.argmax(ds.hb_iterations.values[ok])] if "hb_iterations" in ds else ok[0]
    others = rng.choice(np.setdiff1d(ok, [worst]), min(count - 1, ok.size - 1), replace=False) if count > 1 else []
    picks = np.sort(np.concatenate([[worst], others]).astype(int))
    labels = ds.config.values[picks]
    params = [design.params[int(c)] for c in labels]
    ref = analysis("response").run_chunk(spec, params, labels)
    mine = ds.isel(config=picks)
    common = [p for p in mine.peak.values if p in ref.peak.values]
    order = ("config", "peak", "channel")
    r_amp = ref.peak_amplitude.sel(peak=common).transpose(*order).values
    r_floor = ref.peak_above_floor.sel(peak=common).transpose(*order).values
    r_sep = ref.peak_separable.sel(peak=common).transpose("config", "peak").values
    m_amp = mine.peak_amplitude.sel(peak=common).transpose(*order).values
    strong = (r_floor >= 10) & r_sep[..., None]
    with np.errstate(all="ignore"):
        deviation = np.where(strong, m_amp / r_amp - 1, np.nan)
    full = np.full((len(picks), ds.sizes["peak"], len(CHANNELS)), np.nan)
    where = [list(ds.peak.values).index(p) for p in common]
    full[:, where] = deviation
    out = ds.assign(
        verify_config=(
            "verify",
            labels.astype(np.int64),
            {"long_name": "configurations re-run by the time integrator"},
        ),
        verify_deviation=(
            ("verify", "peak", "channel"),
            full,
            {
                "units": "1",
                "long_name": "steady line amplitude / integrator's - 1 (lines "
                ">= 20 dB above the integrator's floor, separable)",
            },
        ),
    )
    finite = np.isfinite(full)
    per_line = np.where(finite.any(axis=(0, 2)), np.where(finite, np.abs(full), -1.0).max(axis=(0, 2)), np.nan)
    out["verify_max_deviation"] = (
        ("peak",),
        per_line,
        {"units": "1", "long_name": "largest |verify_deviation| per line"},
    )
    out.attrs["verify_max_deviation"] = float(np.abs(full[finite]).max()) if finite.any() else float("nan")
    # 60 dB above the integrator's floor its own error (leakage, the floor) no longer blurs the comparison
    clear = np.abs(np.where((r_floor >= 1000) & r_sep[..., None], deviation, np.nan))
    out.attrs["verify_max_deviation_60dB"] = float(np.nanmax(clear)) if np.isfinite(clear).any() else float("nan")
    return out

"""Identify a wheel's waviness, imbalance and preload from its measured lines (docs/identification.md).

``identify_wheel`` fits the first-order model of the lines (steady.first_order_gains and the imbalance's
linear response on Omega: _unknowns.py) to the lines measured in each record (identify._lines.measured_lines):

1. the unknowns are the sources that reach a line standing above its floor (>= ABOVE_FLOOR) at some record:
   each such waviness harmonic's amplitude (>= 0), the static and dynamic imbalance (>= 0) and, where
   sources share a line, their phases (the static imbalance's is the reference);
2. a non-negative least squares of the magnitudes starts a bounded nonlinear least squares of the lines
   (each record's unknown rotor angle projected out per line, _unknowns.py);
3. the preload by variable projection: a bounded scalar search (a coarse grid, then Brent) over the
   preload, the gains recomputed at each value and the lines fitted inside;
4. refinement against the nonlinear model: the harmonic balance of the identified wheel at each measured
   speed corrects the first-order prediction by its ratio to it (re-evaluated until it changes by less
   than REFINE_CHANGE of the noise, at most REFINE_ITERATIONS sweeps), the amplitudes fitted again;
5. with the preload fitted, the entries where the first order is not the model (the harmonic balance departs
   from it by more than NONLINEAR_SIGMA standard uncertainties and NONLINEAR_SHARE: a line on a resonance,
   whose nonlinear amplitude a first-order fit would buy with a wrong preload) leave the preload's fit: the preload is
   searched again on the other entries (their correction kept), a sweep of the refinement run at it, until
   the preload settles (moves by less than twice PRELOAD_TOLERANCE, at most PRELOAD_ITERATIONS times);
6. standard uncertainties and correlations from the weighted Jacobian at the solution (the record phases
   projected out): cov = (J^T J)^+ where every entry fits every unknown; with entries left out of the
   preload's fit, the two-stage estimator's own covariance (the preload from the kept entries, the rest
   from all at that preload; the left-out entries' preload sensitivity from the harmonic balance); scaled
   by the reduced chi^2 where that exceeds 1 (the data disagree with the model beyond their noise).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np
import scipy.optimize
import xarray as xr

from .._errors import InputError
from .._params import MAX_WAVINESS_ORDER, Harmonic, Parameters
from .._status import Status
from ..system import CHANNELS
from ._report import Identification, build_report
from ._unknowns import (
    ABOVE_FLOOR,
    CHANNEL_SHARE,
    UNIT_IMBALANCE,
    Fit,
    LineModel,
    Measurement,
    fit_lines,
    seen_sources,
    shared_phases,
    typical_amplitudes,
)

__all__ = ["identify_wheel"]

#: The preload search's range, as factors of the drawing's preload, and its coarse grid's points.
PRELOAD_RANGE = (0.5, 2.0)
PRELOAD_GRID = 7
#: Brent's tolerance on the preload, as a fraction of the drawing's.
PRELOAD_TOLERANCE = 2e-3
#: The preload is not determined where its relative standard uncertainty exceeds this (or it sits on a bound).
PRELOAD_UNDETERMINED = 0.25
#: Refinement: sweeps of the harmonic balance at most, and the change of its correction (in units of the
#: lines' standard uncertainty) below which it stops.
REFINE_ITERATIONS = 3
REFINE_CHANGE = 0.5
#: An entry leaves the first-order preload fit where its harmonic balance departs from its first order by
#: more than this many standard uncertainties.
NONLINEAR_SIGMA = 3.0
#: ... and by more than this fraction of it: a strong line's small correction (below a few %, at a record
#: off resonance) barely moves with the preload, so it stays in the preload's fit with its correction kept.
NONLINEAR_SHARE = 0.02
#: The preload's re-search (entries off the first order left out): at most this many times, the first over
#: this factor either side of the current preload.
PRELOAD_ITERATIONS = 3
PRELOAD_RESEARCH = 1.1
#: The imbalance sources' labels (wheel keys).
IMBALANCES = ("static_imbalance", "dynamic_imbalance")
#: The variables ``lines`` must hold.
REQUIRED = ("peak_amplitude", "peak_amplitude_uncertainty", "peak_above_floor", "speed_rpm")
#: Gains tables kept per process (the preload search and the uncertainty re-use them).
_CACHE: dict = {}
_CACHE_SIZE = 4096


@dataclasses.dataclass
class _Problem:
    """What the fit works on: the measurement, the records' unique speeds and their map, the candidate
    sources' surfaces and labels (those reaching a line above its floor), the fitted sources' labels."""

    data: Measurement
    speeds: np.ndarray
    record_speed: np.ndarray
    surfaces: list
    candidates: list
    labels: list
    channel_phases: bool


def identify_wheel(
    lines: xr.Dataset,
    params: Parameters,
    *,
    surfaces: Sequence[str] = ("inner_radial", "outer_radial"),
    orders=range(1, 31),
    fit_preload: bool = True,
    refine: bool = True,
    channel_phases: bool = True,
    preload_bounds: tuple[float, float] | None = None,
) -> Identification:
    """The waviness, imbalance and (optionally) preload of the wheel behind measured lines (module docstring).

    Parameters
    ----------
    lines : xarray.Dataset
        The measured lines (``measured_lines``' layout, dims config, peak, channel): ``peak_amplitude``,
        ``peak_phase`` [rad] (with ``channel_phases``), ``peak_amplitude_uncertainty`` [N, N m],
        ``peak_above_floor`` [1], ``peak_floor``, ``speed_rpm`` (config) the estimated speed [rpm], and
        where present ``peak_separable`` and ``status`` (records or lines not usable are left out); peak
        names as the line catalogue has them, with their lattice coordinates for the refinement.
    params : Parameters
        The wheel as designed (the drawing): its geometry, masses and stiffnesses are taken as they are; its
        waviness on ``surfaces`` (within ``orders``), its imbalance and (``fit_preload``) its preload are
        replaced by the identified ones.
    surfaces : sequence of str
        The waviness surfaces identified (steady.first_order_gains's surfaces).
    orders : iterable of int
        The waviness orders considered, 1 to MAX_WAVINESS_ORDER.
    fit_preload : bool
        Fit the preload [N] (variable projection over the range PRELOAD_RANGE of the drawing's, or
        ``preload_bounds``); False keeps the drawing's.
    refine : bool
        Correct the first-order model by the harmonic balance of the identified wheel at each measured speed.
    channel_phases : bool
        Use the phase differences between the channels of one line in one record (channels sampled
        together; the record's start angle is projected out); False: the magnitudes alone.
    preload_bounds : tuple of float, optional
        (lowest, highest) preload searched [N].

    Returns
    -------
    Identification
        ``dataset`` (the REPORT layout), ``parameters`` (the identified wheel), ``to_toml()``, ``plot()``.

    Raises
    ------
    ValueError
        ``lines`` without a required variable or with an unknown channel, a surface or order out of range,
        preload bounds that do not bracket the drawing's preload (checked before any work).
    """
    started = time.perf_counter()
    surfaces, orders, bounds = _check_inputs(
        lines, params, surfaces, orders, fit_preload, channel_phases, preload_bounds
    )
    notes: list[str] = []
    problem = _problem(lines, params, surfaces, orders, channel_phases, notes)
    preload0 = params.operation.preload
    model = _model_at(problem, params, preload0) if problem.labels else None
    fit = fit_lines(model) if model is not None else None
    preload, preload_note = preload0, "not fitted (fit_preload = False): the drawing's"
    if fit_preload and model is not None:
        preload, model, fit, preload_note = _search_preload(problem, params, model, fit, bounds)
    refinement = "not done (refine = False)"
    balance, left_out = None, None
    if refine and model is not None:
        balance = _balance_setup(lines, problem, model)
        if balance is None:
            refinement = "not done: lines lack the peaks' lattice coordinates (peak_cage_order ...)"
        else:
            # with the preload to settle, one sweep is enough to find the entries off the first order
            model, fit, refinement, _ = _refine(
                problem, params, model, fit, preload, balance, sweeps=1 if fit_preload else REFINE_ITERATIONS
            )
            if fit_preload:
                preload, model, fit, left_out, refinement, settle_note = _settle_preload(
                    problem, params, model, fit, preload, balance, bounds, refinement
                )
                preload_note += "; " + settle_note
    elif model is None:
        refinement = "not done: no source to fit"
    if model is None and fit_preload:
        preload_note = "not fitted: no line above its floor that a source makes (the drawing's kept)"
    covariance, scale, dof = _covariance(
        problem, params, model, fit, preload if fit_preload else None, left_out, balance
    )
    return build_report(
        lines=lines,
        params=params,
        surfaces=surfaces,
        orders=orders,
        problem=problem,
        model=model,
        fit=fit,
        covariance=covariance,
        variance_scale=scale,
        dof=dof,
        preload=preload if fit_preload else None,
        preload_note=preload_note,
        refinement=refinement,
        notes=notes,
        wall_s=time.perf_counter() - started,
    )


def _check_inputs(lines, params, surfaces, orders, fit_preload, channel_phases, bounds):
    from ..steady._first_order import GAIN_SURFACES

    if not isinstance(lines, xr.Dataset):
        raise InputError(f"lines = {type(lines).__name__} is not valid: must be an xarray Dataset (measured_lines)")
    if not isinstance(params, Parameters):
        raise InputError(f"params = {type(params).__name__} is not valid: must be Parameters (the drawing's wheel)")
    for dim in ("config", "peak", "channel"):
        if dim not in lines.dims:
            raise InputError(f"lines has no dimension {dim!r}: must be measured_lines' (config, peak, channel)")
    need = REQUIRED + (("peak_phase",) if channel_phases else ())
    missing = [v for v in need if v not in lines.variables]
    if missing:
        raise InputError(
            f"lines lacks {', '.join(missing)}: must hold {', '.join(need)} (measured_lines' layout)"
            + ("; channel_phases = False fits the magnitudes alone" if "peak_phase" in missing else "")
        )
    bad = [str(c) for c in lines.channel.values if str(c) not in CHANNELS]
    if bad:
        raise InputError(f"lines channel {bad} is not valid: must be among {', '.join(CHANNELS)}")
    speed = np.asarray(lines["speed_rpm"].values, float)
    if speed.ndim != 1 or not np.all(np.isfinite(speed) & (speed > 0)):
        raise InputError(
            f"lines speed_rpm = {speed.tolist()} is out of range: must be finite speeds > 0 rpm per record"
        )
    surfaces = tuple(str(s) for s in surfaces)
    for s in surfaces:
        if s not in GAIN_SURFACES:
            raise InputError(f"surface = {s!r} is not valid: must be one of {', '.join(GAIN_SURFACES)}")
    if not surfaces or len(set(surfaces)) != len(surfaces):
        raise InputError(f"surfaces = {list(surfaces)} is not valid: must be one or more distinct surfaces")
    try:
        orders = [int(n) for n in orders]
    except (TypeError, ValueError):
        raise InputError(f"orders = {orders!r} is not valid: must be integers 1 to {MAX_WAVINESS_ORDER}") from None
    if not orders or min(orders) < 1 or max(orders) > MAX_WAVINESS_ORDER or len(set(orders)) != len(orders):
        raise InputError(f"orders = {orders} is out of range: must be distinct integers 1 to {MAX_WAVINESS_ORDER}")
    p0 = params.operation.preload
    if bounds is None:
        bounds = (PRELOAD_RANGE[0] * p0, PRELOAD_RANGE[1] * p0)
    else:
        bounds = tuple(float(b) for b in bounds)
        if len(bounds) != 2 or not (0 < bounds[0] < p0 < bounds[1]):
            raise InputError(
                f"preload_bounds = {bounds} N is not valid: must be (low, high) with 0 < low < the drawing's "
                f"preload {p0:g} N < high"
            )
    return surfaces, sorted(orders), bounds


def _measurement(lines: xr.Dataset, channel_phases: bool, notes: list) -> Measurement:
    dims = ("config", "peak", "channel")
    amp = lines["peak_amplitude"].transpose(*dims).values.astype(float)
    sigma = lines["peak_amplitude_uncertainty"].transpose(*dims).values.astype(float)
    above = lines["peak_above_floor"].transpose(*dims).values.astype(float)
    phase = lines["peak_phase"].transpose(*dims).values.astype(float) if channel_phases else np.zeros_like(amp)
    valid = np.isfinite(amp) & np.isfinite(sigma) & (sigma > 0) & np.isfinite(phase)
    if "peak_separable" in lines:
        valid &= lines["peak_separable"].transpose("config", "peak").values.astype(bool)[..., None]
    if "status" in lines:
        usable = lines["status"].values.astype(int) == Status.CONVERGED
        if not usable.all():
            names = _record_names(lines)
            notes.append(
                "records left out (status not converged): " + ", ".join(names[i] for i in np.flatnonzero(~usable))
            )
        valid &= usable[:, None, None]
    measured = np.where(valid, np.nan_to_num(amp) * np.exp(1j * np.nan_to_num(phase)), 0)
    seen = valid & (np.nan_to_num(above) >= ABOVE_FLOOR)
    return Measurement(
        peaks=[str(p) for p in lines.peak.values],
        channels=[str(c) for c in lines.channel.values],
        measured=measured,
        sigma=np.where(valid, sigma, 1.0),
        valid=valid,
        seen=seen,
        above=above,
    )


def _record_names(lines: xr.Dataset) -> list[str]:
    if "record_name" in lines:
        return [str(n) for n in lines["record_name"].values]
    return [f"record {i}" for i in range(lines.sizes["config"])]


def _problem(lines, params, surfaces, orders, channel_phases, notes) -> _Problem:
    """The candidate sources (those whose first-order lines, by the selection rules, include one standing
    above its floor) and, from their gains at the drawing's preload, the fitted ones."""
    from ..steady import first_order_lattice, lines_named

    data = _measurement(lines, channel_phases, notes)
    speeds, record_speed = np.unique(np.asarray(lines["speed_rpm"].values, float), return_inverse=True)
    lattice, reach = first_order_lattice(params, surfaces, orders)
    seen_line = {p: bool(data.seen[:, k].any()) for k, p in enumerate(data.peaks)}
    candidate = reach[:, :, [seen_line.get(n, False) for n in lines_named(lattice)]].any(axis=-1)
    cand_surfaces = [s for i, s in enumerate(surfaces) if candidate[i].any()]
    labels = [f"{surfaces[i]}_{orders[j]}" for i, j in zip(*np.nonzero(candidate))] + list(IMBALANCES)
    problem = _Problem(data, speeds, record_speed, cand_surfaces, labels, labels, channel_phases)
    gains, _ = _unit_lines(problem, params, params.operation.preload)
    fitted = seen_sources(gains, data.seen)
    problem.labels = [label for label, f in zip(labels, fitted) if f]
    return problem


def _unit_lines(problem: _Problem, params: Parameters, preload: float, labels=None) -> tuple[np.ndarray, np.ndarray]:
    """(gains (r, j, k, c) complex per unit amplitude, phase signs (r, j, k)) of the sources ``labels``
    (default every candidate) at ``preload`` [N], on the measured lines and channels; each source's kept
    per process (_CACHE), the missing ones computed together."""
    data = problem.data
    labels = problem.candidates if labels is None else labels
    base = (params.smooth_key(), float(preload), tuple(problem.speeds), tuple(data.channels), tuple(data.peaks))
    missing = [label for label in labels if base + (label,) not in _CACHE]
    if missing:
        for label, value in _unit_lines_uncached(problem, params, preload, missing).items():
            if len(_CACHE) >= _CACHE_SIZE:
                _CACHE.pop(next(iter(_CACHE)))
            _CACHE[base + (label,)] = value
    gains = np.stack([_CACHE[base + (label,)][0] for label in labels], axis=1)
    sign = np.stack([_CACHE[base + (label,)][1] for label in labels], axis=1)
    return gains[problem.record_speed], sign[problem.record_speed]


def _unit_lines_uncached(problem: _Problem, params: Parameters, preload: float, labels: list) -> dict:
    """{label: (gains (v, k, c), signs (v, k))} at the unique speeds: the harmonics of ``labels`` in one
    gains table (the cross product of their surfaces and orders), the imbalances from the operator."""
    from ..bearing import rpm_to_rad_s
    from ..steady import first_order_gains
    from ..steady._gains import _imbalance_operator
    from ..system import imbalance_load

    data, speeds = problem.data, problem.speeds
    p = params.smooth_wheel().with_values("operation", preload=float(preload))
    shape = (speeds.size, len(data.peaks), len(data.channels))
    out = {label: (np.zeros(shape, complex), np.ones(shape[:2])) for label in labels}
    position = {name: k for k, name in enumerate(data.peaks)}
    harmonics = [label.rsplit("_", 1) for label in labels if label not in IMBALANCES]
    if harmonics:
        surfaces = [x for x in problem.surfaces if any(h[0] == x for h in harmonics)]
        orders = sorted({int(h[1]) for h in harmonics})
        g = first_order_gains(p, speeds, surfaces=surfaces, orders=orders, channels=data.channels, lines=["Omega"])
        table = g.gain_real.values + 1j * g.gain_imag.values  # (v, s, o, peak, c)
        signs = g.phase_sign.values
        single = (signs == 1) | (signs == -1)  # a line mixing both signs (NaN) or none (0) is not a source's line
        for a, surface in enumerate(surfaces):
            for b, order in enumerate(orders):
                label = f"{surface}_{order}"
                gains, sign = out.setdefault(label, (np.zeros(shape, complex), np.ones(shape[:2])))
                for kg, name in enumerate(str(x) for x in g.peak.values):
                    if name in position:
                        k = position[name]
                        gains[:, k] = np.where(single[:, a, b, kg, None], table[:, a, b, kg], 0)
                        sign[:, k] = np.where(single[:, a, b, kg], signs[:, a, b, kg], 1.0)
    if "Omega" in position and any(label in IMBALANCES for label in labels):
        pick = [CHANNELS.index(c) for c in data.channels]
        unit = dataclasses.replace(
            params.wheel,
            static_imbalance=UNIT_IMBALANCE,
            dynamic_imbalance=UNIT_IMBALANCE,
            static_imbalance_phase=0.0,
            dynamic_imbalance_phase=0.0,
        )
        wheels = {
            "static_imbalance": dataclasses.replace(unit, dynamic_imbalance=0.0),
            "dynamic_imbalance": dataclasses.replace(unit, static_imbalance=0.0),
        }
        for label, wheel in wheels.items():
            out.setdefault(label, (np.zeros(shape, complex), np.ones(shape[:2])))
        for v, speed in enumerate(speeds):
            operator = _imbalance_operator(p.with_values("operation", speed_rpm=float(speed)))
            omega = rpm_to_rad_s(float(speed))
            for label, wheel in wheels.items():
                out[label][0][v, position["Omega"]] = (operator @ imbalance_load(wheel, omega, operator.shape[1]))[
                    pick
                ] / UNIT_IMBALANCE
    return out


def _model_at(problem: _Problem, params: Parameters, preload: float, like: LineModel | None = None) -> LineModel:
    gains, sign = _unit_lines(problem, params, preload, problem.labels)
    if like is not None:
        return dataclasses.replace(like, gains=gains, sign=sign)
    fixed = np.array([label == "static_imbalance" for label in problem.labels])
    model = LineModel(
        data=problem.data,
        gains=gains,
        sign=sign,
        free_phase=shared_phases(gains, fixed),
        scale=np.ones(len(problem.labels)),
        channel_phases=problem.channel_phases,
    )
    model.scale = typical_amplitudes(model)
    return model


def _search_preload(problem, params, model, fit, bounds, *, preload=None, grid=PRELOAD_GRID, fresh=True):
    """Variable projection over the preload: chi^2 of the inner fit (``model``'s entries and correction) on a
    coarse log grid over ``bounds``, then Brent's bounded search between the best grid point's neighbours,
    each inner fit started from the nearest preload's solution; with ``fresh`` the final fit started afresh
    as well (its phases' multi-start). ``fit`` is the fit at ``preload`` (default the drawing's)."""
    p0 = params.operation.preload
    start = p0 if preload is None else float(preload)
    fits: dict[float, Fit] = {start: fit}

    def chi2(preload: float) -> float:
        preload = float(preload)
        if preload not in fits:
            nearest = min(fits, key=lambda q: abs(np.log(q / preload)))
            try:
                fits[preload] = fit_lines(_model_at(problem, params, preload, model), start=fits[nearest])
            except (ValueError, np.linalg.LinAlgError):  # a preload whose static equilibrium fails
                return np.inf
        return fits[preload].chi2

    points = np.geomspace(bounds[0], bounds[1], grid)
    # the grid point nearest the start is the start (its fit is known: no gains recomputed for nothing)
    near = int(np.argmin(np.abs(np.log(points / start))))
    if abs(np.log(points[near] / start)) < 1e-6:
        points[near] = start
    values = [chi2(q) for q in points]
    best = int(np.argmin(values))
    low, high = points[max(best - 1, 0)], points[min(best + 1, points.size - 1)]
    found = scipy.optimize.minimize_scalar(
        chi2, bounds=(low, high), method="bounded", options={"xatol": PRELOAD_TOLERANCE * p0, "maxiter": 12}
    )
    preload = float(found.x) if found.fun <= values[best] else float(points[best])
    model = _model_at(problem, params, preload, model)
    fit = fits[preload]
    if fresh:
        again = fit_lines(model)
        fit = again if again.chi2 < fit.chi2 else fit
    on_bound = min(abs(preload - bounds[0]), abs(bounds[1] - preload)) < 2 * PRELOAD_TOLERANCE * p0
    note = f"fitted: {len(fits)} evaluations (a {grid}-point grid over {bounds[0]:.4g}-{bounds[1]:.4g} N, then Brent)"
    if on_bound:
        note += f"; NOT DETERMINED: the best preload lies on the search bound ({preload:.4g} N)"
    return preload, model, fit, note


def _off_first_order(model: LineModel, fit: Fit) -> np.ndarray:
    """(r, k, c) the fitted entries of each (record, line) where the refinement's correction (harmonic balance
    over first order) departs from 1 by more than NONLINEAR_SHARE and moves the prediction by more than
    NONLINEAR_SIGMA standard uncertainties on a channel:
    where the first order is not the model. The whole line leaves: its weak channels keep the first order in
    the refinement (CHANNEL_SHARE) but are no more its model there."""
    if model.correction is None:
        return np.zeros(model.data.measured.shape, bool)
    entries = model.entries()
    first = dataclasses.replace(model, correction=None).predict(fit.amplitudes, fit.phases)
    share = np.abs(model.correction - 1)
    departure = np.where(entries & (share > NONLINEAR_SHARE), share * np.abs(first) / model.data.sigma, 0.0)
    return entries & (departure > NONLINEAR_SIGMA).any(axis=-1, keepdims=True)


def _without(model: LineModel, entries: np.ndarray) -> LineModel:
    """``model`` with ``entries`` (r, k, c) out of its measurement (neither fitted nor seen)."""
    data = dataclasses.replace(model.data, valid=model.data.valid & ~entries, seen=model.data.seen & ~entries)
    return dataclasses.replace(model, data=data)


def _settle_preload(problem, params, model, fit, preload, balance, bounds, refinement):
    """The preload fitted again without the entries off the first order (``_off_first_order``; the others
    keep their correction), one sweep of the refinement at it, until the preload moves by less than twice
    PRELOAD_TOLERANCE (at most PRELOAD_ITERATIONS times), then the refinement's sweeps completed: (preload,
    model, fit, the entries left out of the preload's last fit or None, the refinement's note, the preload's
    note)."""
    p0 = params.operation.preload
    started = time.perf_counter()
    history, left_out, settled, change, sweeps = [preload], None, False, np.inf, 1
    width = PRELOAD_RESEARCH
    for _ in range(PRELOAD_ITERATIONS):
        off = _off_first_order(model, fit)
        if not off.any():
            settled = True
            break
        left_out = off
        reduced = _without(model, off)
        lo, hi = max(bounds[0], preload / width), min(bounds[1], preload * width)
        new, _, start, _ = _search_preload(
            problem, params, reduced, fit_lines(reduced, start=fit), (lo, hi), preload=preload, grid=3, fresh=False
        )
        move = new - preload
        preload = new
        history.append(preload)
        model = _model_at(problem, params, preload, model)
        model, fit, refinement, change = _refine(
            problem, params, model, fit_lines(model, start=start), preload, balance, sweeps=1
        )
        sweeps += 1
        # the next search brackets a few of the last move (Brent's own resolution at least)
        width = 1 + max(3 * abs(move) / preload, 5 * PRELOAD_TOLERANCE * p0 / preload)
        if abs(move) < 2 * PRELOAD_TOLERANCE * p0:
            settled = True
            break
    if change > REFINE_CHANGE and sweeps < REFINE_ITERATIONS:
        model, fit, refinement, change = _refine(
            problem, params, model, fit, preload, balance, sweeps=REFINE_ITERATIONS - sweeps, change=change
        )
    if left_out is None:
        return preload, model, fit, None, refinement, "every entry follows the first order within the noise"
    names = sorted({problem.data.peaks[k] for k in np.flatnonzero(left_out.any(axis=(0, 2)))})
    speeds = sorted({float(problem.speeds[problem.record_speed[r]]) for r in np.flatnonzero(left_out.any(axis=(1, 2)))})
    note = (
        f"{int(left_out.sum())} entries off the first order (harmonic balance > {NONLINEAR_SIGMA:g} standard "
        f"uncertainties and {100 * NONLINEAR_SHARE:g} % from it: {', '.join(names)} at {', '.join(f'{v:.0f}' for v in speeds)} rpm) left out "
        f"of the preload's fit, refitted {len(history) - 1} time(s): "
        + " -> ".join(f"{q:.4g}" for q in history)
        + f" N ({time.perf_counter() - started:.0f} s)"
        + ("" if settled else f"; NOT SETTLED after {PRELOAD_ITERATIONS} refits")
    )
    return preload, model, fit, left_out, refinement, note


def _identified_wheel(params: Parameters, problem: _Problem, fit: Fit, preload: float) -> Parameters:
    """The drawing's wheel with every fitted source at its fitted value (the nonlinear model's input)."""
    harmonics: dict[str, list] = {s: [] for s in problem.surfaces}
    wheel = params.wheel
    values = {}
    for label, a, phase in zip(problem.labels, fit.amplitudes, fit.phases):
        if label in ("static_imbalance", "dynamic_imbalance"):
            values[label] = float(a)
            values[f"{label}_phase"] = float(phase)
        else:
            surface, order = label.rsplit("_", 1)
            if a > 0:
                harmonics[surface].append(Harmonic(int(order), float(a), float(phase)))
    wheel = dataclasses.replace(wheel, **values)
    waviness = params.waviness.with_surfaces(**{s: tuple(h) for s, h in harmonics.items()})
    return params.replace(waviness=waviness, wheel=wheel).with_values("operation", preload=float(preload))


def _balance_setup(lines: xr.Dataset, problem: _Problem, model: LineModel):
    """(catalogue per unique speed, the harmonic balance's lattice) for the refinement, None without the
    peaks' lattice coordinates."""
    catalogue = _catalogue(lines, problem)
    if catalogue is None:
        return None
    lattice = np.stack([catalogue[k].values for k in ("peak_cage_order", "peak_outer_order")], axis=1)
    # the truncation from the fitted sources' lines only (the catalogue's other lines would raise H for nothing)
    return catalogue, lattice[model.modelled() & (np.abs(lattice).sum(axis=1) > 0)]


def _balance_lines(problem, params, fit, preload, balance, speeds=None) -> tuple[np.ndarray, set]:
    """(the identified wheel's harmonic-balance lines (r, k, c) complex on the measured channels, NaN where
    not solved or not kept or at a record not in ``speeds`` (indices of the unique speeds, default all);
    the speeds [rpm] where it did not converge)."""
    from ..steady import harmonic_balance
    from ..steady._lines import line_harmonics

    catalogue, lattice = balance
    index = np.arange(problem.speeds.size) if speeds is None else np.asarray(speeds, int)
    pick = [CHANNELS.index(c) for c in problem.data.channels]
    wheel = _identified_wheel(params, problem, fit, preload)
    state = harmonic_balance(
        [wheel.with_values("operation", speed_rpm=float(v)) for v in problem.speeds[index]],
        speed_rpm=problem.speeds[index],
        lattice=lattice,
    )
    amp, kept = line_harmonics(state, catalogue.isel(config=index))
    status = np.asarray(state.status)
    ok = (status == Status.CONVERGED)[:, None] & kept
    out = np.full((problem.speeds.size,) + amp.shape[1:2] + (len(pick),), np.nan + 0j)
    out[index] = np.where(ok[..., None], amp[..., pick], np.nan)
    failed = {float(v) for v, s in zip(problem.speeds[index], status) if s != Status.CONVERGED}
    return out[problem.record_speed], failed


def _refine(problem, params, model, fit, preload, balance, sweeps=REFINE_ITERATIONS, change=np.inf):
    """The harmonic balance of the identified wheel at each measured speed, its ratio to the first order
    (per record, line and channel) applied to the model's prediction, and the lines fitted again, until the
    correction changes by less than REFINE_CHANGE standard uncertainties (``change``: the last change before)
    or after ``sweeps`` sweeps (module docstring): (model, fit, note, the last change)."""
    started = time.perf_counter()
    entries, sigma = model.entries(), problem.data.sigma
    done, failed = 0, set()
    ratio = model.correction if model.correction is not None else np.ones_like(problem.data.measured)
    while done < sweeps and change > REFINE_CHANGE:
        nonlinear, missed = _balance_lines(problem, params, fit, preload, balance)
        failed |= missed
        first = dataclasses.replace(model, correction=None).predict(fit.amplitudes, fit.phases)
        # a channel carrying less than CHANNEL_SHARE of its line's largest keeps the first order
        strong = np.abs(first) >= CHANNEL_SHARE * np.abs(first).max(axis=-1, keepdims=True)
        use = np.isfinite(nonlinear) & strong & (np.abs(first) > 0)
        new = np.where(use, nonlinear / np.where(use, first, 1.0), 1.0)
        change = float(np.max((np.abs(new - ratio) * np.abs(first))[entries] / sigma[entries], initial=0.0))
        ratio = new
        model = dataclasses.replace(model, correction=ratio)
        fit = fit_lines(model, start=fit)
        done += 1
    first = dataclasses.replace(model, correction=None).predict(fit.amplitudes, fit.phases)
    size = float(np.max((np.abs(ratio - 1) * np.abs(first))[entries] / sigma[entries], initial=0.0))
    text = (
        f"harmonic balance (steady.harmonic_balance) at the {problem.speeds.size} measured speeds, {done} "
        f"sweep(s), {time.perf_counter() - started:.1f} s: largest correction to the first order {size:.3g} "
        f"standard uncertainties (ratio {np.max(np.abs(ratio - 1)[entries], initial=0.0):.3g}), last change {change:.3g}"
    )
    if failed:
        text += "; not converged at " + ", ".join(f"{v:g}" for v in sorted(failed)) + " rpm (first order kept there)"
    return model, fit, text, change


def _catalogue(lines: xr.Dataset, problem: _Problem) -> xr.Dataset | None:
    """The lines' catalogue per unique speed (line_harmonics' input), None without lattice coordinates."""
    keys = ("peak_cage_order", "peak_outer_order", "peak_spin_order", "peak_kind")
    if any(k not in lines.coords and k not in lines for k in keys) or "line_frequency" not in lines:
        return None
    first = [int(np.flatnonzero(problem.record_speed == v)[0]) for v in range(problem.speeds.size)]
    frequency = lines["line_frequency"].transpose("config", "peak").isel(config=first)
    out = xr.Dataset({"line_frequency": frequency.drop_vars([c for c in frequency.coords if c != "peak"])})
    return out.assign_coords({k: ("peak", np.asarray(lines[k].values)) for k in keys})


def _covariance(problem, params, model, fit, preload, left_out=None, balance=None):
    """(covariance of the fit vector in SI (amplitudes, then free phases, then the preload where fitted),
    the variance scale applied (the reduced chi^2 where > 1, else 1), degrees of freedom).

    Every entry fitting every unknown: cov = (J^T J)^+. With ``left_out`` entries (out of the preload's
    fit, ``_settle_preload``) the estimator has two stages, linear near the solution in the normalised
    residuals e (unit covariance): the preload from the kept rows, dP = -L e (L the preload's row of the
    kept rows' pseudo-inverse), the rest from all rows at that preload, dx = -J_x^+ (e + j_P dP); so
    cov = A A^T with A = -[J_x^+ (I - j_P L); L]. The left-out entries' preload sensitivity j_P is the
    harmonic balance's (their first order, corrected or not, is not their model)."""
    if model is None:
        return np.zeros((0, 0)), 1.0, 0
    jac = model.jacobian(fit.x)
    split = preload is not None and left_out is not None and left_out.any()
    if preload is not None:
        step = 5e-3 * preload
        amplitudes, phases = model.unpack(fit.x)
        ends = []
        for end in (preload + step, preload - step):
            predicted = model.predict(amplitudes, phases, gains=_model_at(problem, params, end, model).gains)
            if split and balance is not None:
                at = np.unique(problem.record_speed[left_out.any(axis=(1, 2))])
                nonlinear, _ = _balance_lines(problem, params, fit, end, balance, at)
                predicted = np.where(left_out & np.isfinite(nonlinear), nonlinear, predicted)
            ends.append(model.residuals_of(predicted))
        jac = np.concatenate([jac, ((ends[0] - ends[1]) / (2 * step))[:, None]], axis=1)
    rank = int(np.linalg.matrix_rank(jac))
    dof = int(jac.shape[0] - rank - model.groups())
    reduced = fit.chi2 / dof if dof > 0 else np.inf
    scale = float(reduced) if reduced > 1 else 1.0
    if split:
        rows = left_out[model.entries()]
        rows = np.concatenate([rows, rows]) if model.channel_phases else rows
        link = np.zeros(jac.shape[0])
        link[~rows] = np.linalg.pinv(jac[~rows], rcond=1e-6)[-1]
        inverse = np.linalg.pinv(jac[:, :-1], rcond=1e-6)
        spread = -np.vstack([inverse - np.outer(inverse @ jac[:, -1], link), link])
        covariance = spread @ spread.T * scale
    else:
        covariance = np.linalg.pinv(jac.T @ jac, rcond=1e-12, hermitian=True) * scale
    units = np.concatenate([model.scale, np.ones(jac.shape[1] - model.n_sources)])
    return covariance * units[:, None] * units[None, :], scale, dof

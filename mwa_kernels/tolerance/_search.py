"""Stage 4 of a tolerance design, the search: along every tolerance direction, the largest common
scale of the tolerances that meets the requirement, its point estimate and intervals, the exceedance
curve around it, the binding line, and the Pareto set of the answers.

At first order every line is linear in the waviness amplitudes, and the wheels reuse one set of unit
draws scaled by the tolerances (common random numbers): at scale t a wheel's margin (largest line
amplitude / limit) is t times its margin at scale 1. The count of wheels that exceed is therefore a
non-decreasing step function of t, and bisection on log t brackets exactly the largest t whose upper
confidence bound on P(exceed) is <= 1 - p, reproducibly for a seed. Where the base wheel's own lines b
touch the requirement a margin is |b + t z| / limit, affine in t: the bisection evaluates the margins
at each scale (a margin function), and brackets a passing and a failing scale as before.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..study import tolerance_statistics
from ._binomial import binomial_interval, upper_bound
from ._line_model import LineModel
from ._spec import ToleranceSpec

CURVE_POINTS = 81  # half over the whole search range, half within a factor 1.5 of the answer


@dataclass(frozen=True)
class Search:
    """The search's answers, one row per tolerance direction ``u`` (direction, variable) [m or kg m]:
    ``tolerance`` the last passing tolerances, ``tolerance_fail`` the first failing ones, the point
    estimate ``tolerance_estimate`` and its interval ``tolerance_low``, ``tolerance_high`` (all
    (direction, variable) [m or kg m]); ``status`` "ok" | "upper_bound" | "infeasible"; at the answer
    the ``exceed_count`` (-1: none) and P(exceed) with its interval [1], the ``binding`` line (a dict of
    ``binding``; empty where no scale passes); the exceedance curve at the scales ``curve_t``
    (direction, point) [1]; the bisection ``traces`` (t, count, meets); ``pareto`` (direction,) bool;
    ``margins`` per direction t -> the wheels' margins [1]; the base wheel's own margin [1] and where it
    is; ``notes``."""

    u: np.ndarray
    t_low: float
    status: tuple[str, ...]
    tolerance: np.ndarray
    tolerance_fail: np.ndarray
    tolerance_estimate: np.ndarray
    tolerance_low: np.ndarray
    tolerance_high: np.ndarray
    exceed_count: np.ndarray
    exceed_probability: np.ndarray
    exceed_low: np.ndarray
    exceed_high: np.ndarray
    binding: tuple[dict, ...]
    curve_t: np.ndarray
    curve_probability: np.ndarray
    curve_low: np.ndarray
    curve_high: np.ndarray
    traces: tuple[list, ...]
    pareto: np.ndarray
    margins: tuple[Callable[[float], np.ndarray], ...]
    base_margin: float
    base_where: dict
    notes: tuple[str, ...] = ()


def search_tolerances(spec: ToleranceSpec, model: LineModel) -> Search:
    """The search along every tolerance direction (``directions``) of ``spec`` on the line ``model``.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design (probability, confidence, interval, rtol, the variables' bounds).
    model : LineModel
        the first-order line model of the drawn wheels.

    Returns
    -------
    Search
        the answers, their intervals, curves and binding lines, and the Pareto set.
    """
    u, t_low = directions(spec)
    n_dir, n_var = u.shape
    n = spec.wheels
    tolerance = {k: np.full((n_dir, n_var), np.nan) for k in ("pass", "fail", "estimate", "low", "high")}
    exceed = {k: np.full(n_dir, np.nan) for k in ("probability", "low", "high")}
    exceed_count = np.full(n_dir, -1)
    curve_t = np.zeros((n_dir, CURVE_POINTS))
    curve = {k: np.full((n_dir, CURVE_POINTS), np.nan) for k in ("probability", "low", "high")}
    status, binds, traces, margin_functions, notes = [], [], [], [], []
    base_margin, base_where = model.base_margin()
    if base_margin > 1.0:
        notes.append(
            "the base wheel alone breaks the requirement: {line} on {channel} at {speed_rpm:g} rpm is "
            "{amplitude:.4g} against {limit:g} with every tolerance at 0 (its imbalance or the waviness no "
            "tolerance replaces): no tolerance can meet it".format(**base_where)
        )
    linear = model.linear
    for d in range(n_dir):
        margins_at = _margin_function(model, u[d], linear)
        margin_functions.append(margins_at)
        t_pass, t_fail, st, trace = bisect_scale(margins_at, spec, t_low)
        if base_margin > 1.0:
            t_pass, t_fail, st = math.nan, t_low, "infeasible"
        traces.append(trace)
        status.append(st)
        tolerance["pass"][d], tolerance["fail"][d] = t_pass * u[d], t_fail * u[d]
        # the point estimate: the scale where the sample P(exceed) is 1 - p (the p-quantile of the
        # margins is 1), with its distribution-free (order-statistic) interval
        est, est_low, est_high, st_notes = _estimates(margins_at, spec, t_low, linear)
        tolerance["estimate"][d] = est * u[d]
        tolerance["low"][d], tolerance["high"][d] = est_low * u[d], est_high * u[d]
        notes += [f"direction {d}: {x}" for x in st_notes]
        curve_t[d] = _curve_scales(t_low, t_pass if math.isfinite(t_pass) else t_fail)
        counts = np.array([np.count_nonzero(margins_at(t) > 1.0) for t in curve_t[d]])
        curve["probability"][d] = counts / n
        for j, c in enumerate(counts):
            curve["low"][d, j], curve["high"][d, j] = binomial_interval(c, n, spec.confidence, spec.interval)
        binds.append({})
        if math.isfinite(t_pass):
            count = int(np.count_nonzero(margins_at(t_pass) > 1.0))
            exceed_count[d] = count
            exceed["probability"][d] = count / n
            exceed["low"][d], exceed["high"][d] = binomial_interval(count, n, spec.confidence, spec.interval)
            binds[d] = binding(model, t_pass * u[d], spec)
    pareto = pareto_mask(tolerance["pass"]) if n_var > 1 else np.isfinite(tolerance["pass"][:, 0])
    return Search(
        u=u,
        t_low=t_low,
        status=tuple(status),
        tolerance=tolerance["pass"],
        tolerance_fail=tolerance["fail"],
        tolerance_estimate=tolerance["estimate"],
        tolerance_low=tolerance["low"],
        tolerance_high=tolerance["high"],
        exceed_count=exceed_count,
        exceed_probability=exceed["probability"],
        exceed_low=exceed["low"],
        exceed_high=exceed["high"],
        binding=tuple(binds),
        curve_t=curve_t,
        curve_probability=curve["probability"],
        curve_low=curve["low"],
        curve_high=curve["high"],
        traces=tuple(traces),
        pareto=pareto,
        margins=tuple(margin_functions),
        base_margin=base_margin,
        base_where=base_where,
        notes=tuple(notes),
    )


def bisect_scale(margins, spec: ToleranceSpec, t_low: float, t_high: float = 1.0):
    """Bisection on log t in [t_low, t_high] of ``meets(t)``: upper bound on P(margins(t) > 1) <= 1 - p.

    Parameters
    ----------
    margins : (wheel,) margins [1] at scale 1 (margins(t) = t margins), or a function t -> (wheel,)
        margins (a base wheel's own lines make them affine in the toleranced amplitudes, not linear).
    spec : probability, confidence, interval, rtol.
    t_low, t_high : the search range of the scale [1].

    Returns
    -------
    (t_pass, t_fail, status, trace): the largest passing and smallest failing scale found (NaN where
    none), status "ok" | "upper_bound" (t_high passes) | "infeasible" (t_low fails), trace a list of
    (t, exceed count, meets).
    """
    margins_at = margins if callable(margins) else (lambda t, m=np.asarray(margins): t * m)
    n, allowed = margins_at(t_high).size, 1 - spec.probability
    trace = []

    def meets(t: float) -> bool:
        count = int(np.count_nonzero(margins_at(t) > 1.0))
        ok = upper_bound(count, n, spec.confidence, spec.interval) <= allowed
        trace.append((t, count, ok))
        return ok

    if meets(t_high):
        return t_high, math.nan, "upper_bound", trace
    if not meets(t_low):
        return math.nan, t_low, "infeasible", trace
    lo, hi = t_low, t_high
    while hi / lo - 1 > spec.rtol:
        mid = math.sqrt(lo * hi)
        if meets(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi, "ok", trace


def directions(spec: ToleranceSpec) -> tuple[np.ndarray, float]:
    """The tolerance directions u (direction, variable) [m or kg m] and the lowest scale t_low [1].

    One variable: u = its upper bound, t in [low / high, 1]. Several: u_j = high_j 10^-a_j with a_j on
    ``ratio_points`` points of [0, log10(high_j / low_j)] and at least one a_j = 0 (u on the upper
    faces of the bounds box), t_low the smallest low_j / high_j: every ratio of the tolerances the
    bounds allow is searched along its own ray.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance study (its variables' bounds and ratio_points).

    Returns
    -------
    tuple of (numpy.ndarray, float)
        (u (direction, variable) [m or kg m], t_low [1]).
    """
    high = np.array([v.bounds[1] for v in spec.variables])
    span = np.log10(high / np.array([v.bounds[0] for v in spec.variables]))
    t_low = float(10 ** -span.max())
    if len(spec.variables) == 1:
        return high[None, :], t_low
    grid = [np.linspace(0.0, s, spec.ratio_points) for s in span]
    rows = [a for a in itertools.product(*grid) if min(a) == 0.0]
    return high * 10.0 ** -np.array(rows), t_low


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """True for the rows of ``points`` (direction, variable) that no other finite row dominates
    (>= in every variable, > in one): larger tolerances are better.

    Parameters
    ----------
    points : numpy.ndarray
        (direction, variable) tolerances; a row with a non-finite value is never kept.

    Returns
    -------
    numpy.ndarray
        (direction,) bool.
    """
    ok = np.all(np.isfinite(points), axis=1)
    keep = ok.copy()
    for i in np.flatnonzero(ok):
        others = points[ok]
        keep[i] = not np.any(np.all(others >= points[i], axis=1) & np.any(others > points[i], axis=1))
    return keep


def binding(model: LineModel, tolerance: np.ndarray, spec: ToleranceSpec) -> dict:
    """The requirement, line, speed and channel that exceed most often at ``tolerance`` (ties: the
    largest p-quantile of amplitude / limit), with that count and quantile."""
    best = None
    for amplitudes, item in zip(model.item_amplitudes(tolerance), model.items):
        ratio = amplitudes / item.limit  # (wheel, speed, peak)
        counts = np.count_nonzero(ratio > 1.0, axis=0)
        quantile = np.quantile(ratio, spec.probability, axis=0)
        for s, p in np.ndindex(counts.shape):
            key = (int(counts[s, p]), float(quantile[s, p]))
            if best is None or key > best[0]:
                best = (key, item, s, p)
    (count, quantile), item, s, p = best
    return {
        "requirement": item.index,
        "line": item.peaks[p],
        "speed_rpm": item.speeds_rpm[s],
        "channel": item.channel,
        "count": count,
        "quantile_ratio": quantile,
    }


def _margin_function(model, direction: np.ndarray, linear: bool):
    """t -> the wheels' margins at the tolerances t ``direction``: with no base line on a requirement
    they are t times those at scale 1 (computed once), else the model's at each t."""
    if linear:
        at_one = model.margins(direction)
        return lambda t: t * at_one
    return lambda t: model.margins(t * direction)


def _estimates(margins_at, spec, t_low: float, linear: bool) -> tuple[float, float, float, list]:
    """(estimate, low, high, notes): the scales [1] where the p-quantile of the margins, and the ends of
    its order-statistic interval (study.tolerance_statistics), reach 1. Linear margins: 1 / the
    quantile at scale 1, exactly; else a bisection on log t of each (the quantiles grow with t: the base
    lines are fixed, the toleranced ones scale)."""

    def quantiles(t):
        st = tolerance_statistics(margins_at(t), percentiles=(100 * spec.probability,), confidence=spec.confidence)
        return [float(st[k][0]) for k in ("value", "upper", "lower")], st["notes"]

    (q, q_hi, q_lo), notes = quantiles(1.0)
    if linear:
        return tuple(1.0 / x if x > 0 else (np.inf if k == 0 else np.nan) for k, x in enumerate((q, q_hi, q_lo))) + (
            notes,
        )
    out = []
    at_low, at_high = quantiles(t_low * 1e-3)[0], quantiles(1e3)[0]
    for k in range(3):
        lo, hi = t_low * 1e-3, 1e3
        if at_low[k] > 1 or not math.isfinite(at_high[k]):
            out.append(math.nan)
            continue
        if at_high[k] <= 1:
            out.append(np.inf if k == 0 else math.nan)
            continue
        while hi / lo - 1 > spec.rtol:
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if quantiles(mid)[0][k] <= 1 else (lo, mid)
        out.append(lo)
    return out[0], out[1], out[2], notes


def _curve_scales(t_low: float, t_answer: float) -> np.ndarray:
    """CURVE_POINTS scales [1]: log-spaced over [t_low, 1], and as many again near ``t_answer``, sorted."""
    half = CURVE_POINTS // 2
    wide = np.geomspace(t_low, 1.0, CURVE_POINTS - half)
    near = np.geomspace(max(t_low, t_answer / 1.5), min(1.0, t_answer * 1.5), half)
    return np.sort(np.concatenate([wide, near]))

"""The tolerance search: the largest common scale of the tolerances that meets the requirement.

At first order every line is linear in the waviness amplitudes, and the wheels reuse one set of unit
draws scaled by the tolerances (common random numbers): at scale t a wheel's margin (largest line
amplitude / limit) is t times its margin at scale 1. The count of wheels that exceed is therefore a
non-decreasing step function of t, and bisection on log t brackets exactly the largest t whose upper
confidence bound on P(exceed) is <= 1 - p, reproducibly for a seed. Where the base wheel's own lines b
touch the requirement a margin is |b + t z| / limit, affine in t: the bisection evaluates the margins
at each scale (a margin function), and brackets a passing and a failing scale as before.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
from scipy import stats

from .._errors import InputError
from ..study import tolerance_statistics
from ._model import LineModel
from ._spec import ToleranceSpec


def binomial_interval(count: int, n: int, confidence: float, method: str = "wilson") -> tuple[float, float]:
    """Two-sided interval on a probability from ``count`` of ``n`` trials at ``confidence``; its upper
    end is a one-sided upper bound at confidence (1 + c) / 2, so "meets" errs on the safe side.

    Parameters
    ----------
    count, n : exceedances and wheels.
    confidence : in (0, 1).
    method : "wilson" (the project's Wilson score interval, study._sensitivity.tolerance_statistics)
        or "clopper-pearson" (exact, scipy.stats.binomtest).

    Returns
    -------
    (low, high) [1]
    """
    return _interval(int(count), int(n), float(confidence), method)


@functools.lru_cache(maxsize=4096)  # the search asks for the same counts again and again
def _interval(count: int, n: int, confidence: float, method: str) -> tuple[float, float]:
    if method == "clopper-pearson":
        ci = stats.binomtest(int(count), int(n)).proportion_ci(confidence_level=confidence, method="exact")
        return float(ci.low), float(ci.high)
    if method != "wilson":
        raise InputError(f"method = {method!r} is not valid (valid: wilson, clopper-pearson)")
    # tolerance_statistics reads counts from values: count ones above the limit 0.5
    values = np.zeros(int(n))
    values[: int(count)] = 1.0
    e = tolerance_statistics(values, percentiles=(50,), limit=0.5, confidence=confidence)["exceedance"]
    return (0.0 if count == 0 else e["lower"]), e["upper"]  # no exceedance: the lower end is 0, not round-off


def upper_bound(count: int, n: int, confidence: float, method: str = "wilson") -> float:
    """Upper end of binomial_interval: the bound on P(exceed) that must be <= 1 - p.

    Parameters
    ----------
    count : int
        exceedances.
    n : int
        trials (wheels).
    confidence : float
        the confidence of the two-sided interval, in (0, 1).
    method : str
        "wilson" or "clopper-pearson" (``binomial_interval``).

    Returns
    -------
    float
        the upper bound on P(exceed) [1].

    Raises
    ------
    ValueError
        an unknown ``method``.
    """
    return binomial_interval(count, n, confidence, method)[1]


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
        "speed_rpm": item.speeds[s],
        "channel": item.channel,
        "count": count,
        "quantile_ratio": quantile,
    }

"""The binomial interval on P(exceed) from a count of exceeding wheels: what "meets the requirement at
confidence c" means, for the spec's check of its wheel count and for the search's every step."""

from __future__ import annotations

import functools

import numpy as np
from scipy import stats

from .._errors import InputError
from ..study import tolerance_statistics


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

"""The binomial intervals of tolerance_statistics / tolerance_summary come from scipy.stats
(``binomtest(...).proportion_ci(method="wilson")``) and are unchanged from the score formula the
package had written out: the old formula is kept here as the reference, with fixed known values."""

import math

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from mwa_kernels.study import tolerance_statistics, tolerance_summary
from mwa_kernels.tolerance import binomial_interval


def wilson_as_written_before(count: int, n: int, confidence: float) -> tuple[float, float]:
    """The Wilson score interval (Wilson 1927, JASA 22:209) as study/_sensitivity.py wrote it out
    before it took scipy's: centre (p + z^2/2n) / (1 + z^2/n), half-width
    z / (1 + z^2/n) sqrt(p (1 - p) / n + z^2 / 4n^2), clipped to [0, 1]."""
    alpha = 1 - confidence
    p, z2 = count / n, stats.norm.ppf(1 - alpha / 2) ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = math.sqrt(z2) / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def sample(count: int, n: int) -> np.ndarray:
    """n values of which ``count`` lie above the limit 0.5."""
    values = np.zeros(n)
    values[:count] = 1.0
    return values


def test_wilson_of_3_in_10_at_95_percent_is_the_known_interval():
    # the old formula's digits (0.1078 to 0.6032 to four)
    e = tolerance_statistics(sample(3, 10), limit=0.5, confidence=0.95)["exceedance"]
    assert e["count"] == 3 and e["probability"] == 0.3
    assert e["lower"] == pytest.approx(0.10779126740630099, abs=1e-12)
    assert e["upper"] == pytest.approx(0.6032218525388546, abs=1e-12)
    assert (round(e["lower"], 4), round(e["upper"], 4)) == (0.1078, 0.6032)


@pytest.mark.parametrize("n", [1, 2, 3, 10, 37, 400, 20000])
@pytest.mark.parametrize("confidence", [0.5, 0.9, 0.95, 0.99, 0.999])
def test_wilson_interval_is_unchanged(n, confidence):
    for count in sorted({0, 1, n // 7, n // 2, n - 1, n} & set(range(n + 1))):
        e = tolerance_statistics(sample(count, n), percentiles=(50,), limit=0.5, confidence=confidence)["exceedance"]
        low, high = wilson_as_written_before(count, n, confidence)
        assert e["count"] == count and e["probability"] == count / n
        assert abs(e["lower"] - low) <= 1e-12 and abs(e["upper"] - high) <= 1e-12, (count, n, confidence)
        assert 0.0 <= e["lower"] <= e["probability"] <= e["upper"] <= 1.0
        # the tolerance design's Wilson interval is this one (its lower end 0 at no exceedance)
        assert binomial_interval(count, n, confidence) == pytest.approx((low, high), abs=1e-12)


def test_tolerance_summary_carries_the_same_wilson_interval():
    n, count = 250, 9
    amplitude = np.where(np.arange(n) < count, 2.0, 1.0)
    ds = xr.Dataset(
        {
            "peak_amplitude": (("config", "peak", "channel"), amplitude[:, None, None], {"units": "N"}),
            "status": ("config", np.zeros(n, int)),
        },
        coords={"config": np.arange(n), "peak": ["Omega"], "channel": ["bearing_Fy"]},
        attrs={"design": "random"},
    )
    t = tolerance_summary(ds, "Omega", "bearing_Fy", limit=1.5, confidence=0.9)
    low, high = wilson_as_written_before(count, n, 0.9)
    assert float(t["exceed_probability"]) == count / n and t.attrs["exceed_count"] == count
    assert abs(float(t["exceed_low"]) - low) <= 1e-12 and abs(float(t["exceed_high"]) - high) <= 1e-12


def test_the_order_statistic_interval_is_the_binomial_rank_rule():
    """The percentile CI [x_(l), x_(u)]: l the largest rank with F(l - 1) <= alpha/2, u the smallest with
    F(u - 1) >= 1 - alpha/2, F the Binomial(n, q) cdf (Hahn & Meeker 1991, ch. 5), unchanged."""
    x = np.sort(np.random.default_rng(2).normal(size=57))
    st = tolerance_statistics(x, percentiles=(10, 50, 90, 99), confidence=0.9)
    for q, lower, upper, coverage in zip(st["percentiles"] / 100, st["lower"], st["upper"], st["coverage"]):
        F = stats.binom.cdf(np.arange(x.size + 1), x.size, q)
        ranks_low = [r for r in range(1, x.size + 1) if F[r - 1] <= 0.05]
        ranks_high = [r for r in range(1, x.size + 1) if F[r - 1] >= 0.95]
        expected_low = x[ranks_low[-1] - 1] if ranks_low else np.nan
        expected_high = x[ranks_high[0] - 1] if ranks_high else np.nan
        np.testing.assert_equal([lower, upper], [expected_low, expected_high])
        if ranks_low and ranks_high:
            assert coverage == pytest.approx(F[ranks_high[0] - 1] - F[ranks_low[-1] - 1], abs=1e-12)
    assert np.isnan(st["upper"][-1])  # P99 of 57 values: no upper bound (needs tail**n <= alpha/2)

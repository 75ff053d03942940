"""Sensitivity and tolerance post-processing on hand-built study datasets (no simulation)."""

import itertools
import json

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from mwa_kernels.study._sensitivity import (
    rank_correlations,
    sensitivity_map,
    sobol_indices,
    tolerance_statistics,
    tolerance_summary,
)

PEAKS = ["Omega", "IF_2"]
CHANNELS = ["bearing_Fy", "bearing_Mx"]


def study(inputs, amplitude, *, status=None, **attrs):
    """A study Dataset: ``inputs`` name -> values; ``amplitude`` (config, peak, channel)."""
    amplitude = np.asarray(amplitude, dtype=float)
    n = amplitude.shape[0]
    coords = {
        "config": np.arange(n),
        "peak": PEAKS[: amplitude.shape[1]],
        "channel": CHANNELS[: amplitude.shape[2]],
        "channel_unit": ("channel", ["N", "N m"][: amplitude.shape[2]]),
    }
    for name, values in inputs.items():
        coords[name] = ("config", np.asarray(values), {"units": f"u_{name}", "long_name": name})
    status = np.zeros(n, int) if status is None else np.asarray(status)
    return xr.Dataset(
        {
            "peak_amplitude": (("config", "peak", "channel"), amplitude, {"units": "N, N m (see channel_unit)"}),
            "status": ("config", status),
        },
        coords=coords,
        attrs=attrs,
    )


def broadcast(y, n_peaks=2, n_channels=2):
    """Same output in every (peak, channel), scaled by (1 + peak index) * (1 + 10 channel index)."""
    scale = (1 + np.arange(n_peaks))[:, None] * (1 + 10 * np.arange(n_channels))[None, :]
    return np.asarray(y, dtype=float)[:, None, None] * scale


# ---------------------------------------------------------------- sensitivity_map


def f_grid(a, b):
    return a**2 + 10 * b


def grid_study(extra=None, status=None):
    a_vals, b_vals, c_vals = [3.0, 1.0, 2.0], [20.0, 10.0], ([0.0, 1.0] if extra else [0.0])
    combos = np.array(list(itertools.product(a_vals, b_vals, c_vals)))
    combos = combos[np.random.default_rng(0).permutation(len(combos))]  # configs in any order
    a, b, c = combos.T
    inputs = {"a": a, "b": b, "a_derived": 2 * a}  # a derived coordinate must not count as an input
    if extra:
        inputs["c"] = c
    return study(inputs, broadcast(f_grid(a, b) + 100 * c), status=status, design="grid")


def test_map_equals_function_on_sorted_grid():
    ds = grid_study()
    m = sensitivity_map(ds, "a", "b", "IF_2", "bearing_Mx")
    assert m.dims == ("b", "a")
    np.testing.assert_array_equal(m["a"], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(m["b"], [10.0, 20.0])
    A, B = np.meshgrid(m["a"].values, m["b"].values)
    np.testing.assert_allclose(m.values, 2 * 11 * f_grid(A, B))
    assert m.attrs["units"] == "N m" and "IF_2" in m.attrs["long_name"]
    assert m["a"].attrs["units"] == "u_a" and m.attrs["n_excluded"] == 0


def test_map_failed_config_is_nan_and_counted():
    ds = grid_study()
    status = np.zeros(ds.sizes["config"], int)
    status[0] = 4
    ds["status"] = ("config", status)
    m = sensitivity_map(ds, "a", "b", "Omega", "bearing_Fy")
    assert m.attrs["n_excluded"] == 1 and int(m.isnull().sum()) == 1
    assert np.isnan(m.sel(a=ds.a.values[0], b=ds.b.values[0]))
    assert m.attrs["units"] == "N"


def test_map_extra_varied_input_needs_reduce():
    ds = grid_study(extra=True)
    with pytest.raises(ValueError, match=r"\['c'\]"):
        sensitivity_map(ds, "a", "b", "Omega", "bearing_Fy")
    m = sensitivity_map(ds, "a", "b", "Omega", "bearing_Fy", reduce="max")
    A, B = np.meshgrid(m["a"].values, m["b"].values)
    np.testing.assert_allclose(m.values, f_grid(A, B) + 100)
    mean = sensitivity_map(ds, "b", "a", "Omega", "bearing_Fy", reduce="mean")
    assert mean.dims == ("a", "b")
    np.testing.assert_allclose(mean.values, (f_grid(A, B) + 50).T)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"x": "nope"}, r"unknown input 'nope'; valid inputs: \['a', 'b', 'a_derived'\]"),
        ({"peak": "OF_3"}, r"unknown peak 'OF_3'; valid peaks: \['Omega', 'IF_2'\]"),
        ({"channel": "bearing_Fz"}, r"unknown channel 'bearing_Fz'"),
        ({"reduce": "min"}, r"reduce='min'"),
        ({"y": "a"}, r"must be different"),
    ],
)
def test_map_validation(kwargs, match):
    args = {"x": "a", "y": "b", "peak": "Omega", "channel": "bearing_Fy", **kwargs}
    with pytest.raises(ValueError, match=match):
        sensitivity_map(grid_study(), **args)


def test_map_needs_grid_design():
    ds = grid_study()
    del ds.attrs["design"]
    with pytest.raises(ValueError, match=r"attrs\['design'\]=None.*\['grid'\]"):
        sensitivity_map(ds, "a", "b", "Omega", "bearing_Fy")
    ds.attrs["design"] = "random"
    with pytest.raises(ValueError, match=r"attrs\['design'\]='random'.*\['grid'\]"):
        sensitivity_map(ds, "a", "b", "Omega", "bearing_Fy")


# ---------------------------------------------------------------- rank_correlations


def random_study(n=300, n_failed=0, seed=1):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    y = 3 * a + rng.normal(0, 0.1, n)
    status = np.zeros(n, int)
    status[:n_failed] = 4
    amp = broadcast(y)
    amp[:n_failed] = np.nan
    return study(
        {"a": a, "b": b, "fixed": np.full(n, 2.0), "label": np.array(["x"] * n)}, amp, status=status, design="random"
    )


def test_rank_correlation_strong_and_irrelevant_input():
    ds = random_study()
    r = rank_correlations(ds)
    assert list(r["input"].values) == ["a", "b"]  # constant, string and index coords left out
    assert r["rho"].dims == ("input", "peak", "channel")
    ra, rb = r.sel(input="a"), r.sel(input="b")
    assert np.all(ra["rho"] > 0.97) and np.all(ra["rho_low"] > 0.95) and np.all(ra["p_value"] < 1e-50)
    assert np.all(rb["rho_low"] < 0) and np.all(rb["rho_high"] > 0) and np.all(rb["p_value"] > 0.05)
    assert np.all(r["rho_low"] < r["rho"]) and np.all(r["rho"] < r["rho_high"])
    ref = stats.spearmanr(ds["b"].values, ds["peak_amplitude"].values[:, 0, 0])
    np.testing.assert_allclose([rb["rho"][0, 0], rb["p_value"][0, 0]], [ref.statistic, ref.pvalue], rtol=1e-10)
    z = np.arctanh(float(rb["rho"][0, 0]))
    half = 1.959963984540054 * np.sqrt(1.06 / (300 - 3))
    np.testing.assert_allclose([rb["rho_low"][0, 0], rb["rho_high"][0, 0]], np.tanh([z - half, z + half]), rtol=1e-10)
    assert r["input_units"].sel(input="a") == "u_a"


def test_rank_correlation_excludes_failed_and_counts():
    ds = random_study(n_failed=12)
    amp = ds["peak_amplitude"].values.copy()
    amp[20, 1, 0] = np.nan  # one more NaN output in one (peak, channel) only
    ds["peak_amplitude"] = (ds["peak_amplitude"].dims, amp)
    r = rank_correlations(ds, ["b", "a"], peaks="IF_2", channels=["bearing_Fy"])
    assert list(r["input"].values) == ["b", "a"] and r.sizes["peak"] == 1
    assert r["n"].item() == 300 - 13 and r["n_excluded"].item() == 13
    assert np.isfinite(r["rho"]).all()
    assert np.all(rank_correlations(ds)["n_excluded"].values == [[12, 12], [13, 12]])


def test_rank_correlation_validation():
    ds = random_study(n=20)
    with pytest.raises(ValueError, match=r"unknown numeric input 'label'; valid numeric inputs: \["):
        rank_correlations(ds, ["label"])
    with pytest.raises(ValueError, match="unknown peak 'OF_3'"):
        rank_correlations(ds, peaks=["OF_3"])
    with pytest.raises(ValueError, match=r"only 3 usable configurations \(17 excluded\).*>= 4"):
        rank_correlations(random_study(n=20, n_failed=17))
    constant = rank_correlations(ds, ["fixed", "a"])  # a constant input: NaN, no warning
    assert constant["rho"].sel(input="fixed").isnull().all()


# ---------------------------------------------------------------- sobol_indices

ISHIGAMI_S1 = [0.3139, 0.4424, 0.0]
ISHIGAMI_ST = [0.5576, 0.4424, 0.2437]


def sobol_study(n=1024, second_order=False, names=("x1", "x2", "x3")):
    from SALib.sample import sobol as sobol_sample
    from SALib.test_functions import Ishigami

    problem = {"num_vars": 3, "names": list(names), "bounds": [[-np.pi, np.pi]] * 3}
    X = sobol_sample.sample(problem, n, calc_second_order=second_order, seed=7)
    y = Ishigami.evaluate(X)
    amp = np.stack([np.stack([y, 2 * y + 5], -1), np.stack([np.full_like(y, 1.5), y], -1)], 1)
    return study(
        dict(zip(names, X.T)),
        amp,
        design="sobol",
        salib_problem=json.dumps(problem),
        salib_second_order=int(second_order),
    )


@pytest.mark.parametrize("second_order", [False, True])
def test_sobol_ishigami(second_order):
    s = sobol_indices(sobol_study(second_order=second_order))
    assert s["S1"].dims == ("input", "peak", "channel")
    assert list(s["input"].values) == ["x1", "x2", "x3"]
    for p, c in [("Omega", "bearing_Fy"), ("Omega", "bearing_Mx"), ("IF_2", "bearing_Mx")]:
        one = s.sel(peak=p, channel=c)
        np.testing.assert_allclose(one["S1"], ISHIGAMI_S1, atol=0.05)
        np.testing.assert_allclose(one["ST"], ISHIGAMI_ST, atol=0.05)
        assert np.all(np.abs(one["S1"] - ISHIGAMI_S1) < one["S1_conf"])
        assert np.all(np.abs(one["ST"] - ISHIGAMI_ST) < one["ST_conf"])
        assert np.all(one["S1_conf"] < 0.1)
    # a constant output has undefined indices
    assert s.sel(peak="IF_2", channel="bearing_Fy")["S1"].isnull().all()
    assert s["S1"].attrs["units"] == "1"


def test_sobol_seed_makes_conf_reproducible():
    ds = sobol_study(n=256)
    a, b = sobol_indices(ds, peaks="Omega", seed=3), sobol_indices(ds, peaks="Omega", seed=3)
    xr.testing.assert_identical(a, b)
    with pytest.raises(ValueError, match="seed=0"):
        sobol_indices(ds, seed=0)


def test_sobol_refuses_failed_configs_unless_filled():
    ds = sobol_study(n=256)
    status = ds["status"].values.copy()
    status[[3, 40, 41]] = 4
    ds["status"] = ("config", status)
    with pytest.raises(ValueError, match=r"3 of 1280 configurations failed.*[Rr]e-run.*rank_correlations"):
        sobol_indices(ds)
    s = sobol_indices(ds, fill="mean", peaks="Omega", channels="bearing_Fy")
    assert s["n_filled"].item() == 3
    np.testing.assert_allclose(s["S1"].squeeze(), ISHIGAMI_S1, atol=0.1)


def test_sobol_validation():
    ds = sobol_study(n=64)
    with pytest.raises(ValueError, match="not in SALib.sample.sobol.sample order"):
        sobol_indices(ds.isel(config=np.random.default_rng(0).permutation(ds.sizes["config"])))
    with pytest.raises(ValueError, match=r"319 configurations.*multiple of 5"):
        sobol_indices(ds.isel(config=slice(1, None)))
    with pytest.raises(ValueError, match="lack 'salib_second_order'"):
        sobol_indices(ds.drop_attrs(deep=False).assign_attrs(design="sobol", salib_problem=ds.attrs["salib_problem"]))
    with pytest.raises(ValueError, match="lack 'salib_problem'"):
        sobol_indices(ds.drop_attrs(deep=False).assign_attrs(design="sobol"))
    with pytest.raises(ValueError, match=r"attrs\['design'\]='grid'.*\['sobol', 'morris'\]"):
        sobol_indices(ds.assign_attrs(design="grid"))
    with pytest.raises(ValueError, match="unknown salib_problem input 'x3'"):
        sobol_indices(ds.drop_vars("x3"))
    with pytest.raises(ValueError, match="unknown channel 'bearing_Fz'"):
        sobol_indices(ds, channels=["bearing_Fz"])


def test_morris_ranks_linear_coefficients():
    from SALib.sample import morris as morris_sample

    coef = np.array([1.0, 5.0, 0.0, 2.5])
    problem = {"num_vars": 4, "names": ["p", "q", "r", "s"], "bounds": [[0.0, 1.0]] * 4}
    X = morris_sample.sample(problem, 20, num_levels=4, seed=2)
    ds = study(
        dict(zip(problem["names"], X.T)),
        broadcast(X @ coef),
        design="morris",
        salib_problem=json.dumps(problem),
        morris_levels=4,
    )
    m = sobol_indices(ds)
    one = m.sel(peak="Omega", channel="bearing_Fy")
    np.testing.assert_allclose(one["mu_star"], coef, atol=1e-9)  # linear: every effect = coefficient
    np.testing.assert_allclose(one["sigma"], 0.0, atol=1e-9)
    assert list(np.argsort(-one["mu_star"].values)) == [1, 3, 0, 2]
    assert list(m["channel_unit"].values) == ["N", "N m"]
    with pytest.raises(ValueError, match="lack 'morris_levels'"):
        sobol_indices(ds.drop_attrs(deep=False).assign_attrs(design="morris", salib_problem=ds.attrs["salib_problem"]))


# ---------------------------------------------------------------- tolerance statistics


def test_tolerance_large_normal_sample():
    mu, sd, n = 1.0, 0.2, 20000
    x = np.random.default_rng(5).normal(mu, sd, n)
    st = tolerance_statistics(np.r_[x, np.nan], limit=1.4)
    assert st["n"] == n and st["n_excluded"] == 1 and st["notes"] == []
    true = stats.norm.ppf(st["percentiles"] / 100, mu, sd)
    np.testing.assert_allclose(st["value"], true, atol=0.01)
    assert np.all(st["lower"] <= true) and np.all(true <= st["upper"])
    assert np.all(st["upper"] - st["lower"] < 0.03) and np.all(st["coverage"] >= 0.95)
    e = st["exceedance"]
    p_true = stats.norm.sf(1.4, mu, sd)
    assert e["lower"] < p_true < e["upper"] and e["count"] == int((x > 1.4).sum())


def test_tolerance_interval_coverage():
    """Order-statistic intervals are distribution-free: coverage >= nominal for any continuous law."""
    rng = np.random.default_rng(11)
    hits = np.zeros(2)
    for _ in range(400):
        st = tolerance_statistics(rng.exponential(1.0, 60), percentiles=(50, 90))
        true = stats.expon.ppf([0.5, 0.9])
        hits += (st["lower"] <= true) & (true <= st["upper"])
    assert np.all(hits / 400 > 0.93)


def test_tolerance_tiny_sample_is_open_ended():
    x = np.random.default_rng(3).normal(0, 1, 20)
    st = tolerance_statistics(x, limit=10.0)
    p50, p99 = 0, 3
    assert st["lower"][p50] < 0 < st["upper"][p50] and st["upper"][p50] - st["lower"][p50] > 0.5
    assert np.isnan(st["upper"][p99]) and np.isfinite(st["lower"][p99]) and np.isnan(st["coverage"][p99])
    assert any("P99" in s and "upper" in s and "n >= 368" in s for s in st["notes"])
    e = st["exceedance"]
    assert e["count"] == 0 and e["probability"] == 0 and e["lower"] == 0 and 0.1 < e["upper"] < 0.2
    assert any("not zero" in s for s in st["notes"])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"percentiles": (50, 100)}, "strictly between 0 and 100"),
        ({"confidence": 1.5}, "confidence=1.5"),
        ({"limit": np.nan}, "limit=nan"),
    ],
)
def test_tolerance_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tolerance_statistics(np.arange(10.0), **kwargs)
    with pytest.raises(ValueError, match="no finite values"):
        tolerance_statistics([np.nan, np.inf])


def test_tolerance_summary_dataset():
    ds = random_study(n=400, n_failed=7)
    t = tolerance_summary(ds, "IF_2", "bearing_Mx", limit=50.0, percentiles=(50, 95))
    y = ds["peak_amplitude"].sel(peak="IF_2", channel="bearing_Mx").values[7:]
    np.testing.assert_allclose(t["value"], np.percentile(y, [50, 95]))
    assert t.attrs["n"] == 393 and t.attrs["n_excluded"] == 7
    assert t["value"].attrs["units"] == "N m" and t["percentile"].attrs["units"] == "%"
    assert float(t["exceed_probability"]) == np.mean(y > 50.0)
    assert t["exceed_low"] < t["exceed_probability"] < t["exceed_high"]
    with pytest.raises(ValueError, match=r"attrs\['design'\]='sobol'.*\['random'\]"):
        tolerance_summary(ds.assign_attrs(design="sobol"), "IF_2", "bearing_Mx")
    with pytest.raises(ValueError, match="unknown peak 'OF_1'"):
        tolerance_summary(ds, "OF_1", "bearing_Mx")

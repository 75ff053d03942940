"""Post-processing of study results: sensitivity maps, rank correlations, Sobol/Morris indices and
distribution-free Monte Carlo tolerance statistics.

A study result is an ``xarray.Dataset`` along ``config``: inputs are 1-D coordinates on ``config``,
``peak_amplitude`` is (config, peak, channel), ``status`` is (config) with 0 = ok, and ``attrs``
carry ``design`` (grid | random | sobol | morris) plus the SALib metadata for sobol/morris designs.
A configuration is excluded when its status is non-zero or its output is not finite.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import xarray as xr
from scipy import stats

from .._errors import InputError
from .._status import Status

__all__ = [
    "input_names",
    "one_at_a_time",
    "sensitivity_map",
    "rank_correlations",
    "sobol_indices",
    "tolerance_statistics",
    "tolerance_summary",
]

_OUT = "peak_amplitude"
_MIN_CORR = 4  # the Fisher-z variance 1.06/(n-3) needs n > 3
_MIN_BASE = 4  # fewer SALib base samples / trajectories make the bootstrap CIs meaningless


def _names(kind, given, valid):
    """Validate a selection (None = all valid names); returns a list of names."""
    valid = [str(v) for v in valid]
    if given is None:
        return valid
    given = [given] if isinstance(given, str) else list(given)
    for g in given or [None]:
        if g not in valid:
            raise InputError(f"unknown {kind} {g!r}; valid {kind}s: {valid}")
    return given


def _check_study(ds, designs=None, **levels):
    """Common validation: a study Dataset, confidence levels in (0, 1), the design if required."""
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"expected an xarray.Dataset, got {type(ds).__name__}")
    for var, dims in ((_OUT, {"config", "peak", "channel"}), ("status", {"config"})):
        if var not in ds.data_vars or set(ds[var].dims) != dims:
            raise InputError(
                f"a study needs variable {var!r} with dims {sorted(dims)}; data "
                f"variables: { {k: ds[k].dims for k in ds.data_vars} }"
            )
    if ds.sizes["config"] < 1:
        raise InputError("the study has no configurations (config dimension of size 0)")
    for name, level in levels.items():
        _check_level(name, level)
    if designs is None:
        return None
    design = ds.attrs.get("design")
    if design not in designs:
        raise InputError(f"attrs['design']={design!r} is not valid here; valid designs: {list(designs)}")
    return design


def _check_level(name, value):
    if not 0 < value < 1:
        raise InputError(f"{name}={value!r}; must lie strictly between 0 and 1")


def input_names(ds, numeric: bool = False) -> list[str]:
    """The inputs of a study result: every 1-D coordinate along config except the config index itself.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.
    numeric : bool
        only the numeric ones.

    Returns
    -------
    list of str
        the coordinate names, in the dataset's order.
    """
    out = [str(k) for k, c in ds.coords.items() if c.dims == ("config",) and k != "config"]
    return [k for k in out if ds[k].dtype.kind in "iuf"] if numeric else out


def _output(ds, peak, channel):
    """Values of one peak amplitude and the mask of excluded configs (failed or non-finite)."""
    _names("peak", peak, ds["peak"].values)
    _names("channel", channel, ds["channel"].values)
    v = ds[_OUT].sel(peak=peak, channel=channel).values.astype(float)
    return v, (ds["status"].values != Status.CONVERGED) | ~np.isfinite(v)


def _units(ds, channel):
    # Forces (N) and moments (N m) share one variable: the per-channel coordinate wins over attrs.
    if "channel_unit" in ds.coords and ds["channel_unit"].dims == ("channel",):
        return str(ds["channel_unit"].sel(channel=channel).values)
    return str(ds[_OUT].attrs.get("units", ""))


def _spread_in_cells(values, cell, size):
    codes = np.unique(values, return_inverse=True)[1]
    lo, hi = np.full(size, codes.size), np.full(size, -1)
    np.minimum.at(lo, cell, codes)
    np.maximum.at(hi, cell, codes)
    return bool(np.any(hi > lo))


def _follows(by_values, values) -> bool:
    """True when ``values`` is a function of ``by_values`` (one value for each value of by): a
    coordinate derived from the input, e.g. static_imbalance = m_fw e of a static_eccentricity sweep."""
    seen = {}
    for b, v in zip(by_values.tolist(), values.tolist()):
        if seen.setdefault(str(b), str(v)) != str(v):
            return False
    return True


def one_at_a_time(ds, by: str, *, name: str = "by"):
    """The configurations of a study result where every other varied input keeps its value at config 0
    (the base of a one-at-a-time comparison), so that each value of ``by`` picks one configuration: what
    an effect figure or a waterfall over ``by`` compares. Coordinates that follow ``by`` (derived from it)
    are not other inputs: they change with it.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result (inputs as 1-D coordinates along ``config``).
    by : str
        the input compared.
    name : str
        what the caller calls ``by`` in the message of a bad one (the command line's ``--by``).

    Returns
    -------
    xarray.Dataset
        ``ds`` at those configurations.

    Raises
    ------
    ValueError
        ``by`` that is not an input of ``ds``.
    """
    if by not in ds.coords or ds[by].dims != ("config",):
        raise InputError(f"{name} = {by!r} is not an input of this dataset (inputs: {', '.join(input_names(ds))})")
    by_values = ds[by].values
    keep = np.ones(ds.sizes["config"], bool)
    for key, coord in ds.coords.items():
        if key in (by, "config") or coord.dims != ("config",):
            continue
        values = coord.values
        if len(set(values.tolist())) > 1 and not _follows(by_values, values):
            keep &= values == values[0]
    return ds.isel(config=np.nonzero(keep)[0])


def sensitivity_map(ds, x: str, y: str, peak: str, channel: str, *, reduce: str | None = None):
    """Peak amplitude over two swept inputs of a grid design, as a DataArray with dims (y, x).

    Coordinates are the sorted unique input values; failed configs and absent pairs are NaN. Inputs
    varying within an (x, y) cell are an error unless ``reduce`` ("mean" or "max" over the usable
    configs of the cell) is given.

    Parameters
    ----------
    ds : xarray.Dataset
        a grid-design study result.
    x : str
        input along x.
    y : str
        input along y.
    peak : str
        the line.
    channel : str
        the channel.
    reduce : str, optional
        'mean' or 'max' over the configurations of a cell.

    Returns
    -------
    xarray.DataArray
        the peak amplitude over (y, x).

    Raises
    ------
    ValueError
        not a grid design, unknown names, or repeated cells without ``reduce``.
    """
    _check_study(ds, ("grid",))
    inputs = input_names(ds)
    _names("input", [x, y], inputs)
    if x == y:
        raise InputError(f"x and y must be different inputs; both are {x!r}")
    if reduce not in (None, "mean", "max"):
        raise InputError(f"reduce={reduce!r}; valid: None, 'mean', 'max'")
    v, bad = _output(ds, peak, channel)
    xs, ix = np.unique(ds[x].values, return_inverse=True)
    ys, iy = np.unique(ds[y].values, return_inverse=True)
    cell, size, g = iy * xs.size + ix, ys.size * xs.size, ~bad
    if reduce is None and np.bincount(cell).max() > 1:
        # Name the inputs that vary within an (x, y) cell; derived coordinates (e.g. speed_rpm
        # from an input 'speed') are constant there and need no reduction.
        others = [k for k in inputs if k not in (x, y) and _spread_in_cells(ds[k].values, cell, size)]
        raise InputError(
            f"(x={x!r}, y={y!r}) pairs repeat (up to {np.bincount(cell).max()} times); "
            f"other varied inputs: {others}; select a slice or pass reduce='mean'/'max'"
        )
    n = np.bincount(cell[g], minlength=size)
    if reduce == "mean":
        grid = np.bincount(cell[g], v[g], size) / np.maximum(n, 1)
    else:  # max; a single config per cell without reduce
        grid = np.full(size, -np.inf)
        np.maximum.at(grid, cell[g], v[g])
    grid = np.where(n > 0, grid, np.nan).reshape(ys.size, xs.size)
    return xr.DataArray(
        grid,
        dims=(y, x),
        name=_OUT,
        coords={y: (y, ys, dict(ds[y].attrs)), x: (x, xs, dict(ds[x].attrs))},
        attrs={
            "units": _units(ds, channel),
            "long_name": f"{peak} peak amplitude, {channel}",
            "peak": peak,
            "channel": channel,
            "reduce": str(reduce),
            "n_excluded": int(bad.sum()),
            "n_empty_cells": int(np.isnan(grid).sum()),
        },
    )


def rank_correlations(
    ds, inputs: list[str] | None = None, *, peaks=None, channels=None, confidence: float = 0.95
) -> xr.Dataset:
    """Spearman rank correlation of each peak amplitude with each input (dims input, peak, channel).

    ``rho_low``/``rho_high``: Fisher-z interval with the Spearman variance 1.06/(n-3) (Fieller,
    Hartley & Pearson 1957, Biometrika 44:470); ``p_value``: two-sided, t approximation with n-2
    dof (as scipy.stats.spearmanr). Ties get average ranks; constant input/output gives NaN.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.
    inputs : list of str, optional
        the inputs (default all).
    peaks : list of str, optional
        the lines (default all).
    channels : list of str, optional
        the channels (default all).
    confidence : float
        level of the intervals, in (0, 1).

    Returns
    -------
    xarray.Dataset
        ``rho``, ``rho_low``, ``rho_high``, ``p_value`` and ``n`` over (input, peak, channel).

    Raises
    ------
    ValueError
        unknown names, a bad confidence or too few usable configurations.
    """
    _check_study(ds, confidence=confidence)
    numeric = input_names(ds, numeric=True)
    if inputs is None:
        inputs = [k for k in numeric if np.unique(ds[k].values).size > 1]
        if not inputs:
            raise InputError(f"no numeric input coordinate varies along config; inputs: {input_names(ds)}")
    else:
        inputs = _names("numeric input", inputs, numeric)
    peaks = _names("peak", peaks, ds["peak"].values)
    channels = _names("channel", channels, ds["channel"].values)
    X = np.column_stack([ds[k].values.astype(float) for k in inputs])
    rho = np.full((len(inputs), len(peaks), len(channels)), np.nan)
    n_used = np.zeros(rho.shape[1:], int)
    n_excl = np.zeros(rho.shape[1:], int)
    for (a, pk), (b, ch) in itertools.product(enumerate(peaks), enumerate(channels)):
        v, bad = _output(ds, pk, ch)
        g = ~bad
        n_used[a, b], n_excl[a, b] = g.sum(), bad.sum()
        if g.sum() < _MIN_CORR:
            raise InputError(
                f"peak {pk!r}, channel {ch!r}: only {g.sum()} usable configurations "
                f"({bad.sum()} excluded); rank correlations need >= {_MIN_CORR}"
            )
        rx, ry = stats.rankdata(X[g], axis=0), stats.rankdata(v[g])
        rx, ry = rx - rx.mean(0), ry - ry.mean()
        den = np.sqrt((rx**2).sum(0) * (ry**2).sum())
        # Constant input or output among the usable configs: undefined -> NaN, not a warning.
        rho[:, a, b] = np.divide(rx.T @ ry, den, out=np.full(len(inputs), np.nan), where=den > 1e-9)
    rc = np.clip(rho, -1 + 1e-15, 1 - 1e-15)  # z and t are infinite at |rho| = 1
    n = n_used[None].astype(float)
    half = stats.norm.ppf(0.5 + confidence / 2) * np.sqrt(1.06 / (n - 3))
    z = np.arctanh(rc)
    p = 2 * stats.t.sf(np.abs(rc * np.sqrt((n - 2) / (1 - rc**2))), n - 2)
    dims, ci = ("input", "peak", "channel"), f"{confidence:.0%} CI"
    data = {
        "rho": (rho, "Spearman rank correlation"),
        "rho_low": (np.tanh(z - half), f"{ci} low"),
        "rho_high": (np.tanh(z + half), f"{ci} high"),
        "p_value": (p, "two-sided p of rho = 0"),
    }
    return xr.Dataset(
        {
            **{k: (dims, a, {"units": "1", "long_name": t}) for k, (a, t) in data.items()},
            "n": (dims[1:], n_used, {"long_name": "configurations used"}),
            "n_excluded": (dims[1:], n_excl, {"long_name": "configurations excluded (failed / NaN)"}),
        },
        coords={
            "input": inputs,
            "peak": peaks,
            "channel": channels,
            "input_units": ("input", [str(ds[k].attrs.get("units", "")) for k in inputs]),
        },
        attrs={"confidence": confidence, "method": "Spearman; Fisher z, var 1.06/(n-3)"},
    )


def _problem(ds):
    raw = ds.attrs.get("salib_problem")
    if raw is None:
        raise InputError(
            f"dataset attrs lack 'salib_problem' (JSON SALib problem), needed for design={ds.attrs['design']!r}"
        )
    try:
        prob = json.loads(raw) if isinstance(raw, str) else dict(raw)
    except (TypeError, ValueError) as err:
        raise InputError(f"attrs['salib_problem'] is not a JSON problem dict: {err}") from None
    names, bounds = prob.get("names"), prob.get("bounds")
    if (
        not isinstance(names, list)
        or not names
        or not isinstance(bounds, list)
        or len(bounds) != len(names)
        or prob.get("num_vars", len(names)) != len(names)
    ):
        raise InputError(f"salib_problem={prob!r} needs consistent 'num_vars', 'names', 'bounds'")
    # SALib's morris.sample writes groups = names into the problem it is given: that is ungrouped.
    if prob.get("groups") is not None and list(prob["groups"]) != names:
        raise InputError(f"salib_problem groups={prob['groups']!r}; grouped designs are not supported")
    _names("salib_problem input", names, input_names(ds, numeric=True))
    return {"num_vars": len(names), "names": names, "bounds": [[float(b) for b in bd] for bd in bounds]}


def _attr_int(ds, key, lowest):
    if key not in ds.attrs:
        raise InputError(f"dataset attrs lack {key!r}, needed for design={ds.attrs['design']!r}")
    val = ds.attrs[key]
    if not float(val).is_integer() or int(val) < lowest:
        raise InputError(f"attrs[{key!r}]={val!r}; must be an integer >= {lowest}")
    return int(val)


def _check_order(X, design, D, block):
    """Configs must still be in SALib's sample order (a sorted or filtered dataset silently gives
    wrong indices): within a Saltelli block row AB_j is row A with input j taken from row B (BA_j
    the converse); within a Morris trajectory consecutive rows differ in at most one input."""
    tol = 1e-9 * (np.abs(X).max(0) + 1e-300)
    R = X.reshape(-1, block, D)
    if design == "sobol":
        A, B, col = R[:, 0], R[:, -1], np.arange(D)
        swaps = [(1 + j, A, B, j) for j in col] + [(1 + D + j, B, A, j) for j in col if block > D + 2]
        if any(np.any(np.abs(np.where(col == j, donor, base) - R[:, row]) > tol) for row, base, donor, j in swaps):
            raise InputError(
                "configs are not in SALib.sample.sobol.sample order; was the dataset sorted, filtered or concatenated?"
            )
    elif np.any((np.abs(np.diff(R, axis=1)) > tol).sum(-1) > 1):
        raise InputError(
            "configs are not in SALib.sample.morris.sample order (a trajectory step "
            "changes more than one input); was the dataset sorted or filtered?"
        )


def sobol_indices(
    ds,
    *,
    peaks=None,
    channels=None,
    fill: str | None = None,
    seed: int = 20240611,
    num_resamples: int = 100,
    conf_level: float = 0.95,
) -> xr.Dataset:
    """Global sensitivity indices per (peak, channel), dims (input, peak, channel).

    design "sobol": SALib.analyze.sobol -> S1, S1_conf, ST, ST_conf (``*_conf`` = half-width of the
    bootstrap CI at ``conf_level``). design "morris": SALib.analyze.morris with X from the input
    coordinates -> mu, mu_star, mu_star_conf, sigma (output units per full input range).
    Failed configs cannot be dropped from these designs, so they are an error unless
    ``fill="mean"``: then they take the mean of the usable outputs, which shrinks the output
    variance and biases every index (toward no effect for the inputs that caused failures).
    ``seed`` (positive: SALib's sobol.analyze ignores 0) makes the bootstrap reproducible.

    Parameters
    ----------
    ds : xarray.Dataset
        a sobol or morris study result, in SALib's order.
    peaks : list of str, optional
        the lines (default all).
    channels : list of str, optional
        the channels (default all).
    fill : str, optional
        'mean': fill failed configurations (biased indices).
    seed : int
        seed of the bootstrap, > 0.
    num_resamples : int
        bootstrap resamples.
    conf_level : float
        level of the confidence intervals.

    Returns
    -------
    xarray.Dataset
        the indices over (input, peak, channel) (above).

    Raises
    ------
    ValueError
        not a sobol or morris design, a size or order SALib's analysis cannot use, failed
        configurations without ``fill``.
    """
    from SALib.analyze import morris as salib_morris  # pulls in pandas: load lazily
    from SALib.analyze import sobol as salib_sobol

    design = _check_study(ds, ("sobol", "morris"), conf_level=conf_level)
    if fill not in (None, "mean"):
        raise InputError(f"fill={fill!r}; valid: None, 'mean'")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 1:
        raise InputError(f"seed={seed!r}; must be a positive integer")
    problem = _problem(ds)
    D = problem["num_vars"]
    X = np.column_stack([ds[k].values.astype(np.float64) for k in problem["names"]])
    if design == "sobol":
        second = bool(_attr_int(ds, "salib_second_order", 0))
        block = 2 * D + 2 if second else D + 2
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        levels = _attr_int(ds, "morris_levels", 2)
        block, keys = D + 1, ("mu", "mu_star", "mu_star_conf", "sigma")
    if X.shape[0] % block or X.shape[0] // block < _MIN_BASE:
        raise InputError(
            f"{X.shape[0]} configurations; a {design} design with {D} inputs needs a "
            f"multiple of {block}, at least {_MIN_BASE * block}"
        )
    _check_order(X, design, D, block)
    peaks = _names("peak", peaks, ds["peak"].values)
    channels = _names("channel", channels, ds["channel"].values)
    res = {k: np.full((D, len(peaks), len(channels)), np.nan) for k in keys}
    n_fill = np.zeros((len(peaks), len(channels)), int)
    for (a, pk), (b, ch) in itertools.product(enumerate(peaks), enumerate(channels)):
        v, bad = _output(ds, pk, ch)
        if bad.any():
            if fill is None or bad.all():
                raise InputError(
                    f"peak {pk!r}, channel {ch!r}: {bad.sum()} of {bad.size} configurations "
                    f"failed; a {design} design cannot drop runs. Re-run the failed configs, use "
                    "rank_correlations(), or pass fill='mean' (biased indices)"
                )
            v = np.where(bad, v[~bad].mean(), v)
            n_fill[a, b] = bad.sum()
        if design == "sobol":
            # S1/ST normalise by the variance of the A and B rows; when it vanishes SALib warns
            # and returns 0, but the indices are undefined -> NaN.
            if np.ptp(v.reshape(-1, block)[:, [0, -1]]) <= 1e-9 * v.std():
                continue
            S = salib_sobol.analyze(
                dict(problem),
                v,
                calc_second_order=second,
                seed=int(seed),
                num_resamples=num_resamples,
                conf_level=conf_level,
            )
        else:
            S = salib_morris.analyze(
                dict(problem),
                X,
                v,
                num_levels=levels,
                seed=int(seed),
                num_resamples=num_resamples,
                conf_level=conf_level,
            )
        for k in keys:
            res[k][:, a, b] = np.asarray(S[k], dtype=float)
    units = {"units": "1" if design == "sobol" else str(ds[_OUT].attrs.get("units", ""))}
    coords = {"input": problem["names"], "peak": peaks, "channel": channels}
    if design == "morris" and "channel_unit" in ds.coords:  # mu, sigma carry the output's units
        # N or N m by channel: no one valid unit, a pointer to channel_unit instead (io/_cf.py)
        coords["channel_unit"] = ("channel", [_units(ds, c) for c in channels])
        units = {"units_by_channel": "channel_unit"}
    dims = ("input", "peak", "channel")
    data = {k: (dims, res[k], {**units, "long_name": f"{design} {k}"}) for k in keys}
    data["n_filled"] = (dims[1:], n_fill, {"long_name": f"failed configs filled by fill={fill!r}"})
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "design": design,
            "seed": int(seed),
            "conf_level": conf_level,
            "num_resamples": num_resamples,
            "n_base": X.shape[0] // block,
            "fill": str(fill),
        },
    )


def tolerance_statistics(values, *, percentiles=(50, 90, 95, 99), limit=None, confidence: float = 0.95) -> dict:
    """Percentiles of a Monte Carlo sample with distribution-free CIs, and P(value > limit).

    Point estimates: ``np.quantile`` (linear). CI of the q-quantile: order statistics
    [x_(l), x_(u)], whose coverage is F(u-1) - F(l-1) with F the Binomial(n, q) cdf (Hahn & Meeker,
    Statistical Intervals, Wiley 1991, ch. 5); l is the largest rank with F(l-1) <= alpha/2, u the
    smallest with F(u-1) >= 1 - alpha/2. If no such rank exists in 1..n the bound is NaN and a note
    says the n needed. P(exceed): Wilson score interval (Wilson 1927, JASA 22:209;
    ``scipy.stats.binomtest(count, n).proportion_ci(method="wilson")``).
    Returns a dict: n, n_excluded (non-finite), confidence, percentiles, value, lower, upper,
    coverage (achieved, NaN if open), exceedance (None or dict) and notes (list of str).

    Parameters
    ----------
    values : array_like
        a Monte Carlo sample (non-finite values are excluded).
    percentiles : sequence of float
        in (0, 100).
    limit : float, optional
        the limit whose exceedance probability is wanted.
    confidence : float
        level of the intervals.

    Returns
    -------
    dict
        the statistics (above).

    Raises
    ------
    ValueError
        no finite value, percentiles out of (0, 100), a bad confidence or limit.
    """
    v = np.asarray(values, dtype=float).ravel()
    x = np.sort(v[np.isfinite(v)])
    n = x.size
    if n < 1:
        raise InputError(f"no finite values among the {v.size} given")
    _check_level("confidence", confidence)
    pct = np.atleast_1d(np.asarray(percentiles, dtype=float))
    if pct.ndim != 1 or np.any((pct <= 0) | (pct >= 100)):
        raise InputError(f"percentiles={percentiles!r}; each must lie strictly between 0 and 100")
    alpha, k = 1 - confidence, np.arange(n + 1)
    lower, upper, cover = (np.full(pct.size, np.nan) for _ in range(3))
    notes = []
    for i, q in enumerate(pct / 100):
        # The ranks straight from scipy's cdf, not binom.ppf: the lower rank is the largest with
        # F <= alpha/2, which ppf (the smallest with F >= alpha/2) misses where F equals alpha/2
        F = stats.binom.cdf(k, n, q)  # F[j] = P(at most j observations below the true quantile)
        lo, hi = np.flatnonzero(F <= alpha / 2), np.flatnonzero(F[:n] >= 1 - alpha / 2)
        for side, ranks, out, rank, tail in (("lower", lo, lower, -1, 1 - q), ("upper", hi, upper, 0, q)):
            if ranks.size:
                out[i] = x[ranks[rank]]  # 0-based index = 1-based rank - 1
            else:  # exists only once tail**n <= alpha/2
                notes.append(
                    f"P{pct[i]:g}: no distribution-free {side} {confidence:.0%} bound with "
                    f"n={n} (needs n >= {math.ceil(math.log(alpha / 2) / math.log(tail))})"
                )
        if lo.size and hi.size:
            cover[i] = F[hi[0]] - F[lo[-1]]
    exceed = None
    if limit is not None:
        if not np.isfinite(limit):
            raise InputError(f"limit={limit!r}; must be a finite number")
        cnt = int((x > limit).sum())
        # Wilson score interval without continuity correction (Wilson 1927; Newcombe 1998, Stat. Med.
        # 17:857, method 3), two-sided at ``confidence``, the bound on P(exceed) of docs/model.md
        # section 15; scipy's puts the end at a count of 0 or n exactly at 0 or 1, where the score
        # formula reaches them only to round-off
        wilson = stats.binomtest(cnt, n).proportion_ci(confidence_level=confidence, method="wilson")
        exceed = {
            "limit": float(limit),
            "count": cnt,
            "probability": cnt / n,
            "lower": float(wilson.low),
            "upper": float(wilson.high),
        }
        if cnt == 0:
            notes.append(
                f"no value exceeds {limit:g}: P(exceed) is below {exceed['upper']:.3g} at "
                f"{confidence:.0%} confidence, not zero"
            )
    return {
        "n": n,
        "n_excluded": int(v.size - n),
        "confidence": confidence,
        "percentiles": pct,
        "value": np.quantile(x, pct / 100),
        "lower": lower,
        "upper": upper,
        "coverage": cover,
        "exceedance": exceed,
        "notes": notes,
    }


def tolerance_summary(
    ds, peak: str, channel: str, *, limit=None, percentiles=(50, 90, 95, 99), confidence: float = 0.95
) -> xr.Dataset:
    """tolerance_statistics of one peak amplitude over a random (Monte Carlo) design, as a Dataset
    with dim ``percentile`` (value, lower, upper, coverage) and, with ``limit``, scalar
    exceed_probability / exceed_low / exceed_high; attrs n, n_excluded, notes.

    Parameters
    ----------
    ds : xarray.Dataset
        a random-design (Monte Carlo) study result.
    peak : str
        the line.
    channel : str
        the channel.
    limit : float, optional
        an amplitude limit [the channel's unit].
    percentiles : sequence of float
        in (0, 100).
    confidence : float
        level of the intervals.

    Returns
    -------
    xarray.Dataset
        value, lower, upper, coverage over ``percentile``; exceed_* with a limit.

    Raises
    ------
    ValueError
        not a random design, unknown names, or every configuration failed.
    """
    # Percentiles of a grid/Sobol/Morris design are not draws from the input distribution.
    _check_study(ds, ("random",), confidence=confidence)
    v, bad = _output(ds, peak, channel)
    if bad.all():
        raise InputError(f"peak {peak!r}, channel {channel!r}: all {bad.size} configurations failed")
    st = tolerance_statistics(v[~bad], percentiles=percentiles, limit=limit, confidence=confidence)
    units, pc, lbl = _units(ds, channel), ("percentile",), f"{peak} peak amplitude, {channel}"
    ci = f"{confidence:.0%} CI"
    labels = {
        "value": (units, f"{lbl}, sample percentile"),
        "lower": (units, f"{ci} lower bound"),
        "upper": (units, f"{ci} upper bound"),
        "coverage": ("1", "achieved CI coverage"),
    }
    out = xr.Dataset(
        {k: (pc, st[k], {"units": u, "long_name": t}) for k, (u, t) in labels.items()},
        coords={"percentile": ("percentile", st["percentiles"], {"units": "%"})},
        attrs={
            "peak": peak,
            "channel": channel,
            "n": st["n"],
            "n_excluded": int(bad.sum()),
            "confidence": confidence,
            "notes": "; ".join(st["notes"]) or "none",
            "method": "order-statistic CI (Hahn & Meeker 1991); Wilson score for P(exceed)",
        },
    )
    if st["exceedance"] is not None:
        e = st["exceedance"]
        for k, key, t in (
            ("probability", "probability", f"P({lbl} > limit)"),
            ("low", "lower", f"Wilson {ci} lower bound"),
            ("high", "upper", f"Wilson {ci} upper bound"),
        ):
            out[f"exceed_{k}"] = ((), e[key], {"units": "1", "long_name": t})
        out.attrs.update(limit=e["limit"], exceed_count=e["count"], limit_units=units)
    return out

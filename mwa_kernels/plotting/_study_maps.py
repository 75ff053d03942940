"""Study figures over many configurations at once: heat maps of a peak over two inputs and Monte Carlo
distributions with percentile marks. matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ._study_common import _TINY, _axes_or_new, _axis_label, _display_unit, _finish, _fmt, _log_range, _number, _units

# ----------------------------------------------------------------------------- 2-D map


def plot_map(amplitude_map, *, ax=None, path=None, title=None):
    """Heat map of a 2-D DataArray (dims (y, x), numeric coordinates, e.g. inner waviness amplitude
    against order) on a log colour scale; one cell per grid point, axes labelled from the coordinates'
    long_name and units, the colour bar from the array's; values written in the cells when the grid
    is at most 12 x 12. NaN cells are left blank. ``ax`` draws on given axes.

    Parameters
    ----------
    amplitude_map : xarray.DataArray
        2-D (y, x), e.g. mk.study.sensitivity_map.
    ax : matplotlib.axes.Axes, optional
        the axes to draw on.
    path : str, optional
        save the figure there.
    title : str, optional
        the title.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        an array that is not 2-D with numeric coordinates.
    """
    import xarray as xr

    if not isinstance(amplitude_map, xr.DataArray):
        raise InputError(f"plot_map takes an xarray.DataArray, got {type(amplitude_map).__name__}")
    if amplitude_map.ndim != 2:
        raise InputError(f"plot_map needs a 2-D DataArray (dims (y, x)), got dims {amplitude_map.dims}")
    dim_y, dim_x = amplitude_map.dims
    for d in (dim_y, dim_x):
        if d in amplitude_map.coords and not np.issubdtype(amplitude_map[d].dtype, np.number):
            raise InputError(f"coordinate {d!r} is not numeric (dtype {amplitude_map[d].dtype})")
    z = np.asarray(amplitude_map.values, float)
    if not (np.isfinite(z) & (z > 0)).any():
        raise InputError("the map has no positive finite value to show on a log scale")
    low, high = _log_range(z, decades=12.0)
    zc = np.where(np.isfinite(z), np.clip(z, low, None), np.nan)

    def coord(d):
        if d in amplitude_map.coords:
            return amplitude_map[d], np.asarray(amplitude_map[d].values)
        return None, np.arange(amplitude_map.sizes[d])

    cy, vy = coord(dim_y)
    cx, vx = coord(dim_x)
    ny, nx = z.shape

    from matplotlib.colors import LogNorm

    fig, ax = _axes_or_new(ax, (max(5.0, min(9.0, 2.5 + 0.6 * nx)), max(4.0, min(7.5, 1.8 + 0.45 * ny))))
    norm = LogNorm(vmin=low, vmax=high) if high > low else LogNorm(vmin=low / 2, vmax=high * 2)
    mesh = ax.pcolormesh(
        np.arange(nx + 1) - 0.5,
        np.arange(ny + 1) - 0.5,
        np.ma.masked_invalid(zc),
        norm=norm,
        cmap="viridis",
        shading="flat",
    )
    cbar = fig.colorbar(mesh, ax=ax, pad=0.02)
    cbar.set_label(_axis_label(amplitude_map, amplitude_map.name or "value"))

    def ticks(n):
        step = max(1, int(np.ceil(n / 12)))
        return np.arange(0, n, step)

    def labelled(c, d, values, positions):
        """(tick labels, axis label) of one axis: readable numbers in a readable unit (0.1 um, not 1e-07 m)."""
        if c is None:
            return [_fmt(v) for v in values[positions]], d
        factor, unit = _display_unit(_units(c), values)
        return [_number(v * factor) for v in values[positions]], _axis_label(c, d, unit=unit)

    tx, ty = ticks(nx), ticks(ny)
    (x_ticks, x_label), (y_ticks, y_label) = labelled(cx, dim_x, vx, tx), labelled(cy, dim_y, vy, ty)
    ax.set_xticks(tx, x_ticks)
    ax.set_yticks(ty, y_ticks)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    if nx <= 12 and ny <= 12:
        log_mid = 0.5 * (np.log10(norm.vmin) + np.log10(norm.vmax))
        for i in range(ny):
            for j in range(nx):
                v = z[i, j]
                if not np.isfinite(v):
                    text, colour = "n/a", "0.3"
                else:
                    text = f"{v:.2g}"
                    colour = "k" if v > 0 and np.log10(max(v, _TINY)) > log_mid else "w"
                ax.text(j, i, text, ha="center", va="center", fontsize=7, color=colour, gid="cell-value")
    ax.set_title(
        title if title is not None else str(amplitude_map.attrs.get("long_name") or amplitude_map.name or ""),
        fontsize=10,
    )
    return _finish(fig, path)


# ----------------------------------------------------------------------------- Monte Carlo distribution

# one style per percentile (colour and dash both differ, so they read apart in grey print too)
_PERCENTILE_STYLES = (
    ("C1", "--"),
    ("C2", "-."),
    ("C4", ":"),
    ("C5", (0, (5, 1, 1, 1))),
    ("C6", (0, (1, 1))),
    ("C8", (0, (8, 2))),
)


def _open_needs(q: float, side: str, confidence: float) -> int:
    """Sample size from which the distribution-free ``side`` bound of the q-quantile exists
    (study._sensitivity.tolerance_statistics: the bound needs tail**n <= alpha/2)."""
    tail = q if side == "upper" else 1.0 - q
    return int(np.ceil(np.log((1.0 - confidence) / 2.0) / np.log(tail)))


def plot_distribution(
    values,
    *,
    percentiles=None,
    intervals=None,
    confidence=None,
    limit=None,
    exceed_probability=None,
    cdf=False,
    ax=None,
    path=None,
    title=None,
):
    """Distribution of a Monte Carlo output (1-D DataArray over config; NaN, i.e. failed configurations,
    skipped and counted): a histogram, or with ``cdf`` the empirical CDF (fraction of wheels at or below
    each value). ``percentiles`` ({95.0: value, ...}) are vertical lines, each in its own colour and dash,
    labelled "P95 = ..."; ``intervals`` ({95.0: (lower, upper), ...}, NaN for a bound that does not exist)
    are their ``confidence`` intervals (e.g. 0.95, stated in the legend and title), drawn as a bar in
    the percentile's style (at height q in the CDF); a bound that is open (the order-statistic interval
    is not bounded with this many wheels) runs to the axes' edge with an arrow and the legend says
    "open" and the sample size that would close it. ``limit`` is a red line and ``exceed_probability``
    = (p, low, high) the probability of exceeding it with its interval, in the legend. ``ax`` draws on
    given axes.

    Parameters
    ----------
    values : xarray.DataArray
        1-D over config, a Monte Carlo output.
    percentiles : dict, optional
        percentile -> value, drawn as lines.
    intervals : dict, optional
        percentile -> (lower, upper).
    confidence : float, optional
        level of the intervals.
    limit : float, optional
        a limit, drawn in red.
    exceed_probability : tuple, optional
        (p, low, high) of exceeding the limit.
    cdf : bool
        the empirical CDF instead of a histogram.
    ax : matplotlib.axes.Axes, optional
        the axes to draw on.
    path : str, optional
        save the figure there.
    title : str, optional
        the title.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        not a 1-D array, or no finite value.
    """
    import xarray as xr

    if not isinstance(values, xr.DataArray):
        raise InputError(f"plot_distribution takes an xarray.DataArray, got {type(values).__name__}")
    if values.ndim != 1:
        raise InputError(f"plot_distribution needs a 1-D DataArray (over config), got dims {values.dims}")
    if percentiles is not None and not isinstance(percentiles, dict):
        raise InputError(f"percentiles must be a dict {{percent: value}}, got {type(percentiles).__name__}")
    for q in percentiles or {}:
        if not 0 <= float(q) <= 100:
            raise InputError(f"percentile {q!r} is outside 0..100")
    if intervals is not None:
        if not isinstance(intervals, dict) or any(len(iv) != 2 for iv in intervals.values()):
            raise InputError(f"intervals must be a dict {{percent: (lower, upper)}}, got {intervals!r}")
        if confidence is None:
            raise InputError("intervals need their confidence level (e.g. confidence=0.95)")
    if confidence is not None and not 0 < float(confidence) < 1:
        raise InputError(f"confidence = {confidence!r} is out of range: must be in (0, 1)")
    if exceed_probability is not None:
        if len(exceed_probability) != 3:
            raise InputError(f"exceed_probability must be (p, low, high), got {exceed_probability!r}")
    v = np.asarray(values.values, float)
    good = v[np.isfinite(v)]
    n_skipped = int(v.size - good.size)
    if good.size == 0:
        raise InputError("every value is NaN: nothing to plot")
    unit = _units(values)
    u = f" {unit}" if unit else ""
    level = f"{float(confidence):.0%}" if confidence is not None else ""

    fig, ax = _axes_or_new(ax, (10.0, 5.0))
    label = f"{good.size} samples" + (f" ({n_skipped} NaN left out)" if n_skipped else "")
    if cdf:
        x = np.sort(good)
        frac = np.arange(1, x.size + 1) / x.size
        ax.step(
            np.concatenate([[x[0]], x]),
            np.concatenate([[0.0], frac]),
            where="post",
            color="C0",
            lw=1.4,
            label=f"empirical CDF, {label}",
        )
        ax.set_ylim(0.0, 1.05)
    else:
        n_bins = int(np.clip(np.ceil(np.sqrt(good.size)), 5, 60))
        ax.hist(good, bins=n_bins, color="C0", alpha=0.6, edgecolor="w", lw=0.5, label=label)
    items = sorted((percentiles or {}).items())
    if items:  # widen the x range to every interval bound first: open bounds then run to the edge
        bounds = [b for q, _ in items for b in (intervals or {}).get(q, ()) if np.isfinite(b)]
        lo_x = min([float(good.min())] + bounds + ([float(limit)] if limit is not None else []))
        hi_x = max([float(good.max())] + bounds + ([float(limit)] if limit is not None else []))
        pad = 0.05 * (hi_x - lo_x if hi_x > lo_x else abs(hi_x) or 1.0)
        # an open bound's arrow needs room beyond the data to show
        open_side = [np.isnan(np.asarray((intervals or {}).get(q, (0.0, 0.0)), float)) for q, _ in items]
        ax.set_xlim(
            lo_x - pad * (2.5 if any(o[0] for o in open_side) else 1.0),
            hi_x + pad * (2.5 if any(o[1] for o in open_side) else 1.0),
        )
    x_lo, x_hi = ax.get_xlim()
    y_top = ax.get_ylim()[1]
    if not cdf and intervals is not None and items:  # room above the bins for one interval bar per percentile
        ax.set_ylim(0.0, y_top * (1.06 + 0.08 * len(items)))
    for k, (q, x) in enumerate(items):
        colour, dash = _PERCENTILE_STYLES[k % len(_PERCENTILE_STYLES)]
        q, x = float(q), float(x)
        text = f"P{q:g} = {_fmt(x)}{u}"
        if intervals is not None and q in intervals:
            lo, hi = (float(b) for b in intervals[q])
            open_lo, open_hi = not np.isfinite(lo), not np.isfinite(hi)
            shown = f"{'open' if open_lo else _fmt(lo)}, {'open' if open_hi else _fmt(hi)}"
            text += f"\n    {level} CI [{shown}]"
            needs = [
                f"{side} bound open: needs n ≥ {_open_needs(q / 100, side, float(confidence))}"
                for side, is_open in (("lower", open_lo), ("upper", open_hi))
                if is_open
            ]
            if needs:
                text += f"\n    {'; '.join(needs)} (here {good.size})"
            # the interval as a bar: at height q in the CDF, stacked under the top of the histogram
            y_bar = q / 100 if cdf else y_top * (1.04 + 0.08 * k)
            a, b = (x_lo if open_lo else lo), (x_hi if open_hi else hi)
            ax.plot([a, b], [y_bar, y_bar], color=colour, ls=dash, lw=2.2, solid_capstyle="butt", gid="percentile-ci")
            for end, is_open, sign in ((a, open_lo, -1), (b, open_hi, 1)):
                if is_open:
                    ax.annotate(
                        "",
                        xy=(end, y_bar),
                        xytext=(end - sign * 0.04 * (x_hi - x_lo), y_bar),
                        arrowprops=dict(arrowstyle="->", color=colour, lw=1.5),
                        gid="open-bound",
                    )
                else:
                    ax.plot([end], [y_bar], "|", color=colour, ms=9, mew=1.8)
            ax.plot([x], [y_bar], "o", color=colour, ms=5)
        ax.axvline(x, color=colour, ls=dash, lw=1.3, label=text, gid="percentile")
    ax.set_xlim(x_lo, x_hi)
    if limit is not None:
        ax.axvline(float(limit), color="C3", lw=1.8, label=f"limit = {_fmt(float(limit))}{u}")
    if exceed_probability is not None:
        p, lo, hi = (float(e) for e in exceed_probability)
        what = f"P(> {_fmt(float(limit))}{u})" if limit is not None else "P(exceed)"
        ci = f"{level} CI " if level else ""
        ax.plot([], [], " ", label=f"{what} = {p:.3g} {ci}[{lo:.3g}, {hi:.3g}]")
    ax.set_xlabel(_axis_label(values, values.name or "value"))
    ax.set_ylabel("fraction of wheels at or below (empirical CDF)" if cdf else "count of wheels")
    ax.grid(alpha=0.3, axis="both" if cdf else "y")
    # beside the axes: inside, it would hide bins, interval bars or the CDF's tail
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if title is None:  # a given title says itself why values are left out (plotting/_figure.py)
        title = str(values.attrs.get("long_name") or values.name or "")
        if n_skipped:
            title = (title + " " if title else "") + f"({n_skipped} skipped)"
    if intervals is not None:
        title += f"\npercentiles with {level} distribution-free confidence intervals (order statistics)"
    import textwrap

    ax.set_title("\n".join(textwrap.fill(part, 80) for part in title.split("\n")), fontsize=10)
    return _finish(fig, path)

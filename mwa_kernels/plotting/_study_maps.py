"""Study figures over many configurations at once: heat maps of a peak over two inputs and Monte Carlo
distributions with percentile marks. matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import numpy as np

from ._study_common import (_TINY, _axis_label, _finish, _fmt, _log_range, _pyplot, _units)


# ----------------------------------------------------------------------------- 2-D map

def plot_map(amplitude_map, *, path=None, title=None):
    """Heat map of a 2-D DataArray (dims (y, x), numeric coordinates, e.g. inner waviness amplitude
    against order) on a log colour scale; one cell per grid point, axes labelled from the coordinates'
    long_name and units, the colour bar from the array's; values written in the cells when the grid
    is at most 12 x 12. NaN cells are left blank."""
    import xarray as xr

    if not isinstance(amplitude_map, xr.DataArray):
        raise ValueError(f"plot_map takes an xarray.DataArray, got {type(amplitude_map).__name__}")
    if amplitude_map.ndim != 2:
        raise ValueError(f"plot_map needs a 2-D DataArray (dims (y, x)), got dims {amplitude_map.dims}")
    dim_y, dim_x = amplitude_map.dims
    for d in (dim_y, dim_x):
        if d in amplitude_map.coords and not np.issubdtype(amplitude_map[d].dtype, np.number):
            raise ValueError(f"coordinate {d!r} is not numeric (dtype {amplitude_map[d].dtype})")
    z = np.asarray(amplitude_map.values, float)
    if not (np.isfinite(z) & (z > 0)).any():
        raise ValueError("the map has no positive finite value to show on a log scale")
    low, high = _log_range(z, decades=12.0)
    zc = np.where(np.isfinite(z), np.clip(z, low, None), np.nan)

    def coord(d):
        if d in amplitude_map.coords:
            return amplitude_map[d], np.asarray(amplitude_map[d].values)
        return None, np.arange(amplitude_map.sizes[d])

    cy, vy = coord(dim_y)
    cx, vx = coord(dim_x)
    ny, nx = z.shape

    plt = _pyplot(path)
    from matplotlib.colors import LogNorm

    fig, ax = plt.subplots(figsize=(max(5.0, min(9.0, 2.5 + 0.6 * nx)), max(4.0, min(7.5, 1.8 + 0.45 * ny))),
                           constrained_layout=True)
    norm = LogNorm(vmin=low, vmax=high) if high > low else LogNorm(vmin=low / 2, vmax=high * 2)
    mesh = ax.pcolormesh(np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5, np.ma.masked_invalid(zc), norm=norm,
                         cmap="viridis", shading="flat")
    cbar = fig.colorbar(mesh, ax=ax, pad=0.02)
    cbar.set_label(_axis_label(amplitude_map, amplitude_map.name or "value"))

    def ticks(n):
        step = max(1, int(np.ceil(n / 12)))
        return np.arange(0, n, step)

    tx, ty = ticks(nx), ticks(ny)
    ax.set_xticks(tx, [_fmt(v) for v in vx[tx]])
    ax.set_yticks(ty, [_fmt(v) for v in vy[ty]])
    ax.set_xlabel(_axis_label(cx, dim_x) if cx is not None else dim_x)
    ax.set_ylabel(_axis_label(cy, dim_y) if cy is not None else dim_y)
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
    ax.set_title(title if title is not None else str(amplitude_map.attrs.get("long_name") or amplitude_map.name or ""),
                 fontsize=10)
    return _finish(fig, path)


# ----------------------------------------------------------------------------- Monte Carlo distribution

def plot_distribution(values, *, percentiles=None, limit=None, exceed_probability=None, path=None, title=None):
    """Histogram of a Monte Carlo output (1-D DataArray over config; NaN, i.e. failed configurations,
    skipped and counted), with vertical marks at ``percentiles`` ({95.0: value, ...}, labelled
    "P95 = ..."), the ``limit`` line and ``exceed_probability`` = (p, low, high), the probability of
    exceeding the limit and its interval, in the legend."""
    import xarray as xr

    if not isinstance(values, xr.DataArray):
        raise ValueError(f"plot_distribution takes an xarray.DataArray, got {type(values).__name__}")
    if values.ndim != 1:
        raise ValueError(f"plot_distribution needs a 1-D DataArray (over config), got dims {values.dims}")
    if percentiles is not None and not isinstance(percentiles, dict):
        raise ValueError(f"percentiles must be a dict {{percent: value}}, got {type(percentiles).__name__}")
    for q in (percentiles or {}):
        if not 0 <= float(q) <= 100:
            raise ValueError(f"percentile {q!r} is outside 0..100")
    if exceed_probability is not None:
        if len(exceed_probability) != 3:
            raise ValueError(f"exceed_probability must be (p, low, high), got {exceed_probability!r}")
    v = np.asarray(values.values, float)
    good = v[np.isfinite(v)]
    n_skipped = int(v.size - good.size)
    if good.size == 0:
        raise ValueError("every value is NaN: nothing to plot")
    unit = _units(values)
    u = f" {unit}" if unit else ""

    plt = _pyplot(path)
    fig, ax = plt.subplots(figsize=(7.0, 4.5), constrained_layout=True)
    n_bins = int(np.clip(np.ceil(np.sqrt(good.size)), 5, 60))
    label = f"{good.size} samples" + (f" ({n_skipped} NaN skipped)" if n_skipped else "")
    ax.hist(good, bins=n_bins, color="C0", alpha=0.75, edgecolor="w", lw=0.5, label=label)
    styles = ["--", "-.", ":", (0, (5, 1, 1, 1))]
    for k, (q, x) in enumerate(sorted((percentiles or {}).items())):
        ax.axvline(float(x), color="k", ls=styles[k % len(styles)], lw=1.0,
                   label=f"P{float(q):g} = {_fmt(float(x))}{u}")
    if limit is not None:
        ax.axvline(float(limit), color="C3", lw=1.5, label=f"limit = {_fmt(float(limit))}{u}")
    if exceed_probability is not None:
        p, lo, hi = (float(e) for e in exceed_probability)
        what = f"P(> {_fmt(float(limit))}{u})" if limit is not None else "P(exceed)"
        ax.plot([], [], " ", label=f"{what} = {p:.3g} [{lo:.3g}, {hi:.3g}]")
    ax.set_xlabel(_axis_label(values, values.name or "value"))
    ax.set_ylabel("count")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    if title is None:
        title = str(values.attrs.get("long_name") or values.name or "")
    if n_skipped:
        title = (title + " " if title else "") + f"({n_skipped} skipped)"
    ax.set_title(title, fontsize=10)
    return _finish(fig, path)

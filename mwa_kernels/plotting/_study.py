"""Figures of a study result (the paper's Figs. 15-23 kind, MODEL.md section 8).

A study dataset has a ``config`` dimension (one wheel configuration each, its inputs as 1-D
coordinates along ``config``), a single-sided amplitude ``spectrum`` (config, frequency, channel)
and a catalogue of spectral lines along ``peak`` (``line_frequency``, ``peak_amplitude``,
``peak_frequency``, ``peak_resolved``, ``peak_above_floor``). Configurations whose ``status`` is
not 0 (NaN outputs) are skipped, and every figure says how many were.

Every function returns the matplotlib Figure and saves it to ``path`` if given. matplotlib is
imported only when a figure is drawn.
"""

from __future__ import annotations

import numpy as np

# the lines the paper's waterfalls and spectra show (Figs. 15-18)
PAPER_LINES = ("Omega", "2Omega", "IF_1", "IF_2", "IF_3", "IF_4", "IF_5", "IF_6", "IF_7", "OF_3", "OF_8",
               "Omega+IF_2", "Omega+OF_3")
# the peaks the paper's before/after figures compare (Figs. 20-23)
EFFECT_PEAKS = ("Omega", "2Omega", "IF_1", "IF_2", "IF_3", "IF_4", "OF_3", "OF_8", "Omega+IF_2")

_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_DPI = 120
_TINY = 1e-300  # below any physical amplitude: only guards the logarithm against zeros


# ----------------------------------------------------------------------------- helpers

def _pyplot(path):
    import matplotlib

    if path is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=_DPI)
    return fig


def peak_label(name: str) -> str:
    """Display form of a catalogue name: ``Omega`` -> ``Ω``, ``IF_2`` -> ``IF₂``, ``Omega+IF_2`` -> ``Ω+IF₂``."""
    out = str(name).replace("Omega", "Ω")
    parts = out.split("_")
    return parts[0] + "".join(p.translate(_SUBSCRIPTS) if p.isdigit() else "_" + p for p in parts[1:])


def _fmt(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.3g}"
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return str(int(value))
    return str(value)


def _units(obj) -> str:
    u = obj.attrs.get("units", "") if hasattr(obj, "attrs") else ""
    return "" if u in (None, "1", "-") else str(u)


def _axis_label(obj, name=None) -> str:
    name = obj.attrs.get("long_name") or name or obj.name
    u = _units(obj)
    return f"{name} [{u}]" if u else str(name)


def _value_text(ds, name, value) -> str:
    u = _units(ds[name])
    return f"{name} = {_fmt(value)}" + (f" {u}" if u else "")


def _require(ds, names):
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise ValueError(f"the dataset lacks {missing}: is it a study result (spectrum and peak catalogue)?")


def _check_channel(ds, channel):
    if "channel" not in ds.coords:
        raise ValueError("the dataset has no 'channel' coordinate")
    valid = [str(c) for c in ds.channel.values]
    if channel not in valid:
        raise ValueError(f"unknown channel {channel!r}; valid channels: {valid}")


def _channel_unit(ds, channel) -> str:
    for name in ("channel_unit", "channel_units"):
        if name in ds.variables and ds[name].dims == ("channel",):
            return str(ds[name].sel(channel=channel).values)
    return _units(ds["spectrum"])


def _inputs(ds):
    """The 1-D coordinates along config other than config itself (the configuration's inputs)."""
    return [str(n) for n, c in ds.coords.items() if c.dims == ("config",) and n != "config"]


def _check_input(ds, name, numeric=False):
    valid = _inputs(ds)
    if name not in valid:
        raise ValueError(f"unknown input {name!r}; valid inputs (1-D coordinates along config): {valid}")
    if numeric and not np.issubdtype(ds[name].dtype, np.number):
        raise ValueError(f"input {name!r} is not numeric (dtype {ds[name].dtype}); it cannot be an axis")


def _check_peaks(ds, names, default):
    """Names to show: the given ones (all must exist) or those of ``default`` that the dataset has."""
    valid = [str(p) for p in ds.peak.values]
    if names is None:
        return [n for n in default if n in valid]
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"unknown peak(s) {unknown}; valid peaks: {valid}")
    return names


def _ok(ds) -> np.ndarray:
    """Configurations with status 0 and a finite spectrum."""
    ok = np.ones(ds.sizes["config"], bool)
    if "status" in ds.variables:
        ok &= np.asarray(ds["status"].values) == 0
    if "spectrum" in ds.variables:
        spec = np.asarray(ds["spectrum"].values)
        ok &= np.isfinite(spec.reshape(spec.shape[0], -1)).any(axis=1)
    return ok


def _skipped_text(n_skipped: int) -> str:
    return f"{n_skipped} failed config{'s' if n_skipped != 1 else ''} skipped" if n_skipped else ""


def _log_range(values, decades=8.0):
    """(low, high) of the positive finite values for a log axis, low at most ``decades`` under high."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return 1e-12, 1.0
    high = float(v.max())
    low = max(float(v.min()), high * 10.0 ** -decades)
    if low >= high:
        low = high / 10.0
    return low, high


def _edges(centres):
    c = np.asarray(centres, float)
    if c.size == 1:
        half = 0.5 * abs(c[0]) if c[0] != 0 else 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _pool_max(freq, z, n_max=3000):
    """Thin the frequency axis to at most ``n_max`` columns keeping each group's maximum (no line lost)."""
    n = freq.size
    if n <= n_max:
        return freq, z
    k = int(np.ceil(n / n_max))
    m = n // k
    f = freq[: m * k].reshape(m, k).mean(axis=1)
    zz = z[:, : m * k].reshape(z.shape[0], m, k)
    with np.errstate(invalid="ignore"):
        zz = np.where(np.isfinite(zz), zz, -np.inf).max(axis=2)
    zz[~np.isfinite(zz)] = np.nan
    return f, zz


def _spread(pos, min_gap, low=-np.inf, high=np.inf):
    """Positions nudged apart so neighbours are at least ``min_gap`` apart, kept within [low, high]."""
    pos = np.asarray(pos, float)
    order = np.argsort(pos)
    p = pos[order].copy()
    for i in range(1, p.size):
        p[i] = max(p[i], p[i - 1] + min_gap)
    if p.size and p[-1] > high:
        p[-1] = high
        for i in range(p.size - 2, -1, -1):
            p[i] = min(p[i], p[i + 1] - min_gap)
    p = np.maximum(p, low)
    out = np.empty_like(p)
    out[order] = p
    return out


def _stagger(xfrac, widths, n_levels=3, pad=0.004):
    """A level (0, 1, ...) per label so labels on one level do not overlap horizontally (axes fractions)."""
    levels = np.zeros(len(xfrac), int)
    right = np.full(n_levels, -np.inf)
    for i in np.argsort(xfrac):
        left_edge = xfrac[i] - widths[i] / 2
        free = np.nonzero(right + pad <= left_edge)[0]
        level = int(free[0]) if free.size else int(np.argmin(right))
        levels[i] = level
        right[level] = xfrac[i] + widths[i] / 2
    return levels


def _text_width_frac(ax, text, fontsize):
    """Approximate width of ``text`` as a fraction of the axes' width."""
    fig = ax.figure
    width_pt = fig.get_figwidth() * 72.0 * ax.get_position().width
    return 0.6 * fontsize * len(text) / max(width_pt, 1.0)


def _varied_inputs(ds):
    """Inputs (other than speed) that take more than one value across the dataset."""
    out = []
    for name in _inputs(ds):
        if name == "speed_rpm":
            continue
        values = ds[name].values
        try:
            n_unique = np.unique(values).size
        except TypeError:
            n_unique = len({str(v) for v in values})
        if n_unique > 1:
            out.append(name)
    return out


def _config_title(ds, c) -> str:
    one = ds.isel(config=c)
    parts = []
    if "speed_rpm" in ds.coords:
        parts.append(f"{float(one.speed_rpm):.0f} rpm")
    parts += [_value_text(ds, name, one[name].values.item()) for name in _varied_inputs(ds)]
    return ", ".join(parts)


# ----------------------------------------------------------------------------- waterfall

def plot_waterfall(ds, channel="bearing_Fy", *, by="speed_rpm", lines=None, max_frequency_hz=None, path=None):
    """Waterfall of a sweep: frequency [Hz] (x) against input ``by`` (y), colour the amplitude of
    ``channel`` on a log scale, with the catalogue lines (``line_frequency`` against ``by``) drawn
    as thin curves labelled at their end. ``lines`` defaults to the paper's set (PAPER_LINES, those
    the dataset has). ``max_frequency_hz`` crops the frequency axis. Each configuration must have its
    own value of ``by`` (select a sub-sweep first otherwise)."""
    _require(ds, ("spectrum", "frequency"))
    _check_channel(ds, channel)
    _check_input(ds, by, numeric=True)
    if "peak" in ds.dims:
        names = _check_peaks(ds, lines, PAPER_LINES)
    elif lines:
        raise ValueError(f"the dataset has no peak catalogue: cannot draw lines {list(lines)}")
    else:
        names = []
    if names:
        _require(ds, ("line_frequency",))
    if max_frequency_hz is not None and not max_frequency_hz > 0:
        raise ValueError(f"max_frequency_hz must be positive, got {max_frequency_hz!r}")

    ok = _ok(ds)
    if not ok.any():
        raise ValueError("every configuration failed: nothing to plot")
    n_skipped = int((~ok).sum())
    sub = ds.isel(config=np.nonzero(ok)[0])
    y = np.asarray(sub[by].values, float)
    if np.unique(y).size != y.size:
        raise ValueError(f"several configurations share a value of {by!r}: a waterfall needs one spectrum per "
                         f"value; select a sub-sweep first (e.g. ds.where(..., drop=True))")
    order = np.argsort(y)
    sub = sub.isel(config=order)
    y = y[order]

    freq = np.asarray(sub.frequency.values, float)
    z = np.asarray(sub.spectrum.sel(channel=channel).transpose("config", "frequency").values, float)
    f_max = float(freq.max()) if max_frequency_hz is None else float(max_frequency_hz)
    keep = freq <= f_max
    freq, z = _pool_max(freq[keep], z[:, keep])
    low, high = _log_range(z, decades=6.0)
    z = np.clip(z, low, None)  # NaN stays NaN (drawn blank)

    plt = _pyplot(path)
    from matplotlib.colors import LogNorm
    import matplotlib.patheffects as pe

    fig, ax = plt.subplots(figsize=(8.0, 5.5), constrained_layout=True)
    mesh = ax.pcolormesh(_edges(freq), _edges(y), np.ma.masked_invalid(z), norm=LogNorm(vmin=low, vmax=high),
                         cmap="viridis", shading="flat", rasterized=True)
    unit = _channel_unit(ds, channel)
    cbar = fig.colorbar(mesh, ax=ax, pad=0.01)
    cbar.set_label(f"{channel} amplitude" + (f" [{unit}]" if unit else ""))
    x_lo, x_hi = float(_edges(freq)[0]), float(_edges(freq)[-1])
    if freq[0] >= 0:
        x_lo = max(x_lo, 0.0)
    y_lo, y_hi = float(_edges(y)[0]), float(_edges(y)[-1])
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)

    top, side = [], []  # (position, text, anchor) of the labels above the axes and at its right edge
    for name in names:
        lf = np.asarray(sub.line_frequency.sel(peak=name).values, float)
        inside = np.isfinite(lf) & (lf >= x_lo) & (lf <= x_hi)
        if not inside.any():
            continue
        ax.plot(np.where(inside, lf, np.nan), y, color="w", lw=0.7, alpha=0.6)
        last = int(np.nonzero(inside)[0][-1])
        if last == y.size - 1:
            top.append((lf[last], peak_label(name)))
        else:
            side.append((y[last], peak_label(name)))
    stroke = [pe.withStroke(linewidth=2.0, foreground="k")]
    if top:
        xf = (np.array([t[0] for t in top]) - x_lo) / (x_hi - x_lo)
        gap = 9.0 / (fig.get_figwidth() * 72.0 * 0.8)  # one rotated line of 7-pt text
        xs = _spread(xf, gap, 0.0, 1.0)
        for (x_line, text), x_text in zip(top, xs):
            ax.annotate(text, xy=((x_line - x_lo) / (x_hi - x_lo), 1.0), xycoords="axes fraction",
                        xytext=(x_text, 1.02), textcoords="axes fraction", rotation=90, ha="center", va="bottom",
                        fontsize=7, annotation_clip=False, gid="line-label",
                        arrowprops=dict(arrowstyle="-", lw=0.5, color="0.4", shrinkA=0, shrinkB=0))
    if side:
        yf = (np.array([s[0] for s in side]) - y_lo) / (y_hi - y_lo)
        gap = 10.0 / (fig.get_figheight() * 72.0 * 0.8)
        ys = _spread(yf, gap, 0.0, 0.97)
        for (_, text), y_text in zip(side, ys):
            ax.text(0.995, y_text, text, transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="w",
                    path_effects=stroke, gid="line-label")

    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(_axis_label(ds[by], by))
    title = f"{channel} spectrum against {ds[by].attrs.get('long_name') or by}"
    if n_skipped:
        title += f" ({_skipped_text(n_skipped)})"
    ax.set_title(title, fontsize=10, pad=42 if top else 6)
    return _finish(fig, path)


# ----------------------------------------------------------------------------- one spectrum

def plot_spectrum(ds, config=0, channel="bearing_Fy", *, label=None, min_above_floor=10.0, max_frequency_hz=None,
                  path=None):
    """Log-amplitude spectrum of configuration ``config`` (position along ``config``) in ``channel``, with
    its identified peaks marked and labelled: the paper's lines (PAPER_LINES) and every catalogue line
    at least ``min_above_floor`` times its local floor. Lines the analysis could not resolve
    (``peak_resolved`` False) get a hollow marker. ``label`` names the curve in the legend."""
    _require(ds, ("spectrum", "frequency"))
    _check_channel(ds, channel)
    n_config = ds.sizes["config"]
    if isinstance(config, (bool, np.bool_)) or not isinstance(config, (int, np.integer)):
        raise ValueError(f"config must be an integer position along config, got {config!r}")
    if not -n_config <= config < n_config:
        raise ValueError(f"config {config} is out of range: the dataset has {n_config} configurations (0..{n_config - 1})")
    config = int(config) % n_config
    if max_frequency_hz is not None and not max_frequency_hz > 0:
        raise ValueError(f"max_frequency_hz must be positive, got {max_frequency_hz!r}")
    ok = _ok(ds)
    if not ok[config]:
        status = int(ds.status.values[config]) if "status" in ds.variables else "non-finite spectrum"
        raise ValueError(f"config {config} failed (status {status}): it has no spectrum to plot")

    one = ds.isel(config=config)
    freq = np.asarray(one.frequency.values, float)
    amp = np.asarray(one.spectrum.sel(channel=channel).values, float)
    f_max = float(freq.max()) if max_frequency_hz is None else float(max_frequency_hz)
    keep = freq <= f_max
    freq, amp = freq[keep], amp[keep]
    low, high = _log_range(amp)

    # peaks to mark: the paper's lines and the strong ones, inside the plotted band
    marks = []
    if "peak" in ds.dims and "peak_amplitude" in ds.variables:
        names = [str(p) for p in ds.peak.values]
        above = (np.asarray(one.peak_above_floor.sel(channel=channel).values, float)
                 if "peak_above_floor" in ds.variables else np.full(len(names), np.nan))
        resolved = (np.asarray(one.peak_resolved.values, bool) if "peak_resolved" in ds.variables
                    else np.ones(len(names), bool))
        pf = np.asarray(one.peak_frequency.sel(channel=channel).values, float)
        pa = np.asarray(one.peak_amplitude.sel(channel=channel).values, float)
        lf = (np.asarray(one.line_frequency.values, float) if "line_frequency" in ds.variables
              else np.full(len(names), np.nan))
        for i, name in enumerate(names):
            strong = np.isfinite(above[i]) and above[i] >= min_above_floor
            if not (name in PAPER_LINES or strong):
                continue
            f = pf[i] if np.isfinite(pf[i]) else lf[i]
            if not np.isfinite(f) or f < freq[0] or f > freq[-1]:
                continue
            a = pa[i] if np.isfinite(pa[i]) and pa[i] > 0 else amp[int(np.argmin(np.abs(freq - f)))]
            if not np.isfinite(a):
                continue
            marks.append((f, max(a, low), name, bool(resolved[i])))

    plt = _pyplot(path)
    fig, ax = plt.subplots(figsize=(8.0, 4.8), constrained_layout=True)
    ax.semilogy(freq, np.clip(amp, low, None), lw=0.8, color="C0", label=label or channel)
    ax.set_xlim(freq[0], freq[-1])
    ax.set_ylim(low / 2, high * 40)
    fontsize = 7
    if marks:
        f = np.array([m[0] for m in marks])
        a = np.array([m[1] for m in marks])
        res = np.array([m[3] for m in marks])
        if res.any():
            ax.plot(f[res], a[res] * 1.25, "v", ms=5, color="C3", label="identified peak")
        if (~res).any():
            ax.plot(f[~res], a[~res] * 1.25, "v", ms=5, mfc="none", color="0.3",
                    label="unresolved (too close to another line)")
        texts = [peak_label(m[2]) for m in marks]
        xfrac = (f - freq[0]) / max(freq[-1] - freq[0], 1e-300)
        widths = np.array([_text_width_frac(ax, t, fontsize) for t in texts])
        levels = _stagger(xfrac, widths)
        for (fx, ay, name, r), text, level in zip(marks, texts, levels):
            ax.annotate(text, xy=(fx, ay * 1.5), xytext=(0, 4 + 10 * level), textcoords="offset points",
                        ha="center", va="bottom", fontsize=fontsize, color="k" if r else "0.35", gid="peak-label",
                        arrowprops=(dict(arrowstyle="-", lw=0.4, color="0.5", shrinkA=0, shrinkB=0)
                                    if level else None))
    unit = _channel_unit(ds, channel)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"{channel} amplitude" + (f" [{unit}]" if unit else ""))
    ax.grid(alpha=0.3, which="major")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"config {config}: {_config_title(ds, config)}", fontsize=10)
    return _finish(fig, path)


# ----------------------------------------------------------------------------- before / after

def plot_effect(ds, by: str, *, channel="bearing_Fy", peaks=None, path=None):
    """Effect of input ``by`` (the paper's Figs. 20-23): for each of its values, grouped bars of the
    chosen peaks' amplitudes in ``channel`` (log scale, top panel) and the spectra of those
    configurations overlaid (bottom panel). ``peaks`` defaults to EFFECT_PEAKS (those the dataset has).
    Each value of ``by`` must pick exactly one (non-failed) configuration: select one speed and one value
    of the other inputs first."""
    _require(ds, ("spectrum", "frequency", "peak_amplitude"))
    _check_channel(ds, channel)
    _check_input(ds, by)
    names = _check_peaks(ds, peaks, EFFECT_PEAKS)
    if not names:
        raise ValueError(f"none of the default peaks {list(EFFECT_PEAKS)} is in the dataset; name them with peaks=")

    ok = _ok(ds)
    if not ok.any():
        raise ValueError("every configuration failed: nothing to plot")
    n_skipped = int((~ok).sum())
    idx = np.nonzero(ok)[0]
    values = ds[by].values[idx]
    try:
        levels = np.unique(values)
    except TypeError:
        levels = np.array(sorted({str(v) for v in values}), dtype=object)
        values = np.array([str(v) for v in values], dtype=object)
    picks = []
    for v in levels:
        hit = idx[values == v]
        if hit.size != 1:
            raise ValueError(f"{hit.size} configurations have {by} = {_fmt(v)}: plot_effect compares one configuration "
                             f"per value; select one speed and one value of the other inputs first")
        picks.append(int(hit[0]))

    amp = np.asarray(ds.peak_amplitude.sel(channel=channel, peak=names).transpose("config", "peak").values, float)
    amp = amp[picks]
    freq = np.asarray(ds.frequency.values, float)
    spectra = np.asarray(ds.spectrum.sel(channel=channel).transpose("config", "frequency").values, float)[picks]
    low, high = _log_range(np.concatenate([amp.ravel(), spectra.ravel()]))
    bar_low = _log_range(amp, decades=8.0)[0] / 3 if np.isfinite(amp).any() and (amp > 0).any() else low

    # frequency band of the bottom panel: up to a little beyond the highest chosen line
    if "line_frequency" in ds.variables:
        lf = np.asarray(ds.line_frequency.sel(peak=names).values, float)[picks]
    else:
        lf = np.asarray(ds.peak_frequency.sel(peak=names, channel=channel).values, float)[picks]
    f_top = float(np.nanmax(lf)) * 1.2 if np.isfinite(lf).any() else float(freq.max())
    f_top = min(max(f_top, freq[1] if freq.size > 1 else 1.0), float(freq.max()))
    band = freq <= f_top

    plt = _pyplot(path)
    fig, (ax_b, ax_s) = plt.subplots(2, 1, figsize=(8.0, 7.0), constrained_layout=True,
                                      gridspec_kw={"height_ratios": [1.0, 1.1]})
    n = len(picks)
    width = 0.8 / n
    x = np.arange(len(names))
    for k, c in enumerate(picks):
        a = amp[k]
        shown = np.isfinite(a) & (a > 0)
        heights = np.where(shown, np.maximum(a, bar_low) - bar_low, 0.0)
        text = _value_text(ds, by, ds[by].values[c])
        ax_b.bar(x + (k - (n - 1) / 2) * width, heights, width * 0.95, bottom=bar_low, color=f"C{k}", label=text)
        ax_s.semilogy(freq[band], np.clip(spectra[k][band], low, None), lw=0.8, color=f"C{k}", alpha=0.85,
                      label=text)
        ok_peaks = np.isfinite(a) & (a > 0)
        pf = np.asarray(ds.peak_frequency.sel(channel=channel, peak=names).values, float)[c]
        ok_peaks &= np.isfinite(pf) & (pf <= f_top)
        if ok_peaks.any():
            ax_s.plot(pf[ok_peaks], a[ok_peaks] * 1.3, "v", ms=4, color=f"C{k}")
    ax_b.set_yscale("log")
    ax_b.set_ylim(bar_low, high * 3)
    ax_b.set_xticks(x, [peak_label(p) for p in names])
    ax_b.set_xlim(-0.6, len(names) - 0.4)
    unit = _channel_unit(ds, channel)
    ylab = f"{channel} amplitude" + (f" [{unit}]" if unit else "")
    ax_b.set_ylabel(ylab)
    ax_b.set_xlabel("spectral line")
    ax_b.grid(alpha=0.3, axis="y")
    ax_b.legend(fontsize=8)
    ax_s.set_xlim(0.0 if freq[0] >= 0 else freq[0], f_top)
    ax_s.set_ylim(low / 2, high * 5)
    ax_s.set_xlabel("frequency [Hz]")
    ax_s.set_ylabel(ylab)
    ax_s.grid(alpha=0.3)
    ax_s.legend(fontsize=8, loc="upper right")
    # the other inputs the compared configurations share (speed first)
    shared = []
    for name in _inputs(ds):
        if name == by:
            continue
        vals = ds[name].values[picks]
        if len({str(v) for v in vals}) == 1 and (name == "speed_rpm" or name in _varied_inputs(ds)):
            shared.append(f"{float(vals[0]):.0f} rpm" if name == "speed_rpm" else _value_text(ds, name, vals[0]))
    title = f"effect of {ds[by].attrs.get('long_name') or by} on {channel}"
    if shared:
        title += " at " + ", ".join(shared)
    if n_skipped:
        title += f" ({_skipped_text(n_skipped)})"
    fig.suptitle(title, fontsize=10)
    return _finish(fig, path)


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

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

from ..spectra import PAPER_LINES  # the lines the paper's waterfalls and spectra show (Figs. 15-18)
from ._study_common import (EFFECT_PEAKS, peak_label, _axis_label, _channel_unit,
                            _check_channel, _check_input, _check_peaks, _config_title, _edges, _finish, _fmt,
                            _inputs, _log_range, _ok, _pool_max, _pyplot, _require, _skipped_text, _spread,
                            _stagger, _text_width_frac, _value_text, _varied_inputs)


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

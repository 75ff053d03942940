"""Figures of a study result (the paper's Figs. 15-23 kind, docs/model.md section 8).

A study dataset has a ``config`` dimension (one wheel configuration each, its inputs as 1-D
coordinates along ``config``), a single-sided amplitude ``spectrum`` (config, frequency, channel)
and a catalogue of spectral lines along ``peak`` (``line_frequency``, ``peak_amplitude``,
``peak_frequency``, ``peak_resolved``, ``peak_above_floor``). Configurations whose ``status`` is
not 0 (NaN outputs) are skipped, and every figure says how many were.

Every function draws on the axes it is given (``ax=``, or ``axes=`` for two panels) or on a new
``matplotlib.figure.Figure`` (no pyplot, no backend chosen), returns the Figure and saves it to
``path`` if given. Axis labels and titles are in words (plotting._study_common.channel_words) and
line names are written one way everywhere (peak_label). matplotlib is imported only when a figure is
drawn.
"""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ..spectra import PAPER_LINES  # the lines the paper's waterfalls and spectra show (Figs. 15-18)
from ._study_common import (
    DEFAULT_CHANNEL,
    _amplitude_label,
    _axes_or_new,
    _check_channel,
    _check_input,
    _check_peaks,
    _display_unit,
    _drop_colliding,
    _edge_label,
    _edges,
    _finish,
    _fmt,
    _input_label,
    _inputs,
    _layout,
    _log_range,
    _note_below,
    _number,
    _ok,
    _place_above,
    _pool_max,
    _require,
    _skipped_text,
    _spread,
    _units,
    _value_text,
    _varied_inputs,
    _words,
    channel_words,
    peak_label,
)

# ----------------------------------------------------------------------------- waterfall


def plot_waterfall(
    ds, channel=DEFAULT_CHANNEL, *, by="speed_rpm", lines=None, max_frequency_hz=None, modes=True, ax=None, path=None
):
    """Waterfall of a sweep: frequency [Hz] (x) against input ``by`` (y), colour the single-sided peak
    amplitude of ``channel`` on a log scale, with the catalogue lines (``line_frequency`` against
    ``by``) drawn as thin white curves and, with ``modes``, the natural frequencies (the catalogue's
    ``mode_p`` lines, when present) as dashed orange curves, each labelled where it leaves the axes
    (top or right edge). Labels that would meet are dropped, the weaker line's first (modes are kept
    first), and listed under the axes. ``lines`` defaults to the paper's set (PAPER_LINES, those the
    dataset has). ``max_frequency_hz`` crops the frequency axis. Each configuration must have its own
    value of ``by`` (select a sub-sweep first otherwise). ``ax`` draws on given axes.

    Parameters
    ----------
    ds : xarray.Dataset
        a sweep's study result with ``spectrum``.
    channel : str
        the channel.
    by : str
        the input along y (default speed_rpm).
    lines : list of str, optional
        catalogue lines drawn (default the paper's).
    max_frequency_hz : float, optional
        top of the frequency axis [Hz].
    modes : bool
        draw the natural frequencies.
    ax : matplotlib.axes.Axes, optional
        the axes to draw on.
    path : str, optional
        save the figure there.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        unknown names, or a value of ``by`` shared by configurations.
    """
    _require(ds, ("spectrum", "frequency"))
    _check_channel(ds, channel)
    _check_input(ds, by, numeric=True)
    names, mode_names = _waterfall_curves(ds, lines, modes)
    if max_frequency_hz is not None and not max_frequency_hz > 0:
        raise InputError(f"max_frequency_hz must be positive, got {max_frequency_hz!r}")
    sub, y, n_skipped = _sweep_by(ds, by)

    fig, ax = _axes_or_new(ax, (9.0, 6.0))
    x_range, y_range = _draw_waterfall_mesh(fig, ax, ds, sub, channel, y, max_frequency_hz)
    top, side = _draw_curves(ax, sub, channel, y, names, mode_names, x_range)
    texts, power = _top_labels(fig, ax, top, x_range)
    more_texts, more_power = _side_labels(fig, ax, side, y_range)
    texts, power = texts + more_texts, power + more_power

    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(_input_label(ds, by))
    title = f"{channel_words(channel)}: spectrum against {_words(by, ds[by].attrs.get('long_name'))}"
    if mode_names:
        title += "; dashed: natural frequencies"
    if n_skipped:
        title += f" ({_skipped_text(n_skipped)})"
    ax.set_title(title, fontsize=10, pad=42 if top else 6)
    if texts:
        removed = _drop_colliding(texts, power, _layout(fig))
        _note_below(
            ax,
            [texts[i].get_text() for i in sorted(removed, key=lambda k: -power[k])],
            "lines drawn, not labelled for room",
        )
    return _finish(fig, path)


def _waterfall_curves(ds, lines, modes) -> tuple[list[str], list[str]]:
    """The catalogue lines a waterfall draws (``lines``, checked; default the paper's) and, with ``modes``,
    the natural frequencies among the dataset's peaks (``peak_kind`` natural, or named ``mode_*``)."""
    if "peak" in ds.dims:
        names = _check_peaks(ds, lines, PAPER_LINES)
    elif lines:
        raise InputError(f"the dataset has no peak catalogue: cannot draw lines {list(lines)}")
    else:
        names = []
    mode_names = []
    if modes and "peak" in ds.dims and "line_frequency" in ds.variables:
        kinds = (
            np.asarray(ds.peak_kind.values).astype(str)
            if "peak_kind" in ds.coords
            else np.array([""] * ds.sizes["peak"])
        )
        mode_names = [
            str(p)
            for p, k in zip(ds.peak.values, kinds)
            if (k == "natural" or str(p).startswith("mode_")) and str(p) not in names
        ]
    if names:
        _require(ds, ("line_frequency",))
    return names, mode_names


def _sweep_by(ds, by):
    """(the configurations that ran, in ascending ``by``; their values of ``by``; how many failed), each
    value of ``by`` held by one configuration."""
    ok = _ok(ds)
    if not ok.any():
        raise InputError("every configuration failed: nothing to plot")
    n_skipped = int((~ok).sum())
    sub = ds.isel(config=np.nonzero(ok)[0])
    y = np.asarray(sub[by].values, float)
    if np.unique(y).size != y.size:
        raise InputError(
            f"several configurations share a value of {by!r}: a waterfall needs one spectrum per "
            f"value; select a sub-sweep first (e.g. ds.where(..., drop=True))"
        )
    order = np.argsort(y)
    return sub.isel(config=order), y[order], n_skipped


def _draw_waterfall_mesh(fig, ax, ds, sub, channel, y, max_frequency_hz):
    """The spectra of ``sub`` as a log-coloured mesh (frequency x, ``y`` up) with its colour bar, up to
    ``max_frequency_hz`` (default: all); the axes' limits ((x_lo, x_hi), (y_lo, y_hi))."""
    from matplotlib.colors import LogNorm

    freq = np.asarray(sub.frequency.values, float)
    z = np.asarray(sub.spectrum.sel(channel=channel).transpose("config", "frequency").values, float)
    f_max = float(freq.max()) if max_frequency_hz is None else float(max_frequency_hz)
    keep = freq <= f_max
    freq, z = _pool_max(freq[keep], z[:, keep])
    low, high = _log_range(z, decades=6.0)
    z = np.clip(z, low, None)  # NaN stays NaN (drawn blank)
    mesh = ax.pcolormesh(
        _edges(freq),
        _edges(y),
        np.ma.masked_invalid(z),
        norm=LogNorm(vmin=low, vmax=high),
        cmap="viridis",
        shading="flat",
        rasterized=True,
    )
    cbar = fig.colorbar(mesh, ax=ax, pad=0.01)
    cbar.set_label(_amplitude_label(ds, channel))
    x_lo, x_hi = float(_edges(freq)[0]), float(_edges(freq)[-1])
    if freq[0] >= 0:
        x_lo = max(x_lo, 0.0)
    y_lo, y_hi = float(_edges(y)[0]), float(_edges(y)[-1])
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    return (x_lo, x_hi), (y_lo, y_hi)


def _draw_curves(ax, sub, channel, y, names, mode_names, x_range):
    """Each line's frequency against ``y``, thin white (a natural frequency dashed orange), where it is
    inside the frequency axis; (top, side): the labels of the curves that leave the axes at the top and at
    the right edge, each (position, text, strength, colour, is_mode), position the frequency at the top
    and the value of ``y`` at the side."""
    x_lo, x_hi = x_range

    # the weaker of two colliding labels goes: a line's strength is its mean amplitude in the channel
    def strength(name):
        if name in mode_names:
            return np.inf
        if "peak_amplitude" not in sub.variables:
            return 0.0
        a = np.asarray(sub.peak_amplitude.sel(peak=name, channel=channel).values, float)
        return float(np.nanmean(a)) if np.isfinite(a).any() else 0.0

    top, side = [], []
    for name in names + mode_names:
        lf = np.asarray(sub.line_frequency.sel(peak=name).values, float)
        inside = np.isfinite(lf) & (lf >= x_lo) & (lf <= x_hi)
        if not inside.any():
            continue
        is_mode = name in mode_names
        colour = "tab:orange" if is_mode else "w"
        ax.plot(
            np.where(inside, lf, np.nan),
            y,
            color=colour,
            lw=1.0 if is_mode else 0.7,
            ls="--" if is_mode else "-",
            alpha=0.9 if is_mode else 0.6,
            gid="mode-curve" if is_mode else None,
        )
        last = int(np.nonzero(inside)[0][-1])
        entry = (lf[last], peak_label(name), strength(name), "tab:orange" if is_mode else "k", is_mode)
        (top if last == y.size - 1 else side).append(entry if last == y.size - 1 else (y[last],) + entry[1:])
    return top, side


def _top_labels(fig, ax, top, x_range):
    """The labels of the curves leaving the axes at the top, spread apart above them with a leader line
    each; (texts, strengths)."""
    texts, power = [], []
    if not top:
        return texts, power
    x_lo, x_hi = x_range
    xf = (np.array([t[0] for t in top]) - x_lo) / (x_hi - x_lo)
    ax.set_title(" ", fontsize=10, pad=42)  # the layout of the finished figure sets the axes' size
    frame = ax.get_window_extent(_layout(fig))
    gap = 9.5 * fig.dpi / 72.0 / frame.width  # one rotated line of 7-pt text, in axes fractions
    xs = _spread(xf, gap, 0.0, 1.0)
    for (x_line, text, p, colour, is_mode), x_text in zip(top, xs):
        t = _edge_label(
            ax,
            text,
            ((x_line - x_lo) / (x_hi - x_lo), 1.0),
            (x_text, 1.02),
            top=True,
            color=colour,
            line_color="0.4",
            gid="mode-label" if is_mode else "line-label",
        )
        t.set_in_layout(False)  # the title's pad keeps their room
        texts.append(t)
        power.append(p)
    return texts, power


def _side_labels(fig, ax, side, y_range):
    """The labels of the curves leaving the axes at the right edge, spread apart inside it; (texts,
    strengths)."""
    import matplotlib.patheffects as pe

    texts, power = [], []
    if not side:
        return texts, power
    y_lo, y_hi = y_range
    stroke = [pe.withStroke(linewidth=2.0, foreground="k")]
    yf = (np.array([s[0] for s in side]) - y_lo) / (y_hi - y_lo)
    gap = 10.0 * fig.dpi / 72.0 / ax.get_window_extent(_layout(fig)).height
    ys = _spread(yf, gap, 0.0, 0.97)
    for (_, text, p, colour, is_mode), y_text in zip(side, ys):
        t = ax.text(
            0.995,
            y_text,
            text,
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="tab:orange" if is_mode else "w",
            path_effects=stroke,
            gid="mode-label" if is_mode else "line-label",
        )
        t.set_in_layout(False)
        texts.append(t)
        power.append(p)
    return texts, power


# ----------------------------------------------------------------------------- one spectrum


def _spectrum_title(ds, config, channel) -> str:
    """The channel in words, then the configuration in words: speed, formulation, the other varied inputs
    with readable values and units (not its index)."""
    one = ds.isel(config=config)
    parts = []
    if "speed_rpm" in ds.coords:
        parts.append(f"{float(one.speed_rpm):.0f} rpm")
    if "formulation" in ds.coords:
        parts.append(f"{one.formulation.values.item()} formulation")
    elif "," not in str(ds.attrs.get("formulation", ",")):
        parts.append(f"{ds.attrs['formulation']} formulation")
    parts += [_value_text(ds, name, one[name].values.item()) for name in _varied_inputs(ds) if name != "formulation"]
    return f"{channel_words(channel)}: " + ", ".join(parts)


def plot_spectrum(
    ds,
    config=0,
    channel=DEFAULT_CHANNEL,
    *,
    label=None,
    min_above_floor=10.0,
    max_frequency_hz=None,
    ax=None,
    path=None,
):
    """Log-amplitude spectrum of configuration ``config`` (position along ``config``) in ``channel``, with
    its identified peaks marked: the paper's lines (PAPER_LINES) and every catalogue line at least
    ``min_above_floor`` times its local floor. Labels are placed strongest first where they meet no
    other label (nor the legend); a line left without room is listed under the axes instead, so every
    marked line is either labelled or listed. Lines the analysis could not resolve (``peak_resolved``
    False) get a hollow marker. ``label`` names the curve in the legend; ``ax`` draws on given axes.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result with ``spectrum`` and the line catalogue.
    config : int
        position along ``config``.
    channel : str
        the channel.
    label : str, optional
        the curve's legend label.
    min_above_floor : float
        catalogue lines at least this far above their floor are marked.
    max_frequency_hz : float, optional
        top of the frequency axis [Hz].
    ax : matplotlib.axes.Axes, optional
        the axes to draw on.
    path : str, optional
        save the figure there.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        unknown names or a configuration out of range.
    """
    _require(ds, ("spectrum", "frequency"))
    _check_channel(ds, channel)
    n_config = ds.sizes["config"]
    if isinstance(config, (bool, np.bool_)) or not isinstance(config, (int, np.integer)):
        raise InputError(f"config must be an integer position along config, got {config!r}")
    if not -n_config <= config < n_config:
        raise InputError(
            f"config {config} is out of range: the dataset has {n_config} configurations (0..{n_config - 1})"
        )
    config = int(config) % n_config
    if max_frequency_hz is not None and not max_frequency_hz > 0:
        raise InputError(f"max_frequency_hz must be positive, got {max_frequency_hz!r}")
    ok = _ok(ds)
    if not ok[config]:
        status = int(ds.status.values[config]) if "status" in ds.variables else "non-finite spectrum"
        raise InputError(f"config {config} failed (status {status}): it has no spectrum to plot")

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
        above = (
            np.asarray(one.peak_above_floor.sel(channel=channel).values, float)
            if "peak_above_floor" in ds.variables
            else np.full(len(names), np.nan)
        )
        resolved = (
            np.asarray(one.peak_resolved.values, bool) if "peak_resolved" in ds.variables else np.ones(len(names), bool)
        )
        pa = np.asarray(one.peak_amplitude.sel(channel=channel).values, float)
        lf = (
            np.asarray(one.line_frequency.values, float)
            if "line_frequency" in ds.variables
            else np.full(len(names), np.nan)
        )
        # where the fit found each line in the channel; a result without it (a hand-made or trimmed
        # dataset) marks the lines at their catalogue frequency
        pf = (
            np.asarray(one.peak_frequency.sel(channel=channel).values, float)
            if "peak_frequency" in ds.variables
            else lf
        )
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

    fig, ax = _axes_or_new(ax, (9.0, 5.4))
    ax.semilogy(freq, np.clip(amp, low, None), lw=0.8, color="C0", label=label or "amplitude spectrum")
    ax.set_xlim(freq[0], freq[-1])
    ax.set_ylim(low / 2, high * 60)
    if marks:
        f = np.array([m[0] for m in marks])
        a = np.array([m[1] for m in marks])
        res = np.array([m[3] for m in marks])
        if res.any():
            ax.plot(f[res], a[res] * 1.25, "v", ms=5, color="C3", label="identified peak")
        if (~res).any():
            ax.plot(
                f[~res],
                a[~res] * 1.25,
                "v",
                ms=5,
                mfc="none",
                color="0.3",
                label="unresolved (too close to another line)",
            )
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(_amplitude_label(ds, channel))
    ax.grid(alpha=0.3, which="major")
    legend = ax.legend(fontsize=8, loc="upper right")
    ax.set_title(_spectrum_title(ds, config, channel), fontsize=10)
    if marks:
        _label_peaks(ax, marks, legend)
    return _finish(fig, path)


def _label_peaks(ax, marks, legend):
    """Labels the marked peaks (f, a, name, resolved) without collisions; lists those left without room
    under the axes, strongest first, with their frequencies."""
    items = [(f, a * 1.45, peak_label(name), a, "k" if r else "0.35") for f, a, name, r in marks]

    def listed(missing):
        names = [f"{items[i][2]} ({marks[i][0]:.4g} Hz)" for i in sorted(missing, key=lambda k: -marks[k][1])]
        return _note_below(ax, names, f"{len(names)} more identified lines, not labelled for room (strongest first)")

    note, missing_before = None, None
    for attempt in range(4):  # the note under the axes shrinks them: place again until the unlabelled set holds
        renderer = _layout(ax.figure)
        texts, renderer = _place_above(ax, items, gid="peak-label", obstacles=[legend.get_window_extent(renderer)])
        missing = [i for i, t in enumerate(texts) if t is None]
        if missing == missing_before or attempt == 3:
            break
        missing_before = missing
        if note is not None:
            note.remove()
        note = listed(missing)
        for t in texts:
            if t is not None:
                t.remove()
    # the last note may differ in height from the one the labels were placed with: drop what now meets
    renderer = _layout(ax.figure)
    shown = [i for i, t in enumerate(texts) if t is not None]
    removed = _drop_colliding(
        [texts[i] for i in shown],
        [items[i][3] for i in shown],
        renderer,
        obstacles=[legend.get_window_extent(renderer)],
    )
    if removed or missing != missing_before:
        if note is not None:
            note.remove()
        listed(missing + [shown[k] for k in removed])


# ----------------------------------------------------------------------------- before / after


#: Lines an effect figure shows by default: the strongest of the compared configurations (_strongest_lines).
EFFECT_LINES = 9
#: How far above its floor a line must stand in one compared configuration to be among them [1] (20 dB, as
#: plot_spectrum marks lines).
EFFECT_MIN_ABOVE_FLOOR = 10.0


def _strongest_lines(ds, channel, picks, count=EFFECT_LINES) -> list[str]:
    """The ``count`` strongest lines of ``channel`` in the configurations ``picks``: the kinematic lines
    (not the natural-frequency ones) at least EFFECT_MIN_ABOVE_FLOOR above their floor in one of them,
    ranked by their largest amplitude, a line that is one with a stronger one (the same frequency in every
    compared configuration: IF_1 = Omega-OF_1) left out; in catalogue order."""
    names = [str(p) for p in ds.peak.values]
    amp = np.asarray(ds.peak_amplitude.sel(channel=channel).transpose("config", "peak").values, float)[picks]
    with np.errstate(invalid="ignore"):
        strength = np.where(np.isfinite(amp) & (amp > 0), amp, -np.inf).max(axis=0)
    keep = np.isfinite(strength)
    if "peak_kind" in ds.coords:
        keep &= ~np.isin(np.asarray(ds.peak_kind.values).astype(str), ("natural", "extra"))
    if "peak_above_floor" in ds.variables:
        above = np.asarray(ds.peak_above_floor.sel(channel=channel).transpose("config", "peak").values, float)[picks]
        keep &= (np.nan_to_num(above, nan=0.0) >= EFFECT_MIN_ABOVE_FLOOR).any(axis=0)
    hz = (
        np.asarray(ds.line_frequency.transpose("config", "peak").values, float)[picks]
        if "line_frequency" in ds.variables
        else None
    )
    chosen: list[int] = []
    for k in sorted(np.flatnonzero(keep), key=lambda k: -strength[k]):
        if hz is not None and any(np.allclose(hz[:, k], hz[:, j], rtol=1e-9, atol=0.0) for j in chosen):
            continue
        chosen.append(int(k))
        if len(chosen) == count:
            break
    return [names[k] for k in sorted(chosen)]


def plot_effect(ds, by: str, *, channel=DEFAULT_CHANNEL, peaks=None, axes=None, path=None):
    """Effect of input ``by`` (the paper's Figs. 20-23): for each of its values, grouped bars of the
    chosen peaks' amplitudes in ``channel`` (log scale, top panel) and the spectra of those
    configurations overlaid (bottom panel). ``peaks`` (a name or a list) defaults to the result's
    strongest lines: the EFFECT_LINES strongest kinematic lines of the compared configurations, each at
    least EFFECT_MIN_ABOVE_FLOOR above its floor in one of them. Each value of ``by`` must pick exactly one
    (non-failed) configuration: select one speed and one value of the other inputs first. ``axes``: two
    Axes (bars, spectra) to draw on.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.
    by : str
        the input whose effect is shown.
    channel : str
        the channel.
    peaks : str or list of str, optional
        the lines.
    axes : sequence of matplotlib.axes.Axes, optional
        two axes (bars, spectra).
    path : str, optional
        save the figure there.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        unknown names, or a value of ``by`` that does not pick one configuration.
    """
    _require(ds, ("spectrum", "frequency", "peak_amplitude"))
    _check_channel(ds, channel)
    _check_input(ds, by)
    if peaks is not None:
        names = _check_peaks(ds, peaks, ())

    ok = _ok(ds)
    if not ok.any():
        raise InputError("every configuration failed: nothing to plot")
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
            raise InputError(
                f"{hit.size} configurations have {by} = {_fmt(v)}: plot_effect compares one configuration "
                f"per value; select one speed and one value of the other inputs first"
            )
        picks.append(int(hit[0]))
    if peaks is None:
        names = _strongest_lines(ds, channel, picks)
        if not names:
            raise InputError(
                f"no line of {channel} stands {EFFECT_MIN_ABOVE_FLOOR:g} x above its floor in the compared "
                "configurations: name the lines with peaks= (--peak)"
            )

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

    fig, (ax_b, ax_s) = _axes_or_new(axes, (9.0, 7.5), n=2, name="axes", gridspec_kw={"height_ratios": [1.0, 1.1]})
    n = len(picks)
    width = 0.8 / n
    x = np.arange(len(names))
    if n > 4:  # many ordered values read best along a sequential colour map
        from matplotlib import colormaps

        colours = [colormaps["viridis"](v) for v in np.linspace(0.0, 0.92, n)]
    else:
        colours = [f"C{k}" for k in range(n)]
    numeric = np.issubdtype(ds[by].dtype, np.number)
    factor, by_unit = _display_unit(_units(ds[by]), ds[by].values[picks]) if numeric else (1.0, "")
    for k, c in enumerate(picks):
        a = amp[k]
        shown = np.isfinite(a) & (a > 0)
        heights = np.where(shown, np.maximum(a, bar_low) - bar_low, 0.0)
        # many values: the legend's title names the input once, each entry gives the value
        value = ds[by].values[c]
        text = _value_text(ds, by, value) if n <= 4 else _number(value * factor) if numeric else str(value)
        ax_b.bar(x + (k - (n - 1) / 2) * width, heights, width * 0.95, bottom=bar_low, color=colours[k], label=text)
        ax_s.semilogy(
            freq[band], np.clip(spectra[k][band], low, None), lw=0.8, color=colours[k], alpha=0.85, label=text
        )
        ok_peaks = np.isfinite(a) & (a > 0)
        pf = np.asarray(ds.peak_frequency.sel(channel=channel, peak=names).values, float)[c]
        ok_peaks &= np.isfinite(pf) & (pf <= f_top)
        if ok_peaks.any():
            ax_s.plot(pf[ok_peaks], a[ok_peaks] * 1.3, "v", ms=4, color=colours[k])
    ax_b.set_yscale("log")
    ax_b.set_ylim(bar_low, high * 3)
    ax_b.set_xticks(x, [peak_label(p) for p in names])
    ax_b.set_xlim(-0.6, len(names) - 0.4)
    ylab = _amplitude_label(ds, channel)
    ax_b.set_ylabel(ylab)
    ax_b.set_xlabel("spectral line")
    ax_b.grid(alpha=0.3, axis="y")
    ax_b.legend(
        fontsize=7,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        title=None if n <= 4 else _input_label(ds, by, unit=by_unit),
        title_fontsize=7,
    )
    ax_s.set_xlim(0.0 if freq[0] >= 0 else freq[0], f_top)
    ax_s.set_ylim(low / 2, high * 5)
    ax_s.set_xlabel("frequency [Hz]")
    ax_s.set_ylabel(ylab)
    ax_s.grid(alpha=0.3)
    if n <= 4:  # more: the colours of the bars' legend above
        ax_s.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    # the other inputs the compared configurations share (speed first)
    shared = []
    for name in _inputs(ds):
        if name == by:
            continue
        vals = ds[name].values[picks]
        if len({str(v) for v in vals}) == 1 and (name == "speed_rpm" or name in _varied_inputs(ds)):
            shared.append(f"{float(vals[0]):.0f} rpm" if name == "speed_rpm" else _value_text(ds, name, vals[0]))
    title = f"effect of the {_words(by, ds[by].attrs.get('long_name'))} on the {channel_words(channel)}"
    if shared:
        title += " at " + ", ".join(shared)
    if n_skipped:
        title += f" ({_skipped_text(n_skipped)})"
    fig.suptitle(title, fontsize=10)
    return _finish(fig, path)

"""Figure of a fitted empirical disturbance model (mwa_kernels.disturbance; Masterson et al. 2002):
the coefficients C_i against the harmonic numbers h_i, and the largest lines' amplitudes over speed
with their fitted C_i Omega^2 curves. matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ._study_common import _log_range, _stagger, _text_width_frac, peak_label

_STRIP = 0.03  # axes fraction per line of the amplified-range strip


def _check(model, family, top, axes):
    if not hasattr(model, "dataset") or not hasattr(model, "table") or not hasattr(model, "amplitudes"):
        raise InputError(f"model is a {type(model).__name__}: must be a DisturbanceModel (fit_disturbance_model)")
    if getattr(model, "n_wheels", 1) > 1:  # one wheel's lines per figure
        raise InputError(
            f"model holds {model.n_wheels} wheels: plot one of them, model.wheel(k) or model.plot(wheel=k)"
        )
    if family not in model.families:
        raise InputError(f"family = {family!r} is not in this model: must be one of {list(model.families)}")
    if isinstance(top, bool) or not isinstance(top, (int, np.integer)) or top < 1:
        raise InputError(f"top = {top!r} is out of range: must be an integer >= 1")
    if axes is not None:
        try:
            n = len(axes)
        except TypeError:
            n = 1
        if n != 2 or not all(hasattr(ax, "plot") for ax in axes):
            raise InputError(f"axes = {axes!r} is not valid: must be two matplotlib Axes (coefficients, speeds)")


def _bands(speed, flag):
    """(low, high) [rpm] of the contiguous flagged runs of ``speed`` (sorted), each widened by half the
    median speed step so that a one-speed run still shows."""
    half = 0.5 * float(np.median(np.diff(speed))) if speed.size > 1 else 0.5
    out, i = [], 0
    while i < speed.size:
        if flag[i]:
            j = i
            while j + 1 < speed.size and flag[j + 1]:
                j += 1
            out.append((speed[i] - half, speed[j] + half, i, j))
            i = j + 1
        else:
            i += 1
    return out


def plot_disturbance_model(model, *, family: str = "radial_force", top: int = 6, axes=None):
    """Two panels for ``family`` of a DisturbanceModel. Left: C_i against h_i as stems on a log scale,
    the ``top`` largest labelled. Right: for those lines, the amplitude at each speed (filled markers:
    used in the fit; hollow: not used, i.e. failed, not separable) and the fitted C_i Omega^2 curve,
    the amplified speed ranges (A / (C Omega^2) > the model's amplification_factor) as bars in the
    line's colour along the top, each with its largest ratio. ``axes``: two Axes to draw into (default a new figure).
    Returns the Figure.

    Parameters
    ----------
    model : DisturbanceModel
        a fitted model (mk.disturbance.fit_disturbance_model).
    family : str
        the load family.
    top : int
        the largest lines drawn over speed.
    axes : sequence of matplotlib.axes.Axes, optional
        two axes to draw into.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        a family the model lacks, or a bad ``top``.
    """
    _check(model, family, top, axes)
    table = model.table(family)
    if table.empty:
        raise InputError(f"family {family!r} has no fitted line: nothing to plot")
    ds = model.dataset
    factor = float(ds.attrs.get("amplification_factor", 2.0))
    unit_c = str(ds["coefficient_unit"].sel(family=family).values)
    unit_a = str(ds["amplitude_unit"].sel(family=family).values)
    label = family.replace("_", " ")
    shown = table.head(int(top))

    if axes is None:
        from ._study_common import _new_figure

        fig, axes = _new_figure((12.0, 4.8), 1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    ax_c, ax_s = axes
    fig = ax_c.figure
    colours = {line: f"C{k % 10}" for k, line in enumerate(shown.line)}

    # ------------------------------------------------------------------ left: C against h
    c = table.C.to_numpy(float)
    h = table.h.to_numpy(float)
    low, high = _log_range(c, decades=6.0)
    bottom = low / 2
    visible = c >= bottom
    grey = visible & ~table.line.isin(colours).to_numpy()
    ax_c.vlines(h[grey], bottom, c[grey], color="0.7", lw=1.0)
    ax_c.plot(h[grey], c[grey], "o", ms=3, color="0.6", label="other lines")
    for _, row in shown.iterrows():
        colour = colours[row.line]
        ax_c.vlines(row.h, bottom, row.C, color=colour, lw=1.6)
        ax_c.plot(row.h, row.C, "o", ms=6, color=colour)
    ax_c.set_yscale("log")
    ax_c.set_ylim(bottom, high * 6)
    h_lo, h_hi = float(np.nanmin(h[visible])), float(np.nanmax(h[visible]))
    pad = 0.05 * max(h_hi - h_lo, 1.0)
    ax_c.set_xlim(max(0.0, h_lo - pad), h_hi + pad)
    texts = [peak_label(line) for line in shown.line]
    xfrac = (shown.h.to_numpy(float) - (h_lo - pad)) / (h_hi - h_lo + 2 * pad)
    levels = _stagger(xfrac, np.array([_text_width_frac(ax_c, t, 8) for t in texts]))
    for (_, row), text, level in zip(shown.iterrows(), texts, levels):
        ax_c.annotate(
            text,
            xy=(row.h, row.C),
            xytext=(0, 5 + 10 * level),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=8,
            color=colours[row.line],
            gid="line-label",
        )
    ax_c.set_xlabel("harmonic number h = line frequency / wheel speed frequency [-]")
    ax_c.set_ylabel(f"coefficient C of A = C Ω² [{unit_c}]")
    ax_c.set_title(f"{label}: empirical model A = C Ω², {len(table)} lines", fontsize=10)
    ax_c.grid(alpha=0.3, which="major")

    # ------------------------------------------------------------------ right: amplitude over speed
    amplitudes = model.amplitudes.sel(family=family)
    speed_all = np.asarray(ds["speed_rpm"].values, float)
    order = np.argsort(speed_all, kind="stable")
    speed_all = speed_all[order]
    finite_speed = speed_all[np.isfinite(speed_all)]
    grid = np.linspace(max(float(finite_speed.min()), 0.0), float(finite_speed.max()), 300)
    omega2 = (2 * np.pi * grid / 60.0) ** 2
    amp_values, bands = [], {}
    for _, row in shown.iterrows():
        colour = colours[row.line]
        a = np.asarray(amplitudes.sel(line=row.line).values, float)[order]
        used = np.asarray(amplitudes.usable.sel(line=row.line).values, bool)[order]
        ratio = np.asarray(ds["model_ratio"].sel(family=family, line=row.line).values, float)[order]
        amp_values.append(a)
        ax_s.plot(
            grid,
            row.C * omega2,
            "-",
            lw=1.3,
            color=colour,
            label=f"{peak_label(row.line)}  h = {row.h:.4g}, C = {row.C:.3g} {unit_c}",
        )
        ax_s.plot(speed_all[used], a[used], "o", ms=4, color=colour)
        other = ~used & np.isfinite(a) & (a > 0)
        if other.any():
            ax_s.plot(speed_all[other], a[other], "o", ms=4, mfc="none", color=colour)
        s_used, q_used = speed_all[used], ratio[used]
        runs = [(lo, hi, float(q_used[i : j + 1].max())) for lo, hi, i, j in _bands(s_used, q_used > factor)]
        if runs:
            bands[row.line] = runs
    # amplified ranges as bars in a strip along the top, one row per amplified line: full-height
    # shading of several lines would hide the points
    strip = _STRIP * len(bands)
    a_low, a_high = _log_range(np.concatenate(amp_values + [np.asarray(shown.C, float) * omega2.max()]), decades=7.0)
    a_low /= 2
    a_top = 10 ** (np.log10(a_low) + np.log10(a_high * 2 / a_low) / (1 - strip))
    ax_s.set_yscale("log")
    ax_s.set_ylim(a_low, a_top)
    for k, (line, runs) in enumerate(bands.items()):
        y_mid = 1 - (k + 0.5) * _STRIP
        for lo, hi, q in runs:
            ax_s.axvspan(
                lo,
                hi,
                ymin=y_mid - 0.35 * _STRIP,
                ymax=y_mid + 0.35 * _STRIP,
                color=colours[line],
                lw=0,
                gid="amplified",
            )
            ax_s.text(
                hi,
                y_mid,
                f" ×{q:.0f}" if q >= 10 else f" ×{q:.2g}",
                transform=ax_s.get_xaxis_transform(),
                ha="left",
                va="center",
                fontsize=6.5,
                color=colours[line],
                clip_on=True,
            )
    if strip:
        ax_s.axhline(a_top / (a_top / a_low) ** strip, color="0.6", lw=0.5)
    ax_s.set_xlim(grid[0], grid[-1] * 1.02)
    ax_s.set_xlabel("wheel speed [rpm]")
    ax_s.set_ylabel(f"{label} amplitude [{unit_a}]")
    ax_s.set_title(
        f"largest {len(shown)} lines: points per speed, fitted C Ω² curves; bars at the top: amplified > ×{factor:g}",
        fontsize=10,
    )
    ax_s.grid(alpha=0.3, which="major")
    from matplotlib.lines import Line2D

    handles, labels = ax_s.get_legend_handles_labels()
    handles.append(Line2D([], [], ls="none", marker="o", mfc="none", color="0.3"))
    labels.append("not used in the fit (failed, not separable)")
    ax_s.legend(handles, labels, fontsize=7, loc="lower right")
    return fig

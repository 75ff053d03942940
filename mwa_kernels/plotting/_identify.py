"""Figure of a wheel identified from a test campaign (the REPORT dataset of ``mwa identify --report``,
``Identification.dataset``): the measured line amplitudes against the identified wheel's predicted ones
over speed for the strongest lines, and the identified waviness spectrum of each surface with its
standard uncertainty. It reads the REPORT dataset only (plotting imports no analysis layer).
matplotlib is imported only when a figure is drawn, and no backend is chosen."""

from __future__ import annotations

import re

import numpy as np

from .._errors import InputError
from ._study_common import (
    DEFAULT_CHANNEL,
    _amplitude_label,
    _channel_unit,
    _display_unit,
    _finish,
    _log_range,
    _new_figure,
    _number,
    channel_quantity,
    peak_label,
)

#: The REPORT variables the figure reads.
REQUIRED = (
    "speed_rpm",
    "measured_amplitude",
    "measured_floor",
    "predicted_amplitude",
    "estimate",
    "standard_uncertainty",
    "observable",
)
_HARMONIC = re.compile(r"^(?P<surface>[a-z][a-z_]*?)_(?P<order>\d+)$")
_SURFACE_WORDS = {
    "inner_radial": "inner race, radial",
    "outer_radial": "outer race, radial",
    "inner_axial": "inner race, axial",
    "outer_axial": "outer race, axial",
    "ball": "balls",
}
_WHEEL_SYMBOLS = {"static_imbalance": "U_s", "dynamic_imbalance": "U_d", "preload": "F_a"}


def _check(report, top, ax, fig):
    import xarray as xr

    if not isinstance(report, xr.Dataset):
        raise InputError(
            f"report is a {type(report).__name__}: must be the REPORT dataset of an identification "
            "(Identification.dataset, or the file of mwa identify --report)"
        )
    missing = [n for n in REQUIRED if n not in report.variables]
    if missing or "parameter" not in report.dims or "record" not in report.dims:
        raise InputError(
            f"report lacks {missing or ['the record and parameter dimensions']}: not the REPORT dataset of an "
            f"identification (needs {list(REQUIRED)} on the dims record, peak, channel, parameter)"
        )
    if isinstance(top, bool) or not isinstance(top, (int, np.integer)) or top < 1:
        raise InputError(f"top = {top!r} is out of range: must be an integer >= 1")
    if ax is not None and fig is not None:
        raise InputError("ax and fig are both given: draw either on two Axes (ax) or on a new pair in a figure (fig)")
    if ax is not None:
        axes = list(ax) if np.iterable(ax) else [ax]
        if len(axes) != 2 or not all(hasattr(a, "plot") and hasattr(a, "figure") for a in axes):
            raise InputError(f"ax = {ax!r} is not valid: must be two matplotlib Axes (lines over speed, spectrum)")
    if fig is not None and not hasattr(fig, "subplots"):
        raise InputError(f"fig = {fig!r} is not valid: must be a matplotlib Figure or SubFigure")


def _channel(report, channel):
    valid = [str(c) for c in report["channel"].values]
    if channel is None:
        return DEFAULT_CHANNEL if DEFAULT_CHANNEL in valid else valid[0]
    if channel not in valid:
        raise InputError(f"channel = {channel!r} is not in the report: must be one of {valid}")
    return channel


def strongest_lines(report, channel: str, top: int) -> list[str]:
    """The ``top`` lines of ``report`` with the largest measured amplitude above its floor in ``channel``
    at any record, strongest first (lines never above their floor are left out).

    Parameters
    ----------
    report : xarray.Dataset
        the REPORT dataset of an identification.
    channel : str
        the channel.
    top : int
        how many lines.

    Returns
    -------
    list of str
        the lines' names.
    """
    measured = np.asarray(report["measured_amplitude"].sel(channel=channel).transpose("record", "peak").values, float)
    floor = np.asarray(report["measured_floor"].sel(channel=channel).transpose("record", "peak").values, float)
    above = np.isfinite(measured) & (measured > np.nan_to_num(floor, nan=0.0)) & (measured > 0)
    score = np.where(above, measured, -np.inf).max(axis=0, initial=-np.inf)
    names = [str(p) for p in report["peak"].values]
    ranked = [k for k in np.argsort(-score, kind="stable") if np.isfinite(score[k])]
    return [names[k] for k in ranked[:top]]


def _draw_lines(ax, report, channel, top):
    shown = strongest_lines(report, channel, top)
    speed = np.asarray(report["speed_rpm"].values, float)
    order = np.argsort(speed, kind="stable")
    speed = speed[order]
    adequacy = report["line_adequacy"] if "line_adequacy" in report else None
    values, below = [], False
    for k, name in enumerate(shown):
        colour = f"C{k % 10}"
        line = report.sel(peak=name, channel=channel)
        measured = np.asarray(line["measured_amplitude"].values, float)[order]
        floor = np.asarray(line["measured_floor"].values, float)[order]
        predicted = np.asarray(line["predicted_amplitude"].values, float)[order]
        above = np.isfinite(measured) & (measured > np.nan_to_num(floor, nan=0.0))
        q = float(adequacy.sel(peak=name)) if adequacy is not None else np.nan
        label = peak_label(name) + (f"  (adequacy {q:.2g})" if np.isfinite(q) else "")
        ax.plot(speed, predicted, "-", lw=1.3, color=colour, label=label, gid="predicted")
        ax.plot(speed[above], measured[above], "o", ms=4.5, color=colour, gid="measured")
        if (~above & np.isfinite(floor)).any():  # at or below its floor: the floor bounds it
            ax.plot(speed[~above], floor[~above], "v", ms=4.5, mfc="none", color=colour, gid="floor")
            below = True
        values += [measured[above], predicted, floor[~above]]
    unit = _channel_unit(report, channel)
    if shown:
        low, high = _log_range(np.concatenate(values), decades=5.0)
        ax.set_yscale("log")
        ax.set_ylim(low / 2, high * 2)
        from matplotlib.lines import Line2D

        handles, labels = ax.get_legend_handles_labels()
        handles += [Line2D([], [], ls="none", marker="o", color="0.3"), Line2D([], [], ls="-", color="0.3")]
        labels += ["measured", "predicted (identified wheel)"]
        if below:
            handles.append(Line2D([], [], ls="none", marker="v", mfc="none", color="0.3"))
            labels.append("at or below its floor: the floor")
        ax.legend(handles, labels, fontsize=7, loc="best")
    else:
        ax.text(0.5, 0.5, "no line above its floor in this channel", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("wheel speed (estimated from the record) [rpm]")
    ax.set_ylabel(_amplitude_label(report, channel) if unit else f"{channel_quantity(channel)} amplitude")
    ax.set_title(f"{channel}: the {len(shown)} strongest lines, measured and predicted", fontsize=10)
    ax.grid(alpha=0.3, which="major")
    return shown


def _parameter_unit(report, name: str) -> str:
    if "parameter_unit" in report.variables:
        return str(report["parameter_unit"].sel(parameter=name).values)
    return str(report["estimate"].attrs.get("units", ""))


def _harmonics(report):
    """{surface: [(order, parameter name)]} of the waviness parameters (labels <surface>_<order>), and the
    other (wheel) parameters' names, in the report's order."""
    surfaces: dict[str, list[tuple[int, str]]] = {}
    others = []
    for name in (str(p) for p in report["parameter"].values):
        match = _HARMONIC.match(name)
        if match and _parameter_unit(report, name) == "m":
            surfaces.setdefault(match["surface"], []).append((int(match["order"]), name))
        else:
            others.append(name)
    return surfaces, others


def _estimate_text(name: str, value: float, sigma: float, unit: str) -> str:
    factor, shown = _display_unit(unit, [value, sigma])
    symbol = _WHEEL_SYMBOLS.get(name, name.replace("_", " "))
    if not np.isfinite(value):
        return f"{symbol}: not observable"
    return f"{symbol} = {_number(value * factor)} ± {sigma * factor:.2g} {shown}".rstrip()


def _draw_spectrum(ax, report):
    surfaces, others = _harmonics(report)
    estimate = report["estimate"]
    sigma = report["standard_uncertainty"]
    observable = report["observable"]
    every = [n for items in surfaces.values() for _, n in items]
    values = [float(estimate.sel(parameter=n)) + float(sigma.sel(parameter=n)) for n in every]
    factor, unit = _display_unit("m", values)
    width = 0.7 / max(len(surfaces), 1)
    hidden = []
    for k, (surface, items) in enumerate(surfaces.items()):
        colour = f"C{k % 10}"
        offset = (k - (len(surfaces) - 1) / 2) * width
        seen = [(o, n) for o, n in items if bool(observable.sel(parameter=n))]
        unseen = [o for o, n in items if not bool(observable.sel(parameter=n))]
        if seen:
            orders = np.array([o for o, _ in seen], float)
            a = np.array([float(estimate.sel(parameter=n)) for _, n in seen]) * factor
            u = np.array([float(sigma.sel(parameter=n)) for _, n in seen]) * factor
            bars = ax.errorbar(
                orders + offset,
                a,
                yerr=np.nan_to_num(u),
                fmt="o",
                ms=5,
                capsize=2.5,
                lw=1.2,
                color=colour,
                label=_SURFACE_WORDS.get(surface, surface.replace("_", " ")),
            )
            bars.lines[0].set_gid(f"estimate-{surface}")  # the markers: a container has no gid
            ax.vlines(orders + offset, 0.0, a, color=colour, lw=0.6, alpha=0.5)
        if unseen:
            ax.plot(
                np.array(unseen, float) + offset,
                np.zeros(len(unseen)),
                "x",
                ms=5,
                color=colour,
                alpha=0.6,
                gid=f"unobservable-{surface}",
            )
            hidden += [f"{surface}_{o}" for o in unseen]
    if every:
        ax.axhline(0.0, color="0.5", lw=0.6)
        high = np.nanmax(np.concatenate([[0.0], np.asarray(values, float) * factor]))
        # head room over the largest bar for the box of the wheel's estimates and the legend
        ax.set_ylim(min(0.0, ax.get_ylim()[0]), 1.45 * high if high > 0 else 1.0)
        handles, labels = ax.get_legend_handles_labels()
        if hidden:
            from matplotlib.lines import Line2D

            handles.append(Line2D([], [], ls="none", marker="x", color="0.4"))
            labels.append(f"not observable ({len(hidden)}: no line above its floor, or shared)")
        ax.legend(handles, labels, fontsize=7, loc="upper right")
        ax.xaxis.get_major_locator().set_params(integer=True)
    else:
        ax.text(0.5, 0.5, "no waviness harmonic identified", ha="center", va="center", transform=ax.transAxes)
    texts = [
        _estimate_text(n, float(estimate.sel(parameter=n)), float(sigma.sel(parameter=n)), _parameter_unit(report, n))
        for n in others
    ]
    if texts:
        ax.text(
            0.02,
            0.97,
            "\n".join(texts),
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=8,
            gid="wheel-estimates",
            bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="0.7", alpha=0.9),
        )
    ax.set_xlabel("waviness order [-]")
    ax.set_ylabel(f"identified waviness amplitude [{unit}]")
    ax.set_title("identified spectrum: bars ± 1 standard uncertainty", fontsize=10)
    ax.grid(alpha=0.3, which="major")


def plot_identification(report, *, ax=None, fig=None, top: int = 6, channel: str | None = None, path=None):
    """Two panels of an identification's REPORT dataset. Left: for the ``top`` strongest lines in
    ``channel`` (the largest measured amplitude above its floor at any record), the measured amplitude
    at each record's estimated speed (filled markers; a hollow triangle at the floor where the line is at
    or below it) and the identified wheel's predicted amplitude (a line through the records), each line's
    adequacy (RMS normalised residual, 1 = within its noise) in the legend. Right: the identified
    waviness amplitude per order of each surface with ± 1 standard uncertainty bars, the orders the data
    cannot see marked x on the axis, and the wheel's other estimates (the imbalances, the preload) with
    their uncertainties in a box.

    Parameters
    ----------
    report : xarray.Dataset
        the REPORT dataset (``Identification.dataset``, or ``mwa identify --report REPORT.nc`` read back
        with ``mk.io.read_dataset``).
    ax : sequence of two matplotlib.axes.Axes, optional
        the axes to draw on (lines over speed, spectrum); default a new figure.
    fig : matplotlib.figure.Figure or SubFigure, optional
        a figure to draw two new axes in (instead of ``ax``).
    top : int
        the strongest lines drawn over speed, >= 1.
    channel : str, optional
        the channel of the left panel (default interface_Fy when the report has it, else its first).
    path : str or os.PathLike, optional
        save the figure there.

    Returns
    -------
    matplotlib.figure.Figure
        the figure (the parent of ``ax`` or ``fig`` when given).

    Raises
    ------
    ValueError
        a dataset that is not a REPORT, a bad ``top``, ``channel``, ``ax`` or ``fig``.
    """
    _check(report, top, ax, fig)
    channel = _channel(report, channel)
    if ax is not None:
        ax_lines, ax_spectrum = list(ax)
    elif fig is not None:
        ax_lines, ax_spectrum = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.25, 1.0]})
    else:
        fig, (ax_lines, ax_spectrum) = _new_figure((12.5, 4.8), 1, 2, gridspec_kw={"width_ratios": [1.25, 1.0]})
    _draw_lines(ax_lines, report, channel, int(top))
    _draw_spectrum(ax_spectrum, report)
    return _finish(ax_lines.figure, path)

"""Figure of a measured waviness profile and its harmonic reconstruction (bearing/_profile.py): a polar
plot (the deviation magnified about a base circle, as roundness charts draw it) and the unrolled profile
against the angle. matplotlib is imported only when a figure is drawn; no backend is chosen."""

from __future__ import annotations

import numpy as np

from .._errors import InputError


def _check_axes(ax):
    if ax is None:
        return None
    try:
        polar, flat = ax
    except (TypeError, ValueError):
        raise InputError(
            f"ax = {ax!r} is not valid: must be two matplotlib Axes (a polar one, then a cartesian one)"
        ) from None
    if not (hasattr(polar, "plot") and hasattr(flat, "plot") and getattr(polar, "name", "") == "polar"):
        raise InputError("ax must be two matplotlib Axes, the first polar (projection='polar')")
    return polar, flat


def plot_profile(profile, fit, *, ax=None, title: str | None = None):
    """Draw ``profile`` (io.Profile) with ``fit`` (bearing.ProfileFit): the measured deviation less the
    removed orders (mean, and those below the fitted range), and its reconstruction from the kept
    harmonics, polar and unrolled, in um. ``ax``: two Axes (polar, cartesian) to draw in; default a new
    Figure. Returns the Figure.

    Parameters
    ----------
    profile : Profile
        the measured profile (``io.read_profile``).
    fit : ProfileFit
        its fit (``bearing.fit_profile``).
    ax : sequence of matplotlib.axes.Axes or None
        (polar, cartesian) Axes to draw in; None: a new Figure.
    title : str or None
        the figure's title; None or "": none.

    Returns
    -------
    matplotlib.figure.Figure
        the figure drawn in.

    Raises
    ------
    ValueError
        ``ax`` not two Axes, the first polar.
    """
    axes = _check_axes(ax)
    if axes is None:
        from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global figure left open

        fig = Figure(figsize=(11.0, 4.6), layout="constrained")
        polar = fig.add_subplot(1, 2, 1, projection="polar")
        flat = fig.add_subplot(1, 2, 2)
    else:
        polar, flat = axes
        fig = flat.figure
    order = np.argsort(profile.angle)
    angle = profile.angle[order]
    removed = fit.evaluate(angle, with_removed=True) - fit.evaluate(angle)  # mean and the low orders
    measured = (profile.deviation[order] - removed) * 1e6
    dense = np.linspace(0.0, 2.0 * np.pi, max(2048, 16 * int(fit.order_range[1])) + 1)
    rebuilt = fit.evaluate(dense) * 1e6
    span = float(max(np.ptp(measured), np.ptp(rebuilt), 1e-12))
    base = 2.0 * span  # the base circle: the profile, magnified, drawn around it
    polar.plot(
        np.append(angle, angle[0] + 2 * np.pi),
        base + np.append(measured, measured[0]),
        ".",
        ms=2.5,
        color="0.45",
        label="measured",
    )
    polar.plot(dense, base + rebuilt, "-", lw=1.0, color="C3", label="harmonics")
    polar.plot(dense, np.full_like(dense, base), ":", lw=0.6, color="0.6")
    polar.set_ylim(0.0, base + 1.2 * max(np.max(measured), np.max(rebuilt)))
    polar.set_yticklabels([])
    polar.set_title(f"polar: the deviation about a base circle, {span:.3g} um peak to peak", fontsize=9)
    flat.plot(np.degrees(angle), measured, ".", ms=2.5, color="0.45", label="measured, less the removed orders")
    flat.plot(
        np.degrees(dense),
        rebuilt,
        "-",
        lw=1.0,
        color="C3",
        label=f"{fit.orders.size} harmonics, orders {fit.order_range[0]}-{fit.order_range[1]}",
    )
    flat.set_xlim(0.0, 360.0)
    flat.set_xticks(np.arange(0, 361, 60))
    flat.set_xlabel("angle [deg]")
    flat.set_ylabel("deviation [um]")
    flat.grid(alpha=0.3)
    flat.legend(fontsize=8, loc="upper right")
    removed_text = ", ".join(f"order {n}: {a * 1e6:.3g} um" for n, a, _ in fit.removed)
    flat.set_title(
        f"residual RMS {fit.residual_rms * 1e6:.3g} um; removed: mean {fit.mean * 1e6:.3g} um"
        + (f", {removed_text}" if removed_text else ""),
        fontsize=9,
    )
    if title:
        fig.suptitle(title)
    return fig

"""The power spectral density of a channel with its cumulative RMS (docs/disturbance.md, Spectral
densities). matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ._study_common import DEFAULT_CHANNEL, _axes_or_new, _finish, channel_words


def plot_psd(
    ds, config: int = 0, channel: str = DEFAULT_CHANNEL, *, max_frequency_hz: float | None = None, ax=None, path=None
):
    """One-sided PSD (log scale, left axis) and cumulative RMS over frequency (right axis) of ``channel``
    for configuration ``config`` of a dataset with ``psd`` and ``cumulative_rms`` (a study with
    spectrum.psd = true, or ``mwa simulate --psd -o``). ``ax``: the axes to draw on (default a new
    figure); ``path``: save the figure there. Returns the figure.

    Parameters
    ----------
    ds : xarray.Dataset
        a dataset with ``psd`` and ``cumulative_rms``.
    config : int
        position along ``config``.
    channel : str
        the channel.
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
        a dataset without a PSD, or unknown names.
    """
    for name in ("psd", "cumulative_rms"):
        if name not in ds:
            raise InputError(
                f"the dataset has no {name!r}: run the study with spectrum.psd = true (or mwa simulate --psd -o OUT.nc)"
            )
    if channel not in ds.channel.values:
        raise InputError(f"channel = {channel!r} is not in the dataset (channels: {', '.join(ds.channel.values)})")
    if not 0 <= config < ds.sizes["config"]:
        raise InputError(f"config = {config} is out of range: must be in [0, {ds.sizes['config'] - 1}]")
    one = ds.isel(config=config).sel(channel=channel)
    unit = str(ds.channel_unit.sel(channel=channel).values) if "channel_unit" in ds.coords else ""
    frequency = one.psd_frequency.values
    keep = frequency > 0 if max_frequency_hz is None else (frequency > 0) & (frequency <= max_frequency_hz)
    fig, ax = _axes_or_new(ax, (9.0, 4.5))
    density = np.asarray(one.psd.values, float)[keep]
    ax.semilogy(frequency[keep], np.where(density > 0, density, np.nan), color="C0", lw=0.9)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"power spectral density [{unit}²/Hz]", color="C0")
    ax.grid(True, which="both", alpha=0.3)
    right = ax.twinx()
    right.plot(frequency[keep], np.asarray(one.cumulative_rms.values, float)[keep], color="C3", lw=1.4)
    right.set_ylabel(f"cumulative RMS from 0 Hz [{unit}]", color="C3")
    right.set_ylim(bottom=0)
    speed = float(one.speed_rpm) if "speed_rpm" in one.coords else float("nan")
    attrs = ds.psd.attrs
    ax.set_title(  # two lines: one is wider than the axes of a figure of the usual size, and is clipped
        f"{channel_words(channel)} at {speed:g} rpm:\nWelch PSD ({attrs.get('window', '')} window, "
        f"{attrs.get('bin_hz', float('nan')):.3g} Hz bins) and cumulative RMS"
    )
    return _finish(fig, path)

"""``mwa plot DATASET.nc --kind KIND``: which figure a result dataset gets, and the reductions it needs
first (a Campbell result, a sensitivity map, tolerance statistics: linear and study compute them); the
figures themselves are plotting's, which imports no analysis layer. Its messages name the command's
flags (``--kind``, ``--peak``, ``--by``)."""

from __future__ import annotations

from ._errors import InputError
from ._status import Status
from .plotting import DEFAULT_CHANNEL

#: The figures ``mwa plot --kind`` draws of a result dataset.
PLOT_KINDS = ("campbell", "waterfall", "spectrum", "psd", "effect", "map", "mc")


def _need(kind: str, **given) -> None:
    for name, value in given.items():
        if value is None:
            raise InputError(f"--kind {kind} needs --{name.replace('_', '-')}")


#: The plot kinds that take --peak (the line they draw; every other kind refuses it), not the kinds of
#: catalogue lines (spectra.PEAK_KINDS).
PLOT_KINDS_TAKING_PEAK = ("effect", "map", "mc")


def _one_per_value(ds, by: str):
    """study.one_at_a_time, its message naming --by: the base configurations of a comparison over ``by``."""
    from .study import one_at_a_time

    return one_at_a_time(ds, by, name="--by")


def study_figure(
    ds,
    kind: str,
    path,
    *,
    channel: str = DEFAULT_CHANNEL,
    config: int = 0,
    peak: str | None = None,
    by: str | None = None,
    x: str | None = None,
    y: str | None = None,
    limit: float | None = None,
    max_frequency_hz: float | None = None,
    cdf: bool = False,
    ax=None,
):
    """Draw figure ``kind`` (PLOT_KINDS) of dataset ``ds`` to ``path`` (None: not saved); returns the Figure.
    ``peak`` is the line an effect (comma-separated names: several), map or mc figure shows; the other
    kinds refuse it rather than ignore it, and every kind but mc refuses ``cdf``. ``ax``: the axes to
    draw on (an effect figure takes two: bars, spectra).

    Parameters
    ----------
    ds : xarray.Dataset
        a result dataset.
    kind : str
        one of PLOT_KINDS.
    path : str or None
        where to save the figure.
    channel : str
        the channel.
    config : int
        configuration of a spectrum or psd figure.
    peak : str, optional
        the line(s) of an effect, map or mc figure.
    by : str, optional
        input of an effect or waterfall figure.
    x : str, optional
        input along x of a map.
    y : str, optional
        input along y of a map.
    limit : float, optional
        amplitude limit of an mc figure.
    max_frequency_hz : float, optional
        top of the frequency axis [Hz].
    cdf : bool
        an mc figure as the empirical CDF.
    ax : matplotlib.axes.Axes, optional
        the axes to draw on.

    Returns
    -------
    matplotlib.figure.Figure
        the figure.

    Raises
    ------
    ValueError
        an unknown kind, or options the kind does not take.
    """
    if kind not in PLOT_KINDS:
        raise InputError(f"--kind {kind!r} is not valid (valid: {', '.join(PLOT_KINDS)})")
    if peak is not None and kind not in PLOT_KINDS_TAKING_PEAK:
        raise InputError(
            f"--kind {kind} does not use --peak (only {', '.join(PLOT_KINDS_TAKING_PEAK)} do): drop --peak {peak}"
        )
    if cdf and kind != "mc":
        raise InputError(f"--kind {kind} does not use --cdf (only mc does)")
    is_campbell = "frequency_hz" in ds and "mode" in ds.dims
    if (kind == "campbell") != is_campbell:
        raise InputError(
            f"--kind {kind} does not fit this dataset ({'a Campbell' if is_campbell else 'a response'} "
            f"study: use {'--kind campbell' if is_campbell else 'waterfall, spectrum, psd, effect, map or mc'})"
        )
    from .plotting import _study, _study_maps
    from .plotting._study_common import channel_quantity, channel_words, peak_label

    if kind == "campbell":
        from .linear import Campbell

        return Campbell(ds).plot(path, max_frequency_hz=max_frequency_hz, ax=ax)
    if kind == "waterfall":
        by = by or "speed_rpm"
        return _study.plot_waterfall(
            _one_per_value(ds, by), channel, by=by, max_frequency_hz=max_frequency_hz, ax=ax, path=path
        )
    if kind == "spectrum":
        return _study.plot_spectrum(ds, config, channel, max_frequency_hz=max_frequency_hz, ax=ax, path=path)
    if kind == "psd":
        from .plotting import plot_psd

        return plot_psd(ds, config, channel, max_frequency_hz=max_frequency_hz, ax=ax, path=path)
    if kind == "effect":
        _need(kind, by=by)
        peaks = None if peak is None else [p.strip() for p in str(peak).split(",") if p.strip()]
        return _study.plot_effect(_one_per_value(ds, by), by, channel=channel, peaks=peaks, axes=ax, path=path)
    from .study import sensitivity_map, tolerance_statistics

    if kind == "map":
        _need(kind, x=x, y=y, peak=peak)
        grid = sensitivity_map(ds, x, y, peak, channel)
        grid.attrs["long_name"] = f"{peak_label(peak)} line, {channel_quantity(channel)}: single-sided peak amplitude"
        title = f"{peak_label(peak)} line of the {channel_words(channel)}"
        return _study_maps.plot_map(grid, ax=ax, path=path, title=title)
    _need(kind, peak=peak)
    if peak not in ds.peak.values:
        raise InputError(f"--peak {peak!r} is not in this dataset's catalogue (e.g. {', '.join(ds.peak.values[:6])})")
    values = ds.peak_amplitude.sel(peak=peak, channel=channel)
    unit = (
        str(ds.channel_unit.sel(channel=channel).values)
        if "channel_unit" in ds.coords
        else values.attrs.get("units", "")
    )
    values.attrs = {
        "units": unit,
        "long_name": f"{peak_label(peak)} line, {channel_quantity(channel)}: single-sided peak amplitude",
    }
    stats = tolerance_statistics(values.values, limit=limit)
    percentiles = {float(p): float(v) for p, v in zip(stats["percentiles"], stats["value"])}
    intervals = {
        float(p): (float(lo), float(hi)) for p, lo, hi in zip(stats["percentiles"], stats["lower"], stats["upper"])
    }
    exceed = None
    if stats["exceedance"] is not None:
        e = stats["exceedance"]
        exceed = (e["probability"], e["lower"], e["upper"])
    return _study_maps.plot_distribution(
        values,
        percentiles=percentiles,
        intervals=intervals,
        confidence=stats["confidence"],
        limit=limit,
        exceed_probability=exceed,
        cdf=cdf,
        ax=ax,
        path=path,
        title=f"{peak_label(peak)} line of the {channel_words(channel)}: {stats['n']} wheels"
        + _excluded_text(ds, stats["n_excluded"]),
    )


def _excluded_text(ds, n_excluded: int) -> str:
    """Why wheels are left out of an mc figure: failed runs (status not 0), and wheels whose sources cannot
    make the line (a NaN amplitude, spectra.restrict_to_sources) told apart."""
    failed = int((ds.status.values != Status.CONVERGED).sum()) if "status" in ds else 0
    absent = max(n_excluded - failed, 0)
    parts = ([f"{failed} failed"] if failed else []) + ([f"{absent} without the line"] if absent else [])
    return f" ({', '.join(parts)})" if parts else ""

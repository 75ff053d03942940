"""One figure of a result dataset by kind (``mwa plot``): picks the plot and the reduction it needs."""

from __future__ import annotations

import numpy as np

KINDS = ("campbell", "waterfall", "spectrum", "psd", "effect", "map", "mc")


def _need(kind: str, **given) -> None:
    for name, value in given.items():
        if value is None:
            raise ValueError(f"--kind {kind} needs --{name.replace('_', '-')}")


def _one_per_value(ds, by: str):
    """The configurations where every other varied input keeps its value at config 0 (the base of a
    one-at-a-time comparison), so that each value of ``by`` picks one configuration."""
    if by not in ds.coords or ds[by].dims != ("config",):
        inputs = [k for k, c in ds.coords.items() if c.dims == ("config",) and k != "config"]
        raise ValueError(f"--by {by!r} is not an input of this dataset (inputs: {', '.join(inputs)})")
    keep = np.ones(ds.sizes["config"], bool)
    for name, coord in ds.coords.items():
        if name in (by, "config") or coord.dims != ("config",):
            continue
        values = coord.values
        if len(set(values.tolist())) > 1:
            keep &= values == values[0]
    return ds.isel(config=np.nonzero(keep)[0])


def study_figure(ds, kind: str, path, *, channel: str = "bearing_Fy", config: int = 0, peak: str | None = None,
                 by: str | None = None, x: str | None = None, y: str | None = None, limit: float | None = None,
                 max_frequency_hz: float | None = None):
    """Draw figure ``kind`` (KINDS) of dataset ``ds`` to ``path``; returns the Figure."""
    if kind not in KINDS:
        raise ValueError(f"--kind {kind!r} is not valid (valid: {', '.join(KINDS)})")
    is_campbell = "frequency_hz" in ds and "mode" in ds.dims
    if (kind == "campbell") != is_campbell:
        raise ValueError(f"--kind {kind} does not fit this dataset ({'a Campbell' if is_campbell else 'a response'} "
                         f"study: use {'--kind campbell' if is_campbell else 'waterfall, spectrum, psd, effect, map or mc'})")
    from . import _study, _study_maps

    if kind == "campbell":
        from ..linear import Campbell

        return Campbell(ds).plot(path, max_frequency_hz=max_frequency_hz)
    if kind == "waterfall":
        by = by or "speed_rpm"
        return _study.plot_waterfall(_one_per_value(ds, by), channel, by=by, max_frequency_hz=max_frequency_hz, path=path)
    if kind == "spectrum":
        return _study.plot_spectrum(ds, config, channel, max_frequency_hz=max_frequency_hz, path=path)
    if kind == "psd":
        from ._psd import plot_psd

        return plot_psd(ds, config, channel, max_frequency_hz=max_frequency_hz, path=path)
    if kind == "effect":
        _need(kind, by=by)
        return _study.plot_effect(_one_per_value(ds, by), by, channel=channel, path=path)
    from ..study._sensitivity import sensitivity_map, tolerance_statistics

    if kind == "map":
        _need(kind, x=x, y=y, peak=peak)
        return _study_maps.plot_map(sensitivity_map(ds, x, y, peak, channel), path=path)
    _need(kind, peak=peak)
    if peak not in ds.peak.values:
        raise ValueError(f"--peak {peak!r} is not in this dataset's catalogue (e.g. {', '.join(ds.peak.values[:6])})")
    values = ds.peak_amplitude.sel(peak=peak, channel=channel)
    unit = str(ds.channel_unit.sel(channel=channel).values) if "channel_unit" in ds.coords else values.attrs.get("units", "")
    values.attrs = {"units": unit, "long_name": f"{peak} amplitude, {channel}"}
    stats = tolerance_statistics(values.values, limit=limit)
    percentiles = {float(p): float(v) for p, v in zip(stats["percentiles"], stats["value"])}
    exceed = None
    if stats["exceedance"] is not None:
        e = stats["exceedance"]
        exceed = (e["probability"], e["lower"], e["upper"])
    return _study_maps.plot_distribution(values, percentiles=percentiles, limit=limit, exceed_probability=exceed, path=path,
                                    title=f"{peak} of {channel}: {stats['n']} wheels ({stats['n_excluded']} failed)")

"""The gain table a designer reads first: each line's amplitude per micrometre of waviness of each
surface and order, from a first-order gains dataset (``mwa_kernels.steady.first_order_gains``)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from .._errors import InputError
from .._params import Waviness
from ._model import check_gains, semi_major
from ._spec import COMBINED_CHANNELS, ToleranceSpec, channel_unit, variable_unit

#: the table is per micrometre of waviness (per kg m of imbalance)
PER = 1e-6


def compute_gains(params, speeds_rpm, *, surfaces, orders) -> xr.Dataset:
    """First-order gains of ``params`` from the harmonic balance of ``mwa_kernels.steady``.

    Parameters
    ----------
    params : Parameters of the wheel.
    speeds_rpm : speeds [rpm].
    surfaces : surface names.
    orders : waviness orders.

    Returns
    -------
    The gains Dataset (speed_rpm, surface, order, peak, channel).
    """
    try:
        from ..steady import first_order_gains
    except ImportError:
        raise RuntimeError(
            "mwa_kernels.steady (first_order_gains) is not available in this installation: "
            "give a gains dataset instead (--gains-from GAINS.nc)"
        ) from None
    return first_order_gains(params, list(speeds_rpm), surfaces=tuple(surfaces), orders=orders)


def spec_gains(spec: ToleranceSpec) -> xr.Dataset:
    """compute_gains for a tolerance study: its base wheel, speeds, surfaces and order range.

    Parameters
    ----------
    spec : ToleranceSpec
        a tolerance study read from a study file.

    Returns
    -------
    xarray.Dataset
        the first-order gains of its base wheel at all its speeds, on the waviness surfaces of its
        variables, orders from the lowest to the highest of them.

    Raises
    ------
    ValueError
        ``spec`` not read from a study file.
    """
    if spec.study is None:
        raise InputError("spec_gains needs a spec read from a study file (its base wheel)")
    # the waviness surfaces only: an imbalance tolerance needs gains with a static_imbalance surface
    # (per kg m, line Omega) merged into the dataset by the caller
    surfaces = list(dict.fromkeys(v.surface for v in spec.variables if v.surface in Waviness.SURFACES))
    low, high = min(v.orders[0] for v in spec.variables), max(v.orders[1] for v in spec.variables)
    return compute_gains(spec.study.base, spec.all_speeds, surfaces=surfaces, orders=range(low, high + 1))


def _with_combined(gains: xr.Dataset) -> tuple[xr.DataArray, list[str]]:
    """|G| per unit amplitude (speed_rpm, surface, order, peak, channel) with the combined channels
    (semi-major axis of the single harmonic's ellipse, phase 0) appended where both components exist."""
    gains = check_gains(gains)
    g = gains.gain_real + 1j * gains.gain_imag
    # per-channel coordinates (channel_unit) have no value for a combined channel: units come from the name
    g = g.drop_vars([k for k, v in g.coords.items() if "channel" in v.dims and k != "channel"])
    parts, names = [np.abs(g)], [str(c) for c in gains.channel.values]
    for name, (cx, cy) in COMBINED_CHANNELS.items():
        if cx in names and cy in names:
            sm = semi_major(g.sel(channel=cx).values, g.sel(channel=cy).values)
            parts.append(
                xr.DataArray(
                    sm[..., None],
                    dims=g.dims,
                    coords={**{k: v for k, v in g.coords.items() if "channel" not in v.dims}, "channel": [name]},
                )
            )
    out = xr.concat(parts, dim="channel") if len(parts) > 1 else parts[0]
    return out, [str(c) for c in out.channel.values]


def gains_table(gains: xr.Dataset, *, channels=None) -> pd.DataFrame:
    """The long gain table: one row per speed, surface, order, line and channel with a non-zero gain.

    Parameters
    ----------
    gains : first-order gains dataset.
    channels : channels kept (default every channel, combined ones included).

    Returns
    -------
    DataFrame with columns speed_rpm, surface, order, line, channel, gain_per_um (line amplitude per
    micrometre of waviness, or per 1e-6 kg m of imbalance), unit (N/um or N m/um).
    """
    amp, names = _with_combined(gains)
    keep = names if channels is None else [c for c in names if c in channels]
    frame = (amp.sel(channel=keep) * PER).rename("gain_per_um").to_dataframe().reset_index()
    frame = frame[frame.gain_per_um > 0].rename(columns={"peak": "line"})
    frame["unit"] = [
        f"{channel_unit(c)}/{'um' if variable_unit(s) == 'm' else '(1e-6 kg m)'}"
        for c, s in zip(frame.channel, frame.surface)
    ]
    return frame[["speed_rpm", "surface", "order", "line", "channel", "gain_per_um", "unit"]].reset_index(drop=True)


def gains_text(gains: xr.Dataset, *, channels=("interface_radial", "interface_Fz", "interface_tilt")) -> str:
    """Per speed, surface and order: the largest line on each of ``channels`` (where the gains have
    them) and its amplitude per micrometre of waviness, as fixed-width text.

    Parameters
    ----------
    gains : xarray.Dataset
        first-order gains (``spec_gains``, ``steady.first_order_gains``).
    channels : sequence of str
        the channels shown (those the gains have; where they have none of them, their first three).

    Returns
    -------
    str
        the table, one row per speed, surface and order.
    """
    amp, names = _with_combined(gains)
    shown = [c for c in channels if c in names] or names[:3]
    lines = ["First-order gains: line amplitude per micrometre of waviness (largest line per channel)"]
    head = f"{'speed [rpm]':>11} {'surface':<14} {'order':>5}  " + "  ".join(
        f"{c + ' [' + channel_unit(c) + '/um]':<24}" for c in shown
    )
    lines += [head, "-" * len(head)]
    for speed in amp.speed_rpm.values:
        for surface in amp.surface.values:
            for order in amp.order.values:
                cells = []
                for c in shown:
                    row = amp.sel(speed_rpm=speed, surface=surface, order=order, channel=c).values * PER
                    k = int(np.argmax(row))
                    cells.append(
                        f"{str(amp.peak.values[k]) + ' ' + format(row[k], '.4g'):<24}" if row[k] > 0 else f"{'-':<24}"
                    )
                lines.append((f"{float(speed):11g} {str(surface):<14} {int(order):5d}  " + "  ".join(cells)).rstrip())
    return "\n".join(lines)

"""The gain table a designer reads first: each line's amplitude per micrometre of waviness of each
surface and order, from a first-order gains dataset (``mwa_kernels.steady.first_order_gains``)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from .._errors import InputError
from .._params import Waviness
from ._channels import COMBINED_CHANNELS, channel_unit, semi_major
from ._coverage import check_gains
from ._spec import IMBALANCE_LINES, ToleranceSpec, variable_unit

#: the table is per micrometre of waviness (per kg m of imbalance)
PER = 1e-6


def compute_gains(params, speeds_rpm, *, surfaces, orders, lines=()) -> xr.Dataset:
    """First-order gains of ``params`` (``mwa_kernels.steady.first_order_gains``): every line the
    harmonics of ``orders`` on ``surfaces`` make at first order, plus the named ``lines``.

    Parameters
    ----------
    params : Parameters of the wheel.
    speeds_rpm : speeds [rpm].
    surfaces : surface names.
    orders : waviness orders.
    lines : further line names to hold (e.g. "Omega" for an imbalance).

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
    return first_order_gains(params, list(speeds_rpm), surfaces=tuple(surfaces), orders=orders, lines=tuple(lines))


def _carried_surfaces(wheel) -> list[str]:
    """The waviness surfaces on which ``wheel`` carries harmonics (the ball surface: shared or per ball)."""
    w = wheel.waviness
    return [s for s in Waviness.SURFACES if getattr(w, s) or (s == "ball" and any(w.balls))]


def gain_plan(spec: ToleranceSpec) -> dict:
    """What the gains of a tolerance study must hold: the surfaces (the toleranced ones and the base
    wheel's other waviness), the orders (one range over all of them) and the extra lines (the
    imbalance's, where the base or a variable has an imbalance).

    Parameters
    ----------
    spec : ToleranceSpec
        a tolerance study read from a study file.

    Returns
    -------
    dict
        surfaces (list of str), orders (range), lines (tuple of str), toleranced (set of the surfaces and
        variables a tolerance replaces: their base harmonics do not count).

    Raises
    ------
    ValueError
        ``spec`` not read from a study file.
    """
    if spec.study is None:
        raise InputError("the gains of a tolerance spec need a spec read from a study file (its base wheel)")
    base = spec.study.base
    toleranced = {v.surface for v in spec.variables}
    surfaces = list(dict.fromkeys(v.surface for v in spec.variables if v.surface in Waviness.SURFACES))
    surfaces += [s for s in _carried_surfaces(base) if s not in toleranced]
    base_orders = [h.order for s in surfaces if s not in toleranced for h in getattr(base.waviness, s)]
    base_orders += [
        h.order for s in surfaces if s == "ball" and s not in toleranced for b in base.waviness.balls for h in b
    ]
    low = min([v.orders[0] for v in spec.variables if v.surface in Waviness.SURFACES] + base_orders, default=1)
    high = max([v.orders[1] for v in spec.variables if v.surface in Waviness.SURFACES] + base_orders, default=1)
    wheel = base.wheel
    imbalance = "static_imbalance" in toleranced or wheel.static_imbalance > 0 or wheel.dynamic_imbalance > 0
    return {
        "surfaces": surfaces,
        "orders": range(low, high + 1),
        "lines": IMBALANCE_LINES if imbalance else (),
        "toleranced": toleranced,
    }


def spec_gains(spec: ToleranceSpec) -> xr.Dataset:
    """The gains of a tolerance study (``gain_plan``): its base wheel at all its speeds, with the base
    wheel's own first-order lines (``base_real``, ``base_imag``: its imbalance and the waviness on the
    surfaces no tolerance replaces), which enter every margin, and a ``static_imbalance`` surface
    (per kg m of static imbalance, on Omega) where a variable tolerances it.

    Parameters
    ----------
    spec : ToleranceSpec
        a tolerance study read from a study file.

    Returns
    -------
    xarray.Dataset
        the first-order gains (speed_rpm, surface, order, peak, channel) and the base lines (speed_rpm,
        peak, channel) [N or N m] (NaN: a line the base's sources do not make at first order).

    Raises
    ------
    ValueError
        ``spec`` not read from a study file.
    """
    plan = gain_plan(spec)
    base = spec.study.base
    # no waviness surface at all (an imbalance tolerance alone): a one-harmonic table holds the layout
    # (speeds, lines, channels) the imbalance surface is added to, and is dropped after
    surfaces, orders = (plan["surfaces"], plan["orders"]) if plan["surfaces"] else (["inner_radial"], [1])
    gains = compute_gains(base, spec.all_speeds, surfaces=surfaces, orders=orders, lines=plan["lines"])
    if "static_imbalance" in plan["toleranced"]:
        gains = _with_imbalance_surface(gains, base)
    if not plan["surfaces"]:
        gains = gains.sel(surface=[s for s in gains.surface.values if s != "inner_radial"])
    return with_base_lines(gains, base, plan["toleranced"])


def with_base_lines(gains: xr.Dataset, base, toleranced) -> xr.Dataset:
    """``gains`` with the first-order lines of the ``base`` wheel's own sources but the ``toleranced``
    surfaces (and static imbalance) as ``base_real``, ``base_imag`` (speed_rpm, peak, channel) [N or N m]
    (steady.wheel_first_order_lines).

    Parameters
    ----------
    gains : xarray.Dataset
        first-order gains of the base wheel.
    base : Parameters
        the base wheel.
    toleranced : collection of str
        the surfaces (and "static_imbalance") a tolerance replaces.

    Returns
    -------
    xarray.Dataset
        the gains with the base lines.
    """
    from ..steady import wheel_first_order_lines

    lines = wheel_first_order_lines(base, gains, exclude=tuple(toleranced))  # its waviness surfaces only
    units = {"units_by_channel": "channel_unit"}
    return gains.assign(
        base_real=(
            lines.dims,
            lines.values.real,
            {**units, "long_name": "the base wheel's own first-order line, real part (NaN: none)"},
        ),
        base_imag=(
            lines.dims,
            lines.values.imag,
            {**units, "long_name": "the base wheel's own first-order line, imaginary part"},
        ),
    )


def _with_imbalance_surface(gains: xr.Dataset, base) -> xr.Dataset:
    """``gains`` with a ``static_imbalance`` surface of order 1: the Omega line per kg m of static
    imbalance at phase 0 (its phase phi_s turns the line by e^{+i phi_s}: phase sign +1)."""
    import dataclasses

    from ..steady import wheel_first_order_lines

    # the first order is linear in U_s: the line of a small imbalance over it (the wheel refuses one of 1 kg m,
    # _params.MAX_IMBALANCE_FRACTION)
    per = 1e-6
    unit = base.smooth_wheel()
    unit = unit.replace(wheel=dataclasses.replace(unit.wheel, static_imbalance=per, static_imbalance_phase=0.0))
    omega = wheel_first_order_lines(unit, gains.isel(surface=slice(0, 0))) / per  # the Omega line alone
    extra = xr.zeros_like(gains.isel(surface=slice(0, 1), order=slice(0, 1)))
    extra = extra.assign_coords(surface=["static_imbalance"], order=[int(gains.order.values[0])])
    g = np.nan_to_num(omega.values)  # (speed, peak, channel)
    extra["gain_real"].values[:, 0, 0] = g.real
    extra["gain_imag"].values[:, 0, 0] = g.imag
    extra["phase_sign"].values[:, 0, 0] = np.where(np.abs(g).max(axis=-1) > 0, 1.0, 0.0)
    extra["line_reachable"].values[0, 0] = np.isfinite(omega.values).any(axis=(0, 2))
    surface_vars = [k for k, v in gains.data_vars.items() if "surface" in v.dims]
    out = xr.concat([gains[surface_vars], extra[surface_vars]], dim="surface", join="outer", fill_value=0)
    return out.merge(gains.drop_vars(surface_vars), join="left").assign_attrs(gains.attrs)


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
                    k = int(np.argmax(row)) if row.size else 0  # no line at all: the order makes none
                    cells.append(
                        f"{str(amp.peak.values[k]) + ' ' + format(row[k], '.4g'):<24}"
                        if row.size and row[k] > 0
                        else f"{'-':<24}"
                    )
                lines.append((f"{float(speed):11g} {str(surface):<14} {int(order):5d}  " + "  ".join(cells)).rstrip())
    return "\n".join(lines)

"""Which catalogue lines a configuration's excitation sources can make (docs/model.md, Line frequencies;
docs/lines.md): the line catalogue restricted by the selection rules, which are bearing physics and live in
bearing/_selection.py (``source_patterns``, ``pattern_lines``, ``reachable_lines``, re-exported here for
the users of spectra).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from ..bearing import canonical_points
from ..bearing._selection import (
    INNER_SURFACES,
    OUTER_SURFACES,
    pattern_lines,
    point_keys,
    reachable_lines,
    reachable_points,
    source_patterns,
)

__all__ = [
    "source_patterns",
    "pattern_lines",
    "reachable_lines",
    "possible_lines",
    "restrict_to_sources",
    "catalogue_orders",
    "wheel_line_catalogue",
]


def possible_lines(lines: xr.Dataset, params: Sequence[Parameters], *, waviness: bool = True) -> xr.DataArray:
    """(config, peak) True where the configuration's sources can make the catalogue line (lattice
    coordinates ``peak_cage_order``, ``peak_outer_order``, ``peak_spin_order`` of line_catalogue);
    natural-frequency and extra lines are always possible (they have no lattice point).

    Parameters
    ----------
    lines : xarray.Dataset
        a catalogue (line_catalogue) over the configurations.
    params : sequence of Parameters
        one per configuration.
    waviness : bool
        False: smooth bearings, the imbalance alone.

    Returns
    -------
    xarray.DataArray
        (config, peak) bool.

    Raises
    ------
    ValueError
        a number of Parameters other than the catalogue's configurations.
    """
    if len(params) != lines.sizes.get("config", 1):
        raise InputError(
            f"params has {len(params)} configurations, lines has {lines.sizes.get('config', 1)}: "
            f"must be one Parameters per configuration"
        )
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], axis=1)
    lattice = canonical_points(lattice.astype(np.int64))
    on_lattice = np.isin(lines["peak_kind"].values, ("natural", "extra"), invert=True)
    unique, where = np.unique(point_keys(lattice), return_inverse=True)
    reach = np.zeros((len(params), unique.size), bool)
    config, keys = np.zeros(0, int), unique
    if unique.size:
        config, points = reachable_points([source_patterns(p, waviness) for p in params])
        keys = point_keys(points)
    position = np.minimum(np.searchsorted(unique, keys), unique.size - 1)
    hit = unique[position] == keys
    reach[config[hit], position[hit]] = True
    out = reach[:, where.ravel()] | ~on_lattice
    return xr.DataArray(
        out,
        dims=("config", "peak"),
        coords={"peak": lines["peak"].values},
        attrs={"long_name": "the configuration's sources can make the line (docs/lines.md)"},
    )


def restrict_to_sources(lines: xr.Dataset, params: Sequence[Parameters], *, waviness: bool = True) -> xr.Dataset:
    """``lines`` with the frequency of every line that the configuration's sources cannot make set to
    NaN (absent: never fitted, never found, never makes a real line "unresolved"); ``line_possible``
    (config, peak) records which.

    Parameters
    ----------
    lines : xarray.Dataset
        a catalogue (line_catalogue).
    params : sequence of Parameters
        one per configuration.
    waviness : bool
        False: smooth bearings.

    Returns
    -------
    xarray.Dataset
        the catalogue, impossible lines at NaN, with ``line_possible``.
    """
    possible = possible_lines(lines, params, waviness=waviness)
    frequency = lines["line_frequency"].transpose("config", "peak")
    out = lines.assign(line_frequency=frequency.where(possible.values))
    out["line_frequency"].attrs = lines["line_frequency"].attrs
    out["line_possible"] = (("config", "peak"), possible.values, possible.attrs)
    return out


def catalogue_orders(params: Sequence[Parameters], inner_orders: int, outer_orders: int, spin_orders: int) -> dict:
    """The catalogue's orders, raised where the configurations' sources make first-order lines beyond them:
    a race harmonic of order n makes lines up to order n + 1 (IF_{n+1}, Omega +- OF_{n+1}; bearing/_selection.py),
    a ball harmonic of order n the spin line BS_n (docs/model.md section 10, docs/lines.md). A line the
    catalogue leaves out is not fitted, and one
    that lies near a catalogued line biases that line's fit (its leakage is fitted as the neighbour's
    amplitude), so every line the sources make must be in it.

    Parameters
    ----------
    params : sequence of Parameters
        the configurations (all of a study: one catalogue for all its chunks).
    inner_orders, outer_orders, spin_orders : int
        the orders asked for (spectrum.inner_orders, outer_orders, spin_orders).

    Returns
    -------
    dict
        inner_orders, outer_orders, spin_orders: at least those asked for.
    """
    races = [h.order for p in params for s in (*INNER_SURFACES, *OUTER_SURFACES) for h in getattr(p.waviness, s)]
    balls = [h.order for p in params for h in p.waviness.ball] + [
        h.order for p in params for own in p.waviness.balls for h in own
    ]
    race_top = max(races, default=0) + 1 if races else 0
    return {
        "inner_orders": max(int(inner_orders), race_top),
        "outer_orders": max(int(outer_orders), race_top),
        "spin_orders": max(int(spin_orders), max(balls, default=0)),
    }


def wheel_line_catalogue(
    params: Sequence[Parameters],
    *,
    waviness: bool = True,
    inner_orders: int = 12,
    outer_orders: int = 12,
    spin_orders: int = 2,
    combinations: bool = True,
    natural_hz=None,
) -> xr.Dataset:
    """The line catalogue of each configuration of ``params`` (one Parameters each, at its
    operation.speed_rpm): frequencies from the ball kinematics at the nominal contact angle
    (docs/model.md section 1: omega_c = (1 + gamma) Omega / 2, omega_s = (d_e / 2 d_b)(1 - gamma^2) Omega),
    restricted to the lines the configuration's sources can make (``restrict_to_sources``).

    Parameters
    ----------
    params : sequence of Parameters
        one per configuration, each at its operation.speed_rpm.
    waviness : bool
        False: smooth bearings.
    inner_orders : int
        IF_1 .. IF_n.
    outer_orders : int
        OF_1 .. OF_m.
    spin_orders : int
        BS_1 .. BS_k.
    combinations : bool
        also Omega +- IF_n and Omega +- OF_m.
    natural_hz : array_like, optional
        (config, mode) natural frequencies [Hz] for mode_p lines.

    Returns
    -------
    xarray.Dataset
        the catalogue over (config, peak) with ``line_frequency`` and ``line_possible``.
    """
    from ..bearing import ball_kinematics
    from ._lines import line_catalogue

    kin = [ball_kinematics(p.bearing, p.material, p.operation.speed_rpm) for p in params]
    hz = 1 / (2 * np.pi)
    lines = line_catalogue(
        np.array([k.speed_rad_s for k in kin]) * hz,
        np.array([k.cage_speed_rad_s for k in kin]) * hz,
        np.array([k.spin_speed_rad_s for k in kin]) * hz,
        inner_orders=inner_orders,
        outer_orders=outer_orders,
        spin_orders=spin_orders,
        combinations=combinations,
        natural_hz=natural_hz,
    )
    return restrict_to_sources(lines, params, waviness=waviness)

"""First-order line amplitudes of many random wheels from a gains dataset.

The gains dataset (``mwa_kernels.steady.first_order_gains``) has dims (speed_rpm, surface, order,
peak, channel) and variables gain_real, gain_imag [N/m or N m/m] and phase_sign [1]: one harmonic
A cos(order ... + psi) on ``surface`` gives the line complex amplitude G A exp(i s psi), and
harmonics add as complex numbers. A wheel built to tolerances T_j draws A = T_j U with unit draws U
(uniform on [0, 1] or 1) and phases psi uniform on [0, 2 pi), so every line is linear in the T_j:
the unit contributions Z_j (T_j = 1) are computed once and a tolerance vector only weights them.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ._spec import COMBINED_CHANNELS, ToleranceSpec

GAIN_DIMS = ("speed_rpm", "surface", "order", "peak", "channel")


def check_gains(gains: xr.Dataset) -> xr.Dataset:
    """``gains`` with gain_real, gain_imag, phase_sign broadcast to GAIN_DIMS (ValueError naming what is missing).

    Parameters
    ----------
    gains : xarray.Dataset
        first-order gains (``steady.first_order_gains``) with gain_real, gain_imag, phase_sign.

    Returns
    -------
    xarray.Dataset
        those three variables broadcast and transposed to GAIN_DIMS, with the coords and attrs of
        ``gains``.

    Raises
    ------
    ValueError
        not a Dataset, a variable or dimension missing, or a variable with dims outside GAIN_DIMS.
    """
    if not isinstance(gains, xr.Dataset):
        raise InputError(f"gains is a {type(gains).__name__}: must be an xarray.Dataset (first_order_gains)")
    for name in ("gain_real", "gain_imag", "phase_sign"):
        if name not in gains.data_vars:
            raise InputError(f"gains lacks variable {name!r}: must have gain_real, gain_imag, phase_sign")
        extra = set(gains[name].dims) - set(GAIN_DIMS)
        if extra:
            raise InputError(f"gains[{name!r}] has dims {gains[name].dims}: must be within {GAIN_DIMS}")
    for dim in GAIN_DIMS:
        if dim not in gains.dims:
            raise InputError(f"gains lacks dimension {dim!r}: must have {GAIN_DIMS}")
    out = xr.broadcast(gains.gain_real, gains.gain_imag, gains.phase_sign)
    return xr.Dataset(
        {k: v.transpose(*GAIN_DIMS) for k, v in zip(("gain_real", "gain_imag", "phase_sign"), out)},
        coords=gains.coords,
        attrs=gains.attrs,
    )


@dataclass(frozen=True)
class UnitDraws:
    """Per decision variable: ``orders`` (wheel, harmonic) [1], ``unit`` amplitudes (wheel, harmonic)
    [1] (the amplitude is the tolerance times this), ``phases`` (wheel, harmonic) [rad]."""

    orders: tuple[np.ndarray, ...]
    unit: tuple[np.ndarray, ...]
    phases: tuple[np.ndarray, ...]


def draw_units(spec: ToleranceSpec) -> UnitDraws:
    """The unit draws of ``spec.wheels`` wheels (numpy PCG64 seeded by ``spec.seed``; variables in
    their order, for each: orders, unit amplitudes, phases), the common random numbers of the search.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance study (its wheels, seed and variables).

    Returns
    -------
    UnitDraws
        per variable: orders [1], unit amplitudes [1] and phases [rad], each (wheel, harmonic).
    """
    rng = np.random.Generator(np.random.PCG64(spec.seed))
    n, orders, unit, phases = spec.wheels, [], [], []
    for v in spec.variables:
        span = np.arange(v.orders[0], v.orders[1] + 1)
        if v.count is None:
            o = np.broadcast_to(span, (n, span.size)).copy()
        else:
            o = np.sort(np.argsort(rng.random((n, span.size)), axis=1)[:, : v.count], axis=1) + v.orders[0]
        orders.append(o)
        unit.append(rng.uniform(0.0, 1.0, o.shape) if v.draw == "uniform" else np.ones(o.shape))
        phases.append(rng.uniform(0.0, 2 * np.pi, o.shape))
    return UnitDraws(tuple(orders), tuple(unit), tuple(phases))


@dataclass(frozen=True)
class Item:
    """One resolved requirement: the lines, speeds and base channels of the gains it reads."""

    index: int
    peaks: tuple[str, ...]
    speeds: tuple[float, ...]
    channels: tuple[str, ...]  # one base channel, or the two components of a combined one
    channel: str
    limit: float


@dataclass(frozen=True)
class LineModel:
    """Unit contributions ``z`` [variable] (wheel, speed, peak, channel) complex [N/m ...] of each
    variable (tolerance 1) on the gains' ``speeds``, ``peaks``, ``channels`` the requirement reads."""

    z: tuple[np.ndarray, ...]
    speeds: tuple[float, ...]
    peaks: tuple[str, ...]
    channels: tuple[str, ...]
    items: tuple[Item, ...]
    notes: tuple[str, ...] = ()

    def item_amplitudes(self, tolerance, wheels=None) -> list[np.ndarray]:
        """Line amplitudes [N or N m] (wheel, speed, peak) of each requirement item for the tolerance
        vector ``tolerance`` (one per variable); ``wheels``: an index of the wheels to compute."""
        take = slice(None) if wheels is None else np.asarray(wheels)
        total = sum(t * z[take] for t, z in zip(np.asarray(tolerance, float), self.z))
        return [_amplitude(total, self, item) for item in self.items]

    def margins(self, tolerance, wheels=None) -> np.ndarray:
        """Per wheel, the largest amplitude / limit over every requirement, speed and line [1]:
        the wheel exceeds the requirement when this is above 1."""
        parts = [
            a.reshape(a.shape[0], -1).max(axis=1) / item.limit
            for a, item in zip(self.item_amplitudes(tolerance, wheels), self.items)
        ]
        return np.max(parts, axis=0)


def _amplitude(total: np.ndarray, model: LineModel, item: Item) -> np.ndarray:
    s = [model.speeds.index(x) for x in item.speeds]
    p = [model.peaks.index(x) for x in item.peaks]
    c = [model.channels.index(x) for x in item.channels]
    block = total[:, s][:, :, p][..., c]
    return semi_major(block[..., 0], block[..., 1]) if len(c) == 2 else np.abs(block[..., 0])


def semi_major(x, y):
    """Semi-major axis of the ellipse (Re(X e^{iwt}), Re(Y e^{iwt})): |a+| + |a-|, a± = (X ± iY) / 2.

    Parameters
    ----------
    x : array_like
        complex amplitude X of the first component.
    y : array_like
        complex amplitude Y of the second component, broadcast against ``x``.

    Returns
    -------
    numpy.ndarray
        the semi-major axis, in the components' unit.
    """
    x, y = np.asarray(x), np.asarray(y)
    return 0.5 * (np.abs(x + 1j * y) + np.abs(x - 1j * y))


def match_lines(patterns, names, path: str) -> tuple[str, ...]:
    """The names matching any shell-style pattern, in the names' order (ValueError if one matches nothing)."""
    names = [str(n) for n in names]
    hits = set()
    for i, pattern in enumerate(patterns):
        found = fnmatch.filter(names, pattern)
        if not found:
            raise InputError(
                f"{path}.lines[{i}] = {pattern!r} matches no line of the gains (lines: "
                f"{', '.join(names[:12])}{', ...' if len(names) > 12 else ''})"
            )
        hits.update(found)
    return tuple(n for n in names if n in hits)


def _pick_speed(available: np.ndarray, speed: float, path: str) -> float:
    k = int(np.argmin(np.abs(available - speed)))
    if abs(available[k] - speed) > 1e-6 * max(1.0, speed):
        raise InputError(
            f"{path} = {speed:g} rpm is not a speed of the gains ({', '.join(f'{x:g}' for x in available)})"
        )
    return float(available[k])


def build_line_model(spec: ToleranceSpec, gains: xr.Dataset, draws: UnitDraws | None = None) -> LineModel:
    """The unit contributions of ``spec``'s variables from ``gains`` (see the module docstring).

    Parameters
    ----------
    spec : the tolerance design.
    gains : a first-order gains dataset (check_gains).
    draws : the unit draws (default: draw_units(spec)).

    Returns
    -------
    LineModel
    """
    gains = check_gains(gains)
    draws = draws or draw_units(spec)
    available = gains.speed_rpm.values.astype(float)
    gain_channels = [str(c) for c in gains.channel.values]
    items, channels, peaks, speeds = [], [], [], []
    for i, r in enumerate(spec.requirements):
        path = f"tolerance.requirement[{i}]"
        need = COMBINED_CHANNELS.get(r.channel, (r.channel,))
        for c in need:
            if c not in gain_channels:
                raise InputError(
                    f"{path}.channel = {r.channel!r} needs {c}, which the gains lack "
                    f"(channels: {', '.join(gain_channels)})"
                )
        names = match_lines(r.lines, gains.peak.values, path)
        at = tuple(_pick_speed(available, s, f"{path}.speeds_rpm") for s in r.speeds_rpm)
        items.append(Item(i, names, at, need, r.channel, r.limit))
        channels += [c for c in need if c not in channels]
        peaks += [p for p in names if p not in peaks]
        speeds += [s for s in at if s not in speeds]
    sub = gains.sel(speed_rpm=speeds, peak=peaks, channel=channels)
    order_coord = sub.order.values.astype(int)
    z, notes = [], []
    for k, v in enumerate(spec.variables):
        where = f"tolerance.surface[{k}]"
        if v.surface not in [str(s) for s in sub.surface.values]:
            raise InputError(
                f"{where}.surface = {v.surface!r} is not in the gains (surfaces: "
                f"{', '.join(map(str, sub.surface.values))})"
            )
        missing = sorted(set(range(v.orders[0], v.orders[1] + 1)) - set(order_coord.tolist()))
        if missing:
            raise InputError(
                f"{where}.orders = {list(v.orders)}: the gains lack orders {missing[:8]} "
                f"(they have {order_coord.min()}-{order_coord.max()})"
            )
        g = sub.sel(surface=v.surface)
        # (speed, order, peak, channel); NaN: a line the first order does not give, so no contribution
        gain = np.nan_to_num(g.gain_real.values) + 1j * np.nan_to_num(g.gain_imag.values)
        sign = g.phase_sign.values
        # NaN: the line takes both e^{+i psi} and e^{-i psi}, which G A e^{i s psi} cannot state; it is
        # left out, as steady.first_order_lines does, and said so
        # (only lines within 1e-3 of the largest gain: the rest is the solver's round-off)
        mixed = np.isnan(sign) & (np.abs(gain) > 1e-3 * np.abs(gain).max())
        if mixed.any():
            names = sorted({peaks[i] for i in np.nonzero(mixed)[2]})
            notes.append(
                f"{v.name}: lines with both phase signs left out ({', '.join(names[:6])}"
                f"{', ...' if len(names) > 6 else ''})"
            )
        col = np.searchsorted(order_coord, draws.orders[k])  # the gains' order index of each harmonic
        coeff = np.zeros((spec.wheels, order_coord.size), complex)  # U exp(i psi) per wheel and order
        np.add.at(coeff, (np.arange(spec.wheels)[:, None], col), draws.unit[k] * np.exp(1j * draws.phases[k]))
        # exp(-i psi) = conj(exp(i psi)) for the lines whose phase sign is -1
        z.append(
            np.einsum("wo,sopc->wspc", coeff, np.where(sign >= 0, gain, 0))
            + np.einsum("wo,sopc->wspc", coeff.conj(), np.where(sign < 0, gain, 0))
        )
    return LineModel(tuple(z), tuple(speeds), tuple(peaks), tuple(channels), tuple(items), tuple(notes))


def wheel_harmonics(spec: ToleranceSpec, draws: UnitDraws, tolerance, wheel: int) -> dict[str, list]:
    """The harmonics (order, amplitude [m or kg m], phase [rad]) of ``wheel`` built to the tolerance
    vector ``tolerance``, per surface (bands of one surface joined)."""
    out: dict[str, list] = {}
    for k, v in enumerate(spec.variables):
        out.setdefault(v.surface, []).extend(
            (int(o), float(tolerance[k] * u), float(f))
            for o, u, f in zip(draws.orders[k][wheel], draws.unit[k][wheel], draws.phases[k][wheel])
        )
    return out

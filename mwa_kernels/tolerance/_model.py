"""First-order line amplitudes of many random wheels from a gains dataset.

The gains dataset (``mwa_kernels.steady.first_order_gains``) has dims (speed_rpm, surface, order,
peak, channel) and variables gain_real, gain_imag [N/m or N m/m] and phase_sign [1]: one harmonic
A cos(order ... + psi) on ``surface`` gives the line complex amplitude G A exp(i s psi), and
harmonics add as complex numbers. A wheel built to tolerances T_j draws A = T_j U with unit draws U
(uniform on [0, 1] or 1) and phases psi uniform on [0, 2 pi), so every line is linear in the T_j:
the unit contributions Z_j (T_j = 1) are computed once and a tolerance vector only weights them. The
base wheel's own line b (``base_real``, ``base_imag``: its imbalance and the waviness no tolerance
replaces) adds to every wheel's: b + sum T_j Z_j (docs/model.md section 15). Which lines a requirement
covers (patterns, source families, band) is ``requirement_lines``.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ._spec import COMBINED_CHANNELS, DRIVERS, IMBALANCE_LINES, OTHER_VARIABLES, Requirement, ToleranceSpec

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
    """One resolved requirement: the lines, speeds and base channels of the gains it reads, and
    ``within`` (speed, peak) bool: the line lies in the requirement's frequency band at that speed."""

    index: int
    peaks: tuple[str, ...]
    speeds: tuple[float, ...]
    channels: tuple[str, ...]  # one base channel, or the two components of a combined one
    channel: str
    limit: float
    within: np.ndarray | None = None
    frequency_range_hz: tuple[float, float] = (math.nan, math.nan)


@dataclass(frozen=True)
class LineModel:
    """Unit contributions ``z`` [variable] (wheel, speed, peak, channel) complex [N/m ...] of each
    variable (tolerance 1) on the gains' ``speeds``, ``peaks``, ``channels`` the requirement reads, and
    ``base`` (speed, peak, channel) complex [N or N m]: the base wheel's own lines (its imbalance, the
    waviness no tolerance replaces), which every wheel carries; ``draws`` the unit draws they were built on."""

    z: tuple[np.ndarray, ...]
    speeds: tuple[float, ...]
    peaks: tuple[str, ...]
    channels: tuple[str, ...]
    items: tuple[Item, ...]
    notes: tuple[str, ...] = ()
    base: np.ndarray | None = None
    draws: UnitDraws | None = None

    @property
    def linear(self) -> bool:
        """True when no base line touches a requirement: every margin is then the tolerance scale times
        its margin at scale 1 (bisection on the scale alone)."""
        if self.base is None:
            return True
        return all(not np.any(_amplitude(self.base[None], self, item)) for item in self.items)

    def item_amplitudes(self, tolerance, wheels=None) -> list[np.ndarray]:
        """Line amplitudes [N or N m] (wheel, speed, peak) of each requirement item for the tolerance
        vector ``tolerance`` (one per variable), base lines included (0 outside an item's band);
        ``wheels``: an index of the wheels to compute."""
        take = slice(None) if wheels is None else np.asarray(wheels)
        total = sum(t * z[take] for t, z in zip(np.asarray(tolerance, float), self.z))
        if self.base is not None:
            total = total + self.base[None]
        return [_amplitude(total, self, item) for item in self.items]

    def margins(self, tolerance, wheels=None) -> np.ndarray:
        """Per wheel, the largest amplitude / limit over every requirement, speed and line [1]:
        the wheel exceeds the requirement when this is above 1."""
        parts = [
            a.reshape(a.shape[0], -1).max(axis=1, initial=0.0) / item.limit
            for a, item in zip(self.item_amplitudes(tolerance, wheels), self.items)
        ]
        return np.max(parts, axis=0)

    def base_margin(self) -> tuple[float, dict]:
        """The base wheel's own largest amplitude / limit [1] (every tolerance at 0) and where it is
        (requirement, line, speed_rpm, channel, amplitude)."""
        if self.base is None:
            return 0.0, {}
        best, where = 0.0, {}
        for item in self.items:
            a = _amplitude(self.base[None], self, item)[0]  # (speed, peak)
            if a.size and a.max() / item.limit > best:
                s, k = np.unravel_index(int(np.argmax(a)), a.shape)
                best = float(a.max() / item.limit)
                where = {
                    "requirement": item.index,
                    "line": item.peaks[k],
                    "speed_rpm": item.speeds[s],
                    "channel": item.channel,
                    "amplitude": float(a[s, k]),
                    "limit": item.limit,
                }
        return best, where


def _amplitude(total: np.ndarray, model: LineModel, item: Item) -> np.ndarray:
    s = [model.speeds.index(x) for x in item.speeds]
    p = [model.peaks.index(x) for x in item.peaks]
    c = [model.channels.index(x) for x in item.channels]
    block = total[:, s][:, :, p][..., c]
    out = semi_major(block[..., 0], block[..., 1]) if len(c) == 2 else np.abs(block[..., 0])
    return out if item.within is None else np.where(item.within[None], out, 0.0)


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


def match_lines(patterns, names, path: str, notes: list | None = None) -> tuple[str, ...]:
    """The names matching any shell-style pattern, in the names' order. ValueError for a plain name
    (no wildcard) that is not among ``names``, or when no pattern matches anything; a wildcard pattern
    that matches nothing while others do is said in ``notes`` (when given), else an error too."""
    names = [str(n) for n in names]
    hits, empty = set(), []
    for i, pattern in enumerate(patterns):
        found = fnmatch.filter(names, pattern)
        wildcard = any(ch in pattern for ch in "*?[")
        if not found and (not wildcard or notes is None or (not hits and i == len(patterns) - 1 and not empty)):
            raise InputError(
                f"{path}.lines[{i}] = {pattern!r} {'matches' if wildcard else 'names'} no line of the gains: "
                f"the lines the toleranced and base sources make at first order are "
                f"{', '.join(names[:16])}{', ...' if len(names) > 16 else ''}"
            )
        if not found:
            empty.append(pattern)
        hits.update(found)
    if empty and notes is not None:
        if not hits:
            raise InputError(
                f"{path}.lines = {list(patterns)} match no line of the gains: the lines the toleranced and "
                f"base sources make at first order are {', '.join(names[:16])}{', ...' if len(names) > 16 else ''}"
            )
        notes.append(f"{path}.lines: {', '.join(empty)} match no line the sources make at first order")
    return tuple(n for n in names if n in hits)


def _active(spec: ToleranceSpec, gains: xr.Dataset) -> np.ndarray:
    """(surface, order) bool of the gains: the harmonics some wheel carries (a variable's order band on
    its surface; on the other surfaces, the orders of the base wheel's harmonics; every order where the
    spec has no study)."""
    surfaces = [str(x) for x in gains.surface.values]
    orders = gains.order.values.astype(int)
    active = np.zeros((len(surfaces), orders.size), bool)
    for v in spec.variables:
        if v.surface in surfaces:
            row = surfaces.index(v.surface)
            active[row] |= (
                (orders >= v.orders[0]) & (orders <= v.orders[1]) if v.surface not in OTHER_VARIABLES else True
            )
    toleranced = {v.surface for v in spec.variables}
    base = spec.study.base if spec.study is not None else None
    for row, surface in enumerate(surfaces):
        if surface in toleranced:
            continue
        if base is None:
            active[row] = True
            continue
        carried = [h.order for h in getattr(base.waviness, surface, ())]
        carried += [h.order for b in base.waviness.balls for h in b] if surface == "ball" else []
        active[row] |= np.isin(orders, carried)
    return active


def _reachable(gains: xr.Dataset) -> np.ndarray:
    """(surface, order, peak) bool: the harmonic makes the line at first order (``line_reachable``; for
    a gains dataset without it, a non-zero gain)."""
    if "line_reachable" in gains:
        return gains.line_reachable.transpose("surface", "order", "peak").values.astype(bool)
    g = np.hypot(gains.gain_real, gains.gain_imag).max(("speed_rpm", "channel"))
    return g.transpose("surface", "order", "peak").values > 0


def requirement_lines(
    r: Requirement, gains: xr.Dataset, active: np.ndarray, path: str, notes: list | None = None
) -> tuple[str, ...]:
    """The lines of the gains a requirement covers (module docstring of _spec.py: patterns, source
    families, exclusions), in the gains' order.

    Parameters
    ----------
    r : Requirement
        the requirement.
    gains : xarray.Dataset
        first-order gains (check_gains).
    active : numpy.ndarray
        (surface, order) bool: the harmonics the wheels carry (``_active``).
    path : str
        the requirement's key path, for messages.
    notes : list, optional
        collects what is said of patterns that match nothing (``match_lines``).

    Returns
    -------
    tuple of str
        the line names.

    Raises
    ------
    ValueError
        a pattern matching nothing, a family without a surface or line in the gains, or nothing left.
    """
    surfaces = [str(x) for x in gains.surface.values]
    reach = _reachable(gains) & active[..., None]
    # the lines some wheel can carry: those its toleranced harmonics reach, and the base wheel's own
    made = reach.any(axis=(0, 1))
    if "base_real" in gains:
        made |= np.isfinite(gains.base_real.transpose("speed_rpm", "peak", "channel").values).any(axis=(0, 2))
    names = [str(n) for n, m in zip(gains.peak.values, made) if m]
    hits = set(match_lines(r.lines, names, path, None if r.driven_by else notes)) if r.lines else set()
    for i, family in enumerate(r.driven_by):
        if family == "imbalance":
            found = [n for n in IMBALANCE_LINES if n in names]
        else:
            rows = [k for k, s in enumerate(surfaces) if s in DRIVERS[family]]
            found = [str(n) for n, hit in zip(gains.peak.values, reach[rows].any(axis=(0, 1))) if hit] if rows else []
        if not found:
            raise InputError(
                f"{path}.driven_by[{i}] = {family!r}: no toleranced or base source of that family "
                f"(surfaces {', '.join(DRIVERS[family])}) makes a line in the gains"
            )
        hits.update(found)
    for pattern in r.exclude:
        hits -= set(fnmatch.filter(list(hits), pattern))
    if not hits:
        raise InputError(f"{path}: no line is left once {', '.join(r.exclude)} are excluded")
    return tuple(str(n) for n in gains.peak.values if n in hits)


def _pick_speed(available: np.ndarray, speed: float, path: str) -> float:
    k = int(np.argmin(np.abs(available - speed)))
    if abs(available[k] - speed) > 1e-6 * max(1.0, speed):
        raise InputError(
            f"{path} = {speed:g} rpm is not a speed of the gains ({', '.join(f'{x:g}' for x in available)})"
        )
    return float(available[k])


def _base_lines(spec: ToleranceSpec, gains: xr.Dataset) -> np.ndarray | None:
    """(speed, peak, channel) complex: the base wheel's own lines from the gains (``base_real``,
    ``base_imag``, spec_gains), 0 where it has none; None for a spec without a study (no base wheel)."""
    if "base_real" in gains:
        base = gains.base_real.values + 1j * gains.base_imag.values
        return np.nan_to_num(base)
    if spec.study is None:
        return None
    raise InputError(
        "the gains lack the base wheel's own lines (base_real, base_imag): compute them from the study "
        "(mwa tolerance --gains STUDY.toml --dataset GAINS.nc, or tolerance.spec_gains)"
    )


#: Complex (wheel, speed, peak, channel) arrays the search holds at once: one unit contribution per
#: variable, their weighted sum and the amplitudes taken from it.
_ARRAYS_BEYOND_VARIABLES = 3


def _check_memory(spec: ToleranceSpec, speeds: int, peaks: int, channels: int) -> None:
    """A ValueError naming tolerance.wheels when the search's arrays would exceed the memory budget
    (dynamics.MEMORY_BUDGET), before they are built."""
    from ..dynamics import MEMORY_BUDGET

    harmonics = sum(v.count or (v.orders[1] - v.orders[0] + 1) for v in spec.variables)
    need = spec.wheels * speeds * peaks * channels * 16 * (len(spec.variables) + _ARRAYS_BEYOND_VARIABLES)
    need += spec.wheels * harmonics * 3 * 8  # the unit draws: orders, amplitudes, phases
    if need > MEMORY_BUDGET:
        fits = max(10, int(spec.wheels * MEMORY_BUDGET / need))
        raise InputError(
            f"tolerance.wheels (--wheels) = {spec.wheels} needs about {need / 2**30:.1f} GiB for "
            f"{len(spec.variables)} tolerances x {speeds} speeds x {peaks} lines x {channels} channels: more "
            f"than the memory budget of {MEMORY_BUDGET / 2**30:g} GiB; at most about {fits} wheels fit"
        )


def build_line_model(spec: ToleranceSpec, gains: xr.Dataset, draws: UnitDraws | None = None) -> LineModel:
    """The unit contributions of ``spec``'s variables and the base wheel's lines from ``gains`` (see the
    module docstring).

    Parameters
    ----------
    spec : the tolerance design.
    gains : a first-order gains dataset (check_gains; with spec_gains' base lines for a study's spec).
    draws : the unit draws (default: draw_units(spec)).

    Returns
    -------
    LineModel
    """
    full = gains
    if spec.study is not None and "line_reachable" not in gains:
        raise InputError(
            "the gains lack line_reachable (which lines each harmonic makes): they predate this version; "
            "recompute them (mwa tolerance --gains STUDY.toml --dataset GAINS.nc)"
        )
    gains = check_gains(gains)
    available = gains.speed_rpm.values.astype(float)
    gain_channels = [str(c) for c in gains.channel.values]
    for k, v in enumerate(spec.variables):  # before the lines: a missing surface explains a missing line
        if v.surface not in [str(x) for x in gains.surface.values]:
            raise InputError(
                f"tolerance.surface[{k}].surface = {v.surface!r} is not in the gains (surfaces: "
                f"{', '.join(map(str, gains.surface.values))})"
            )
    active = _active(spec, full)
    base_all = _base_lines(spec, full)
    items, channels, peaks, speeds, notes = [], [], [], [], []
    for i, r in enumerate(spec.requirements):
        path = f"tolerance.requirement[{i}]"
        need = COMBINED_CHANNELS.get(r.channel, (r.channel,))
        for c in need:
            if c not in gain_channels:
                raise InputError(
                    f"{path}.channel = {r.channel!r} needs {c}, which the gains lack "
                    f"(channels: {', '.join(gain_channels)})"
                )
        names = requirement_lines(r, full, active, path, notes)
        at = tuple(_pick_speed(available, s, f"{path}.speeds_rpm") for s in r.speeds_rpm)
        within, band = None, (math.nan, math.nan)
        if "line_frequency" in full:
            f = full.line_frequency.sel(speed_rpm=list(at), peak=list(names)).transpose("speed_rpm", "peak").values
            if r.frequency_hz is not None:
                within = (f >= r.frequency_hz[0]) & (f <= r.frequency_hz[1])
                if not within.any():
                    raise InputError(
                        f"{path}.frequency_hz = {list(r.frequency_hz)}: none of its lines lies in the band "
                        f"at {', '.join(f'{s:g}' for s in at)} rpm ({f.min():.4g}-{f.max():.4g} Hz)"
                    )
            shown = f[within] if within is not None else f.ravel()
            band = (float(shown.min()), float(shown.max()))
        elif r.frequency_hz is not None:
            raise InputError(f"{path}.frequency_hz: the gains have no line_frequency to compare")
        items.append(Item(i, names, at, need, r.channel, r.limit, within, band))
        channels += [c for c in need if c not in channels]
        peaks += [p for p in names if p not in peaks]
        speeds += [s for s in at if s not in speeds]
    _check_memory(spec, len(speeds), len(peaks), len(channels))
    draws = draws or draw_units(spec)
    sub = gains.sel(speed_rpm=speeds, peak=peaks, channel=channels)
    base = None
    if base_all is not None:
        pick = (
            [list(available).index(s) for s in speeds],
            [list(gains.peak.values).index(p) for p in peaks],
            [gain_channels.index(c) for c in channels],
        )
        base = base_all[np.ix_(*pick)]
    order_coord = sub.order.values.astype(int)
    z = []
    for k, v in enumerate(spec.variables):
        where = f"tolerance.surface[{k}]"
        if v.surface not in [str(s) for s in sub.surface.values]:
            raise InputError(
                f"{where}.surface = {v.surface!r} is not in the gains (surfaces: "
                f"{', '.join(map(str, sub.surface.values))})"
            )
        missing = sorted(set(range(v.orders[0], v.orders[1] + 1)) - set(order_coord.tolist()))
        if missing and v.surface not in OTHER_VARIABLES:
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
        # the gains' order index of each harmonic (a variable other than waviness: its one row, the first)
        col = (
            np.searchsorted(order_coord, draws.orders[k])
            if v.surface not in OTHER_VARIABLES
            else np.zeros_like(draws.orders[k])
        )
        coeff = np.zeros((spec.wheels, order_coord.size), complex)  # U exp(i psi) per wheel and order
        np.add.at(coeff, (np.arange(spec.wheels)[:, None], col), draws.unit[k] * np.exp(1j * draws.phases[k]))
        # exp(-i psi) = conj(exp(i psi)) for the lines whose phase sign is -1
        z.append(
            np.einsum("wo,sopc->wspc", coeff, np.where(sign >= 0, gain, 0))
            + np.einsum("wo,sopc->wspc", coeff.conj(), np.where(sign < 0, gain, 0))
        )
    return LineModel(tuple(z), tuple(speeds), tuple(peaks), tuple(channels), tuple(items), tuple(notes), base, draws)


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

"""Stage 1 of a tolerance design, the coverage: the gains read against the requirement. Which lines,
speeds and channels of the gains each requirement covers (patterns, source families, exclusions, band:
``requirement_lines``), the base wheel's own lines on them, and the refusal of a search too large for
memory, before any wheel is drawn.

The gains dataset (``mwa_kernels.steady.first_order_gains``) has dims (speed_rpm, surface, order,
peak, channel) and variables gain_real, gain_imag [N/m or N m/m] and phase_sign [1] (``check_gains``);
a study's gains carry ``line_reachable`` (which lines each harmonic makes) and the base wheel's own
lines ``base_real``, ``base_imag`` (``spec_gains``).
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ._channels import COMBINED_CHANNELS
from ._spec import DRIVERS, IMBALANCE_LINES, OTHER_VARIABLES, Requirement, ToleranceSpec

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
class Item:
    """One resolved requirement: the lines, speeds and base channels of the gains it reads, and
    ``within`` (speed, peak) bool: the line lies in the requirement's frequency band at that speed."""

    index: int
    peaks: tuple[str, ...]
    speeds_rpm: tuple[float, ...]
    channels: tuple[str, ...]  # one base channel, or the two components of a combined one
    channel: str
    limit: float
    within: np.ndarray | None = None
    frequency_range_hz: tuple[float, float] = (math.nan, math.nan)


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
    """The lines of the gains a requirement covers (the module docstring of _spec.py: patterns, source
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


def _check_memory(spec: ToleranceSpec, n_speeds: int, peaks: int, channels: int) -> None:
    """A ValueError naming tolerance.wheels when the search's arrays would exceed the memory budget
    (dynamics.MEMORY_BUDGET), before they are built."""
    from ..dynamics import MEMORY_BUDGET

    harmonics = sum(v.count or (v.orders[1] - v.orders[0] + 1) for v in spec.variables)
    need = spec.wheels * n_speeds * peaks * channels * 16 * (len(spec.variables) + _ARRAYS_BEYOND_VARIABLES)
    need += spec.wheels * harmonics * 3 * 8  # the unit draws: orders, amplitudes, phases
    if need > MEMORY_BUDGET:
        fits = max(10, int(spec.wheels * MEMORY_BUDGET / need))
        raise InputError(
            f"tolerance.wheels = {spec.wheels} needs about {need / 2**30:.1f} GiB for "
            f"{len(spec.variables)} tolerances x {n_speeds} speeds x {peaks} lines x {channels} channels: more "
            f"than the memory budget of {MEMORY_BUDGET / 2**30:g} GiB; at most about {fits} wheels fit"
        )


@dataclass(frozen=True)
class Coverage:
    """What the search reads of the gains: the resolved requirements ``items``, the union of their
    ``speeds_rpm``, ``peaks`` and base ``channels``, the checked ``gains`` on those, the base wheel's
    own lines ``base`` (speed, peak, channel) complex [N or N m] (None: a spec without a study), and the
    ``notes`` on patterns that matched nothing."""

    gains: xr.Dataset
    items: tuple[Item, ...]
    speeds_rpm: tuple[float, ...]
    peaks: tuple[str, ...]
    channels: tuple[str, ...]
    base: np.ndarray | None
    notes: tuple[str, ...] = ()


def cover_requirements(spec: ToleranceSpec, gains: xr.Dataset) -> Coverage:
    """The lines, speeds and channels of ``gains`` each of ``spec``'s requirements reads, and the base
    wheel's lines on them; refuses a gains dataset that does not fit the spec and a search too large
    for memory.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design.
    gains : xarray.Dataset
        a first-order gains dataset (check_gains; with spec_gains' base lines for a study's spec).

    Returns
    -------
    Coverage
        the resolved requirements and the gains they read.

    Raises
    ------
    ValueError
        gains without what the spec needs (a surface, channel, speed, line, base lines or
        line_reachable), a requirement covering no line, or a search beyond the memory budget.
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
        item = _item(i, r, full, active, available, gain_channels, notes)
        items.append(item)
        channels += [c for c in item.channels if c not in channels]
        peaks += [p for p in item.peaks if p not in peaks]
        speeds += [s for s in item.speeds_rpm if s not in speeds]
    _check_memory(spec, len(speeds), len(peaks), len(channels))
    base = None
    if base_all is not None:
        pick = (
            [list(available).index(s) for s in speeds],
            [list(gains.peak.values).index(p) for p in peaks],
            [gain_channels.index(c) for c in channels],
        )
        base = base_all[np.ix_(*pick)]
    covered = gains.sel(speed_rpm=speeds, peak=peaks, channel=channels)
    return Coverage(covered, tuple(items), tuple(speeds), tuple(peaks), tuple(channels), base, tuple(notes))


def _item(i: int, r: Requirement, gains: xr.Dataset, active, available, gain_channels, notes: list) -> Item:
    """Requirement ``i`` resolved on the (unchecked, full) ``gains``: its lines, its speeds among the
    ``available`` ones, its base channels and, where the gains give line frequencies, its band."""
    path = f"tolerance.requirement[{i}]"
    need = COMBINED_CHANNELS.get(r.channel, (r.channel,))
    for c in need:
        if c not in gain_channels:
            raise InputError(
                f"{path}.channel = {r.channel!r} needs {c}, which the gains lack (channels: {', '.join(gain_channels)})"
            )
    names = requirement_lines(r, gains, active, path, notes)
    at = tuple(_pick_speed(available, s, f"{path}.speeds_rpm") for s in r.speeds_rpm)
    within, band = None, (math.nan, math.nan)
    if "line_frequency" in gains:
        f = gains.line_frequency.sel(speed_rpm=list(at), peak=list(names)).transpose("speed_rpm", "peak").values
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
    return Item(i, names, at, need, r.channel, r.limit, within, band)

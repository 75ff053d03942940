"""Which catalogue lines a configuration's excitation sources can make (docs/model.md, Line frequencies;
docs/lines.md).

Every line of the wheel lies on the lattice p f_c + q f_o + s f_s of the cage frequency f_c, the outer
race's frequency relative to the cage f_o = f - f_c, and the ball spin f_s (Omega = f_c + f_o; paper
Eqs. 47-48). Each source perturbs ball j like exp(i (a phi_j + nu t)), phi_j = omega_c t + 2 pi j / N_b
its azimuth, with a per-ball order a and a lattice frequency nu (docs/model.md, Waviness):

- imbalance: the whirl of the outer race, forward and backward, a = 1, nu = -+Omega;
- inner-race harmonic of order k (radial or axial): geometric a = k, nu = 0; paper a = 1, nu = (k - 1) omega_c
  (the printed phase lacks the order multiplier);
- outer-race harmonic of order k: geometric a = k, nu = -k Omega (the race turns); paper a = 1,
  nu = k omega_o - omega_c;
- ball harmonic of order n: a = 0, nu = n omega_s.

The bearing sums the balls: the radial force and the tilt moments (sum of Q_j e^{+-i phi_j}) keep a
pattern where a +- 1 is a multiple of N_b, at frequency nu + (a +- 1) omega_c; the axial force
(sum of Q_j) where a is, at nu + a omega_c. The linear response carries the sources' own lines; the
bearing's nonlinearity adds the products of two patterns (a1 + a2, nu1 + nu2). A catalogue line is
possible when one of these lands on its lattice point; ball-to-ball differences (per-ball phases of a
ball waviness) break the N_b-fold symmetry, and then every a counts. Lines beyond second order in the
sources are left out: they lie far below the floor at waviness and imbalance amplitudes of practice.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from ..bearing import canonical_points

_INNER = ("inner_radial", "inner_axial")
_OUTER = ("outer_radial", "outer_axial")


def source_patterns(params: Parameters, waviness: bool = True) -> tuple[np.ndarray, int]:
    """The first-order per-ball patterns of the configuration's sources (module docstring;
    docs/model.md section 10): each source perturbs ball j like exp(i (a phi_j + nu t)), nu on the
    lattice (p, q, s).

    Parameters
    ----------
    params : Parameters
        the wheel (its waviness, imbalance, ball sizes and phase convention).
    waviness : bool
        False: smooth bearings, the imbalance alone.

    Returns
    -------
    tuple
        (patterns, symmetry): the rows (a, p, q, s) of the patterns, their conjugates included, as an
        int64 array (rows, 4); and the symmetry order N_b (1 when ball-to-ball differences break it).
    """
    w, geometric = params.waviness, params.model.waviness_phase == "geometric"
    rows = []
    if params.wheel.static_imbalance > 0 or params.wheel.dynamic_imbalance > 0:
        rows += [(1, -1, -1, 0), (1, 1, 1, 0)]
    symmetry = params.bearing.n_balls
    if waviness:
        for k in sorted({h.order for s in _INNER for h in getattr(w, s)}):
            rows.append((k, 0, 0, 0) if geometric else (1, k - 1, 0, 0))
        for k in sorted({h.order for s in _OUTER for h in getattr(w, s)}):
            rows.append((k, -k, -k, 0) if geometric else (1, -1, k, 0))
        for n in sorted({h.order for h in w.ball}):
            rows.append((0, 0, 0, n))
        for n in sorted({h.order for own in w.balls for h in own}):  # each ball's own waviness
            rows.append((0, 0, 0, n))
        if (w.ball and len(set(w.ball_phase_offsets)) > 1) or any(w.balls):
            symmetry = 1
    if len(set(params.bearing.ball_diameter_deviations)) > 1:
        # balls of different sizes: a per-ball pattern fixed in the cage (a = 0, nu = 0) that breaks the
        # N_b-fold symmetry, so its lines lie at multiples of the cage frequency
        rows.append((0, 0, 0, 0))
        symmetry = 1
    patterns = np.array(rows, dtype=np.int64).reshape(-1, 4)
    return np.concatenate([patterns, -patterns]), symmetry


def pattern_lines(patterns: np.ndarray, symmetry: int) -> np.ndarray:
    """The lattice points of the bearing-force lines that per-ball ``patterns`` make (module docstring;
    docs/model.md section 10): the sum over the balls keeps a pattern in the radial force and the tilt
    moments where a +- 1 is a multiple of ``symmetry``, in the axial force where a is, at
    nu + (a +- 1) omega_c or nu + a omega_c.

    Parameters
    ----------
    patterns : numpy.ndarray
        (rows, 4) int rows (a, p, q, s), as ``source_patterns`` gives them.
    symmetry : int
        the symmetry order (N_b, or 1 when ball-to-ball differences break it).

    Returns
    -------
    numpy.ndarray
        (m, 3) canonical lattice points (p, q, s), first non-zero entry positive, the zero point left out.
    """
    points = canonical_points(_pattern_points(patterns, np.full(patterns.shape[0], symmetry))[1])
    return points[np.any(points != 0, axis=1)]


def _pattern_points(patterns: np.ndarray, symmetry: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, point): the lattice points (k, 3) that pattern rows (rows, 4) keep (``pattern_lines``), each
    row with its own symmetry order (rows,), and the row each point comes from; not yet canonical."""
    a, nu = patterns[:, 0], patterns[:, 1:]
    rows, points = [], []
    for shift in (-1, 0, 1):
        ball_sum = a + shift  # the per-ball order that the sum over the balls keeps
        keep = np.flatnonzero(ball_sum % symmetry == 0)
        point = nu[keep].copy()
        point[:, 0] += ball_sum[keep]
        rows.append(keep)
        points.append(point)
    return np.concatenate(rows), np.concatenate(points)


#: Offset of a lattice coordinate in its point's integer key (``_point_keys``): orders of practice and
#: their second-order sums lie far inside +-2^19, and three 20-bit fields fit an int64.
_KEY_BITS = 20


def _point_keys(points: np.ndarray) -> np.ndarray:
    """One int64 per lattice point (..., 3), so that sets of points compare by np.isin."""
    shifted = points.astype(np.int64) + (1 << (_KEY_BITS - 1))
    return (shifted[..., 0] << (2 * _KEY_BITS)) | (shifted[..., 1] << _KEY_BITS) | shifted[..., 2]


def _reachable_points(found: Sequence[tuple[np.ndarray, int]]) -> tuple[np.ndarray, np.ndarray]:
    """(config, points): the canonical lattice points (m, 3) of the first- and second-order lines (the
    patterns and their pairwise sums, ``pattern_lines``; repeats kept, the zero point left out) of each
    configuration's (patterns, symmetry) in ``found`` (``source_patterns``), for a whole batch in array
    operations: a set of tuples per configuration costs ~1 ms, and a study builds thousands of catalogues
    a second."""
    width = max((patterns.shape[0] for patterns, _ in found), default=0)
    table = np.zeros((len(found), width, 4), np.int64)
    valid = np.zeros((len(found), width), bool)
    for c, (patterns, _) in enumerate(found):
        table[c, : patterns.shape[0]], valid[c, : patterns.shape[0]] = patterns, True
    pairs = (table[:, :, None] + table[:, None, :]).reshape(len(found), -1, 4)
    both = (valid[:, :, None] & valid[:, None, :]).reshape(len(found), -1)
    rows = np.concatenate([table, pairs], axis=1)
    config, column = np.nonzero(np.concatenate([valid, both], axis=1))
    symmetry = np.array([s for _, s in found], np.int64)[config]
    origin, points = _pattern_points(rows[config, column], symmetry)
    points = canonical_points(points)
    nonzero = np.any(points != 0, axis=1)
    return config[origin[nonzero]], points[nonzero]


@functools.lru_cache(maxsize=4096)
def _reachable(patterns_key: bytes, n_rows: int, symmetry: int) -> frozenset:
    patterns = np.frombuffer(patterns_key, dtype=np.int64).reshape(n_rows, 4)
    _, points = _reachable_points([(patterns, symmetry)])
    return frozenset(map(tuple, np.unique(points, axis=0).tolist()))


def reachable_lines(params: Parameters, *, waviness: bool = True) -> frozenset:
    """Canonical lattice points (p, q, s) of every line that the sources of ``params`` make, up to
    second order (module docstring); ``waviness=False``: smooth bearings, the imbalance alone.

    Parameters
    ----------
    params : Parameters
        the wheel (its waviness, imbalance and phase convention).
    waviness : bool
        False: the imbalance alone.

    Returns
    -------
    frozenset
        the lattice points (p, q, s), first non-zero entry positive.
    """
    patterns, symmetry = source_patterns(params, waviness)
    return _reachable(patterns.tobytes(), patterns.shape[0], symmetry)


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
    unique, where = np.unique(_point_keys(lattice), return_inverse=True)
    reach = np.zeros((len(params), unique.size), bool)
    config, keys = np.zeros(0, int), unique
    if unique.size:
        config, points = _reachable_points([source_patterns(p, waviness) for p in params])
        keys = _point_keys(points)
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
    a race harmonic of order n makes lines up to order n + 1 (IF_{n+1}, Omega +- OF_{n+1}; module docstring),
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
    races = [h.order for p in params for s in (*_INNER, *_OUTER) for h in getattr(p.waviness, s)]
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
        np.array([k.speed for k in kin]) * hz,
        np.array([k.cage_speed for k in kin]) * hz,
        np.array([k.spin_speed for k in kin]) * hz,
        inner_orders=inner_orders,
        outer_orders=outer_orders,
        spin_orders=spin_orders,
        combinations=combinations,
        natural_hz=natural_hz,
    )
    return restrict_to_sources(lines, params, waviness=waviness)

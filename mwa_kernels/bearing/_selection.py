"""The selection rules: which lines of the bearing forces a configuration's excitation sources make
(docs/model.md, Line frequencies; docs/lines.md). Bearing physics (how the balls sum the per-ball
perturbations), used by the line catalogue (spectra), the harmonic balance (steady) and the Campbell
diagram (linear).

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

from .._params import Parameters
from ._kinematics import canonical_points

__all__ = ["source_patterns", "pattern_lines", "reachable_lines", "reachable_points", "point_keys"]

#: The race surfaces whose harmonics enter at the inner and at the outer contact.
INNER_SURFACES = ("inner_radial", "inner_axial")
OUTER_SURFACES = ("outer_radial", "outer_axial")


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
        for k in sorted({h.order for s in INNER_SURFACES for h in getattr(w, s)}):
            rows.append((k, 0, 0, 0) if geometric else (1, k - 1, 0, 0))
        for k in sorted({h.order for s in OUTER_SURFACES for h in getattr(w, s)}):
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


#: Offset of a lattice coordinate in its point's integer key (``point_keys``): orders of practice and
#: their second-order sums lie far inside +-2^19, and three 20-bit fields fit an int64.
_KEY_BITS = 20


def point_keys(points: np.ndarray) -> np.ndarray:
    """One int64 per lattice point (..., 3), so that sets of points compare by np.isin (the line catalogue
    matches its lines to the reachable points with them)."""
    shifted = points.astype(np.int64) + (1 << (_KEY_BITS - 1))
    return (shifted[..., 0] << (2 * _KEY_BITS)) | (shifted[..., 1] << _KEY_BITS) | shifted[..., 2]


def reachable_points(found: Sequence[tuple[np.ndarray, int]]) -> tuple[np.ndarray, np.ndarray]:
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
    _, points = reachable_points([(patterns, symmetry)])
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

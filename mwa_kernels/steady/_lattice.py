"""Which torus harmonics the harmonic balance keeps, and how fine its grid is.

A quasi-periodic response on the torus (theta_c, theta_o) is q = sum_{|a|, |b| <= H} Q_ab
e^{i (a theta_c + b theta_o)}; harmonic (a, b) is the catalogue's lattice point (p, q) = (a, b) at the
frequency a f_c + b f_o (paper Eqs. 47-48; bearing/_selection.py). H must hold every line asked for and
every line the waviness makes at first order (the waviness orders in the configuration's phase
convention: paper inner order n acts at a = n - 1, outer order m at (-1, m); geometric orders at the
multiples of N_b next to them, bearing/_selection.py), so that no first-order force is left out of the
balance, and a margin beyond (HARMONIC_MARGIN, BALL_PASS_MULTIPLES: the products that feed the kept
lines). The grid N x N samples the bearing force; products of two kept harmonics reach 2H and of
three 3H, which alias onto the kept ones unless N > 2H (two) or N > 4H (three: the Hertz contact's
cubic term is strong where the ball-pass harmonics are, in the geometric convention). Measured on the
paper's 5000 rpm case, geometric convention (H = 12): N = 38 (3H + 2) changes the lines by 1.2e-3 when
doubled, N = 50 (4H + 2) by < 1e-4 (tests/test_steady_balance.py).

Ball waviness adds the ball spin theta_s = omega_s t as a third angle (docs/model.md sections 3 and 14):
q = sum Q_abs e^{i (a theta_c + b theta_o + s theta_s)}, |s| <= S, on an N x N x N_s grid. A ball
harmonic of order n enters each contact as e^{+-i n theta_s} (bearing/_selection.py: the pattern
(a, nu) = (0, n omega_s)), so the bearing force carries every multiple m n of it and the sums and
differences of the orders. How strongly depends on the parity: the inner and outer contacts are opposite
points of the ball, so the outer contact reads w_o = (-1)^n w_i (geometric convention) or -w_i (paper
convention, the half turn not multiplied by the order). Where w_o = -w_i (odd orders, and every order in
the paper convention) the two contacts' interferences cancel to first order, the ball only shifts along
its contact line, and the force at s = n is ~1e-3 of an even geometric order's (the blocked force of 0.1 um
at 5000 rpm, consistent formulation: 1.3e-3 N for order 3 or for any order in the paper convention, 6.4 N
for order 2 in the geometric one; 8e-3 N in the paper formulation, whose ball waviness also shifts the
reference geometry); its multiples fall off by 1e-2 to 5e-4 each. S therefore holds SPIN_MULTIPLES times the largest ball order (the
products of up to three ball harmonics, which feed back on the lines) and the lines asked for plus
SPIN_MARGIN; N_s follows the rule of N (4 S + 2: no aliasing of products of up to three kept harmonics;
at S = 14, N_s = 30, 44, 58 change the lines > 1 % of their channel's largest by 0.17, 1.0e-4, 7e-8 against
N_s = 116). The (a, b) harmonics of a
configuration with ball waviness but smooth races carry only the imbalance and, where the balls differ,
their cage-order patterns: H then needs no ball-pass multiples and a smaller margin (BALL_HARMONIC_MARGIN).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._errors import InputError
from .._params import Parameters
from ..bearing import canonical_points, pattern_lines, reachable_lines, source_patterns

#: Smallest H: the imbalance's second harmonic (2 Omega = lattice (2, 2)) and its neighbours.
MIN_HARMONICS = 3
#: Harmonics kept beyond the largest line asked for and the largest first-order source line: their
#: products with the waviness and imbalance feed the kept lines. Measured on the paper's 5000 rpm case
#: (lines up to order 13, tolerance 1e-9, against H = 21 on a 172 grid): H = 12, 14, 16 change the lines
#: > 1 % of the channel's largest by up to 1.0e-2, 6.9e-3, 4.3e-3 (geometric) and 5.3e-4 .. 3.6e-4
#: (paper convention); H = 21 (margin 8) by 2.4e-7.
HARMONIC_MARGIN = 8
#: With race waviness, H covers the ball-pass harmonics up to this multiple of N_b (+ 1): the strong
#: ball-pass line k N_b and its nonlinear products feed each other. Measured on the paper's 5000 rpm case,
#: geometric convention, against H = 48: H = 21, 26, 32 leave 7.1e-3 on the lines > 1 % of the channel's
#: largest, H = 39 (> 3 N_b) 9.7e-5.
BALL_PASS_MULTIPLES = 3
#: With race waviness, H also holds every first- and second-order line of the sources (spectra
#: reachable_lines: the products of two patterns, which in the geometric convention reach the sum of two
#: orders) shifted by this many ball passes (N_b in the cage order): the ball-pass modulation of the
#: bearing's stiffness mixes each line into its neighbours k N_b away, and the lines asked for converge
#: only with those kept. Measured (benchmarks/steady_accuracy.py: the paper case and 32 random wheels of
#: 12-24 harmonics per race, orders 1-30, up to 0.3 um, 1000-5000 rpm; against 12 s integrations settled
#: 4 s), the share of the lines >= 20 dB / >= 60 dB above the integrator's floor within 0.5 % with every
#: wheel at H = 39 (the first-order lines + 8 alone), 56, 72, 88: 80.1 / 95.6, 89.0 / 98.5, 92.8 / 99.55,
#: 94.9 / 99.75 % (the geometric wheels, whose second-order lines reach order 60: 55.8 / 78.6, 79.0 / 93.0,
#: 90.3 / 98.1, 95.0 / 99.2 %); the paper case is the same from H = 39.
SOURCE_BALL_PASSES = 2
#: HARMONIC_MARGIN where the batch has ball waviness and no race waviness: the (a, b) harmonics then carry
#: the imbalance and, where ball-to-ball differences break the N_b-fold symmetry, the cage-order patterns of
#: the balls. Measured at 4000 rpm, ball orders 2-6 of 0.05-0.1 um, geometric convention (S = 14), against
#: H = 12 (every ball alike) and H = 10 (per-ball phase offsets), on the lines > 1 % of the channel's largest:
#: every ball alike, H = 2 leaves 1e-9; with the offsets (lines up to |a| = 3) H = 3, 4, 6 leave 4.2e-3,
#: 4.6e-4, 1.4e-7.
BALL_HARMONIC_MARGIN = 3
#: With ball waviness, S covers this multiple of the largest ball order: the products of up to three ball
#: harmonics. Measured at 4000 rpm, ball orders 2-6 of 0.05-0.1 um, geometric convention, every ball alike
#: (H = 4, tolerance 1e-9), against S = 24, on the lines > 1 % of the channel's largest: S = 6, 8, 10, 12,
#: 14, 18 leave 7.6e-2, 1.3e-2, 9.4e-3, 9.5e-4, 1.6e-4, 3.8e-7 (per-ball phase offsets, 3000 rpm: 5.7e-2,
#: 9.5e-4, 1.2e-3, 2.2e-5, 2.2e-6, 6e-9; paper convention < 2e-9 from S = 6). The weak lines of second order
#: in the balls converge later: with the phase offsets, L(-4, 0, 8) (3e-5 of its channel's largest) is 6.2 %
#: off at S = 14 and 16, 4e-4 at S = 18 (against S = 30; tests/test_steady_ball.py).
SPIN_MULTIPLES = 3
#: Spin harmonics kept beyond the largest spin order of the lines asked for.
SPIN_MARGIN = 2

_RACES = ("inner_radial", "inner_axial", "outer_radial", "outer_axial")


def has_ball_waviness(params: Parameters) -> bool:
    """True when a ball carries waviness (the shared ``waviness.ball`` or a ball's own ``waviness.balls``):
    the response then depends on the ball spin, the third torus angle.

    Parameters
    ----------
    params : Parameters
        the configuration.

    Returns
    -------
    bool
        whether its harmonic balance needs the spin angle.
    """
    return bool(params.waviness.ball) or any(params.waviness.balls)


def _has_race_waviness(params: Parameters) -> bool:
    return any(getattr(params.waviness, s) for s in _RACES)


def source_extent(params: Parameters) -> int:
    """Largest |a|, |b| of the first-order lines of the configuration's waviness and imbalance
    (bearing/_selection.py ``source_patterns``: the per-ball patterns; a radial line where a +- 1, an
    axial one where a is a multiple of N_b)."""
    patterns, symmetry = source_patterns(params, True)
    if patterns.size == 0:
        return 0
    points = pattern_lines(patterns, symmetry)
    return int(np.abs(points[:, :2]).max()) if points.size else 0


def reach_extent(params: Parameters) -> int:
    """Largest |a|, |b| of the first- and second-order lines of the configuration's waviness and imbalance
    (spectra.reachable_lines)."""
    reach = reachable_lines(params)
    return max((max(abs(p), abs(q)) for p, q, _ in reach), default=0)


def spin_extent(params: Parameters) -> int:
    """Largest ball waviness order of the configuration (shared and per-ball surfaces): the largest |s|
    of its first-order lines (bearing/_selection.py, pattern (0, n omega_s)); 0 without ball waviness."""
    w = params.waviness
    return max([h.order for h in w.ball] + [h.order for own in w.balls for h in own], default=0)


def required_harmonics(params: Sequence[Parameters], lattice: np.ndarray | None = None) -> int:
    """The least H that can resolve the lines: the largest |p|, |q| of the ``lattice`` points (m, 2 or 3)
    of the lines asked for and of every configuration's first-order source lines (``source_extent``).
    Below it a line asked for is no kept harmonic (not solved for) and a source's first-order force is
    left out of the balance, which changes the lines that are kept (harmonics = 1 on the paper's wheel
    doubles IF_1). ``choose_harmonics`` adds the margins that make the kept lines converge.

    Parameters
    ----------
    params : sequence of Parameters
        the configurations.
    lattice : numpy.ndarray or None
        (m, 2 or 3) lattice points of the lines asked for; None: none.

    Returns
    -------
    int
        the least H.
    """
    extent = [0] + [source_extent(p) for p in params]
    if lattice is not None and np.size(lattice):
        extent.append(int(np.abs(np.asarray(lattice)[:, :2]).max()))
    return max(extent)


def choose_harmonics(params: Sequence[Parameters], lattice: np.ndarray | None = None) -> int:
    """H for a batch: the largest |p|, |q| of the ``lattice`` points (m, 2 or 3) of the lines asked for
    and of every configuration's first-order source lines (``source_extent``), plus HARMONIC_MARGIN
    (BALL_HARMONIC_MARGIN where the batch has ball waviness and no race waviness); with race waviness at
    least BALL_PASS_MULTIPLES N_b + 1 and the extent of the first- and second-order source lines
    (``reach_extent``) plus SOURCE_BALL_PASSES N_b; at least MIN_HARMONICS.

    Parameters
    ----------
    params : sequence of Parameters
        the batch's configurations.
    lattice : numpy.ndarray or None
        (m, 2 or 3) lattice points (cage, outer[, spin] orders) of the lines asked for; None: none.

    Returns
    -------
    int
        H, the harmonics kept per angle.
    """
    least = required_harmonics(params, lattice)
    ball_pass = [
        max(BALL_PASS_MULTIPLES * p.bearing.n_balls + 1, reach_extent(p) + SOURCE_BALL_PASSES * p.bearing.n_balls)
        for p in params
        if _has_race_waviness(p)
    ]
    ball_only = not ball_pass and any(has_ball_waviness(p) for p in params)
    return max([MIN_HARMONICS, least + (BALL_HARMONIC_MARGIN if ball_only else HARMONIC_MARGIN)] + ball_pass)


def choose_spin_harmonics(params: Sequence[Parameters], lattice: np.ndarray | None = None) -> int:
    """S for a batch: 0 without ball waviness; else the larger of SPIN_MULTIPLES times the largest ball
    order (``spin_extent``) and the largest |s| of the ``lattice`` points plus SPIN_MARGIN (module
    docstring).

    Parameters
    ----------
    params : sequence of Parameters
        the batch's configurations.
    lattice : numpy.ndarray or None
        (m, 2 or 3) lattice points of the lines asked for (the third column, if any, the spin order).

    Returns
    -------
    int
        S, the spin harmonics kept.
    """
    orders = [spin_extent(p) for p in params if has_ball_waviness(p)]
    if not orders:
        return 0
    asked = 0
    if lattice is not None and np.size(lattice) and np.shape(lattice)[1] > 2:
        asked = int(np.abs(np.asarray(lattice)[:, 2]).max())
    return max(SPIN_MULTIPLES * max(orders), asked + SPIN_MARGIN)


def choose_grid(harmonics: int) -> int:
    """N for H kept harmonics: the smallest even N >= 4H + 1 (no aliasing of products of up to three
    kept harmonics onto a kept one; module docstring).

    Parameters
    ----------
    harmonics : int
        H, the harmonics kept per angle.

    Returns
    -------
    int
        N, the grid points per angle.
    """
    n = 4 * int(harmonics) + 1
    return n + (n % 2)


def choose_spin_grid(spin_harmonics: int) -> int:
    """N_s for S kept spin harmonics: 1 for S = 0 (no spin angle), else ``choose_grid(S)`` (the same
    rule against aliasing; module docstring).

    Parameters
    ----------
    spin_harmonics : int
        S, the spin harmonics kept.

    Returns
    -------
    int
        N_s, the grid points along the spin angle.
    """
    return 1 if int(spin_harmonics) == 0 else choose_grid(spin_harmonics)


def harmonic_indices(harmonics: int, grid: int) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) (K,) of the kept harmonics |a|, |b| <= H, K = (2H + 1)^2, in ascending a then b; their
    FFT bins on an N-grid are a mod N, b mod N.

    Parameters
    ----------
    harmonics : int
        H, the harmonics kept per angle, >= 0.
    grid : int
        N, the grid points per angle, > 2 H.

    Returns
    -------
    tuple of (numpy.ndarray, numpy.ndarray)
        (a, b), each (K,) integers.

    Raises
    ------
    ValueError
        H < 0 or 2 H >= N.
    """
    if not 0 <= 2 * harmonics < grid:
        raise InputError(
            f"harmonics = {harmonics} is out of range for grid = {grid}: must have 2 H < N "
            f"(grid >= {2 * harmonics + 1})"
        )
    r = np.arange(-harmonics, harmonics + 1)
    a, b = np.meshgrid(r, r, indexing="ij")
    return a.ravel(), b.ravel()


def torus_harmonics(
    harmonics: int, grid: int, spin_harmonics: int = 0, spin_grid: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, s) (K,) of the kept harmonics |a|, |b| <= H, |s| <= S, K = (2H + 1)^2 (2S + 1), in
    ascending a, then b, then s (for S = 0 the order of ``harmonic_indices``, s = 0); their flat FFT bin
    on the N x N x N_s grid is ((a mod N) N + b mod N) N_s + s mod N_s.

    Parameters
    ----------
    harmonics : int
        H, the harmonics kept per race angle, >= 0.
    grid : int
        N, the grid points per race angle, > 2 H.
    spin_harmonics : int
        S, the spin harmonics kept, >= 0.
    spin_grid : int
        N_s, the grid points along the spin angle, > 2 S.

    Returns
    -------
    tuple of numpy.ndarray
        (a, b, s), each (K,) integers.

    Raises
    ------
    ValueError
        H or S < 0, 2 H >= N or 2 S >= N_s.
    """
    a, b = harmonic_indices(harmonics, grid)
    if not 0 <= 2 * spin_harmonics < spin_grid:
        raise InputError(
            f"spin_harmonics = {spin_harmonics} is out of range for spin_grid = {spin_grid}: must have 2 S < N_s "
            f"(spin_grid >= {2 * spin_harmonics + 1})"
        )
    r = np.arange(-spin_harmonics, spin_harmonics + 1)
    return np.repeat(a, r.size), np.repeat(b, r.size), np.tile(r, a.size)


def reachable_part(lattice: np.ndarray | None, params: Sequence[Parameters]) -> np.ndarray | None:
    """The rows of ``lattice`` (m, 2 or 3) that the sources of some configuration of ``params`` can make
    (spectra.reachable_lines, up to second order): the lines a configuration's catalogue keeps
    (spectra.restrict_to_sources). The ball-waviness group sizes its H from them, so that the race lines a
    study asks for of other configurations do not inflate its 3-D grid.

    Parameters
    ----------
    lattice : numpy.ndarray or None
        (m, 2 or 3) lattice points (p, q[, s]); None: none.
    params : sequence of Parameters
        the configurations.

    Returns
    -------
    numpy.ndarray or None
        the reachable rows (as given), or None.
    """
    if lattice is None or not np.size(lattice):
        return lattice
    points = np.asarray(lattice, np.int64)
    full = np.zeros((points.shape[0], 3), np.int64)
    full[:, : points.shape[1]] = points
    reach = set().union(*(reachable_lines(p) for p in params))
    keep = np.array([tuple(x) in reach for x in canonical_points(full).tolist()], bool)
    return points[keep]

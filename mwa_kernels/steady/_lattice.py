"""Which torus harmonics the harmonic balance keeps, and how fine its grid is.

A quasi-periodic response on the torus (theta_c, theta_o) is q = sum_{|a|, |b| <= H} Q_ab
e^{i (a theta_c + b theta_o)}; harmonic (a, b) is the catalogue's lattice point (p, q) = (a, b) at the
frequency a f_c + b f_o (paper Eqs. 47-48; spectra/_sources.py). H must hold every line asked for and
every line the waviness makes at first order (the waviness orders in the configuration's phase
convention: paper inner order n acts at a = n - 1, outer order m at (-1, m); geometric orders at the
multiples of N_b next to them, spectra/_sources.py), so that no first-order force is left out of the
balance, and a margin beyond (HARMONIC_MARGIN, BALL_PASS_MULTIPLES: the products that feed the kept
lines). The grid N x N samples the bearing force; products of two kept harmonics reach 2H and of
three 3H, which alias onto the kept ones unless N > 2H (two) or N > 4H (three: the Hertz contact's
cubic term is strong where the ball-pass harmonics are, in the geometric convention). Measured on the
paper's 5000 rpm case, geometric convention (H = 12): N = 38 (3H + 2) changes the lines by 1.2e-3 when
doubled, N = 50 (4H + 2) by < 1e-4 (tests/test_steady_balance.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._errors import InputError
from .._params import Parameters
from ..spectra._sources import _lines_of, _patterns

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


def source_extent(params: Parameters) -> int:
    """Largest |a|, |b| of the first-order lines of the configuration's waviness and imbalance
    (spectra/_sources.py ``_patterns``: the per-ball patterns; a radial line where a +- 1, an axial one
    where a is a multiple of N_b)."""
    patterns, symmetry = _patterns(params, True)
    if patterns.size == 0:
        return 0
    points = _lines_of(patterns, symmetry)
    return int(np.abs(points[:, :2]).max()) if points.size else 0


def choose_harmonics(params: Sequence[Parameters], lattice: np.ndarray | None = None) -> int:
    """H for a batch: the largest |p|, |q| of the ``lattice`` points (m, 2 or 3) of the lines asked for
    and of every configuration's first-order source lines (``source_extent``), plus HARMONIC_MARGIN; with
    race waviness at least BALL_PASS_MULTIPLES N_b + 1; at least MIN_HARMONICS.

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
    extent = [0] + [source_extent(p) for p in params]
    if lattice is not None and np.size(lattice):
        extent.append(int(np.abs(np.asarray(lattice)[:, :2]).max()))
    ball_pass = [BALL_PASS_MULTIPLES * p.bearing.n_balls + 1 for p in params if not p.waviness.is_smooth]
    return max([MIN_HARMONICS, max(extent) + HARMONIC_MARGIN] + ball_pass)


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

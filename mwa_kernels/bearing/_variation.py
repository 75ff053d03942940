"""Random manufacturing variation for Monte Carlo designs (docs/model.md, Ball-size variation and
Waviness spectra): the ball set's size variation by ball grade, and waviness spectra from a power law.

Ball grades: ISO 3290-1:2014 (steel balls), the tolerances by grade, "variation of ball lot diameter" V_DwL, the
difference between the mean diameters of the largest and the smallest ball of a lot; ABMA STD 10 grades
the same (G3: 5 uin, G5: 10 uin, G10: 20 uin). The balls of one bearing come from one lot, so V_DwL
bounds the spread of their diameters: drawn uniformly in +-V_DwL / 2 (or normally, sigma = V_DwL / 4,
truncated there), about the nominal d_b (the lot's own gauge offset is not drawn: it moves every ball
alike, a preload matter, not a ball-to-ball one).

Waviness spectrum: A_k = A_ref (k / k_ref)^(-s) F_k for every order k of a range, F_k a random factor
per order, psi_k a random phase (a measured spectrum's amplitudes scatter about a power-law fit; the
random phases make the profile a random process with that amplitude spectrum).
"""

from __future__ import annotations

import numpy as np

from .._errors import InputError

__all__ = ["BALL_GRADES", "draw_ball_diameter_deviations", "spectrum_law"]

#: Lot diameter variation V_DwL [m] of the ISO 3290-1:2014 grades of steel balls.
BALL_GRADES = {
    "G3": 0.13e-6,
    "G5": 0.25e-6,
    "G10": 0.5e-6,
    "G16": 0.8e-6,
    "G20": 1.0e-6,
    "G24": 1.2e-6,
    "G28": 1.4e-6,
    "G40": 2.0e-6,
    "G60": 3.0e-6,
    "G100": 5.0e-6,
    "G200": 10.0e-6,
}
DEVIATION_KINDS = ("uniform", "normal")


def draw_ball_diameter_deviations(
    rng: np.random.Generator, size: tuple[int, int], spread: float, kind: str = "uniform"
) -> np.ndarray:
    """Ball diameter deviations [m], shape ``size`` (wheel, ball), from nominal, of spread ``spread``
    [m] (the lot diameter variation: largest minus smallest at most): ``uniform`` in +-spread/2, or
    ``normal`` with sigma = spread/4 truncated at +-spread/2 by redrawing (a function of the seed alone).

    Parameters
    ----------
    rng : numpy.random.Generator
        the random source.
    size : tuple of int
        (wheel, ball).
    spread : float
        the lot diameter variation [m] (BALL_GRADES).
    kind : str
        'uniform' or 'normal'.

    Returns
    -------
    numpy.ndarray
        the deviations [m], shape ``size``.

    Raises
    ------
    ValueError
        an unknown ``kind``.
    """
    half = 0.5 * float(spread)
    if kind == "uniform":
        return rng.uniform(-half, half, size)
    if kind != "normal":
        raise InputError(f"kind = {kind!r} is not valid: must be one of {', '.join(DEVIATION_KINDS)}")
    values = rng.normal(0.0, 0.5 * half, size)
    bad = np.abs(values) > half
    while bad.any():
        values[bad] = rng.normal(0.0, 0.5 * half, int(bad.sum()))
        bad = np.abs(values) > half
    return values


def spectrum_law(orders: np.ndarray, reference_amplitude: float, reference_order: float, exponent: float) -> np.ndarray:
    """A_ref (k / k_ref)^(-s) [m] at ``orders`` k: the power law of a waviness spectrum.

    Parameters
    ----------
    orders : numpy.ndarray
        the harmonic orders k.
    reference_amplitude : float
        A_ref [m], the amplitude at the reference order.
    reference_order : float
        k_ref.
    exponent : float
        s, the spectrum's slope.

    Returns
    -------
    numpy.ndarray
        the amplitudes [m] at ``orders``.
    """
    return reference_amplitude * (np.asarray(orders, float) / reference_order) ** (-exponent)

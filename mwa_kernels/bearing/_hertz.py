"""Hertz point contact of a ball on a grooved raceway (docs/model.md section 2, paper section 2.2.1).

Host side only: the stiffness coefficient K of Q = K delta^1.5 depends on the geometry alone, so it is
computed once per configuration with scipy and handed to the kernels as a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from .._errors import InputError
from .._params import BearingGeometry, Material

HertzMethod = Literal["exact", "hamrock-brewe"]
Race = Literal["inner", "outer"]


@dataclass(frozen=True)
class HertzContact:
    """Hertz properties of one ball-raceway contact.

    Attributes: ``stiffness`` K [N/m^1.5]; ``rx``, ``ry`` the principal radii R_x (rolling direction)
    and R_y (transverse) [m]; ``effective_radius`` R, 1/R = 1/R_x + 1/R_y [m]; ``ellipticity`` k = a/b [-];
    ``first_integral`` F and ``second_integral`` E, the complete elliptic integrals of modulus
    e^2 = 1 - 1/k^2 [-]; ``method`` "exact" or "hamrock-brewe".
    """

    stiffness: float
    rx: float
    ry: float
    effective_radius: float
    ellipticity: float
    first_integral: float
    second_integral: float
    method: str


def contact_radii(geometry: BearingGeometry, race: Race) -> tuple[float, float]:
    """Principal radii (R_x, R_y) [m] of the contact at ``race`` (docs/model.md section 2).

    R_x = r_b (1 -/+ gamma) (- inner, + outer), R_y = r_g r_b / (r_g - r_b): the groove is concave
    transversally, so R_y is the conformal radius of ball and groove.

    Parameters
    ----------
    geometry : BearingGeometry
        the bearing.
    race : str
        'inner' or 'outer'.

    Returns
    -------
    tuple of float
        (R_x, R_y) [m].

    Raises
    ------
    ValueError
        a race that is not 'inner' or 'outer'.
    """
    rb = geometry.ball_radius
    if race == "inner":
        rx, rg = rb * (1.0 - geometry.gamma), geometry.inner_groove_radius
    elif race == "outer":
        rx, rg = rb * (1.0 + geometry.gamma), geometry.outer_groove_radius
    else:
        raise InputError(f"race = {race!r} is invalid: must be 'inner' or 'outer'")
    return rx, rg * rb / (rg - rb)


def _ellipticity_residual(k: float, curvature_difference: float) -> float:
    # (1/Rx - 1/Ry)/(1/Rx + 1/Ry) = [(k^2+1) E - 2F] / [(k^2-1) E], e^2 = 1 - 1/k^2 (docs/model.md section 2)
    m = 1.0 - 1.0 / (k * k)
    e_int, f_int = ellipe(m), ellipk(m)
    return ((k * k + 1.0) * e_int - 2.0 * f_int) / ((k * k - 1.0) * e_int) - curvature_difference


def hertz_stiffness(rx: float, ry: float, effective_modulus: float, method: HertzMethod = "exact") -> HertzContact:
    """Hertz stiffness K [N/m^1.5] of a point contact with principal relative radii R_y >= R_x [m].

    K = pi k E' sqrt(2 E R / (9 F^3)) (docs/model.md section 2; the paper's K = (pi k E'/3F) sqrt(2 E R / F)).
    ``method="exact"`` solves the ellipticity equation with the complete elliptic integrals;
    ``"hamrock-brewe"`` uses k = (R_y/R_x)^(2/pi), E = 1 + (pi/2 - 1) R_x/R_y,
    F = pi/2 + (pi/2 - 1) ln(R_y/R_x).

    Parameters
    ----------
    rx : float
        principal relative radius R_x in the rolling direction [m].
    ry : float
        principal relative radius R_y across it [m], R_y >= R_x.
    effective_modulus : float
        E' = E / (1 - nu^2) [Pa].
    method : str
        'exact' or 'hamrock-brewe'.

    Returns
    -------
    HertzContact
        the contact's Hertz properties.

    Raises
    ------
    ValueError
        R_y < R_x, or an unknown method.
    """
    if ry < rx:
        raise InputError(
            f"R_y = {ry:.6g} m < R_x = {rx:.6g} m: the contact ellipse would turn across the rolling "
            "direction (groove radius too large for this ball and pitch diameter)"
        )
    radius = 1.0 / (1.0 / rx + 1.0 / ry)
    if method == "exact":
        difference = (1.0 / rx - 1.0 / ry) / (1.0 / rx + 1.0 / ry)
        if difference < 1e-9:  # circular contact: k = 1, E = F = pi/2
            k, f_int, e_int = 1.0, math.pi / 2.0, math.pi / 2.0
        else:
            # The residual rises monotonically from -difference (k -> 1) to 1 - difference (k -> inf);
            # the Hamrock-Brewe value brackets the root generously on both sides.
            k_guess = (ry / rx) ** (2.0 / math.pi)
            lo, hi = 1.0 + 1e-6, 4.0 * k_guess + 10.0
            k = brentq(_ellipticity_residual, lo, hi, args=(difference,), xtol=1e-14, rtol=1e-15, maxiter=500)
            m = 1.0 - 1.0 / (k * k)
            f_int, e_int = float(ellipk(m)), float(ellipe(m))
    elif method == "hamrock-brewe":
        k = (ry / rx) ** (2.0 / math.pi)
        e_int = 1.0 + (math.pi / 2.0 - 1.0) * rx / ry
        f_int = math.pi / 2.0 + (math.pi / 2.0 - 1.0) * math.log(ry / rx)
    else:
        raise InputError(f"hertz = {method!r} is invalid: must be 'exact' or 'hamrock-brewe'")
    stiffness = math.pi * k * effective_modulus * math.sqrt(2.0 * e_int * radius / (9.0 * f_int**3))
    return HertzContact(stiffness, rx, ry, radius, float(k), f_int, e_int, method)


def hertz_contact(
    geometry: BearingGeometry, material: Material, race: Race, method: HertzMethod = "exact"
) -> HertzContact:
    """Hertz properties of the contact at the ``race`` ("inner" or "outer") raceway.

    Parameters
    ----------
    geometry : BearingGeometry
        the bearing.
    material : Material
        E and nu of balls and races.
    race : str
        'inner' or 'outer'.
    method : str
        'exact' (the ellipticity from the complete elliptic integrals) or 'hamrock-brewe' (the
        approximations).

    Returns
    -------
    HertzContact
        stiffness K [N/m^1.5], principal radii, ellipticity and elliptic integrals.

    Raises
    ------
    ValueError
        an unknown race or method, or a groove so open that R_y < R_x.
    """
    rx, ry = contact_radii(geometry, race)
    return hertz_stiffness(rx, ry, material.effective_modulus, method)

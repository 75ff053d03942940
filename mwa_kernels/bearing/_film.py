"""Elastohydrodynamic film thickness, Hamrock-Dowson central film (docs/model.md section 2, paper Eq. 15).

h_c = 2.69 R_x U^0.67 G^0.53 W^-0.067 (1 - 0.61 exp(-0.73 k)), W = Q / (E' R_x^2). Everything but the
load is fixed by geometry, material, lubricant and speed, so the host folds it into one coefficient:
h_c = H Q^-0.067. The load-dependent part is evaluated inside the per-ball iteration (kernels/_contact.py).
"""

from __future__ import annotations

import math

from .._params import Lubricant, Material
from ._hertz import HertzContact

#: Exponent of the load in the Hamrock-Dowson film formula: h_c ~ Q^-FILM_LOAD_EXPONENT.
FILM_LOAD_EXPONENT = 0.067
#: Dimensionless load W below which the film stops thickening. The formula's h ~ W^-0.067 diverges
#: as the load vanishes; held at its value at W = 1e-9 (Q of about 1 mN here, two to four decades
#: below the loads it was fitted to), the film stays finite, a contact can open, and the load is a
#: continuous function of the geometry. Loaded contacts (W > 1e-9) follow Eq. 15 exactly.
FILM_MIN_LOAD = 1e-9
#: Exponent of the deflection: h ~ delta^-FILM_DELTA_EXPONENT, since Q ~ delta^1.5.
FILM_DELTA_EXPONENT = 1.5 * FILM_LOAD_EXPONENT


def film_coefficient(contact: HertzContact, material: Material, lubricant: Lubricant, rolling_speed: float) -> float:
    """H [m N^0.067] such that h_c = H Q^-0.067 at this contact; 0 at rest (``rolling_speed`` [m/s] = 0).

    Parameters
    ----------
    contact : HertzContact
        the contact (its R_x and ellipticity).
    material : Material
        E' of balls and races.
    lubricant : Lubricant
        viscosity and pressure-viscosity coefficient.
    rolling_speed : float
        entrainment speed u [m/s] (BallKinematics.rolling_speed).

    Returns
    -------
    float
        H [m N^0.067]; 0 at rest.
    """
    if rolling_speed <= 0.0:
        return 0.0
    e_eff, rx = material.effective_modulus, contact.rx
    speed_parameter = lubricant.viscosity * rolling_speed / (e_eff * rx)  # U
    material_parameter = lubricant.pressure_viscosity * e_eff  # G
    load_scale = e_eff * rx * rx  # W = Q / load_scale
    return (
        2.69
        * rx
        * speed_parameter**0.67
        * material_parameter**0.53
        * load_scale**FILM_LOAD_EXPONENT
        * (1.0 - 0.61 * math.exp(-0.73 * contact.ellipticity))
    )


def film_cap(coefficient: float, contact: HertzContact, material: Material) -> float:
    """h_max [m]: the film at W = FILM_MIN_LOAD, the thickest the regularised film gets."""
    if coefficient == 0.0:
        return 0.0
    load = FILM_MIN_LOAD * material.effective_modulus * contact.rx**2
    return coefficient * load ** (-FILM_LOAD_EXPONENT)

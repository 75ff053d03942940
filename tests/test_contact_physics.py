"""Hertz stiffness, film coefficient and ball kinematics (host side, docs/model.md sections 1-2)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

import mwa_kernels as mk
from mwa_kernels.bearing import ball_kinematics, contact_radii, film_coefficient, hertz_contact, hertz_stiffness

P = mk.Parameters.paper()


@pytest.mark.parametrize("race", ["inner", "outer"])
def test_exact_and_hamrock_brewe_agree_for_b7004c(race):
    exact = hertz_contact(P.bearing, P.material, race, "exact")
    approx = hertz_contact(P.bearing, P.material, race, "hamrock-brewe")
    assert abs(approx.stiffness / exact.stiffness - 1) < 0.03
    assert abs(approx.ellipticity / exact.ellipticity - 1) < 0.03


@pytest.mark.parametrize("race", ["inner", "outer"])
def test_stiffness_matches_hand_calculation(race):
    # B7004C by hand: r_b = 3 mm, gamma = 6 cos 15 / 31, R_x = r_b (1 -/+ gamma), R_y = r_g r_b / (r_g - r_b)
    rb, gamma = 3e-3, 6e-3 * math.cos(math.radians(15)) / 31e-3
    rx = rb * (1 - gamma) if race == "inner" else rb * (1 + gamma)
    ry = 3.1e-3 * rb / 0.1e-3
    kappa = (1 / rx - 1 / ry) / (1 / rx + 1 / ry)
    k = brentq(
        lambda k: (
            ((k * k + 1) * ellipe(1 - 1 / k**2) - 2 * ellipk(1 - 1 / k**2)) / ((k * k - 1) * ellipe(1 - 1 / k**2))
            - kappa
        ),
        1.5,
        50.0,
        xtol=1e-14,
    )
    m = 1 - 1 / k**2
    e_prime = 2.075e11 / (1 - 0.3**2)
    radius = 1 / (1 / rx + 1 / ry)
    hand = math.pi * k * e_prime * math.sqrt(2 * ellipe(m) * radius / (9 * ellipk(m) ** 3))
    contact = hertz_contact(P.bearing, P.material, race)
    assert contact.rx == pytest.approx(rx, rel=1e-14) and contact.ry == pytest.approx(ry, rel=1e-12)
    assert contact.stiffness == pytest.approx(hand, rel=1e-10)
    assert 2.0e10 < contact.stiffness < 3.0e10  # N/m^1.5, the range of a 6 mm steel ball in a close groove


def test_circular_contact_is_classical_hertz_sphere():
    # Equal principal radii rho: Q = (4/3) E* sqrt(rho) delta^1.5 with E* = E'/2 (two equal bodies)
    rho, e_prime = 5e-3, 2.28e11
    for method in ("exact", "hamrock-brewe"):
        contact = hertz_stiffness(rho, rho, e_prime, method)
        assert contact.stiffness == pytest.approx(4 / 3 * (e_prime / 2) * math.sqrt(rho), rel=1e-12)


def test_near_circular_limit_is_continuous():
    e_prime = 2.28e11
    assert hertz_stiffness(1e-3, 1.0001e-3, e_prime).stiffness == pytest.approx(
        hertz_stiffness(1e-3, 1e-3, e_prime).stiffness, rel=1e-4
    )


def test_contact_radii_reject_unknown_race():
    with pytest.raises(ValueError, match="race = 'middle'"):
        contact_radii(P.bearing, "middle")


def test_kinematics_at_working_speed():
    kin = ball_kinematics(P.bearing, P.material, 5000.0)
    assert kin.speed_rad_s / (2 * math.pi) == pytest.approx(83.333, rel=1e-4)
    assert kin.inner_frequency(1) == pytest.approx(49.46, rel=1e-3)
    assert kin.outer_frequency(1) == pytest.approx(33.88, rel=1e-3)
    assert kin.spin_speed_rad_s / (2 * math.pi) == pytest.approx(207.8, rel=1e-3)
    # F_c = m_b d_e omega_c^2 / 2 with m_b = rho pi d_b^3 / 6
    m_b = 7800 * math.pi * 6e-3**3 / 6
    assert kin.centrifugal_force == pytest.approx(0.5 * m_b * 31e-3 * kin.cage_speed_rad_s**2, rel=1e-14)
    assert kin.ball_inertia == pytest.approx(m_b * 36e-6 / 10, rel=1e-14)


def test_kinematics_vanish_at_rest():
    kin = ball_kinematics(P.bearing, P.material, 0.0)
    assert kin.centrifugal_force == kin.gyroscopic_moment == kin.rolling_speed == 0.0


def test_film_coefficient_scaling():
    contact = hertz_contact(P.bearing, P.material, "inner")
    assert film_coefficient(contact, P.material, P.lubricant, 0.0) == 0.0
    u = ball_kinematics(P.bearing, P.material, 5000.0).rolling_speed
    h1 = film_coefficient(contact, P.material, P.lubricant, u)
    h2 = film_coefficient(contact, P.material, P.lubricant, 2 * u)
    assert h2 / h1 == pytest.approx(2**0.67, rel=1e-12)  # h ~ U^0.67
    film_at_15N = h1 * 15.0**-0.067
    assert 1e-8 < film_at_15N < 1e-6  # tens of nanometres: a thin, light oil at 5000 rpm


def test_the_film_series_is_exact_to_rounding_over_its_range():
    # kernels/_contact.py follows the film h ~ delta^-b by the series of (1 + c)^-b for |c| <= 1e-2
    from mwa_kernels.kernels import _contact

    b = _contact.FILM_DELTA_EXPONENT
    for c in np.linspace(-_contact._SERIES_RANGE, _contact._SERIES_RANGE, 41):
        series = sum(a * c**k for k, a in enumerate(_contact._FILM_SERIES))
        assert abs(series / (1.0 + c) ** -b - 1.0) < 4e-16

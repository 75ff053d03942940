"""Bearing physics: Hertz contacts, film, kinematics and the batched load distribution."""

from ._film import film_coefficient
from ._hertz import HertzContact, contact_radii, hertz_contact, hertz_stiffness
from ._kinematics import BallKinematics, ball_kinematics, rpm_to_rad_s
from ._load_distribution import DOFS, FORCE_COMPONENTS, bearing_force, solve_load_distribution
from ._loads import OPENED_CONTACT_FRACTION, bearing_load, contact_opened
from ._profile import ProfileFit, fit_profile

__all__ = [
    "HertzContact",
    "contact_radii",
    "hertz_contact",
    "hertz_stiffness",
    "film_coefficient",
    "BallKinematics",
    "ball_kinematics",
    "rpm_to_rad_s",
    "DOFS",
    "FORCE_COMPONENTS",
    "bearing_force",
    "solve_load_distribution",
    "OPENED_CONTACT_FRACTION",
    "bearing_load",
    "contact_opened",
    "ProfileFit",
    "fit_profile",
]

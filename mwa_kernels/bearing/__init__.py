"""Bearing physics: Hertz contacts, film, kinematics, the selection rules of the lines the sources make,
measured profiles fitted with harmonics and the batched load distribution."""

from . import _warm_up  # noqa: F401  (registers the kernel set with the compile phase)
from ._batch import RACE_RESIDUAL_TOLERANCE, pack_batch
from ._film import film_coefficient
from ._hertz import HertzContact, contact_radii, hertz_contact, hertz_stiffness
from ._kinematics import (
    LINE_KINDS,
    BallKinematics,
    KinematicLine,
    ball_kinematics,
    cage_speed_ratio,
    canonical_points,
    kinematic_lines,
    lattice_frequency,
    point_names,
    rpm_to_rad_s,
)
from ._load_distribution import DOFS, FORCE_COMPONENTS, bearing_force, solve_load_distribution
from ._loads import OPENED_CONTACT_FRACTION, bearing_load, contact_opened
from ._profile import ProfileFit, fit_profile
from ._selection import pattern_lines, reachable_lines, source_patterns
from ._variation import BALL_GRADES, draw_ball_diameter_deviations, spectrum_law

__all__ = [
    "HertzContact",
    "contact_radii",
    "hertz_contact",
    "hertz_stiffness",
    "film_coefficient",
    "BallKinematics",
    "KinematicLine",
    "LINE_KINDS",
    "ball_kinematics",
    "cage_speed_ratio",
    "canonical_points",
    "kinematic_lines",
    "point_names",
    "lattice_frequency",
    "rpm_to_rad_s",
    "RACE_RESIDUAL_TOLERANCE",
    "pack_batch",
    "DOFS",
    "FORCE_COMPONENTS",
    "bearing_force",
    "solve_load_distribution",
    "OPENED_CONTACT_FRACTION",
    "bearing_load",
    "contact_opened",
    "ProfileFit",
    "fit_profile",
    "source_patterns",
    "pattern_lines",
    "reachable_lines",
    "BALL_GRADES",
    "draw_ball_diameter_deviations",
    "spectrum_law",
]

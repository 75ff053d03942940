"""Ball kinematics and ball inertia loads (docs/model.md section 1; paper section 2.2.1, Eqs. 47-48).

Inner race fixed on the spindle, outer race turning with the flywheel at Omega, pure rolling at the
nominal contact angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._params import BearingGeometry, Material


def rpm_to_rad_s(speed_rpm: float) -> float:
    """Wheel speed [rpm] -> Omega [rad/s].

    Parameters
    ----------
    speed_rpm : float
        speed [rpm].

    Returns
    -------
    float
        the same speed [rad/s].
    """
    return float(speed_rpm) * 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class BallKinematics:
    """Ball motion and inertia loads at one wheel speed.

    ``speed`` Omega [rad/s]; ``cage_speed`` omega_c [rad/s]; ``spin_speed`` omega_s [rad/s];
    ``spin_axis_angle`` alpha [rad]; ``ball_mass`` m_b [kg]; ``ball_inertia`` I_b [kg m^2];
    ``centrifugal_force`` F_c [N]; ``gyroscopic_moment`` M_g [N m]; ``rolling_speed`` the
    entrainment speed u of the film [m/s].
    """

    speed: float
    cage_speed: float
    spin_speed: float
    spin_axis_angle: float
    ball_mass: float
    ball_inertia: float
    centrifugal_force: float
    gyroscopic_moment: float
    rolling_speed: float

    def inner_frequency(self, n: int | np.ndarray) -> float | np.ndarray:
        """IF_n = n omega_c / 2 pi [Hz] (Eq. 47)."""
        return np.asarray(n) * self.cage_speed / (2.0 * math.pi)

    def outer_frequency(self, m: int | np.ndarray) -> float | np.ndarray:
        """OF_m = m (Omega - omega_c) / 2 pi [Hz] (Eq. 48)."""
        return np.asarray(m) * (self.speed - self.cage_speed) / (2.0 * math.pi)


def ball_kinematics(geometry: BearingGeometry, material: Material, speed_rpm: float) -> BallKinematics:
    """Kinematics of docs/model.md section 1 at ``speed_rpm`` [rpm].

    Parameters
    ----------
    geometry : BearingGeometry
        the bearing (its kinematics are taken at the nominal contact angle).
    material : Material
        the ball material (the ball's mass and inertia).
    speed_rpm : float
        wheel speed [rpm] (the outer race's; the inner race is fixed).

    Returns
    -------
    BallKinematics
        cage and spin speeds, spin-axis angle, ball mass and inertia, centrifugal force, gyroscopic
        moment and the film's entrainment speed, SI units.
    """
    omega = rpm_to_rad_s(speed_rpm)
    db, de, b0 = geometry.ball_diameter, geometry.pitch_diameter, geometry.contact_angle
    gamma = geometry.gamma
    cage = 0.5 * (1.0 + gamma) * omega  # omega_c = (1 + gamma) Omega / 2
    spin = de / (2.0 * db) * (1.0 - gamma * gamma) * omega  # omega_s = (d_e / 2 d_b)(1 - gamma^2) Omega
    alpha = math.atan(math.sin(b0) / (math.cos(b0) + db / de))
    mass = material.density * math.pi * db**3 / 6.0
    inertia = mass * db * db / 10.0
    centrifugal = 0.5 * mass * de * cage * cage  # F_c = m_b d_e omega_c^2 / 2
    gyroscopic = inertia * spin * cage * math.sin(alpha)  # M_g = I_b omega_s omega_c sin(alpha)
    rolling = omega * (de * de - (db * math.cos(b0)) ** 2) / (4.0 * de)  # u of Eq. 15
    return BallKinematics(omega, cage, spin, alpha, mass, inertia, centrifugal, gyroscopic, rolling)

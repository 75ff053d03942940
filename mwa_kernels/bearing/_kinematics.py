"""Ball kinematics and ball inertia loads (docs/model.md section 1; paper section 2.2.1, Eqs. 47-48),
and the package's one definition of the kinematic line frequencies (docs/model.md section 10).

Inner race fixed on the spindle, outer race turning with the flywheel at Omega, pure rolling at the
nominal contact angle. Every line of the wheel lies on the lattice |p f_c + q f_o + s f_s| of the cage
frequency f_c, the outer race's frequency relative to the cage f_o = f - f_c and the ball spin f_s;
``kinematic_lines`` names the lattice points (Omega, 2Omega, IF_n, OF_m, BS_k and the combinations) and
``lattice_frequency`` gives their frequency. The spectra's line catalogue, the Campbell diagram's
excitation lines and ``BallKinematics.inner_frequency`` / ``outer_frequency`` all take them from here:
the lowest layer that needs them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import InputError
from .._params import BearingGeometry, Material

#: The line families of ``kinematic_lines``, in the catalogue's order.
LINE_KINDS = ("rotation", "inner", "outer", "spin", "combination")


def _family_point(kind: str, order):
    """Lattice point (p, q, s) of the line of ``order`` in a family (docs/model.md section 10): n Omega =
    (n, n, 0) as f = f_c + f_o; IF_n = n f_c = (n, 0, 0) (paper Eq. 47); OF_m = m (f - f_c) = (0, m, 0)
    (Eq. 48); BS_k = k f_s = (0, 0, k). ``order`` may be an array (then so are p, q, s)."""
    return {
        "rotation": (order, order, 0),
        "inner": (order, 0, 0),
        "outer": (0, order, 0),
        "spin": (0, 0, order),
    }[kind]


def lattice_frequency(point, cage, outer, spin=0.0):
    """|p f_c + q f_o + s f_s|: the frequency of the lattice point (p, q, s) (docs/model.md section 10;
    paper Eqs. 47-48), in the unit of the three rates (Hz, rad/s, or multiples of the wheel frequency).

    Parameters
    ----------
    point : sequence of int or array_like
        (p, q, s), the multiples of the cage, relative outer-race and spin rates.
    cage : float or array_like
        the cage rate f_c over the fixed frame.
    outer : float or array_like
        the outer race's rate relative to the cage, f_o = f - f_c.
    spin : float or array_like
        the ball spin rate f_s (needed only where s is not 0).

    Returns
    -------
    float or numpy.ndarray
        the line frequency (the rates broadcast together), >= 0.
    """
    p, q, s = point
    return np.abs(p * cage + q * outer + s * spin)


@dataclass(frozen=True)
class KinematicLine:
    """One named point of the line lattice (docs/model.md section 10): ``name`` as the spectra's
    catalogue names it (Omega, 2Omega, IF_n, OF_m, BS_k, Omega+IF_n ...), ``kind`` its family (one of
    LINE_KINDS), ``order`` its n, m or k and ``point`` (p, q, s), whose frequency is
    |p f_c + q f_o + s f_s| (``lattice_frequency``)."""

    name: str
    kind: str
    order: int
    point: tuple[int, int, int]


def kinematic_lines(
    inner_orders: int = 12, outer_orders: int = 12, spin_orders: int = 2, *, combinations: bool = True
) -> dict[str, KinematicLine]:
    """The named kinematic lines and their lattice points (docs/model.md section 10; paper Eqs. 47-48):
    Omega = (1, 1, 0), 2Omega = (2, 2, 0), IF_n = (n, 0, 0), OF_m = (0, m, 0), BS_k = (0, 0, k) and with
    ``combinations`` the rotation line modulated by the race lines, Omega+IF_n = (1 + n, 1, 0),
    Omega-IF_n = (1 - n, 1, 0), Omega+OF_m = (1, 1 + m, 0), Omega-OF_m = (1, 1 - m, 0).

    Parameters
    ----------
    inner_orders : int
        IF_1 .. IF_n.
    outer_orders : int
        OF_1 .. OF_m.
    spin_orders : int
        BS_1 .. BS_k.
    combinations : bool
        also Omega +- IF_n and Omega +- OF_m.

    Returns
    -------
    dict
        name -> KinematicLine, in the order of the spectra's line catalogue.

    Raises
    ------
    ValueError
        an order count that is not an integer >= 0.
    """
    counts = {"inner_orders": inner_orders, "outer_orders": outer_orders, "spin_orders": spin_orders}
    for key, value in counts.items():
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise InputError(f"{key} = {value!r} is out of range: must be an integer >= 0")
    lines: dict[str, KinematicLine] = {}

    def add(name: str, kind: str, order: int, point) -> None:
        lines[name] = KinematicLine(name, kind, int(order), tuple(int(x) for x in point))

    add("Omega", "rotation", 1, _family_point("rotation", 1))
    add("2Omega", "rotation", 2, _family_point("rotation", 2))
    for prefix, kind, count in (
        ("IF", "inner", inner_orders),
        ("OF", "outer", outer_orders),
        ("BS", "spin", spin_orders),
    ):
        for n in range(1, int(count) + 1):
            add(f"{prefix}_{n}", kind, n, _family_point(kind, n))
    if combinations:
        # modulation of the rotation line by the race waviness (the paper's Figs. 15-18 show Omega + IF_2,
        # Omega + OF_3): the rotation point plus or minus the race line's
        rotation = np.array(_family_point("rotation", 1))
        for prefix, kind, count in (("IF", "inner", inner_orders), ("OF", "outer", outer_orders)):
            for sign, label in ((1, "+"), (-1, "-")):
                for n in range(1, int(count) + 1):
                    add(
                        f"Omega{label}{prefix}_{n}",
                        "combination",
                        n,
                        rotation + sign * np.array(_family_point(kind, n)),
                    )
    return lines


def canonical_points(points) -> np.ndarray:
    """Lattice points (..., 3) with the sign that makes the first non-zero entry positive: a line is
    |p f_c + q f_o + s f_s|, so (p, q, s) and (-p, -q, -s) are one line (docs/model.md section 10).

    Parameters
    ----------
    points : array_like
        (..., 3) integer lattice points.

    Returns
    -------
    numpy.ndarray
        the points (int64), each with its first non-zero entry positive (the zero point as it is).
    """
    points = np.asarray(points, np.int64)
    first = np.take_along_axis(points, np.argmax(points != 0, axis=-1)[..., None], axis=-1)
    return points * np.where(first < 0, -1, 1)


def point_names(max_order: int) -> dict[tuple[int, int, int], str]:
    """Canonical lattice point -> its catalogue name, for every kinematic line up to ``max_order`` in each
    family (``kinematic_lines``); a point with several names (IF_1 = Omega-OF_1, Omega-IF_2 = Omega-OF_2)
    under the first the catalogue lists.

    Parameters
    ----------
    max_order : int
        the largest n, m, k of IF_n, OF_m, BS_k and their combinations.

    Returns
    -------
    dict
        (p, q, s) -> name.
    """
    lines = kinematic_lines(max_order, max_order, max_order)
    points = canonical_points([line.point for line in lines.values()]).reshape(-1, 3)
    out: dict[tuple[int, int, int], str] = {}
    for name, point in zip(lines, map(tuple, points.tolist())):
        out.setdefault(point, name)
    return out


def cage_speed_ratio(gamma: float) -> float:
    """omega_c / Omega = (1 + gamma) / 2: the cage's speed over the wheel's, the inner race fixed and the
    outer race turning (docs/model.md section 1; paper section 2.2.1).

    Parameters
    ----------
    gamma : float
        d_b cos(beta0) / d_e of the bearing.

    Returns
    -------
    float
        the ratio [1]; the outer race turns relative to the cage at 1 minus it.
    """
    return 0.5 * (1.0 + gamma)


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

    ``speed_rad_s`` Omega [rad/s]; ``cage_speed_rad_s`` omega_c [rad/s]; ``spin_speed_rad_s`` omega_s [rad/s];
    ``spin_axis_angle`` alpha [rad]; ``ball_mass`` m_b [kg]; ``ball_inertia`` I_b [kg m^2];
    ``centrifugal_force`` F_c [N]; ``gyroscopic_moment`` M_g [N m]; ``rolling_speed`` the
    entrainment speed u of the film [m/s].
    """

    speed_rad_s: float
    cage_speed_rad_s: float
    spin_speed_rad_s: float
    spin_axis_angle: float
    ball_mass: float
    ball_inertia: float
    centrifugal_force: float
    gyroscopic_moment: float
    rolling_speed: float

    def _rates_hz(self) -> tuple[float, float, float]:
        """(f_c, f_o, f_s) [Hz], the rates of the line lattice."""
        hz = 1.0 / (2.0 * math.pi)
        return self.cage_speed_rad_s * hz, (self.speed_rad_s - self.cage_speed_rad_s) * hz, self.spin_speed_rad_s * hz

    def inner_frequency(self, n: int | np.ndarray) -> float | np.ndarray:
        """IF_n = n omega_c / 2 pi [Hz] (Eq. 47), from the one lattice (kinematic_lines)."""
        return lattice_frequency(_family_point("inner", np.asarray(n)), *self._rates_hz())

    def outer_frequency(self, m: int | np.ndarray) -> float | np.ndarray:
        """OF_m = m (Omega - omega_c) / 2 pi [Hz] (Eq. 48), from the one lattice (kinematic_lines)."""
        return lattice_frequency(_family_point("outer", np.asarray(m)), *self._rates_hz())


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
    cage = cage_speed_ratio(gamma) * omega  # omega_c = (1 + gamma) Omega / 2
    spin = de / (2.0 * db) * (1.0 - gamma * gamma) * omega  # omega_s = (d_e / 2 d_b)(1 - gamma^2) Omega
    alpha = math.atan(math.sin(b0) / (math.cos(b0) + db / de))
    mass = material.density * math.pi * db**3 / 6.0
    inertia = mass * db * db / 10.0
    centrifugal = 0.5 * mass * de * cage * cage  # F_c = m_b d_e omega_c^2 / 2
    gyroscopic = inertia * spin * cage * math.sin(alpha)  # M_g = I_b omega_s omega_c sin(alpha)
    rolling = omega * (de * de - (db * math.cos(b0)) ** 2) / (4.0 * de)  # u of Eq. 15
    return BallKinematics(omega, cage, spin, alpha, mass, inertia, centrifugal, gyroscopic, rolling)

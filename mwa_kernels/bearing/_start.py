"""A start for the load distribution of any load (docs/model.md, Load distribution; docs/model.md section 4).

Newton on the race displacement needs a start where the balls that will carry the load already touch:
at the free-contact position u = 0 of a bearing with clearance, or of any bearing under a load without
an axial part, every contact is just closed, the bearing has no stiffness in most directions, and the
first step is undefined. The rigid rings do better: from the centred position (groove-curvature centres
in one radial plane, u = [0, 0, -A_0 sin beta0, 0, 0]), move the outer race along the load's direction
(forces as translations, moments over R_o as tilts times R_o) until rigid balls on the lines of their
groove centres, with the two Hertz contacts in series and no speed effects, carry the load's magnitude
along that direction. That closes the gap in the load direction and loads the balls that will carry it;
the kernel's Newton takes it from there.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .._params import BearingGeometry
from ._hertz import HertzContact

_BISECTIONS = 200


def _rigid_force(
    geometry: BearingGeometry, k_eff: float, azimuth: np.ndarray, interference: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Restoring force f(u) [N, N m] of rigid balls on their groove-centre lines (Eqs. 4-5, 22-23 with
    Q = K_eff delta^1.5 along the line, no friction, no inertia loads)."""
    a0, beta = geometry.groove_centre_distance, geometry.contact_angle
    r_o = geometry.outer_groove_centre_radius
    cp, sp = np.cos(azimuth), np.sin(azimuth)
    zeta = u[0] * cp + u[1] * sp
    eta = u[2] + r_o * (u[3] * sp - u[4] * cp)
    sy, sz = a0 * math.cos(beta) - zeta, a0 * math.sin(beta) + eta  # separation of the groove centres
    length = np.hypot(sy, sz)
    delta = np.maximum(length - a0 + interference, 0.0)
    q = k_eff * delta * np.sqrt(delta)
    q_y, q_z = q * sy / length, -q * sz / length
    return np.array([np.sum(q_y * cp), np.sum(q_y * sp), np.sum(q_z), np.sum(r_o * q_z * sp), -np.sum(r_o * q_z * cp)])


@lru_cache(maxsize=4096)
def _rigid_start(
    geometry: BearingGeometry, k_inner: float, k_outer: float, load: tuple[float, ...], cage_angle: float
) -> tuple[float, ...]:
    r_o = geometry.outer_groove_centre_radius
    weights = np.array([1.0, 1.0, 1.0, 1.0 / r_o, 1.0 / r_o])  # forces and moments over R_o, alike
    scaled = np.asarray(load) * weights
    magnitude = float(np.linalg.norm(scaled))
    origin = np.array([0.0, 0.0, -geometry.centred_offset, 0.0, 0.0])
    if magnitude == 0.0:
        return tuple(np.zeros(5))  # nothing to carry: the free-contact position (singular: reported so)
    unit = scaled / magnitude
    direction = unit * weights  # translations along the forces, tilts R_o theta along the moments
    k_eff = (k_inner ** (-2.0 / 3.0) + k_outer ** (-2.0 / 3.0)) ** -1.5  # contacts in series, same load
    n = geometry.n_balls
    azimuth = cage_angle + 2.0 * math.pi * np.arange(n) / n
    interference = 2.0 * np.array(geometry.ball_radius_deviations)  # Delta d_j / 2 at each contact

    def carried(s: float) -> float:  # the load's share the rings carry at s along the direction
        return float(-_rigid_force(geometry, k_eff, azimuth, interference, origin + s * direction) @ unit)

    # bracket: from the centred position out past the gap (at most the groove-centre distance A_0)
    lo, hi = 0.0, geometry.clearance + 1e-9
    while carried(hi) < magnitude:
        lo, hi = hi, 2.0 * hi
        if hi > 10.0 * geometry.groove_centre_distance:  # the rings cannot carry it this way
            return tuple(origin + lo * direction)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if carried(mid) < magnitude:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return tuple(origin + 0.5 * (lo + hi) * direction)


def rigid_start(
    geometry: BearingGeometry, inner: HertzContact, outer: HertzContact, load: np.ndarray, cage_angle: float = 0.0
) -> np.ndarray:
    """The rigid rings' displacement [m, rad] (u, v, w, theta_u, theta_v) that carries ``load`` (5,)
    [N, N m] along its own direction from the centred position (module docstring), with the balls at
    azimuths ``cage_angle`` + 2 pi j / N_b [rad] (the cage angle omega_c t of the solve's waviness time)."""
    key = tuple(float(x) for x in load)
    return np.array(_rigid_start(geometry, inner.stiffness, outer.stiffness, key, float(cage_angle)))

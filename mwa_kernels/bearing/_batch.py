"""Pack a batch of bearing configurations into the tables the kernels read (kernels/_layout.py).

Host-side constants per configuration (MODEL.md sections 1-2): Hertz stiffness, film coefficients,
ball kinematics and inertia loads, the load scale, and a start for the race displacement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._params import BearingGeometry, Material, Parameters
from ..kernels import _layout as L
from ._film import FILM_DELTA_EXPONENT, FILM_LOAD_EXPONENT, film_cap, film_coefficient
from ._hertz import HertzContact, hertz_contact
from ._kinematics import BallKinematics, ball_kinematics

#: Default relative tolerance of the race residual (of the load scale F_s), by precision.
DEFAULT_TOLERANCE = {"f64": 1e-10, "f32": 1e-4}
#: Balls are solved 100 times tighter than the race (N_b ball errors add up in the race force),
#: but not below what the precision resolves.
BALL_TOLERANCE_FACTOR = 0.01
BALL_TOLERANCE_FLOOR = {"f64": 1e-13, "f32": 1e-5}


def ball_tolerance(tolerance: float, precision: str) -> float:
    """Relative ball residual tolerance that goes with the race ``tolerance``."""
    return max(BALL_TOLERANCE_FACTOR * tolerance, BALL_TOLERANCE_FLOOR[precision])


@lru_cache(maxsize=1024)  # a batch repeats a handful of bearings; the parameters are frozen
def _contacts(geometry: BearingGeometry, material: Material, method: str) -> tuple[HertzContact, HertzContact]:
    return hertz_contact(geometry, material, "inner", method), hertz_contact(geometry, material, "outer", method)


@dataclass(frozen=True)
class ConfigConstants:
    """Host-side constants of one configuration (for labelling the results)."""

    inner: HertzContact
    outer: HertzContact
    kinematics: BallKinematics
    film_inner: float  # H_i [m N^0.067], h = H Q^-0.067
    film_outer: float
    load_scale: float  # F_s [N]


@dataclass
class BearingBatch:
    """The kernel tables of a batch and the host constants behind them."""

    table: np.ndarray  # (config, slot)
    harmonics: np.ndarray  # (config, surface, harmonic, [order, A cos psi, A sin psi]), by ascending order
    ball_phase: np.ndarray  # (config, ball)
    start: np.ndarray  # (config, 5) start displacement [m, rad]
    constants: list[ConfigConstants]
    n_balls_max: int


def load_scale(load: np.ndarray, outer_groove_centre_radius: float, n_balls: int, centrifugal: float) -> float:
    """F_s [N]: the largest of the load's forces, its moments over R_o and N_b F_c (1 mN at least)."""
    forces = np.abs(load[:3]).max()
    moments = np.abs(load[3:]).max() / outer_groove_centre_radius
    return float(max(forces, moments, n_balls * centrifugal, 1e-3))


@lru_cache(maxsize=4096)
def axial_start(geometry: BearingGeometry, inner: HertzContact, outer: HertzContact, force: float) -> float:
    """Axial race displacement w [m] at which N_b balls on their nominal lines, equally loaded, carry
    ``force`` [N] (no film, no inertia loads): a start that loads every ball, so that Newton starts
    with a regular stiffness even where it vanishes at w = 0 (a deep-groove bearing, beta0 = 0)."""
    span = geometry.inner_groove_offset + geometry.outer_groove_offset
    c0, s0 = math.cos(geometry.contact_angle), math.sin(geometry.contact_angle)
    k_eff = (inner.stiffness ** (-2.0 / 3.0) + outer.stiffness ** (-2.0 / 3.0)) ** -1.5

    def carried(w: float) -> float:
        length = math.hypot(span * c0, span * s0 + w)
        return geometry.n_balls * k_eff * (length - span) ** 1.5 * (span * s0 + w) / length

    lo, hi = 0.0, 0.5 * span
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if carried(mid) < force else (lo, mid)
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


def pack_batch(
    params: list[Parameters],
    loads: np.ndarray,
    speeds_rpm: np.ndarray,
    times: np.ndarray,
    smooth: np.ndarray,
    tolerance: float,
    dtype=np.float64,
    precision: str = "f64",
) -> BearingBatch:
    """Tables for len(params) configurations; ``loads`` (n, 5), ``speeds_rpm``, ``times`` [s] and
    ``smooth`` (ignore the waviness) per configuration."""
    n = len(params)
    n_balls_max = max(p.bearing.n_balls for p in params)
    n_harm = max(1, max(0 if s else p.waviness.max_harmonics() for p, s in zip(params, smooth)))
    table = np.zeros((n, L.N_SLOTS))
    harm = np.zeros((n, len(L.SURFACES), n_harm, 3))
    ball_phase = np.zeros((n, n_balls_max))
    start = np.zeros((n, 5))
    constants = []
    for c, p in enumerate(params):
        g, mat = p.bearing, p.material
        inner, outer = _contacts(g, mat, p.model.hertz)
        kin = ball_kinematics(g, mat, float(speeds_rpm[c]))
        h_i = film_coefficient(inner, mat, p.lubricant, kin.rolling_speed)
        h_o = film_coefficient(outer, mat, p.lubricant, kin.rolling_speed)
        r_o = g.outer_groove_centre_radius
        scale = load_scale(loads[c], r_o, g.n_balls, kin.centrifugal_force)
        gyro = kin.gyroscopic_moment / g.ball_diameter
        row = table[c]
        row[L.N_BALLS] = g.n_balls
        row[L.COS_B0], row[L.SIN_B0] = math.cos(g.contact_angle), math.sin(g.contact_angle)
        row[L.L_INNER], row[L.L_OUTER], row[L.R_OUTER] = g.inner_groove_offset, g.outer_groove_offset, r_o
        row[L.K_INNER], row[L.K_OUTER] = inner.stiffness, outer.stiffness
        # h = H Q^-a = H K^-a delta^-1.5a: the film in terms of the deflection (kernels/_contact.py)
        row[L.FILM_INNER] = h_i * inner.stiffness ** -FILM_LOAD_EXPONENT
        row[L.FILM_OUTER] = h_o * outer.stiffness ** -FILM_LOAD_EXPONENT
        row[L.FILM_CAP_INNER] = film_cap(h_i, inner, mat)
        row[L.FILM_CAP_OUTER] = film_cap(h_o, outer, mat)
        for slot, cap, coeff in ((L.FILM_THIN_INNER, row[L.FILM_CAP_INNER], row[L.FILM_INNER]),
                                 (L.FILM_THIN_OUTER, row[L.FILM_CAP_OUTER], row[L.FILM_OUTER])):
            row[slot] = (coeff / cap) ** (1.0 / FILM_DELTA_EXPONENT) if cap > 0 else 0.0
        row[L.CENTRIFUGAL] = kin.centrifugal_force
        row[L.FRICTION_INNER] = g.raceway_control_inner * gyro  # lambda_i M_g / d_b (Eqs. 20-21)
        row[L.FRICTION_OUTER] = g.raceway_control_outer * gyro
        row[L.TILT_MOMENT] = g.raceway_control_outer * gyro * g.outer_groove_radius  # Q_theta (Eq. 22)
        row[L.CAGE_SPEED], row[L.SPIN_SPEED], row[L.SPEED] = kin.cage_speed, kin.spin_speed, kin.speed
        row[L.TIME] = times[c]
        row[L.FORMULATION] = L.FORMULATION_CODES[p.model.formulation]
        row[L.WAVINESS_PHASE] = L.WAVINESS_PHASE_CODES[p.model.waviness_phase]
        row[L.FORCE_SCALE] = scale
        row[L.TOLERANCE] = tolerance
        row[L.BALL_TOLERANCE] = ball_tolerance(tolerance, precision)
        row[L.LOAD : L.LOAD + 5] = loads[c]
        if not smooth[c]:
            for s, name in enumerate(L.SURFACES):
                surface = sorted(getattr(p.waviness, name), key=lambda hm: hm.order)
                row[L.HARMONICS + s] = len(surface)
                for k, hm in enumerate(surface):  # kernels/_waviness.py: (n, A cos psi, A sin psi)
                    harm[c, s, k] = (hm.order, hm.amplitude * math.cos(hm.phase), hm.amplitude * math.sin(hm.phase))
            if p.waviness.ball_phase_offsets:
                ball_phase[c, : g.n_balls] = p.waviness.ball_phase_offsets
        radial = math.hypot(loads[c, 0], loads[c, 1])
        moment = math.hypot(loads[c, 3], loads[c, 4]) / r_o
        start[c, 2] = axial_start(g, inner, outer, max(loads[c, 2], radial, moment, 1e-3 * scale))
        constants.append(ConfigConstants(inner, outer, kin, h_i, h_o, scale))
    return BearingBatch(table.astype(dtype), harm.astype(dtype), ball_phase.astype(dtype), start.astype(dtype),
                        constants, n_balls_max)

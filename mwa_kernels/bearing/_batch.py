"""Pack a batch of bearing configurations into the tables the kernels read (kernels/_layout.py).

Host-side constants per configuration (docs/model.md sections 1-2): Hertz stiffness, film coefficients,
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
from ._start import rigid_start

#: Default relative tolerance of the race residual (of the load scale F_s), by precision.
RACE_RESIDUAL_TOLERANCE = {"f64": 1e-10, "f32": 1e-4}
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
    # (config, surface, harmonic, [order, A cos psi, A sin psi]), by ascending order; surfaces layout.SURFACES,
    # then, where any ball has its own waviness, one per ball from layout.BALL_OWN
    harmonics: np.ndarray
    ball_phase: np.ndarray  # the per-ball table (config, ball * N_PER_BALL): waviness phase offset, radius deviation
    start: np.ndarray  # (config, 5) start displacement [m, rad]
    constants: list[ConfigConstants]
    n_balls_max: int
    fallback_start: np.ndarray | None = None  # (config, 5) a second start for configurations that fail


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
    *,
    starts: bool = True,
) -> BearingBatch:
    """The kernel tables (kernels/_layout.py) of len(params) configurations, with a start for each.

    Parameters
    ----------
    params : list of Parameters
        the configurations.
    loads : numpy.ndarray
        (n, 5) the load on each bearing [N, N m] (F_u, F_v, F_w, M_u, M_v).
    speeds_rpm : numpy.ndarray
        (n,) wheel speeds [rpm].
    times : numpy.ndarray
        (n,) the time [s] at which each configuration's waviness and ball azimuths are frozen.
    smooth : numpy.ndarray
        (n,) bool: ignore that configuration's waviness.
    tolerance : float
        the relative race residual tolerance (of the load scale).
    dtype : numpy dtype
        the tables' float type.
    precision : str
        "f64" or "f32" (the ball tolerance's floor).
    starts : bool
        False: no race starts (zeros, no fallback), for a batch whose races are held (bearing_force).

    Returns
    -------
    BearingBatch
        the tables, the starts and the host constants behind them.
    """
    n = len(params)
    n_balls_max = max(p.bearing.n_balls for p in params)
    wavy = {id(p): p for p, s in zip(params, smooth) if not s}.values()  # a configuration's rows share it
    n_harm = max(1, max((p.waviness.max_harmonics() for p in wavy), default=0))
    own = any(p.waviness.balls for p in wavy)  # any ball with its own waviness
    table = np.zeros((n, L.N_SLOTS))
    harm = np.zeros((n, L.BALL_OWN + (n_balls_max if own else 0), n_harm, 3))
    ball_phase = np.zeros((n, n_balls_max * L.N_PER_BALL))
    start = np.zeros((n, 5))
    fallback = np.zeros((n, 5))
    constants = []
    for c, p in enumerate(params):
        g = p.bearing
        if c and p is params[c - 1] and smooth[c] == smooth[c - 1] and speeds_rpm[c] == speeds_rpm[c - 1]:
            if np.array_equal(loads[c], loads[c - 1]):
                # the same configuration frozen at another instant (the screen's instants, a torus grid):
                # only the time and the start that follows the cage differ from the row before
                table[c], harm[c], ball_phase[c] = table[c - 1], harm[c - 1], ball_phase[c - 1]
                table[c, L.TIME] = times[c]
                previous = constants[-1]
                if starts:
                    start[c], fallback[c] = load_starts(
                        g,
                        previous.inner,
                        previous.outer,
                        loads[c],
                        previous.load_scale,
                        previous.kinematics.cage_speed_rad_s * times[c],
                    )
                constants.append(previous)
                continue
        constant = _constant_slots(g, p.material, p.lubricant, p.model.hertz, float(speeds_rpm[c]))
        inner, outer, kin, h_i, h_o = constant.contacts
        scale = load_scale(loads[c], g.outer_groove_centre_radius, g.n_balls, kin.centrifugal_force)
        row = table[c]
        row[:] = constant.row
        row[L.TIME] = times[c]
        row[L.FORMULATION] = L.FORMULATION_CODES[p.model.formulation]
        row[L.WAVINESS_PHASE] = L.WAVINESS_PHASE_CODES[p.model.waviness_phase]
        row[L.FORCE_SCALE] = scale
        row[L.TOLERANCE] = tolerance
        row[L.BALL_TOLERANCE] = ball_tolerance(tolerance, precision)
        row[L.LOAD : L.LOAD + 5] = loads[c]
        per_ball = ball_phase[c].reshape(n_balls_max, L.N_PER_BALL)
        # the ball-size variation is the bearing's geometry, not waviness: it acts on smooth runs too
        per_ball[: g.n_balls, L.PER_BALL_RADIUS] = g.ball_radius_deviations
        if not smooth[c]:
            convention = p.model.waviness_phase
            for s, name in enumerate(L.SURFACES):
                surface = sorted(p.waviness.surface_harmonics(name, convention), key=lambda hm: hm.order)
                row[L.HARMONICS + s] = len(surface)
                _pack_surface(harm[c, s], surface)
            if p.waviness.ball_phase_offsets:
                per_ball[: g.n_balls, L.PER_BALL_PHASE] = p.waviness.ball_phase_offsets
            if p.waviness.balls:
                row[L.BALL_OWN_HARMONICS] = max(len(b) for b in p.waviness.balls)
                for j, surface in enumerate(p.waviness.balls):
                    _pack_surface(harm[c, L.BALL_OWN + j], sorted(surface, key=lambda hm: hm.order))
        if starts:
            start[c], fallback[c] = load_starts(g, inner, outer, loads[c], scale, kin.cage_speed_rad_s * times[c])
        constants.append(ConfigConstants(inner, outer, kin, h_i, h_o, scale))
    return BearingBatch(
        table.astype(dtype),
        harm.astype(dtype),
        ball_phase.astype(dtype),
        start.astype(dtype),
        constants,
        n_balls_max,
        fallback.astype(dtype) if starts else None,
    )


@dataclass(frozen=True)
class _ConstantSlots:
    contacts: tuple  # (inner, outer, kinematics, H_i, H_o)
    row: np.ndarray  # the table row's slots that depend on the bearing and the speed only (read-only)


@lru_cache(maxsize=4096)  # a study repeats a handful of (bearing, speed) pairs over thousands of rows
def _constant_slots(g: BearingGeometry, mat: Material, lubricant, hertz: str, speed_rpm: float) -> _ConstantSlots:
    """The table slots of a configuration that depend on its bearing, material, lubricant, Hertz method
    and speed alone (docs/model.md sections 1-2, Friction): computed once per distinct set."""
    inner, outer = _contacts(g, mat, hertz)
    kin = ball_kinematics(g, mat, speed_rpm)
    h_i = film_coefficient(inner, mat, lubricant, kin.rolling_speed)
    h_o = film_coefficient(outer, mat, lubricant, kin.rolling_speed)
    gyro = kin.gyroscopic_moment / g.ball_diameter
    row = np.zeros(L.N_SLOTS)
    row[L.N_BALLS] = g.n_balls
    row[L.COS_B0], row[L.SIN_B0] = math.cos(g.contact_angle), math.sin(g.contact_angle)
    row[L.L_INNER], row[L.L_OUTER] = g.inner_groove_offset, g.outer_groove_offset
    row[L.R_OUTER] = g.outer_groove_centre_radius
    row[L.K_INNER], row[L.K_OUTER] = inner.stiffness, outer.stiffness
    # h = H Q^-a = H K^-a delta^-1.5a: the film in terms of the deflection (kernels/_contact.py)
    row[L.FILM_INNER] = h_i * inner.stiffness**-FILM_LOAD_EXPONENT
    row[L.FILM_OUTER] = h_o * outer.stiffness**-FILM_LOAD_EXPONENT
    row[L.FILM_CAP_INNER] = film_cap(h_i, inner, mat)
    row[L.FILM_CAP_OUTER] = film_cap(h_o, outer, mat)
    for slot, cap, coeff in (
        (L.FILM_THIN_INNER, row[L.FILM_CAP_INNER], row[L.FILM_INNER]),
        (L.FILM_THIN_OUTER, row[L.FILM_CAP_OUTER], row[L.FILM_OUTER]),
    ):
        row[slot] = (coeff / cap) ** (1.0 / FILM_DELTA_EXPONENT) if cap > 0 else 0.0
    row[L.CENTRIFUGAL] = kin.centrifugal_force
    row[L.FRICTION_INNER] = g.raceway_control_inner * gyro  # lambda_i M_g / d_b (Eqs. 20-21)
    row[L.FRICTION_OUTER] = g.raceway_control_outer * gyro
    row[L.TILT_MOMENT] = g.raceway_control_outer * gyro * g.outer_groove_radius  # Q_theta (Eq. 22)
    row[L.GROOVE_OUTER] = g.outer_groove_radius
    row[L.TRACTION] = lubricant.traction_coefficient  # friction <= mu Q (docs/model.md, Friction)
    row[L.SATURATION_INNER] = saturation_load(row[L.FRICTION_INNER], row[L.TRACTION])
    row[L.SATURATION_OUTER] = saturation_load(row[L.FRICTION_OUTER], row[L.TRACTION])
    row[L.CAGE_SPEED], row[L.SPIN_SPEED], row[L.SPEED] = kin.cage_speed_rad_s, kin.spin_speed_rad_s, kin.speed_rad_s
    row.flags.writeable = False
    return _ConstantSlots((inner, outer, kin, h_i, h_o), row)


def saturation_load(friction: float, traction: float) -> float:
    """Q [N] from which the friction ``friction`` [N] limited by the traction ``traction`` Q is ``friction``
    exactly: tanh(mu Q / m) = 1 in double precision (kernels/_contact.py, limited_friction)."""
    return L.FRICTION_SATURATION * friction / traction


def _pack_surface(out: np.ndarray, surface) -> None:
    """Harmonics (ascending order) into rows (n, A cos psi, A sin psi) of ``out`` (kernels/_waviness.py);
    the rows after them repeat the last order with zero amplitude (a no-op for the kernel's sum)."""
    for k, hm in enumerate(surface):
        out[k] = (hm.order, hm.amplitude * math.cos(hm.phase), hm.amplitude * math.sin(hm.phase))
    if surface:
        out[len(surface) :, 0] = surface[-1].order


def load_starts(
    geometry: BearingGeometry,
    inner: HertzContact,
    outer: HertzContact,
    load: np.ndarray,
    scale: float,
    cage_angle: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Two starts [m, rad] for the load distribution of ``load`` (5,) [N, N m] (docs/model.md, Load
    distribution): the first the one that suits the load, the second tried where the first fails.

    A load that presses the races together axially (F_w > 0) starts where every ball, equally loaded,
    carries the largest of its parts (axial_start: the preloaded bearing, radial load and moment on top
    included, converges fastest from there); a load without an axial part, or one pulling the races
    apart, from the rigid rings closing the gap in the load's direction (rigid_start; a clearance
    bearing under a radial load or a moment: the free-contact position would leave it unloaded). Each
    is the other's fallback."""
    radial = math.hypot(load[0], load[1])
    moment = math.hypot(load[3], load[4]) / geometry.outer_groove_centre_radius
    axial = np.zeros(5)
    axial[2] = axial_start(geometry, inner, outer, max(load[2], radial, moment, 1e-3 * scale))
    if load[2] <= 0.0:
        return rigid_start(geometry, inner, outer, load, cage_angle), axial
    return axial, rigid_start(geometry, inner, outer, load, cage_angle)

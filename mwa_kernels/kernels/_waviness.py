"""Race and ball waviness read at the contacts of one ball (MODEL.md section 3, paper Eqs. 6-12)."""


import math

from ._taichi import ti

from . import _layout as L


@ti.dataclass
class BallWaviness:
    """Waviness at the contacts of one ball [m]: radial p and axial q of the inner and outer race,
    and the ball's own waviness w at its inner and outer contact."""

    p_inner: float
    p_outer: float
    q_inner: float
    q_outer: float
    w_inner: float
    w_outer: float


@ti.func
def ball_azimuth(prm: ti.template(), c, j, t):
    """phi_j(t) = omega_c t + 2 pi j / N_b [rad] at time t [s], j = 0..N_b-1 (MODEL.md section 3)."""
    return prm[c, L.CAGE_SPEED] * t + 2.0 * math.pi * j / prm[c, L.N_BALLS]


@ti.func
def _surface(prm: ti.template(), harm: ti.template(), c, s, angle_rate, angle_offset):
    # sum_k A_k cos(n_k x + o + psi_k) = Re(sum_k e^{i n_k x} e^{i o} A_k e^{i psi_k}) over the
    # harmonics of surface s, x = angle_rate, o = angle_offset. The host stores the harmonics by
    # ascending order as (n, A cos psi, A sin psi), so e^{i n x} follows by multiplication from the
    # previous order: two trigonometric calls per surface instead of one per harmonic.
    total = 0.0
    count = ti.cast(prm[c, L.HARMONICS + s] + 0.5, ti.i32)
    if count > 0:
        step = ti.math.vec2(ti.cos(angle_rate), ti.sin(angle_rate))
        power = ti.math.vec2(ti.cos(angle_offset), ti.sin(angle_offset))  # e^{i (n x + o)}, n = 0
        order = 0
        for k in range(count):
            target = ti.cast(harm[c, s, k, 0] + 0.5, ti.i32)
            for _ in range(target - order):
                power = ti.math.vec2(power[0] * step[0] - power[1] * step[1],
                                     power[0] * step[1] + power[1] * step[0])
            order = target
            total += power[0] * harm[c, s, k, 1] - power[1] * harm[c, s, k, 2]
    return total


@ti.func
def ball_waviness(prm: ti.template(), harm: ti.template(), ball_phase: ti.template(), c, j, t) -> BallWaviness:
    """Waviness at ball j of configuration c at time t [s], in the configuration's convention.

    ``paper`` (as printed, Eqs. 6-11): race angle n omega t + 2 pi j/N_b + psi, ball n omega_s t (+ pi) + theta.
    ``geometric``: race profile read at the contact, n phi_j + psi (inner, fixed) and
    n (phi_j - Omega t) + psi (outer, turning); ball n omega_s t + theta and n (omega_s t + pi) + theta.
    """
    wc, ws, wo = prm[c, L.CAGE_SPEED], prm[c, L.SPIN_SPEED], prm[c, L.SPEED]
    slot = 2.0 * math.pi * j / prm[c, L.N_BALLS]
    phi = ball_azimuth(prm, c, j, t)
    ball_offset = ball_phase[c, j]
    out = BallWaviness()
    if prm[c, L.WAVINESS_PHASE] < 0.5:  # paper
        out.p_inner = _surface(prm, harm, c, 0, wc * t, slot)
        out.q_inner = _surface(prm, harm, c, 1, wc * t, slot)
        out.p_outer = _surface(prm, harm, c, 2, (wo - wc) * t, slot)
        out.q_outer = _surface(prm, harm, c, 3, (wo - wc) * t, slot)
        out.w_inner = _surface(prm, harm, c, 4, ws * t, ball_offset)
        out.w_outer = _surface(prm, harm, c, 4, ws * t, ball_offset + math.pi)
    else:  # geometric
        out.p_inner = _surface(prm, harm, c, 0, phi, 0.0)
        out.q_inner = _surface(prm, harm, c, 1, phi, 0.0)
        out.p_outer = _surface(prm, harm, c, 2, phi - wo * t, 0.0)
        out.q_outer = _surface(prm, harm, c, 3, phi - wo * t, 0.0)
        out.w_inner = _surface(prm, harm, c, 4, ws * t, ball_offset)
        out.w_outer = _surface(prm, harm, c, 4, ws * t + math.pi, ball_offset)
    return out

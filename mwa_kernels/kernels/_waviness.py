"""Race and ball waviness read at the contacts of one ball (docs/model.md section 3, paper Eqs. 6-12).

A surface's waviness is sum_k A_k cos(n_k x + o + psi_k) = Re(e^{i o} S(x)) with the complex sum
S(x) = sum_k A_k e^{i psi_k} e^{i n_k x}. In the paper's convention x depends on time only and the
offset o on the ball, so S is formed once per time for every ball of both bearings
(``waviness_clock``) and each ball adds one complex product; in the geometric convention the race
angle n phi_j + psi carries the ball in x, and each ball forms its own sums, by recurrence from
e^{i phi_j}, without trigonometric calls.
"""

import math

from . import _layout as L
from ._taichi import ti

vec2 = ti.math.vec2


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


@ti.dataclass
class WavinessClock:
    """What every ball shares at one time t: e^{i omega_c t} (``cage``), e^{i 2 pi / N_b}
    (``slot_step``), e^{-i Omega t} (``turn``), e^{i omega_s t} (``spin``), the complex sums S [m] of the
    race surfaces in the paper convention (``inner_p`` .. ``outer_q``) and of the ball surface at the
    inner and outer contact (``ball_inner``, ``ball_outer``)."""

    cage: vec2
    slot_step: vec2
    turn: vec2
    spin: vec2
    inner_p: vec2
    inner_q: vec2
    outer_p: vec2
    outer_q: vec2
    ball_inner: vec2
    ball_outer: vec2


@ti.func
def complex_product(a, b):
    """a b for complex numbers stored as vec2 (re, im)."""
    return vec2(a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


@ti.func
def _expi(x):
    return vec2(ti.cos(x), ti.sin(x))


@ti.func
def _harmonic_sum(prm: ti.template(), harm: ti.template(), c, s, step):
    # S over the harmonics of race or shared ball surface s, counted in the table's HARMONICS slots
    return _surface_sum(harm, c, s, step, ti.cast(prm[c, L.HARMONICS + s] + 0.5, ti.i32))


@ti.func
def _surface_sum(harm: ti.template(), c, s, step, count):
    # S = sum_k (A cos psi + i A sin psi)_k step^{n_k} over the first ``count`` harmonics of surface s,
    # step = e^{i x}. The host stores them by ascending order as (n, A cos psi, A sin psi), so each power
    # follows from the previous one by multiplication (zero-amplitude padding repeats the last order).
    total = vec2(0.0, 0.0)
    power = vec2(1.0, 0.0)
    order = 0
    for k in range(count):
        target = ti.cast(harm[c, s, k, 0] + 0.5, ti.i32)
        for _ in range(target - order):
            power = complex_product(power, step)
        order = target
        total += complex_product(power, vec2(harm[c, s, k, 1], harm[c, s, k, 2]))
    return total


@ti.func
def waviness_clock(prm: ti.template(), harm: ti.template(), c, t) -> WavinessClock:
    """The shared part of the waviness of configuration c at time t [s] (paper Eqs. 6-11).

    ``paper`` (as printed): race angle n omega t + 2 pi j/N_b + psi (omega = omega_c inner,
    Omega - omega_c outer), ball n omega_s t (+ pi) + theta. ``geometric``: the ball's sums here,
    the races' per ball (``ball_waviness``): n phi_j + psi inner, n (phi_j - Omega t) + psi outer,
    ball n omega_s t + theta and n (omega_s t + pi) + theta.
    """
    wc, ws, wo = prm[c, L.CAGE_SPEED], prm[c, L.SPIN_SPEED], prm[c, L.SPEED]
    spin = _expi(ws * t)
    out = WavinessClock(
        cage=_expi(wc * t), slot_step=_expi(2.0 * math.pi / prm[c, L.N_BALLS]), turn=_expi(-wo * t), spin=spin
    )
    out.ball_inner = _harmonic_sum(prm, harm, c, 4, spin)
    if prm[c, L.WAVINESS_PHASE] < 0.5:  # paper
        out.inner_p = _harmonic_sum(prm, harm, c, 0, out.cage)
        out.inner_q = _harmonic_sum(prm, harm, c, 1, out.cage)
        relative = complex_product(out.turn, out.cage)  # e^{-i (Omega - omega_c) t}
        relative[1] = -relative[1]
        out.outer_p = _harmonic_sum(prm, harm, c, 2, relative)
        out.outer_q = _harmonic_sum(prm, harm, c, 3, relative)
        out.ball_outer = -out.ball_inner  # offset theta + pi, not multiplied by the order
    else:
        out.ball_outer = _harmonic_sum(prm, harm, c, 4, -spin)  # e^{i (omega_s t + pi)}
    return out


@ti.func
def ball_waviness(
    prm: ti.template(), harm: ti.template(), clock: WavinessClock, c, slot, ball_phase, j
) -> BallWaviness:
    """Waviness at ball ``j`` of configuration c, given its slot e^{i 2 pi j / N_b} and its own phase
    offset theta_j [rad], in the configuration's convention (see ``waviness_clock``). The ball's own
    waviness (surface BALL_OWN + j, no phase offset: its phases are its own) adds to the shared one, read
    like it: n omega_s t + theta at the inner contact and, in the paper convention, the offset pi not
    multiplied by the order at the outer one, in the geometric convention n (omega_s t + pi) + theta."""
    out = BallWaviness()
    spin_offset = vec2(1.0, 0.0)
    if prm[c, L.HARMONICS + 4] > 0.5:
        spin_offset = _expi(ball_phase)
    out.w_inner = complex_product(spin_offset, clock.ball_inner)[0]
    out.w_outer = complex_product(spin_offset, clock.ball_outer)[0]
    own = ti.cast(prm[c, L.BALL_OWN_HARMONICS] + 0.5, ti.i32)
    if own > 0:
        s_inner = _surface_sum(harm, c, L.BALL_OWN + j, clock.spin, own)
        out.w_inner += s_inner[0]
        if prm[c, L.WAVINESS_PHASE] < 0.5:  # paper
            out.w_outer -= s_inner[0]
        else:
            out.w_outer += _surface_sum(harm, c, L.BALL_OWN + j, -clock.spin, own)[0]
    if prm[c, L.WAVINESS_PHASE] < 0.5:  # paper: the slot is an offset of the angle
        out.p_inner = complex_product(slot, clock.inner_p)[0]
        out.q_inner = complex_product(slot, clock.inner_q)[0]
        out.p_outer = complex_product(slot, clock.outer_p)[0]
        out.q_outer = complex_product(slot, clock.outer_q)[0]
    else:  # geometric: the profile read at the contact angle phi_j (inner) and phi_j - Omega t (outer)
        phi = complex_product(clock.cage, slot)
        outer = complex_product(phi, clock.turn)
        out.p_inner = _harmonic_sum(prm, harm, c, 0, phi)[0]
        out.q_inner = _harmonic_sum(prm, harm, c, 1, phi)[0]
        out.p_outer = _harmonic_sum(prm, harm, c, 2, outer)[0]
        out.q_outer = _harmonic_sum(prm, harm, c, 3, outer)[0]
    return out

"""Equilibrium of one ball between its races (docs/model.md section 4, paper Eqs. 16-22).

Unknowns: the ball-centre displacement v = (v_y, v_z). Newton iteration with the analytic 2x2
Jacobian (film coupling included through the contact derivatives), backtracking on |R|, started
from the caller's warm start.
"""

from . import _layout as L
from ._contact import Contact, contact, contact_force, limited_friction, search_dload
from ._taichi import ti
from ._waviness import BallWaviness

_BALL_ITERATIONS = 100
_RESTART_AT = 40  # iterations from the warm start before a restart from the cold start
_MIN_STEP = 1.0 / 1024.0
#: Largest Newton step, of the smaller contact deflection, taken unconfirmed in time integration.
#: Measured on the paper's 5000 rpm case against iterating every ball and film to tolerance
#: (simulate(inner_solves="converged")): the channels differ by 4.6e-4 N at most over 0.1 s, the
#: Y-force spectrum by 5e-5 N (tests/test_dynamics.py bounds the difference by 1e-3 N).
_ONE_STEP = 1e-2
_SWITCH_STEP = 1.0 / 16.0  # line-search step below which the alternative direction is tried
_FLOOR = 1e-12  # [m] smallest closure assumed for the search direction at an open contact


@ti.dataclass
class Ball:
    """Converged state of one ball.

    ``v`` ball-centre displacement (v_y, v_z) [m]; ``inner``/``outer`` the two contacts;
    ``film_pair`` (delta_i, delta_o, h_i, h_o) [m] of the last contact solutions, the next warm start;
    ``race_force`` (Q_y, Q_z) on the outer race [N] (Eq. 22 without Q_theta); ``tilt`` Q_theta [N m],
    the outer contact's friction times r_go (Eq. 22); ``friction`` (F_i, F_o) [N] the contacts'
    raceway-control friction, limited by their traction; ``stiffness`` the 2x2 matrix
    -d(Q_y, Q_z)/d(zeta, eta) with the ball kept in equilibrium [N/m] and ``tilt_stiffness``
    -dQ_theta/d(zeta, eta) [N]; ``residual`` |R| [N]; ``converged`` 1 or 0; ``iterations``.
    """

    v: ti.math.vec2
    film_pair: ti.math.vec4
    inner: Contact
    outer: Contact
    race_force: ti.math.vec2
    tilt: float
    friction: ti.math.vec2
    stiffness: ti.math.mat2
    tilt_stiffness: ti.math.vec2
    residual: float
    converged: ti.i32
    iterations: ti.i32


@ti.func
def contact_offsets(prm: ti.template(), c, wav: BallWaviness, radius_deviation):
    """(Ld0, Ldel0) of the inner and outer contact for the configuration's formulation (docs/model.md section 4).

    consistent: the film and ball waviness compress the contact (Ldel0 = L0 - w);
    paper: Eqs. 13-14 literally, L = L0 + p - w (- h, added in the contact law) in d and delta alike.
    ``radius_deviation`` Delta d_j / 2 [m], the ball's size deviation, is an interference at both
    contacts in either formulation (docs/model.md, Ball-size variation): the ball is larger, the groove
    centres are where the races put them, delta = |d| - (r_g - r_b - Delta d_j / 2). It is no part of
    the paper, so no literal reading of Eqs. 13-14 cancels it.
    """
    li, lo = prm[c, L.L_INNER], prm[c, L.L_OUTER]
    ld_i, ldel_i, ld_o, ldel_o = li, li - wav.w_inner, lo, lo - wav.w_outer
    if prm[c, L.FORMULATION] > 0.5:
        ld_i = li + wav.p_inner - wav.w_inner
        ld_o = lo + wav.p_outer - wav.w_outer
        ldel_i, ldel_o = ld_i, ld_o
    return ti.math.vec4(ld_i, ldel_i - radius_deviation, ld_o, ldel_o - radius_deviation)


@ti.func
def _v_from_inner(offsets, e0, d_inner):
    # d_i = Ld0_i e0 + (-v_y, v_z)  ->  v
    return ti.math.vec2(offsets[0] * e0[0] - d_inner[0], d_inner[1] - offsets[0] * e0[1])


@ti.func
def _v_from_outer(offsets, e0, zeta, eta, d_outer):
    # d_o = Ld0_o e0 + (v_y - zeta, eta - v_z)  ->  v
    return ti.math.vec2(d_outer[0] - offsets[2] * e0[0] + zeta, eta + offsets[2] * e0[1] - d_outer[1])


@ti.func
def _inner_gap(offsets, e0, v):
    # dry inner deflection |d_i| - Ldel0_i at ball position v (no film)
    return (offsets[0] * e0 + ti.math.vec2(-v[0], v[1])).norm() - offsets[1]


@ti.func
def cold_start(prm: ti.template(), c, zeta, eta, offsets):
    """A start for the ball's Newton iteration without a previous solution (no film).

    Where the races squeeze the ball (rigid approach > 0 along the line of the groove centres), the
    ball sits on that line with the approach shared so that K_i delta_i^1.5 = K_o delta_o^1.5. Where
    they leave it loose, a turning bearing throws it against the outer race: there it balances its
    centrifugal force and friction with the inner contact open, which in the close-conforming grooves
    can lie microns along the groove; if the inner race is reached on the way, the ball starts where
    it just touches it.
    """
    e0 = ti.math.vec2(prm[c, L.COS_B0], prm[c, L.SIN_B0])
    span = (offsets[0] + offsets[2]) * e0 + ti.math.vec2(-zeta, eta)  # d_i + d_o, fixed by the races
    approach = span.norm() - offsets[1] - offsets[3]
    inner_deflection = approach / (1.0 + ti.pow(prm[c, L.K_INNER] / prm[c, L.K_OUTER], 2.0 / 3.0))
    v_line = _v_from_inner(offsets, e0, (offsets[1] + inner_deflection) * span / span.norm())
    v = v_line
    fc = prm[c, L.CENTRIFUGAL]
    if approach <= 0.0 and fc > 0.0:
        m_o, mu, sat_o = prm[c, L.FRICTION_OUTER], prm[c, L.TRACTION], prm[c, L.SATURATION_OUTER]
        # Eqs. 20-21 with Q_i = 0, and so no inner friction: Q_o (cos b, -sin b) + F_o (sin b, cos b) = (F_c, 0),
        # |(Q_o, F_o)| = F_c with F_o = F(Q_o) limited by the traction (a contraction: F' <= mu)
        q_o = fc
        f_o = 0.0
        for _ in range(3):
            f_o, _slope = limited_friction(m_o, mu, sat_o, q_o)
            q_o = ti.sqrt(ti.max(fc * fc - f_o * f_o, 0.0))
        beta_o = ti.atan2(f_o, q_o)
        l_o = offsets[3] + ti.pow(q_o / prm[c, L.K_OUTER], 2.0 / 3.0)
        d_o = l_o * ti.math.vec2(ti.cos(beta_o), ti.sin(beta_o))
        # d_o = Ld0_o e0 + (v_y - zeta, eta - v_z)
        v = _v_from_outer(offsets, e0, zeta, eta, d_o)
        if _inner_gap(offsets, e0, v) > 0.0:
            # roll back along the outer groove (radius l_o) towards the line of centres, where the
            # inner contact is open, to the angle at which it just touches
            lo, hi = ti.atan2(span[1], span[0]), beta_o
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                v_mid = _v_from_outer(offsets, e0, zeta, eta, l_o * ti.math.vec2(ti.cos(mid), ti.sin(mid)))
                if _inner_gap(offsets, e0, v_mid) > 0.0:
                    hi = mid
                else:
                    lo = mid
            v = _v_from_outer(offsets, e0, zeta, eta, l_o * ti.math.vec2(ti.cos(hi), ti.sin(hi)))
    return v


@ti.func
def _newton_step(inner_jac, outer_jac, residual):
    # dR/dv with r_inner = (-v_y, v_z), r_outer = (v_y - zeta, eta - v_z); -J^-1 R (0 if singular)
    jac = ti.math.mat2(
        [
            [-inner_jac[0, 0] - outer_jac[0, 0], inner_jac[0, 1] + outer_jac[0, 1]],
            [-inner_jac[1, 0] - outer_jac[1, 0], inner_jac[1, 1] + outer_jac[1, 1]],
        ]
    )
    step = ti.math.vec2(0.0, 0.0)
    if ti.abs(jac.determinant()) > 0.0:
        step = -(jac.inverse() @ residual)
    return step


@ti.func
def ball_equilibrium(
    prm: ti.template(),
    c,
    zeta,
    eta,
    offsets,
    v_start,
    guess,
    tol,
    with_stiffness: ti.template(),
    one_step: ti.template(),
) -> Ball:
    """Solve R(v) = 0 (Eqs. 20-21) for one ball with race-relative displacement (zeta, eta) [m].

    ``offsets`` from contact_offsets; ``v_start`` the warm start [m]; ``guess`` the previous contact
    deflections and films (delta_i, delta_o, h_i, h_o) [m] for the film iteration (<= 0: none); ``tol`` on |R| [N];
    ``with_stiffness`` (compile time) also condenses the ball's stiffness (the time integrator does not);
    ``one_step`` (compile time, time integration) takes a small first Newton step unconfirmed, here
    and in the film's iteration (kernels/_contact.py).
    """
    e0 = ti.math.vec2(prm[c, L.COS_B0], prm[c, L.SIN_B0])
    kappa = prm[c, L.FORMULATION]
    fc = prm[c, L.CENTRIFUGAL]
    m_i, m_o = prm[c, L.FRICTION_INNER], prm[c, L.FRICTION_OUTER]
    mu = prm[c, L.TRACTION]
    sat_i, sat_o = prm[c, L.SATURATION_INNER], prm[c, L.SATURATION_OUTER]
    out = Ball(v=v_start, residual=1e300, converged=0)
    one_step_dv = ti.math.vec2(0.0, 0.0)  # the unconfirmed step of the one-step path (time integration)
    trial = ti.math.vec2(v_start[0], v_start[1])
    step = ti.math.vec2(0.0, 0.0)
    lam = 1.0
    film_guess = guess
    accepted_residual = ti.math.vec2(0.0, 0.0)
    switched = 1
    for it in range(_BALL_ITERATIONS):
        if it == _RESTART_AT:
            # A warm start can sit where the landscape is flat (a ball the races are letting go of,
            # held only by its film or a small centrifugal force): start afresh from the cold start.
            trial = cold_start(prm, c, zeta, eta, offsets)
            out.residual = 1e300
            film_guess = ti.math.vec4(0.0)
            step = ti.math.vec2(0.0, 0.0)
            lam = 1.0
            switched = 1
        ci = contact(
            ti.math.vec2(-trial[0], trial[1]),
            e0,
            offsets[0],
            offsets[1],
            kappa,
            prm[c, L.K_INNER],
            prm[c, L.FILM_INNER],
            prm[c, L.FILM_CAP_INNER],
            prm[c, L.FILM_THIN_INNER],
            film_guess[0],
            film_guess[2],
            one_step,
        )
        co = contact(
            ti.math.vec2(-zeta + trial[0], eta - trial[1]),
            e0,
            offsets[2],
            offsets[3],
            kappa,
            prm[c, L.K_OUTER],
            prm[c, L.FILM_OUTER],
            prm[c, L.FILM_CAP_OUTER],
            prm[c, L.FILM_THIN_OUTER],
            film_guess[1],
            film_guess[3],
            one_step,
        )
        p_i, b_i = contact_force(ci, m_i, mu, sat_i, ci.dload)
        p_o, a_o = contact_force(co, m_o, mu, sat_o, co.dload)
        residual = p_i - p_o + ti.math.vec2(fc, 0.0)  # Eqs. 20-21
        norm = residual.norm()
        out.iterations = it + 1
        if norm < out.residual or lam < _MIN_STEP:
            out.v, out.inner, out.outer, out.race_force, out.residual = trial, ci, co, p_o, norm
            film_guess = ti.math.vec4(ci.deflection, co.deflection, ci.film, co.film)
            out.film_pair = film_guess
            if norm <= tol:
                out.converged = 1
                break
            step = _newton_step(b_i, a_o, residual)
            if ti.static(one_step):
                # Time integration: the warm start is a few nanometres off, so one Newton step
                # lands within O(step^2); take it, with the race force linearised along it
                # (dP_o/dv = A_o So), instead of evaluating the contacts again to confirm.
                limit = _ONE_STEP * ti.min(ci.deflection, co.deflection)
                small = step.norm_sqr() <= limit * limit
                if it == 0 and ci.load > 0.0 and co.load > 0.0 and small:
                    x = ti.math.mat2([[a_o[0, 0], -a_o[0, 1]], [a_o[1, 0], -a_o[1, 1]]])
                    out.v = trial + step
                    out.race_force = p_o + x @ step
                    one_step_dv = step
                    out.converged = 1
                    break
            accepted_residual = residual
            switched = 0
            lam = 1.0
        else:
            lam *= 0.5
            if lam < _SWITCH_STEP and switched == 0:
                # the alternative direction, where the exact one fails: an open contact's slope taken
                # as that of a contact closed by `floor`, so a step can see a contact it would close
                ai, ao = out.inner, out.outer
                floor = ti.max(0.1 * ti.max(ai.deflection, ao.deflection), _FLOOR)
                _, b_f = contact_force(ai, m_i, mu, sat_i, search_dload(ai, prm[c, L.K_INNER], floor))
                _, a_f = contact_force(ao, m_o, mu, sat_o, search_dload(ao, prm[c, L.K_OUTER], floor))
                step, lam, switched = _newton_step(b_f, a_f, accepted_residual), 1.0, 1
        trial = out.v + lam * step
    if ti.static(with_stiffness):
        if out.inner.load <= 0.0 and out.outer.load <= 0.0 and fc <= 0.0:
            # A free ball at rest (no contact, no inertia load, so no friction) may sit anywhere in its
            # clearance, and a solve leaves it wherever its path did: report it on the line of its
            # groove centres (the cold start), so that the report is a function of the state alone.
            out.v = cold_start(prm, c, zeta, eta, offsets)
            out.inner = contact(
                ti.math.vec2(-out.v[0], out.v[1]),
                e0,
                offsets[0],
                offsets[1],
                kappa,
                prm[c, L.K_INNER],
                prm[c, L.FILM_INNER],
                prm[c, L.FILM_CAP_INNER],
                prm[c, L.FILM_THIN_INNER],
                0.0,
                0.0,
                one_step,
            )
            out.outer = contact(
                ti.math.vec2(-zeta + out.v[0], eta - out.v[1]),
                e0,
                offsets[2],
                offsets[3],
                kappa,
                prm[c, L.K_OUTER],
                prm[c, L.FILM_OUTER],
                prm[c, L.FILM_CAP_OUTER],
                prm[c, L.FILM_THIN_OUTER],
                0.0,
                0.0,
                one_step,
            )
    f_o, slope_o = limited_friction(m_o, mu, sat_o, out.outer.load)
    out.tilt = prm[c, L.GROOVE_OUTER] * f_o  # Q_theta = r_go F_o (Eq. 22)
    if ti.static(one_step):
        # linearised along an unconfirmed step like the race force (dr_o/dv = So = diag(1, -1))
        dq_o = out.outer.dload.dot(ti.math.vec2(one_step_dv[0], -one_step_dv[1]))
        out.tilt += prm[c, L.GROOVE_OUTER] * slope_o * dq_o
    if ti.static(with_stiffness):
        f_i, _slope_i = limited_friction(m_i, mu, sat_i, out.inner.load)
        out.friction = ti.math.vec2(f_i, f_o)
        _, inner_jac = contact_force(out.inner, m_i, mu, sat_i, out.inner.dload)
        _, outer_jac = contact_force(out.outer, m_o, mu, sat_o, out.outer.dload)
        # Condensed stiffness of the ball: with X = A So (So = diag(1, -1)), dR/d(zeta, eta) = X,
        # d(Q_y, Q_z)/d(zeta, eta) = -X - X J^-1 X with the ball kept in equilibrium. Likewise for
        # Q_theta = r_go F_o(Q_o) with g = dQ_theta/dr_o: -dQ_theta/d(zeta, eta) = g So (I + J^-1 X),
        # zero wherever the outer contact's friction is saturated.
        x = ti.math.mat2([[outer_jac[0, 0], -outer_jac[0, 1]], [outer_jac[1, 0], -outer_jac[1, 1]]])
        jac = ti.math.mat2([[-inner_jac[0, 0], inner_jac[0, 1]], [-inner_jac[1, 0], inner_jac[1, 1]]]) - x
        det = jac.determinant()
        g = prm[c, L.GROOVE_OUTER] * slope_o * out.outer.dload
        g_so = ti.math.vec2(g[0], -g[1])
        out.stiffness = x
        out.tilt_stiffness = g_so
        if ti.abs(det) > 1e-300:
            condensed = jac.inverse() @ x
            out.stiffness = x + x @ condensed
            out.tilt_stiffness = g_so + condensed.transpose() @ g_so
    return out

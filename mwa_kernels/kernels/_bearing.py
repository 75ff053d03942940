"""The bearing's restoring force and stiffness from its balls (docs/model.md section 4, paper Eqs. 4-5, 22-23)."""

from . import _layout as L
from ._ball import ball_equilibrium, cold_start, contact_offsets
from ._taichi import ti
from ._waviness import WavinessClock, ball_waviness, complex_product

vec5 = ti.types.vector(5, float)
mat5 = ti.types.matrix(5, 5, float)


@ti.dataclass
class BearingState:
    """Restoring force ``force`` f = [f_u, f_v, f_w, m_u, m_v] on the outer race [N, N m], its
    stiffness ``stiffness`` K_b = -df/du (balls in equilibrium), ``balls_converged`` (1 if every
    ball converged), ``unloaded`` the number of balls with a lost contact, ``ball_residual`` the
    largest |R| [N]."""

    force: vec5
    stiffness: mat5
    balls_converged: ti.i32
    unloaded: ti.i32
    ball_residual: float


@ti.func
def bearing_state(
    prm: ti.template(),
    harm: ti.template(),
    ball_phase: ti.template(),
    balls: ti.template(),
    ball_out: ti.template(),
    c,
    first,
    u,
    clock: WavinessClock,
    warm,
    with_details: ti.template(),
    one_step: ti.template(),
) -> BearingState:
    """Solve every ball of configuration c at race displacement u = [u, v, w, theta_u, theta_v]
    (relative to the inner race) at the time of ``clock`` (waviness_clock: ball azimuths, waviness)
    and sum them up (Eq. 23).

    ``ball_phase[c, j * N_PER_BALL + k]`` is ball j's row of the per-ball table (layout: its waviness
    phase offset and its radius deviation). ``balls[c, first + j, :]`` holds the warm start of ball j (layout.WARM_START), read
    when ``warm`` is nonzero and always written back; ``ball_out[c, first + j, :]`` receives the
    per-ball outputs (layout.BALL_OUTPUTS). ``first`` lets one array hold several bearings.
    ``with_details`` (compile time): also the stiffness and the per-ball outputs; the time
    integrator needs only the force and the count of balls that lost contact. ``one_step`` (compile
    time): the ball and film solves take a small first Newton step unconfirmed (kernels/_ball.py).
    """
    out = BearingState(balls_converged=1, unloaded=0, ball_residual=0.0)
    out.force = vec5(0.0)
    out.stiffness = mat5(0.0)
    r_o = prm[c, L.R_OUTER]
    tol = prm[c, L.BALL_TOLERANCE] * prm[c, L.FORCE_SCALE]
    loss = L.CONTACT_LOSS_FRACTION * prm[c, L.FORCE_SCALE]
    n_balls = ti.cast(prm[c, L.N_BALLS] + 0.5, ti.i32)
    slot = ti.math.vec2(1.0, 0.0)  # e^{i 2 pi j / N_b}, by rotation from ball to ball
    for j in range(n_balls):
        e_phi = complex_product(clock.cage, slot)
        cp, sp = e_phi[0], e_phi[1]  # phi_j = omega_c t + 2 pi j / N_b (docs/model.md section 3)
        per_ball = j * L.N_PER_BALL
        wav = ball_waviness(prm, harm, clock, c, slot, ball_phase[c, per_ball + L.PER_BALL_PHASE], j)
        slot = complex_product(slot, clock.slot_step)
        # Eqs. 4-5 and 12: race displacement seen by ball j, waviness included
        zeta = u[0] * cp + u[1] * sp + wav.p_outer - wav.p_inner
        eta = u[2] + r_o * (u[3] * sp - u[4] * cp) + wav.q_outer - wav.q_inner
        offsets = contact_offsets(prm, c, wav, ball_phase[c, per_ball + L.PER_BALL_RADIUS])
        v_start = ti.math.vec2(balls[c, first + j, L.WARM_V], balls[c, first + j, L.WARM_V + 1])
        guess = ti.math.vec4(
            balls[c, first + j, L.WARM_DELTA],
            balls[c, first + j, L.WARM_DELTA + 1],
            balls[c, first + j, L.WARM_FILM],
            balls[c, first + j, L.WARM_FILM + 1],
        )
        if warm == 0:
            v_start = cold_start(prm, c, zeta, eta, offsets)
            guess = ti.math.vec4(0.0)
        ball = ball_equilibrium(prm, c, zeta, eta, offsets, v_start, guess, tol, with_details, one_step)
        balls[c, first + j, L.WARM_V], balls[c, first + j, L.WARM_V + 1] = ball.v[0], ball.v[1]
        for k in ti.static(range(4)):
            balls[c, first + j, L.WARM_DELTA + k] = ball.film_pair[k]
        if ti.static(with_details):
            ball_out[c, first + j, 0] = ball.inner.load
            ball_out[c, first + j, 1] = ball.outer.load
            ball_out[c, first + j, 2] = ti.atan2(ball.inner.sin_beta, ball.inner.cos_beta)
            ball_out[c, first + j, 3] = ti.atan2(ball.outer.sin_beta, ball.outer.cos_beta)
            ball_out[c, first + j, 4] = ball.inner.deflection
            ball_out[c, first + j, 5] = ball.outer.deflection
            ball_out[c, first + j, 6] = ball.inner.film
            ball_out[c, first + j, 7] = ball.outer.film
            ball_out[c, first + j, 8] = ball.friction[0]
            ball_out[c, first + j, 9] = ball.friction[1]
        if ball.converged == 0:
            out.balls_converged = 0
        if ball.inner.load <= loss or ball.outer.load <= loss:
            out.unloaded += 1
        out.ball_residual = ti.max(out.ball_residual, ball.residual)
        # Eq. 23: f += T_j^T (Q_y, Q_z, Q_theta); K_b += T'^T k T' over the (zeta, eta) rows of T_j
        a = vec5(cp, sp, 0.0, 0.0, 0.0)
        b = vec5(0.0, 0.0, 1.0, r_o * sp, -r_o * cp)
        out.force += a * ball.race_force[0] + b * ball.race_force[1]
        out.force[3] += ball.tilt * sp
        out.force[4] -= ball.tilt * cp
        if ti.static(with_details):
            k = ball.stiffness
            out.stiffness += (
                k[0, 0] * a.outer_product(a)
                + k[0, 1] * a.outer_product(b)
                + k[1, 0] * b.outer_product(a)
                + k[1, 1] * b.outer_product(b)
            )
            # Q_theta enters the tilt rows (0, 0, 0, sin phi, -cos phi) once its friction is not saturated
            kt = ball.tilt_stiffness
            tilt_row = vec5(0.0, 0.0, 0.0, sp, -cp)
            out.stiffness += tilt_row.outer_product(kt[0] * a + kt[1] * b)
    return out


@ti.func
def solve5(a: mat5, rhs: vec5):
    """x with a x = rhs by Gaussian elimination on the diagonally scaled system (no pivoting: the
    bearing stiffness is near symmetric positive definite wherever a solution exists). Returns
    (x, ok); ok = 0 where a pivot vanishes."""
    scale = vec5(0.0)
    for i in ti.static(range(5)):
        scale[i] = 1.0 / ti.sqrt(ti.max(ti.abs(a[i, i]), 1e-300))
    m = mat5(0.0)
    y = vec5(0.0)
    for i in ti.static(range(5)):
        y[i] = rhs[i] * scale[i]
        for k in ti.static(range(5)):
            m[i, k] = a[i, k] * scale[i] * scale[k]
    ok = 1
    for p in ti.static(range(5)):
        if ti.abs(m[p, p]) < 1e-13:
            ok = 0
        else:
            for i in ti.static(range(p + 1, 5)):
                factor = m[i, p] / m[p, p]
                for k in ti.static(range(p, 5)):
                    m[i, k] -= factor * m[p, k]
                y[i] -= factor * y[p]
    x = vec5(0.0)
    if ok == 1:
        for q in ti.static(range(5)):
            p = ti.static(4 - q)
            acc = y[p]
            for k in ti.static(range(p + 1, 5)):
                acc -= m[p, k] * x[k]
            x[p] = acc / m[p, p]
        for i in ti.static(range(5)):
            x[i] *= scale[i]
    return x, ok

"""Batched time integration of the 13-DOF wheel (docs/model.md sections 5 and 7, paper Eq. 32).

Classical RK4 with a fixed step; the bearing forces are re-solved ball by ball at every
right-hand-side evaluation (both bearings, each ball warm-started from its last solution). The
time loop runs inside the kernel; the host calls it in chunks.
"""

from . import _layout as L
from ._bearing import bearing_state, vec5
from ._taichi import ti
from ._waviness import WavinessClock, waviness_clock

vec13 = ti.types.vector(13, float)
mat5 = ti.types.matrix(5, 5, float)

# columns of the per-configuration drive table
OMEGA = 0  # Omega [rad/s]
STATIC_C, STATIC_S, DYNAMIC_C, DYNAMIC_S = 1, 2, 3, 4  # U_s cos phi_s, U_s sin phi_s [kg m], U_d ... [kg m^2]
PRE_DEFLECTION = 5  # 5 slots: u_o [m, rad]
GRAVITY = 10  # 13 slots: F_g [N]
N_DRIVE = 23
N_CHANNELS = 10  # bearing loads (5) on the flywheel, interface loads (5) on the base
N_RECORD = 39  # recorded state: q (13), q' (13), q'' (13)


@ti.func
def _load_mat5(arr: ti.template(), c):
    m = mat5(0.0)
    for i in ti.static(range(5)):
        for k in ti.static(range(5)):
            m[i, k] = arr[c, i, k]
    return m


@ti.func
def _rhs(
    prm: ti.template(),
    harm: ti.template(),
    ball_phase: ti.template(),
    balls: ti.template(),
    ball_out: ti.template(),
    minv: ti.template(),
    k1: ti.template(),
    c1: ti.template(),
    drive: ti.template(),
    c,
    tl,
    tu,
    q,
    v,
    t,
    clock,
    one_step: ti.template(),
):
    """(q'', total bearing force on the flywheel [f_L + f_U], balls converged, balls with a lost
    contact in both bearings) at state (q, q') and
    time t (``clock`` its waviness_clock, shared by both bearings): M q'' = F_b + F_e + F_g - (C1 + Omega G) q' - K1 q (Eq. 32); ``c1`` holds C1 + Omega G."""
    rel = vec5(0.0)
    u_o = vec5(0.0)
    for i in ti.static(range(5)):
        rel[i] = q[i] - q[i + 5]
        u_o[i] = drive[c, PRE_DEFLECTION + i]
    fb = vec5(0.0)
    converged = 1
    unloaded = 0
    nb = ti.cast(prm[c, L.N_BALLS] + 0.5, ti.i32)
    for b in range(2):  # lower, upper bearing (one call site: the ball solver is inlined once)
        t_b = tl
        if b == 1:
            t_b = tu
        u_b = t_b @ rel + u_o  # Eqs. 25-26
        state = bearing_state(prm, harm, ball_phase, balls, ball_out, c, b * nb, u_b, clock, 1, False, one_step)
        fb += t_b.transpose() @ state.force  # Eqs. 28-29
        if state.balls_converged == 0:
            converged = 0
        unloaded += state.unloaded
    omega = drive[c, OMEGA]
    force = vec13(0.0)
    for i in ti.static(range(5)):
        force[i] = fb[i]
        force[i + 5] = -fb[i]
    # imbalance (Eqs. 2-3): Omega^2 U cos(Omega t + phi), Omega^2 U sin(Omega t + phi)
    co, so = ti.cos(omega * t), ti.sin(omega * t)
    w2 = omega * omega
    force[0] += w2 * (drive[c, STATIC_C] * co - drive[c, STATIC_S] * so)
    force[1] += w2 * (drive[c, STATIC_S] * co + drive[c, STATIC_C] * so)
    force[3] += w2 * (drive[c, DYNAMIC_C] * co - drive[c, DYNAMIC_S] * so)
    force[4] += w2 * (drive[c, DYNAMIC_S] * co + drive[c, DYNAMIC_C] * so)
    acc = vec13(0.0)
    for i in ti.static(range(13)):
        s = force[i] + drive[c, GRAVITY + i]
        for k in ti.static(range(13)):
            s -= k1[c, i, k] * q[k] + c1[c, i, k] * v[k]
        acc[i] = s * minv[c, i]
    return acc, fb, converged, unloaded


@ti.data_oriented
class IntegratorKernels:
    """The stepping kernel; one instance per process (see ``integrator_kernels()``)."""

    @ti.kernel
    def advance(
        self,
        prm: ti.types.ndarray(ndim=2),
        harm: ti.types.ndarray(ndim=4),
        ball_phase: ti.types.ndarray(ndim=2),
        balls: ti.types.ndarray(ndim=3),
        ball_out: ti.types.ndarray(ndim=3),
        minv: ti.types.ndarray(ndim=2),
        k1: ti.types.ndarray(ndim=3),
        c1: ti.types.ndarray(ndim=3),
        tl_all: ti.types.ndarray(ndim=3),
        tu_all: ti.types.ndarray(ndim=3),
        drive: ti.types.ndarray(ndim=2),
        interface: ti.types.ndarray(ndim=3),
        q_state: ti.types.ndarray(ndim=2),
        v_state: ti.types.ndarray(ndim=2),
        dt: float,
        step0: ti.i64,
        n_steps: ti.i64,
        every: ti.i64,
        channels: ti.types.ndarray(ndim=3),
        dofs: ti.types.ndarray(ndim=3),
        record_dofs: ti.i32,
        status: ti.types.ndarray(ndim=1),
        ball_failures: ti.types.ndarray(ndim=1),
        lost_contact: ti.types.ndarray(ndim=1),
        one_step: ti.template(),
    ):
        """Advance every configuration by ``n_steps`` RK4 steps of ``dt`` [s] from step ``step0``
        (time = step * dt), recording the channels (and q, q', q'') of the state at the start of every
        ``every``-th step into sample ``(step - step0) // every`` (step counts are 64-bit: a long run
        at a fine step passes 2**31 steps, and the host bounds them, dynamics/_settings.py). The interface loads are
        ``interface[c] @ [q, q']`` (``SystemModel.interface_matrices``, (5, 26) per configuration).
        A configuration whose state turns non-finite is flagged and frozen. ``lost_contact[c]``: the most balls (both bearings) with a
        lost contact at any right-hand side. ``one_step`` (compile time): the ball and film solves
        take a small first Newton step unconfirmed (kernels/_ball.py); False iterates them to tolerance."""
        for c in range(prm.shape[0]):
            if status[c] == L.STATUS_CONVERGED:
                tl = _load_mat5(tl_all, c)
                tu = _load_mat5(tu_all, c)
                q = vec13(0.0)
                v = vec13(0.0)
                for i in ti.static(range(13)):
                    q[i] = q_state[c, i]
                    v[i] = v_state[c, i]
                # a while loop: Taichi's range-for casts its bounds to i32, and a long run at a fine step
                # passes 2**31 steps
                s = ti.cast(0, ti.i64)
                while s < n_steps:
                    t0 = (step0 + s) * dt
                    qs, vs, ts = q, v, t0
                    dq, dv = vec13(0.0), vec13(0.0)
                    clock = WavinessClock()
                    for stage in range(4):
                        if stage != 2:  # stages 1 and 2 share the time t0 + dt / 2
                            clock = waviness_clock(prm, harm, c, ts)
                        a, fb, ok, lost = _rhs(
                            prm,
                            harm,
                            ball_phase,
                            balls,
                            ball_out,
                            minv,
                            k1,
                            c1,
                            drive,
                            c,
                            tl,
                            tu,
                            qs,
                            vs,
                            ts,
                            clock,
                            one_step,
                        )
                        if ok == 0:
                            ball_failures[c] += 1
                        lost_contact[c] = ti.max(lost_contact[c], lost)
                        if stage == 0 and s % every == 0:
                            m = s // every
                            for i in ti.static(range(5)):
                                channels[c, m, i] = fb[i]
                            for i in ti.static(range(5)):
                                load = 0.0
                                for k in ti.static(range(13)):
                                    load += interface[c, i, k] * q[k] + interface[c, i, 13 + k] * v[k]
                                channels[c, m, 5 + i] = load
                            if record_dofs != 0:
                                for i in ti.static(range(13)):
                                    dofs[c, m, i] = q[i]
                                    dofs[c, m, 13 + i] = v[i]
                                    dofs[c, m, 26 + i] = a[i]
                        weight = 1.0 / 3.0
                        if stage == 0 or stage == 3:
                            weight = 1.0 / 6.0
                        dq += weight * vs
                        dv += weight * a
                        factor = 0.5
                        if stage == 2:
                            factor = 1.0
                        qs = q + factor * dt * vs
                        vs = v + factor * dt * a
                        ts = t0 + factor * dt
                    q += dt * dq
                    v += dt * dv
                    finite = 1
                    for i in ti.static(range(13)):
                        if not (ti.abs(q[i]) < 1e30 and ti.abs(v[i]) < 1e30):
                            finite = 0
                    if finite == 0:
                        status[c] = L.STATUS_NON_FINITE
                        break
                    s += 1
                for i in ti.static(range(13)):
                    q_state[c, i] = q[i]
                    v_state[c, i] = v[i]


_instance = None


def integrator_kernels() -> IntegratorKernels:
    """The process's integrator kernel object."""
    global _instance
    if _instance is None:
        _instance = IntegratorKernels()
    return _instance

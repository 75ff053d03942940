"""Batched time integration of the 13-DOF wheel, alone or on its mounting structure (docs/model.md
sections 5, 7 and 17, paper Eq. 32).

Classical RK4 with a fixed step; the bearing forces are re-solved ball by ball at every
right-hand-side evaluation (both bearings, each ball warm-started from its last solution). The
time loop runs inside the kernel; the host calls it in chunks. The kernels are built per size of the state
(``integrator_kernels(layout)``, ``kernel_size``): the sizes are compile-time constants of the code, so a
wheel on a structure (13 + n_s coordinates, more channels) has kernels of its own beside the wheel's.
"""

from .._status import Status
from ..system._layout import WHEEL_LAYOUT, StateLayout
from . import _layout as L
from ._bearing import bearing_state, vec5
from ._taichi import ti
from ._waviness import WavinessClock, waviness_clock

# The sizes and offsets of the state, the channels and the record come from a state layout
# (system/_layout.py). The kernels read them as Python ints (closure constants of _build), so Taichi folds
# them in at compile time: nothing looks them up while stepping. The flywheel and spindle offsets and the
# wheel's channels are the same in every layout (a structure's coordinates and channels come after).
N_DOF = WHEEL_LAYOUT.n_dof  # the wheel alone's
_FLYWHEEL = WHEEL_LAYOUT.group("flywheel").start
_SPINDLE = WHEEL_LAYOUT.group("spindle").start
_BEARING_CHANNELS = WHEEL_LAYOUT.channel_group("bearing")
_INTERFACE_CHANNELS = WHEEL_LAYOUT.channel_group("interface")
vecq = ti.types.vector(N_DOF, float)  # q, q' or q'' of the wheel alone
mat5 = ti.types.matrix(5, 5, float)

# columns of the per-configuration drive table
OMEGA = 0  # Omega [rad/s]
STATIC_C, STATIC_S, DYNAMIC_C, DYNAMIC_S = 1, 2, 3, 4  # U_s cos phi_s, U_s sin phi_s [kg m], U_d ... [kg m^2]
PRE_DEFLECTION = 5  # 5 slots: u_o [m, rad]
GRAVITY = PRE_DEFLECTION + 5  # n_dof slots: F_g [N]
N_DRIVE = GRAVITY + N_DOF  # the wheel alone's (drive_columns)


def drive_columns(n_dof: int) -> int:
    """Columns of the drive table for a state of ``n_dof`` coordinates (the gravity load fills the last)."""
    return GRAVITY + n_dof


@ti.func
def _load_mat5(arr: ti.template(), c):
    m = mat5(0.0)
    for i in ti.static(range(5)):
        for k in ti.static(range(5)):
            m[i, k] = arr[c, i, k]
    return m


# Why argument packs (Taichi 1.7.4, measured on the CPU backend with scratch probes; the facts the
# code relies on are pinned in tests/test_kernel_argpack.py): the stepping kernel took 25 arguments
# and _rhs 17.
# The ndarrays are grouped here into three ti.types.argpack's (what the model reads, what a call carries
# over to the next, what it records), so the kernel takes 9 and _rhs 9. The generated code is the same
# (results bit-identical to the flat signature: tests/kernel_argpack_reference.npz). What the packs do
# and do not do in 1.7.4:
# - ndarray members without a dtype accept f32 and f64 numpy arrays as flat ndarray arguments do; the
#   pack is handed to ti.funcs as ti.template() (an argpack type as a ti.func annotation is a
#   TaichiSyntaxError) and its members to the ti.funcs that take arrays (bearing_state, waviness_clock).
# - A float scalar member must be typed ti.f64 / ti.f32 itself: `float` (or the runtime's default_fp
#   object) is rejected at pack construction ("Argument type mismatch. Expecting f64, got <class
#   'float'>"). So dt stays a kernel argument typed `float` (the runtime's precision), with the step
#   counters; record_dofs (i32) rides in the record pack.
# - A member's name must not be reused for a local variable of the kernel: Taichi registers member
#   names as kernel arguments, and `tl = ...` with a member `tl` fails to compile ('Kernel argument
#   "tl" is immutable in the kernel'). Hence t_lower / q_state rather than tl / q.
# - The packs do not lift the 64-argument limit: each member and each pack counts as one slot.
# - Nested packs compiled on the CPU here but Taichi's own test suite skips them ("nested argpacks not
#   supported currently"), so the packs are flat.
# - The packs are built per call: building the three costs ~1.6 ms here, against ~0.5 ms for the
#   launch itself with prebuilt packs (2 configurations, no step). The host calls advance once per
#   chunk of samples (500 by default), where that is a few per cent of a one-configuration chunk and
#   nothing at batch sizes. Reusing packs (reassigning members costs ~0.06 ms) would save it, but a
#   pack still alive at interpreter exit prints an ignored TypeError from ArgPack.__del__.
# - CUDA: the members are bound as ordinary ndarray arguments at launch (kernel_impl.py sets them
#   after the top-level arguments, the same code path for every backend), and Taichi's argpack tests
#   run on every backend; not run on a GPU here.
_ndarray = ti.types.ndarray
#: what the model reads (and the ball warm starts it updates in place)
ModelPack = ti.types.argpack(
    prm=_ndarray(ndim=2),
    harm=_ndarray(ndim=4),
    ball_phase=_ndarray(ndim=2),
    balls=_ndarray(ndim=3),
    ball_out=_ndarray(ndim=3),
    minv=_ndarray(ndim=2),
    k1=_ndarray(ndim=3),
    c1=_ndarray(ndim=3),
    t_lower=_ndarray(ndim=3),
    t_upper=_ndarray(ndim=3),
    drive=_ndarray(ndim=2),
    interface=_ndarray(ndim=3),
)
#: what one call carries over to the next: the state, its status and the failure counters
CarryPack = ti.types.argpack(
    q_state=_ndarray(ndim=2),
    v_state=_ndarray(ndim=2),
    status=_ndarray(ndim=1),
    ball_failures=_ndarray(ndim=1),
    lost_contact=_ndarray(ndim=1),
)
#: what a call records
RecordPack = ti.types.argpack(channels=_ndarray(ndim=3), dofs=_ndarray(ndim=3), record_dofs=ti.i32)


#: A structure's kernels come in size classes: coordinates padded to 13 + a multiple of STATE_PAD, channels
#: to 10 + a multiple of CHANNEL_PAD, so that structures of other sizes (a test's, a study's variants) share
#: one compilation (each takes as long as the wheel's, ~40 s on one core). The padding coordinates are inert
#: (unit mass, no stiffness, at rest) and the padding channels zero rows: the host adds and strips them
#: (dynamics/_simulate.py); the wheel alone is not padded.
STATE_PAD = 8
CHANNEL_PAD = 10


def kernel_size(layout: StateLayout) -> tuple[int, int]:
    """(coordinates, channels) of the kernels that integrate ``layout``: its own for the wheel alone, else
    padded up to the size class (STATE_PAD, CHANNEL_PAD)."""
    if layout.n_dof == N_DOF and layout.n_channels == WHEEL_LAYOUT.n_channels:
        return N_DOF, WHEEL_LAYOUT.n_channels
    extra_dof, extra_channels = layout.n_dof - N_DOF, layout.n_channels - WHEEL_LAYOUT.n_channels
    return (
        N_DOF + STATE_PAD * -(-extra_dof // STATE_PAD),
        WHEEL_LAYOUT.n_channels + CHANNEL_PAD * max(1, -(-extra_channels // CHANNEL_PAD)),
    )


def _build(n_dof: int, n_channels: int):
    """The integrator kernels of a state of ``n_dof`` coordinates and ``n_channels`` channels (the wheel's
    first): the sizes are closure constants of the code below."""
    n_outputs = n_channels - _INTERFACE_CHANNELS.start
    positions, velocities, accelerations = 0, n_dof, 2 * n_dof  # the record q, q', q'' (StateLayout.record)
    vec_state = ti.types.vector(n_dof, float)  # q, q' or q''
    # The wheel's 13 x 13 products are unrolled (compile-time indices, as they always were); a structure's
    # larger state loops at run time over dynamically indexed vectors: unrolled, 23 coordinates took 80 s
    # to compile here against a few for the wheel, for the same stepping cost.
    unrolled = n_dof <= N_DOF

    @ti.func
    def _rhs(model: ti.template(), c, tl, tu, q, v, t, clock, one_step: ti.template()):
        """(q'', total bearing force on the flywheel [f_L + f_U], balls converged, balls with a lost
        contact in both bearings) at state (q, q') and
        time t (``clock`` its waviness_clock, shared by both bearings): M q'' = F_b + F_e + F_g - (C1 + Omega G) q' - K1 q (Eq. 32); ``c1`` holds C1 + Omega G."""
        rel = vec5(0.0)
        u_o = vec5(0.0)
        for i in ti.static(range(5)):
            rel[i] = q[_FLYWHEEL + i] - q[_SPINDLE + i]
            u_o[i] = model.drive[c, PRE_DEFLECTION + i]
        fb = vec5(0.0)
        converged = 1
        unloaded = 0
        nb = ti.cast(model.prm[c, L.N_BALLS] + 0.5, ti.i32)
        for b in range(2):  # lower, upper bearing (one call site: the ball solver is inlined once)
            t_b = tl
            if b == 1:
                t_b = tu
            u_b = t_b @ rel + u_o  # Eqs. 25-26
            state = bearing_state(
                model.prm,
                model.harm,
                model.ball_phase,
                model.balls,
                model.ball_out,
                c,
                b * nb,
                u_b,
                clock,
                1,
                False,
                one_step,
            )
            fb += t_b.transpose() @ state.force  # Eqs. 28-29
            if state.balls_converged == 0:
                converged = 0
            unloaded += state.unloaded
        omega = model.drive[c, OMEGA]
        force = vec_state(0.0)
        for i in ti.static(range(5)):
            force[_FLYWHEEL + i] = fb[i]
            force[_SPINDLE + i] = -fb[i]
        # imbalance (Eqs. 2-3): Omega^2 U cos(Omega t + phi), Omega^2 U sin(Omega t + phi)
        co, so = ti.cos(omega * t), ti.sin(omega * t)
        w2 = omega * omega
        force[0] += w2 * (model.drive[c, STATIC_C] * co - model.drive[c, STATIC_S] * so)
        force[1] += w2 * (model.drive[c, STATIC_S] * co + model.drive[c, STATIC_C] * so)
        force[3] += w2 * (model.drive[c, DYNAMIC_C] * co - model.drive[c, DYNAMIC_S] * so)
        force[4] += w2 * (model.drive[c, DYNAMIC_S] * co + model.drive[c, DYNAMIC_C] * so)
        acc = vec_state(0.0)
        if ti.static(unrolled):
            for i in ti.static(range(n_dof)):
                s = force[i] + model.drive[c, GRAVITY + i]
                for k in ti.static(range(n_dof)):
                    s -= model.k1[c, i, k] * q[k] + model.c1[c, i, k] * v[k]
                acc[i] = s * model.minv[c, i]
        else:
            for i in range(n_dof):
                s = force[i] + model.drive[c, GRAVITY + i]
                for k in range(n_dof):
                    s -= model.k1[c, i, k] * q[k] + model.c1[c, i, k] * v[k]
                acc[i] = s * model.minv[c, i]
        return acc, fb, converged, unloaded

    @ti.func
    def _record_outputs(model: ti.template(), record: ti.template(), c, m, q, v, a):
        """The channels after the bearing-pair load of a structure's layout: the interface loads (linear
        in q, q'), then the accelerations (linear in q''), run-time loops (see ``unrolled``)."""
        for i in range(5):
            load = 0.0
            for k in range(n_dof):
                load += model.interface[c, i, k] * q[k] + model.interface[c, i, n_dof + k] * v[k]
            record.channels[c, m, _INTERFACE_CHANNELS.start + i] = load
        for i in range(5, n_outputs):
            motion = 0.0
            for k in range(n_dof):
                motion += model.interface[c, i, 2 * n_dof + k] * a[k]
            record.channels[c, m, _INTERFACE_CHANNELS.start + i] = motion

    @ti.data_oriented
    class IntegratorKernels:
        """The stepping kernel of one state layout; one instance per layout and process (see
        ``integrator_kernels``)."""

        def advance(
            self,
            prm,
            harm,
            ball_phase,
            balls,
            ball_out,
            minv,
            k1,
            c1,
            tl_all,
            tu_all,
            drive,
            interface,
            q_state,
            v_state,
            dt,
            step0,
            n_steps,
            every,
            channels,
            dofs,
            record_dofs,
            status,
            ball_failures,
            lost_contact,
            one_step,
        ):
            """Advance every configuration by ``n_steps`` RK4 steps of ``dt`` [s] from step ``step0``
            (time = step * dt), recording the channels (and q, q', q'') of the state at the start of every
            ``every``-th step into sample ``(step - step0) // every`` (step counts are 64-bit: a long run
            at a fine step passes 2**31 steps, and the host bounds them, dynamics/_settings.py). The channels after
            the bearing-pair load are ``interface[c] @ [q, q', q'']`` (``SystemModel.output_matrices``,
            (n_channels - 5, 3 n_dof) per configuration): the interface loads (their first 5 rows, read from
            q and q'), then on a structure the accelerations (read from q'').
            A configuration whose state turns non-finite is flagged and frozen. ``lost_contact[c]``: the most balls (both bearings) with a
            lost contact at any right-hand side. ``one_step`` (compile time): the ball and film solves
            take a small first Newton step unconfirmed (kernels/_ball.py); False iterates them to tolerance.
            The arrays are packed into argument packs for ``_advance`` (comment above ``ModelPack``); the
            call signature is the flat one the host uses (dynamics/_simulate.py)."""
            model = ModelPack(
                prm=prm,
                harm=harm,
                ball_phase=ball_phase,
                balls=balls,
                ball_out=ball_out,
                minv=minv,
                k1=k1,
                c1=c1,
                t_lower=tl_all,
                t_upper=tu_all,
                drive=drive,
                interface=interface,
            )
            carry = CarryPack(
                q_state=q_state, v_state=v_state, status=status, ball_failures=ball_failures, lost_contact=lost_contact
            )
            record = RecordPack(channels=channels, dofs=dofs, record_dofs=int(record_dofs))
            self._advance(model, carry, record, dt, step0, n_steps, every, one_step)

        @ti.kernel
        def _advance(
            self,
            model: ModelPack,
            carry: CarryPack,
            record: RecordPack,
            dt: float,
            step0: ti.i64,
            n_steps: ti.i64,
            every: ti.i64,
            one_step: ti.template(),
        ):
            """``advance`` on the packed arrays."""
            for c in range(model.prm.shape[0]):
                if carry.status[c] == Status.CONVERGED:
                    tl = _load_mat5(model.t_lower, c)
                    tu = _load_mat5(model.t_upper, c)
                    q = vec_state(0.0)
                    v = vec_state(0.0)
                    for i in ti.static(range(n_dof)):
                        q[i] = carry.q_state[c, i]
                        v[i] = carry.v_state[c, i]
                    # a while loop: Taichi's range-for casts its bounds to i32, and a long run at a fine step
                    # passes 2**31 steps
                    s = ti.cast(0, ti.i64)
                    while s < n_steps:
                        t0 = (step0 + s) * dt
                        qs, vs, ts = q, v, t0
                        dq, dv = vec_state(0.0), vec_state(0.0)
                        clock = WavinessClock()
                        for stage in range(4):
                            if stage != 2:  # stages 1 and 2 share the time t0 + dt / 2
                                clock = waviness_clock(model.prm, model.harm, c, ts)
                            a, fb, ok, lost = _rhs(model, c, tl, tu, qs, vs, ts, clock, one_step)
                            if ok == 0:
                                carry.ball_failures[c] += 1
                            carry.lost_contact[c] = ti.max(carry.lost_contact[c], lost)
                            if stage == 0 and s % every == 0:
                                m = s // every
                                for i in ti.static(range(5)):
                                    record.channels[c, m, _BEARING_CHANNELS.start + i] = fb[i]
                                if ti.static(unrolled):
                                    for i in ti.static(range(5)):
                                        load = 0.0
                                        for k in ti.static(range(n_dof)):
                                            load += (
                                                model.interface[c, i, k] * q[k]
                                                + model.interface[c, i, n_dof + k] * v[k]
                                            )
                                        record.channels[c, m, _INTERFACE_CHANNELS.start + i] = load
                                else:
                                    _record_outputs(model, record, c, m, q, v, a)
                                if record.record_dofs != 0:
                                    for i in ti.static(range(n_dof)):
                                        record.dofs[c, m, positions + i] = q[i]
                                        record.dofs[c, m, velocities + i] = v[i]
                                        record.dofs[c, m, accelerations + i] = a[i]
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
                        for i in ti.static(range(n_dof)):
                            if not (ti.abs(q[i]) < 1e30 and ti.abs(v[i]) < 1e30):
                                finite = 0
                        if finite == 0:
                            carry.status[c] = Status.NON_FINITE
                            break
                        s += 1
                    for i in ti.static(range(n_dof)):
                        carry.q_state[c, i] = q[i]
                        carry.v_state[c, i] = v[i]

    return IntegratorKernels()


_instances: dict = {}


def integrator_kernels(layout: StateLayout = WHEEL_LAYOUT):
    """The process's integrator kernel object for ``layout`` (the wheel's by default), built once per size
    class (``kernel_size``: the host pads a structure's arrays to it)."""
    if layout.channel_group("bearing") != _BEARING_CHANNELS or layout.channel_group("interface") != _INTERFACE_CHANNELS:
        raise ValueError("a layout's first channels must be the wheel's (bearing, then interface)")
    key = kernel_size(layout)
    if key not in _instances:
        _instances[key] = _build(*key)
    return _instances[key]

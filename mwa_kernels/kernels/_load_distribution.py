"""Quasi-static load distribution of a batch of bearings in one kernel launch (docs/model.md section 4,
paper Eq. 24; the stiffness of docs/model.md section 6).

The 2 N_b + 5 equations (ball equilibria and the outer race's F_ext + f(u) = 0) are solved by Newton
on the five race DOFs with the balls eliminated: each ball is brought to equilibrium at every trial
u, and the Jacobian of the race equation is the condensed stiffness K_b = -df/du. That is the full
Newton step of the coupled system (block elimination), with a backtracking line search on the
scaled residual. After convergence the kernel also takes the paper's stiffness, a central finite
difference of each f_k along its own u_k with the balls re-solved (the diagonal variant).
"""

from .._status import Status
from . import _layout as L
from ._bearing import bearing_state, solve5, vec5
from ._taichi import ti
from ._waviness import waviness_clock

_MAX_NEWTON = 100
_NEWTON, _FINITE_DIFFERENCE, _FINAL = 0, 1, 2
#: Relative finite-difference step of the paper's stiffness (of the largest translation).
FD_RELATIVE_STEP = 1e-4


@ti.func
def _unit(k):
    e = vec5(0.0)
    for i in ti.static(range(5)):
        if i == k:
            e[i] = 1.0
    return e


# Why these kernels keep flat arguments (12 and 14) where the integrator packs its 25 into argument
# packs (kernels/_integrator.py, the comment at ModelPack, with the Taichi 1.7.4 facts): a pack is
# built in Python at every call, ~0.5 ms per pack measured here against a ~0.5 ms launch, and evaluate
# is called once per residual of the steady-state Newton solve (steady/_torus.py) and solve once per
# load case, often on a few configurations, where that cost would show. The generated code is the same
# either way, so the packs would buy only a shorter signature.
@ti.data_oriented
class LoadDistributionKernels:
    """Kernels of the batched load distribution; one instance per process (see ``kernels()``)."""

    @ti.kernel
    def solve(
        self,
        prm: ti.types.ndarray(ndim=2),
        harm: ti.types.ndarray(ndim=4),
        ball_phase: ti.types.ndarray(ndim=2),
        balls: ti.types.ndarray(ndim=3),
        ball_out: ti.types.ndarray(ndim=3),
        displacement: ti.types.ndarray(ndim=2),
        warm: ti.i32,
        force: ti.types.ndarray(ndim=2),
        stiffness: ti.types.ndarray(ndim=3),
        stiffness_fd: ti.types.ndarray(ndim=2),
        status: ti.types.ndarray(ndim=1),
        iterations: ti.types.ndarray(ndim=1),
        unloaded: ti.types.ndarray(ndim=1),
        residual: ti.types.ndarray(ndim=2),
    ):
        """Solve every configuration (row of ``prm``) from the start ``displacement[c, :]`` and write
        the solution back into it. ``residual[c] = (scaled race residual, largest ball |R| / F_s)``."""
        for c in range(prm.shape[0]):
            fs = prm[c, L.FORCE_SCALE]
            r_o = prm[c, L.R_OUTER]
            tol = prm[c, L.TOLERANCE]
            load = vec5(0.0)
            u = vec5(0.0)
            for i in ti.static(range(5)):
                load[i] = prm[c, L.LOAD + i]
                u[i] = displacement[c, i]
            scale = vec5(fs, fs, fs, fs * r_o, fs * r_o)
            trial = u
            step = vec5(0.0)
            lam = 1.0
            merit = 1e300
            mode = _NEWTON
            code = Status.MAX_ITERATIONS
            fd_index = 0
            fd_step = vec5(0.0)
            force_plus = vec5(0.0)
            warm_c = warm
            last_merit = 1e300
            clock = waviness_clock(prm, harm, c, prm[c, L.TIME])
            for it in range(_MAX_NEWTON + 11):
                state = bearing_state(prm, harm, ball_phase, balls, ball_out, c, 0, trial, clock, warm_c, True, False)
                warm_c = 1
                if mode == _NEWTON:
                    r = load + state.force
                    scaled = r / scale
                    # merit of the whole 2 N_b + 5 system: race residual and the worst ball's
                    m = ti.sqrt(scaled.norm_sqr() + (state.ball_residual / fs) ** 2)
                    if not (m < 1e300):  # NaN or overflow: reject like a worse trial
                        m = 1e300
                    if m < merit or lam < 1e-6:
                        u = trial
                        merit = m
                        last_merit = ti.abs(scaled).max()
                        iterations[c] = it + 1
                        unloaded[c] = state.unloaded
                        residual[c, 1] = state.ball_residual / fs
                        if last_merit <= tol and state.balls_converged == 1:
                            code = Status.CONVERGED
                            for i in ti.static(range(5)):
                                force[c, i] = state.force[i]
                                for k in ti.static(range(5)):
                                    stiffness[c, i, k] = state.stiffness[i, k]
                            span = ti.max(ti.max(ti.abs(u[0]), ti.abs(u[1])), ti.abs(u[2]))
                            h = FD_RELATIVE_STEP * ti.max(span, 1e-9)
                            fd_step = vec5(h, h, h, h / r_o, h / r_o)
                            mode = _FINITE_DIFFERENCE
                            fd_index = 0
                            trial = u + fd_step[0] * _unit(0)
                        else:
                            step, ok = solve5(state.stiffness, r)
                            if ok == 0:
                                code = Status.SINGULAR
                                break
                            # Keep a step within an order of magnitude of the current deflection,
                            # so a nearly singular start cannot throw the races apart.
                            span = ti.max(ti.max(ti.abs(u[0]), ti.abs(u[1])), ti.abs(u[2]))
                            cap = 10.0 * span + 1e-7
                            big = ti.max(ti.max(ti.abs(step[0]), ti.abs(step[1])), ti.abs(step[2]))
                            big = ti.max(big, ti.max(ti.abs(step[3]), ti.abs(step[4])) * r_o)
                            if big > cap:
                                step *= cap / big
                            lam = 1.0
                            trial = u + step
                    else:
                        lam *= 0.5
                        trial = u + lam * step
                elif mode == _FINITE_DIFFERENCE:
                    k = fd_index // 2
                    e = _unit(k)
                    if fd_index % 2 == 0:
                        force_plus = state.force
                        trial = u - fd_step.dot(e) * e
                    else:
                        stiffness_fd[c, k] = -(force_plus - state.force).dot(e) / (2.0 * fd_step.dot(e))
                        if k + 1 < 5:
                            e = _unit(k + 1)
                            trial = u + fd_step.dot(e) * e
                        else:
                            mode = _FINAL
                            trial = u
                    fd_index += 1
                else:  # the converged state once more, so the ball outputs describe u itself
                    if state.balls_converged == 0:
                        code = Status.BALL_FAILED
                    unloaded[c] = state.unloaded
                    residual[c, 1] = state.ball_residual / fs
                    break
            if code == Status.MAX_ITERATIONS:
                if not (merit < 1e300):
                    code = Status.NON_FINITE
            for i in ti.static(range(5)):
                displacement[c, i] = u[i]
                if not (ti.abs(u[i]) < 1e300):
                    code = Status.NON_FINITE
            residual[c, 0] = last_merit
            status[c] = code

    @ti.kernel
    def evaluate(
        self,
        prm: ti.types.ndarray(ndim=2),
        harm: ti.types.ndarray(ndim=4),
        ball_phase: ti.types.ndarray(ndim=2),
        balls: ti.types.ndarray(ndim=3),
        ball_out: ti.types.ndarray(ndim=3),
        displacement: ti.types.ndarray(ndim=2),
        warm: ti.i32,
        force: ti.types.ndarray(ndim=2),
        stiffness: ti.types.ndarray(ndim=3),
        status: ti.types.ndarray(ndim=1),
        unloaded: ti.types.ndarray(ndim=1),
        residual: ti.types.ndarray(ndim=1),
    ):
        """Restoring force f(u) and stiffness K_b(u) at the given race displacements (balls in
        equilibrium, race not): the bearing as the time integrator sees it."""
        for c in range(prm.shape[0]):
            u = vec5(0.0)
            for i in ti.static(range(5)):
                u[i] = displacement[c, i]
            state = bearing_state(
                prm,
                harm,
                ball_phase,
                balls,
                ball_out,
                c,
                0,
                u,
                waviness_clock(prm, harm, c, prm[c, L.TIME]),
                warm,
                True,
                False,
            )
            for i in ti.static(range(5)):
                force[c, i] = state.force[i]
                for k in ti.static(range(5)):
                    stiffness[c, i, k] = state.stiffness[i, k]
            status[c] = Status.CONVERGED
            if state.balls_converged == 0:
                status[c] = Status.BALL_FAILED
            unloaded[c] = state.unloaded
            residual[c] = state.ball_residual / prm[c, L.FORCE_SCALE]


_instance = None


def load_distribution_kernels() -> LoadDistributionKernels:
    """The process's kernel object (Taichi must be running: see mwa_kernels._runtime)."""
    global _instance
    if _instance is None:
        _instance = LoadDistributionKernels()
    return _instance

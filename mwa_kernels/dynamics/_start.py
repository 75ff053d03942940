"""Start-up of a time integration (docs/model.md section 7): the quasi-static preload, the static
equilibrium under gravity (Newton on the 13 DOFs), and a start state that suppresses the start-up
transient (static equilibrium plus the steady linear imbalance response)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import InputError
from .._runtime import ensure_runtime
from .._status import Status
from ..bearing import RACE_RESIDUAL_TOLERANCE, bearing_force, rpm_to_rad_s
from ..system import SystemModel, common_layout

_STATIC_ITERATIONS = 30


def _bearing_pair(systems, plist, q, pre_deflection, speeds):
    """Bearing forces and stiffnesses of both bearings at states q (n, n_dof), balls in equilibrium,
    smooth races (the static state), one batched call; and per configuration whether both solves
    converged and how many balls (both bearings) lost a contact."""
    u_l, u_u = zip(*(s.bearing_displacements(qi, po) for s, qi, po in zip(systems, q, pre_deflection)))
    n = len(plist)
    ds = bearing_force(
        np.concatenate([np.array(u_l), np.array(u_u)]), plist + plist, speed_rpm=np.concatenate([speeds, speeds])
    )
    f, k = ds.restoring_force.values, ds.stiffness.values
    ok = (
        (ds.status.values[:n] == Status.CONVERGED)
        & (ds.status.values[n:] == Status.CONVERGED)
        & np.isfinite(f).all(axis=1).reshape(2, n).all(axis=0)
    )
    unloaded = ds.balls_unloaded.values[:n] + ds.balls_unloaded.values[n:]
    return f[:n], f[n:], k[:n], k[n:], ok, unloaded


#: Static equilibrium tolerance: |residual| below this fraction of (largest weight + preload), by the
#: runtime's precision: the race tolerance of the bearing solves (bearing/_batch.py), since the bearing
#: forces come from the kernels in that precision, converged to it. Measured on the paper's case: f64
#: reaches ~1e-14; f32 ~1e-7 at rest and ~7e-6 at 5000 rpm, where the f32 ball solves (converged to
#: 1e-5 of F_s) set the floor.
STATIC_TOLERANCE = dict(RACE_RESIDUAL_TOLERANCE)


@dataclass
class StaticEquilibrium:
    """The static equilibrium of a batch (see ``solve_static``): per configuration ``q`` (n, n_dof) [m, rad],
    the lower/upper bearing stiffness there (n, 5, 5) each, ``converged``, ``unloaded`` (balls, both
    bearings, with a lost contact at the equilibrium), ``residual`` (the last |residual| over the load
    scale) and, for one that failed, ``reason`` (why, in a few words; "" where converged)."""

    q: np.ndarray
    k_lower: np.ndarray
    k_upper: np.ndarray
    converged: np.ndarray
    unloaded: np.ndarray
    residual: np.ndarray
    reason: list[str]
    tolerance: float


def solve_static(
    systems: list[SystemModel], pre_deflection: np.ndarray, speeds_rpm: np.ndarray, tolerance: float | None = None
) -> StaticEquilibrium:
    """q with K1 q = F_b(q) + F_g (Eq. 32 at rest, smooth bearings), by Newton with the bearings'
    analytic stiffness, to |residual| < ``tolerance`` (default STATIC_TOLERANCE of the runtime's
    precision) x (largest weight + preload). A configuration that fails (a ball or bearing solve, a
    singular Jacobian, no convergence in _STATIC_ITERATIONS) is reported with its reason, q left at
    its last iterate; the others go on, each stopping where it converged (its result does not depend
    on the batch).

    Parameters
    ----------
    systems : list of SystemModel
        the configurations' models.
    pre_deflection : numpy.ndarray
        (n, 5) race displacement under the preload [m, rad] (``displacement`` of
        ``solve_load_distribution``).
    speeds_rpm : numpy.ndarray
        (n,) wheel speeds [rpm].
    tolerance : float or None
        the residual tolerance relative to the load scale, in (0, 0.01); None: STATIC_TOLERANCE of the
        runtime's precision.

    Returns
    -------
    StaticEquilibrium
        q (n, n_dof) [m, rad], the bearing stiffness there, converged, unloaded balls, the relative
        residual and the reason of each failure.

    Raises
    ------
    ValueError
        ``tolerance`` not in (0, 0.01).
    """
    if tolerance is None:
        tolerance = STATIC_TOLERANCE[ensure_runtime().precision]
    if not (isinstance(tolerance, (int, float)) and 0.0 < tolerance < 1e-2):
        raise InputError(f"tolerance = {tolerance!r} is out of range: must be in (0, 0.01)")
    plist = [s.params for s in systems]
    n = len(systems)
    q = np.zeros((n, common_layout(systems).n_dof))
    scale = np.array([np.abs(s.gravity_load()).max() + s.params.operation.preload for s in systems])
    done = np.zeros(n, bool)
    failed = np.zeros(n, bool)
    unloaded = np.zeros(n, np.int64)
    relative = np.full(n, np.nan)
    reason = [""] * n
    k_lower, k_upper = np.zeros((n, 5, 5)), np.zeros((n, 5, 5))
    for iteration in range(_STATIC_ITERATIONS):
        f_l, f_u, k_l, k_u, ok, lost = _bearing_pair(systems, plist, q, pre_deflection, speeds_rpm)
        for i in np.nonzero(~done & ~failed & ~ok)[0]:
            reason[i] = (
                f"the bearings' ball or race solve fails at Newton iteration {iteration} (the bearings "
                "cannot carry the weight at this preload)"
            )
        failed |= ~done & ~ok
        residual = np.array(
            [
                s.bearing_load(fl, fu) + s.gravity_load() - s.stiffness @ qi
                for s, fl, fu, qi in zip(systems, f_l, f_u, q)
            ]
        )
        relative = np.where(done | failed, relative, np.abs(residual).max(axis=1) / scale)
        # a configuration stops where it converged, so its result does not depend on the batch
        newly = ~done & ~failed & (relative <= tolerance)
        k_lower[newly], k_upper[newly] = k_l[newly], k_u[newly]
        unloaded[newly] = lost[newly]
        done |= newly
        active = ~done & ~failed
        if not active.any():
            break
        for i in np.nonzero(active)[0]:
            # a free structure (docs/model.md section 17) floats: its rigid motions, which nothing loads at
            # rest, are held at zero by the anchor (SystemModel.rigid_anchor; zero on any other)
            jac = systems[i].stiffness + systems[i].bearing_stiffness_blocks(k_l[i], k_u[i]) + systems[i].rigid_anchor()
            try:
                q[i] = q[i] + np.linalg.solve(jac, residual[i])
            except np.linalg.LinAlgError:
                failed[i] = True
                reason[i] = "the stiffness at the iterate is singular (the bearings hold the wheel in no direction)"
    for i in np.nonzero(~done & ~failed)[0]:
        reason[i] = (
            f"no convergence in {_STATIC_ITERATIONS} Newton iterations: the residual is {relative[i]:.2g} of "
            f"the load scale against the tolerance {tolerance:g}"
        )
    return StaticEquilibrium(q, k_lower, k_upper, done, unloaded, relative, reason, tolerance)


def static_equilibrium(
    systems: list[SystemModel], pre_deflection: np.ndarray, speeds_rpm: np.ndarray, tolerance: float | None = None
):
    """``solve_static`` as a tuple: q (n, n_dof) [m, rad], the lower/upper bearing stiffness there
    (n, 5, 5) each, ``converged`` (bool) and ``unloaded`` (balls, both bearings, with a lost contact
    at the equilibrium) per configuration.

    Parameters
    ----------
    systems : list of SystemModel
        one per configuration.
    pre_deflection : ndarray
        (n, 5) preload displacement u_o of each configuration [m, rad].
    speeds_rpm : ndarray
        (n,) wheel speeds [rpm] (the bearings' speed-dependent loads).
    tolerance : float, optional
        relative residual tolerance (see solve_static).

    Returns
    -------
    tuple
        (q (n, n_dof), lower bearing stiffness (n, 5, 5), upper bearing stiffness (n, 5, 5), converged
        (n,) bool, unloaded (n,) int).
    """
    s = solve_static(systems, pre_deflection, speeds_rpm, tolerance)
    return s.q, s.k_lower, s.k_upper, s.converged, s.unloaded


def steady_start(
    systems: list[SystemModel],
    q_static: np.ndarray,
    k_lower: np.ndarray,
    k_upper: np.ndarray,
    speeds_rpm: np.ndarray,
    valid: np.ndarray | None = None,
):
    """(q0, q0') (n, n_dof): the static equilibrium plus the steady response of the wheel linearised
    there to the imbalance at Omega, q = Re(X e^{i Omega t}), so that the barely damped flywheel
    modes start near their steady state instead of ringing for seconds. Configurations not ``valid``
    (failed before, default: none) keep the static state.

    Parameters
    ----------
    systems : list of SystemModel
        one per configuration.
    q_static : ndarray
        (n, n_dof) static equilibrium [m, rad].
    k_lower : ndarray
        (n, 5, 5) lower bearing stiffness there.
    k_upper : ndarray
        (n, 5, 5) upper bearing stiffness there.
    speeds_rpm : ndarray
        (n,) wheel speeds [rpm].
    valid : ndarray, optional
        (n,) bool: configurations that may take the steady state.

    Returns
    -------
    tuple of ndarray
        (q0, q0'), each (n, n_dof) [m, rad; m/s, rad/s].
    """
    q0, v0 = q_static.copy(), np.zeros_like(q_static)
    for i, (s, speed) in enumerate(zip(systems, speeds_rpm)):
        omega = rpm_to_rad_s(speed)
        if omega == 0.0 or (valid is not None and not valid[i]):
            continue
        k = s.stiffness + s.bearing_stiffness_blocks(k_lower[i], k_upper[i])
        dynamic = -(omega**2) * s.mass + 1j * omega * (s.damping + omega * s.gyroscopic) + k
        x = np.linalg.solve(dynamic, s.imbalance_amplitude(omega))
        q0[i] += x.real
        v0[i] = (1j * omega * x).real
    return q0, v0

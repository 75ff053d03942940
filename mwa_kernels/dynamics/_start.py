"""Start-up of a time integration (MODEL.md section 7): the quasi-static preload, the static
equilibrium under gravity (Newton on the 13 DOFs), and a start state that suppresses the start-up
transient (static equilibrium plus the steady linear imbalance response)."""

from __future__ import annotations

import numpy as np

from ..bearing import bearing_force, rpm_to_rad_s
from ..system import SystemModel

_STATIC_ITERATIONS = 30


def _bearing_pair(systems, plist, q, pre_deflection, speeds):
    """Bearing forces and stiffnesses of both bearings at states q (n, 13), balls in equilibrium,
    smooth races (the static state), one batched call; and per configuration whether both solves
    converged and how many balls (both bearings) lost a contact."""
    u_l, u_u = zip(*(s.bearing_displacements(qi, po) for s, qi, po in zip(systems, q, pre_deflection)))
    n = len(plist)
    ds = bearing_force(np.concatenate([np.array(u_l), np.array(u_u)]), plist + plist,
                       speed_rpm=np.concatenate([speeds, speeds]))
    f, k = ds.restoring_force.values, ds.stiffness.values
    ok = (ds.status.values[:n] == 0) & (ds.status.values[n:] == 0) & np.isfinite(f).all(axis=1).reshape(2, n).all(axis=0)
    unloaded = ds.balls_unloaded.values[:n] + ds.balls_unloaded.values[n:]
    return f[:n], f[n:], k[:n], k[n:], ok, unloaded


def static_equilibrium(systems: list[SystemModel], pre_deflection: np.ndarray, speeds_rpm: np.ndarray,
                       tolerance: float = 1e-10):
    """q (n, 13) [m, rad] with K1 q = F_b(q) + F_g (Eq. 32 at rest, smooth bearings), by Newton with
    the bearings' analytic stiffness; the lower/upper bearing stiffness there (n, 5, 5) each; and per
    configuration ``converged`` (bool) and ``unloaded`` (balls, both bearings, with a lost contact at
    the equilibrium). A configuration that fails (a ball or bearing solve, a singular Jacobian, no
    convergence in _STATIC_ITERATIONS) is reported, with q left at its last iterate; the others go on.
    Converges to |residual| < tolerance * (largest weight + preload)."""
    plist = [s.params for s in systems]
    n = len(systems)
    q = np.zeros((n, 13))
    scale = np.array([np.abs(s.gravity_load()).max() + s.params.operation.preload for s in systems])
    done = np.zeros(n, bool)
    failed = np.zeros(n, bool)
    unloaded = np.zeros(n, np.int64)
    k_lower, k_upper = np.zeros((n, 5, 5)), np.zeros((n, 5, 5))
    for _ in range(_STATIC_ITERATIONS):
        f_l, f_u, k_l, k_u, ok, lost = _bearing_pair(systems, plist, q, pre_deflection, speeds_rpm)
        failed |= ~done & ~ok
        residual = np.array([s.bearing_load(fl, fu) + s.gravity_load() - s.stiffness @ qi
                             for s, fl, fu, qi in zip(systems, f_l, f_u, q)])
        # a configuration stops where it converged, so its result does not depend on the batch
        newly = ~done & ~failed & (np.abs(residual).max(axis=1) <= tolerance * scale)
        k_lower[newly], k_upper[newly] = k_l[newly], k_u[newly]
        unloaded[newly] = lost[newly]
        done |= newly
        active = ~done & ~failed
        if not active.any():
            break
        for i in np.nonzero(active)[0]:
            jac = systems[i].stiffness + systems[i].bearing_stiffness_blocks(k_l[i], k_u[i])
            try:
                q[i] = q[i] + np.linalg.solve(jac, residual[i])
            except np.linalg.LinAlgError:
                failed[i] = True
    return q, k_lower, k_upper, done, unloaded


def steady_start(systems: list[SystemModel], q_static: np.ndarray, k_lower: np.ndarray, k_upper: np.ndarray,
                 speeds_rpm: np.ndarray, valid: np.ndarray | None = None):
    """(q0, q0') (n, 13): the static equilibrium plus the steady response of the wheel linearised
    there to the imbalance at Omega, q = Re(X e^{i Omega t}), so that the barely damped flywheel
    modes start near their steady state instead of ringing for seconds. Configurations not ``valid``
    (failed before, default: none) keep the static state."""
    q0, v0 = q_static.copy(), np.zeros_like(q_static)
    for i, (s, speed) in enumerate(zip(systems, speeds_rpm)):
        omega = rpm_to_rad_s(speed)
        if omega == 0.0 or (valid is not None and not valid[i]):
            continue
        k = s.stiffness + s.bearing_stiffness_blocks(k_lower[i], k_upper[i])
        dynamic = -omega**2 * s.mass + 1j * omega * (s.damping + omega * s.gyroscopic) + k
        x = np.linalg.solve(dynamic, s.imbalance_amplitude(omega))
        q0[i] += x.real
        v0[i] = (1j * omega * x).real
    return q0, v0

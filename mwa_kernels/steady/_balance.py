"""Steady quasi-periodic response of the wheel by harmonic balance on the torus (theta_c, theta_o).

The unknowns are the torus harmonics q = sum Q_ab e^{i (a theta_c + b theta_o)}, |a|, |b| <= H
(_lattice.py), real q: Q_{-a,-b} = conj(Q_ab); d/dt = i w_ab with w_ab = a omega_c + b omega_o
(omega_o = Omega - omega_c). Per harmonic the equations of motion (paper Eq. 32) read
R_ab = [-w^2 M + i w (C1 + Omega G) + K1] Q_ab - F_ab = 0, with F = F_b + F_e + F_g: the bearing load
F_b (Eqs. 28-31: T_L^T f(u_L) + T_U^T f(u_U) on the flywheel, the opposite on the spindle) sampled on
the N x N torus grid (_torus.py, one kernel evaluation per grid point and bearing) and 2-D FFT'd, the
imbalance F_e (Eqs. 2-3, 36) at (1, 1) and (-1, -1), the weight F_g at (0, 0).

Newton with the mean stiffness: the Jacobian is block diagonal per harmonic, J_ab = D_ab + K_B with
K_B = bearing_stiffness_blocks(mean K_L, mean K_U) (Eqs. 43-45, the means over the grid of each
bearing's 5x5 stiffness), and dQ_ab = -J_ab^{-1} R_ab. The start is the static equilibrium under
gravity plus the linear imbalance response (dynamics.static_equilibrium, steady_start); the first
step adds the linear response to the blocked waviness force. A configuration stops iterating when
max |dQ| <= tolerance * max |Q_ab|, both over the kept harmonics and DOFs except the static (0, 0)
one (the mean deflection is 100-1000 times the vibration and would hide its error), or when
max |dQ| <= ABSOLUTE_FLOOR (a nearly smooth wheel, whose vibration is at the round-off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import InputError
from .._params import Parameters
from .._runtime import ensure_runtime
from ..bearing import rpm_to_rad_s, solve_load_distribution
from ..dynamics import static_equilibrium
from ..kernels import _layout as L
from ..system import SystemModel
from ..system._model import FLYWHEEL, SPINDLE
from ._krylov import newton_step
from ._lattice import choose_grid, choose_harmonics, harmonic_indices
from ._torus import TorusBearings

DEFAULT_TOLERANCE = 1e-6
DEFAULT_MAX_ITERATIONS = 30
#: Kernel rows (configurations x grid points) per batch: bounds the replicated tables' memory.
MAX_ROWS = 65536
#: max |dQ| [m, rad] below which a configuration counts as converged whatever its vibration: the ball
#: solves' round-off (1e-12 of the load scale over a bearing stiffness ~1e8 N/m is ~1e-18 m).
ABSOLUTE_FLOOR = 1e-15


@dataclass
class SteadyState:
    """Harmonic-balance result of a batch (two-sided torus harmonics, signal = sum X e^{i(a theta_c + b theta_o)}).

    ``a``, ``b`` (K,): the kept harmonics; ``frequency`` (n, K) w_ab / 2 pi [Hz] (signed);
    ``dofs`` (n, K, 13) Q_ab [m, rad]; ``bearing`` (n, K, 5) the harmonics of f_L + f_U on the
    flywheel [N, N m]; ``interface`` (n, K, 5) those of the interface loads [N, N m]; ``floor`` (n, 10)
    the convergence floor per channel (bearing then interface: the largest change of any harmonic in
    the last iteration, plus 1e-12 of the largest harmonic); ``status`` (n,) layout codes;
    ``iterations`` (n,); ``change`` (n,) the last max |dQ| / max |Q|; ``harmonics`` H, ``grid`` N.
    """

    a: np.ndarray
    b: np.ndarray
    frequency: np.ndarray
    dofs: np.ndarray
    bearing: np.ndarray
    interface: np.ndarray
    floor: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    change: np.ndarray
    balls_lost_contact: np.ndarray
    harmonics: int
    grid: int

    def index(self, a: int, b: int) -> int:
        """Position of harmonic (a, b) in the K axis (ValueError when it is not kept)."""
        h = self.harmonics
        if abs(a) > h or abs(b) > h:
            raise InputError(f"harmonic ({a}, {b}) is not kept: |a|, |b| must be <= harmonics = {h}")
        return (a + h) * (2 * h + 1) + (b + h)


def _check(name, value, low, kind=int):
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(value)
        or value < low
        or (kind is int and float(value) != int(value))
    ):
        raise InputError(
            f"{name} = {value!r} is out of range: must be {'an integer' if kind is int else 'a number'} >= {low}"
        )
    return kind(value)


def harmonic_balance(
    params: Parameters | list[Parameters],
    *,
    speed_rpm=None,
    harmonics: int | None = None,
    grid: int | None = None,
    lattice: np.ndarray | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    jacobian: str = "krylov",
) -> SteadyState:
    """Steady quasi-periodic response of each configuration (module docstring).

    Parameters
    ----------
    params : Parameters or list of Parameters
        The configurations (formulation, waviness phase convention and waviness as configured).
    speed_rpm : float or array (n,), optional
        Wheel speeds [rpm]; default each configuration's operation.speed_rpm.
    harmonics : int, optional
        H, the largest |a|, |b| kept; default ``choose_harmonics`` of the configurations and ``lattice``.
    grid : int, optional
        N, torus grid points per angle (> 2H); default ``choose_grid(H)`` = 4H + 1 rounded up to even.
    lattice : array (m, 2 or 3), optional
        Lattice points (p, q[, s]) of the lines asked for (they set the default H).
    tolerance : float
        Stop when max |dQ| <= tolerance * max |Q| over the vibration harmonics (module docstring).
    max_iterations : int
        Newton iterations at most; a configuration not converged by then gets STATUS_HB_NOT_CONVERGED.
    jacobian : {"krylov", "mean"}
        ``krylov`` (default): the exact Newton step by preconditioned GMRES (_krylov.py); ``mean``: the
        mean-stiffness step alone (cheaper per iteration, slower or no convergence where the waviness
        modulates the stiffness strongly or near a lightly damped mode).

    Returns
    -------
    SteadyState
        Harmonics of the DOFs and the channels, the status per configuration (0 converged;
        STATUS_HB_UNSUPPORTED for ball waviness, which needs a third torus angle).
    """
    plist = [params] if isinstance(params, Parameters) else list(params)
    if jacobian not in ("krylov", "mean"):
        raise InputError(f"jacobian = {jacobian!r} is not valid: must be 'krylov' or 'mean'")
    if not plist:
        raise InputError("params is empty: must be one or more Parameters")
    speeds = np.broadcast_to(
        np.asarray([p.operation.speed_rpm for p in plist] if speed_rpm is None else speed_rpm, float), (len(plist),)
    ).copy()
    plist = [p.with_values("operation", speed_rpm=float(s)) for p, s in zip(plist, speeds)]
    _check("tolerance", tolerance, 0.0, float)
    max_iterations = _check("max_iterations", max_iterations, 1)
    h = _check("harmonics", harmonics, 1) or choose_harmonics(plist, lattice)
    n_grid = _check("grid", grid, 2 * h + 1) or choose_grid(h)
    a, b = harmonic_indices(h, n_grid)
    per_batch = max(1, MAX_ROWS // (n_grid * n_grid))
    parts = [
        _solve(
            plist[k : k + per_batch], speeds[k : k + per_batch], a, b, h, n_grid, tolerance, max_iterations, jacobian
        )
        for k in range(0, len(plist), per_batch)
    ]
    joined = {
        f: np.concatenate([getattr(p, f) for p in parts])
        for f in (
            "frequency",
            "dofs",
            "bearing",
            "interface",
            "floor",
            "status",
            "iterations",
            "change",
            "balls_lost_contact",
        )
    }
    return SteadyState(a=a, b=b, harmonics=h, grid=n_grid, **joined)


def _solve(plist, speeds, a, b, h, n_grid, tolerance, max_iterations, jacobian) -> SteadyState:
    runtime = ensure_runtime()
    n, k_count = len(plist), a.size
    systems = [SystemModel.from_parameters(p) for p in plist]
    status = np.zeros(n, np.int32)
    status[[bool(p.waviness.ball) for p in plist]] = L.STATUS_HB_UNSUPPORTED
    pre = solve_load_distribution(plist, speed_rpm=speeds)
    status[(status == 0) & (pre.status.values != 0)] = pre.status.values[(status == 0) & (pre.status.values != 0)]
    u_o = pre.displacement.values
    q_static, k_l, k_u, static_ok, _ = static_equilibrium(systems, u_o, speeds)
    status[(status == 0) & ~static_ok] = L.STATUS_STATIC_FAILED
    from ..bearing import ball_kinematics

    kin = [ball_kinematics(p.bearing, p.material, s) for p, s in zip(plist, speeds)]
    omega_c = np.array([k.cage_speed for k in kin])
    omega = np.array([rpm_to_rad_s(s) for s in speeds])
    w = a[None, :] * omega_c[:, None] + b[None, :] * (omega - omega_c)[:, None]  # (n, K) [rad/s]
    mass = np.array([s.mass for s in systems])
    damping = np.array([s.damping + om * s.gyroscopic for s, om in zip(systems, omega)])
    k1 = np.array([s.stiffness for s in systems])
    dynamic = (
        -(w[..., None, None] ** 2) * mass[:, None] + 1j * w[..., None, None] * damping[:, None] + k1[:, None]
    )  # D_ab (n, K, 13, 13)
    external = np.zeros((n, k_count, 13), complex)
    zero, one, minus = (int(np.flatnonzero((a == x) & (b == x))[0]) for x in (0, 1, -1))
    external[:, zero] = [s.gravity_load() for s in systems]
    for i, (s, om) in enumerate(zip(systems, omega)):
        fe = s.imbalance_amplitude(om)  # F_e = Re(F e^{i Omega t}) = F/2 e^{i..} + conj(F)/2 e^{-i..}
        external[i, one] += fe / 2
        external[i, minus] += np.conj(fe) / 2
    # start: static equilibrium plus the linear imbalance response (dynamics.steady_start)
    q = np.zeros((n, k_count, 13), complex)
    q[:, zero] = q_static
    for i, s in enumerate(systems):
        jac = dynamic[i, one] + s.bearing_stiffness_blocks(k_l[i], k_u[i])
        if status[i] == 0:
            x = np.linalg.solve(jac, 2 * external[i, one])
            q[i, one], q[i, minus] = x / 2, np.conj(x) / 2
    t_l, t_u = np.array([s.lower for s in systems]), np.array([s.upper for s in systems])
    torus = TorusBearings(plist, speeds, n_grid, runtime.dtype, runtime.precision)
    bins = (a % n_grid) * n_grid + (b % n_grid)
    vib = np.ones(k_count, bool)
    vib[zero] = False
    active = status == 0
    iterations = np.zeros(n, np.int32)
    change = np.full(n, np.nan)
    lost = np.zeros(n, np.int64)
    bearing_h = np.zeros((n, k_count, 5), complex)
    last_dq = np.zeros((n, k_count, 13), complex)
    last_df = np.zeros((n, k_count, 5), complex)
    for it in range(max_iterations):
        if not active.any():
            break
        spectrum = np.zeros((n, n_grid * n_grid, 13), complex)
        spectrum[:, bins] = q
        q_grid = np.fft.ifft2(spectrum.reshape(n, n_grid, n_grid, 13), axes=(1, 2)).real * n_grid**2
        rel = q_grid.reshape(n, -1, 13)[..., FLYWHEEL] - q_grid.reshape(n, -1, 13)[..., SPINDLE]
        u_lower = np.einsum("cij,cpj->cpi", t_l, rel) + u_o[:, None]  # Eqs. 25-26
        u_upper = np.einsum("cij,cpj->cpi", t_u, rel) + u_o[:, None]
        (f_l, f_u), (kl, ku), bad, lost_now = torus.evaluate(u_lower, u_upper)
        lost = np.maximum(lost, lost_now)
        fb = np.einsum("cpi,cij->cpj", f_l, t_l) + np.einsum("cpi,cij->cpj", f_u, t_u)  # Eqs. 28-29
        fb_hat = np.fft.fft2(fb.reshape(n, n_grid, n_grid, 5), axes=(1, 2)).reshape(n, -1, 5)[:, bins] / n_grid**2
        force = external.copy()
        force[..., FLYWHEEL] += fb_hat
        force[..., SPINDLE] -= fb_hat
        residual = np.einsum("ckij,ckj->cki", dynamic, q) - force
        k_b = np.array([s.bearing_stiffness_blocks(x, y) for s, x, y in zip(systems, kl.mean(axis=1), ku.mean(axis=1))])
        mean_jacobian = dynamic + k_b[:, None]
        dq = -np.linalg.solve(mean_jacobian, residual[..., None])[..., 0]
        if jacobian == "krylov":  # the exact Newton step, from the mean-stiffness one (_krylov.py)
            for i in np.flatnonzero(active & np.isfinite(dq).all(axis=(1, 2))):
                dq[i], _ = newton_step(
                    dynamic[i], mean_jacobian[i], kl[i], ku[i], t_l[i], t_u[i], residual[i], bins, n_grid, dq[i]
                )
        finite = np.isfinite(dq).all(axis=(1, 2)) & np.isfinite(fb_hat).all(axis=(1, 2))
        status[active & (bad != 0)] = bad[active & (bad != 0)]
        status[active & ~finite] = L.STATUS_HB_NOT_CONVERGED
        step = active & (status == 0)
        q[step] += dq[step]
        last_dq[step] = dq[step]
        # the bearing load at the updated Q, to first order: f_L + f_U - K_fw (dq_fw - dq_s) (Eqs. 43-45)
        k_fw = k_b[:, FLYWHEEL, FLYWHEEL]
        d_force = -np.einsum("cij,ckj->cki", k_fw, dq[..., FLYWHEEL] - dq[..., SPINDLE])
        bearing_h[step] = fb_hat[step] + d_force[step]
        last_df[step] = d_force[step]
        size = np.abs(q[:, vib]).max(axis=(1, 2))
        change[step] = (np.abs(dq[:, vib]).max(axis=(1, 2)) / np.where(size > 0, size, 1.0))[step]
        iterations[step] = it + 1
        # converged: relative to the vibration, or at the round-off of the ball solves (ABSOLUTE_FLOOR)
        small = np.abs(dq[:, vib]).max(axis=(1, 2)) <= ABSOLUTE_FLOOR
        active = step & ~((change <= tolerance) | small)
    status[active] = L.STATUS_HB_NOT_CONVERGED
    all_balls = 2 * np.array([p.bearing.n_balls for p in plist])
    status[(status == 0) & (lost >= all_balls)] = L.STATUS_CONTACT_LOST
    a_k = np.array([s.interface_matrices()[0] for s in systems])
    a_c = np.array([s.interface_matrices()[1] for s in systems])
    interface = np.einsum("cij,ckj->cki", a_k, q) + 1j * w[..., None] * np.einsum("cij,ckj->cki", a_c, q)
    # convergence floor per channel: the largest change of any harmonic in the last iteration
    d_interface = np.einsum("cij,ckj->cki", a_k, last_dq) + 1j * w[..., None] * np.einsum("cij,ckj->cki", a_c, last_dq)
    floor = np.concatenate([np.abs(last_df).max(axis=1), np.abs(d_interface).max(axis=1)], axis=1)
    floor += 1e-12 * np.abs(np.concatenate([bearing_h[:, vib], interface[:, vib]], axis=2)).max(axis=1)
    bad = status != 0
    for arr in (q, bearing_h, interface):
        arr[bad] = np.nan
    floor[bad] = np.nan
    return SteadyState(
        a=a,
        b=b,
        frequency=w / (2 * math.pi),
        dofs=q,
        bearing=bearing_h,
        interface=interface,
        floor=floor,
        status=status,
        iterations=iterations,
        change=change,
        balls_lost_contact=lost,
        harmonics=h,
        grid=n_grid,
    )

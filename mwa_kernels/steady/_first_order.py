"""First-order line gains of the waviness: the linearised wheel driven by the blocked waviness force.

About the static equilibrium under gravity q_s (dynamics.static_equilibrium), one harmonic
A cos(n x + psi) (docs/model.md section 3, paper Eqs. 6-11; x the surface's angle in the configuration's
phase convention) perturbs the bearing force, at first order in A, by the blocked force F_blk: the
force with the races held at q_s and the waviness running, minus the smooth force. A race harmonic's
lives on the torus (theta_c, theta_o), a ball harmonic's (the shared ``ball`` surface, every ball alike)
on (theta_c, theta_s): with the races held, nothing in it turns with the outer race (_torus.py). It is
found there by a central difference in A, sampled on an N x N (N x N_s) grid by the kernels and FFT'd.
The wheel linearised at q_s answers each torus harmonic with
Q_abs = (D_abs + K_B)^{-1} [F_blk,abs; -F_blk,abs; 0] (paper Eq. 32 with Eqs. 43-45, K_B the static
bearing stiffness, D_abs as in _balance.py); the channels are f_L + f_U = F_blk - K_fw (Q_fw - Q_s) and
the interface loads (A_K + i w A_C) Q.

A line (positive frequency) then carries G A e^{i s psi}: G the complex gain per unit amplitude
[N/m, N m/m], s = +1 or -1 the line's phase sign (whether the line comes from e^{+i psi} or e^{-i psi}
of the harmonic). Both are measured: G from psi = 0, s from psi = pi / 2 (G e^{i s pi/2} = i s G).
"""

from __future__ import annotations

import math

import numpy as np

from .._params import Harmonic, Parameters, Waviness
from .._runtime import ensure_runtime
from ..bearing import ball_kinematics, rpm_to_rad_s, solve_load_distribution
from ..dynamics import static_equilibrium
from ..system import FLYWHEEL, SPINDLE, SystemModel
from ._torus import TorusBearings

RACE_SURFACES = tuple(s for s in Waviness.SURFACES if s != "ball")
#: The surfaces with gains: the races and the shared ball surface (every ball the same harmonic).
GAIN_SURFACES = (*RACE_SURFACES, "ball")
#: Amplitude of the central difference [m]: the blocked force's cubic term is (A / delta)^2 ~ 1e-6 of
#: its linear one at a contact deflection delta ~ 1 um, the kernels' round-off ~1e-12 of the preload.
DIFFERENCE_AMPLITUDE = 1e-9
#: Kernel rows (harmonic evaluations x grid points) per batch.
MAX_ROWS = 65536


def gain_grid(orders) -> int:
    """Torus grid N for waviness orders up to max(orders): a one-harmonic blocked force has its
    first-order lines at |a|, |b| <= n + 1 (spectra/_sources.py), which N >= 2 (n + 1) + 2 holds."""
    n = 2 * (int(max(orders)) + 1) + 2
    return n + (n % 2)


def _blocked(smooth, speed_rpm, cases, u_lower, u_upper, system, angles, shape, bins, runtime):
    """The blocked force's harmonics (cases, m, 5) at ``bins`` of the ``shape`` grid of torus points
    ``angles``, one evaluation per case (surface, order, phase, sign of the central difference)."""
    points = int(np.prod(shape))
    per_batch = max(1, MAX_ROWS // points)
    out = np.zeros((len(cases), bins[0].size, 5), complex)
    for first in range(0, len(cases), per_batch):
        part = cases[first : first + per_batch]
        plist = [
            smooth.replace(
                waviness=Waviness(**{s: (Harmonic(n, DIFFERENCE_AMPLITUDE, ph + (0 if sg > 0 else math.pi)),)})
            )
            for s, n, ph, sg in part
        ]
        torus = TorusBearings(
            plist, np.full(len(plist), speed_rpm), shape[0], runtime.dtype, runtime.precision, angles=angles
        )
        grid = (len(plist), points, 5)
        (f_l, f_u), _, status, _ = torus.evaluate(np.broadcast_to(u_lower, grid), np.broadcast_to(u_upper, grid))
        if status.any():
            raise RuntimeError(f"first_order_gains: a ball equilibrium failed at {speed_rpm} rpm")
        fb = f_l @ system.lower + f_u @ system.upper  # Eqs. 28-29
        spectrum = np.fft.fft2(fb.reshape(len(plist), *shape, 5), axes=(1, 2)) / points
        out[first : first + len(part)] = spectrum[:, bins[0], bins[1]]
    return out


def harmonic_responses(
    params: Parameters,
    speed_rpm: float,
    harmonics: list[tuple[str, int, float]],
    lattice: np.ndarray,
    grid: int,
    *,
    per_order_grids: bool = True,
):
    """Complex channel amplitudes (H, m, 10) of the positive-frequency lines at the ``lattice`` points
    (m, 2 or 3: (p, q[, s])) for each harmonic (surface, order, phase [rad]) of unit amplitude [per m], at
    first order about the static equilibrium of ``params`` (without its waviness) at ``speed_rpm``; and
    the line frequencies (m,) [Hz] (>= 0). A race harmonic reaches the lines without a spin order, a ball
    harmonic those with b = 0 (module docstring). ``grid`` N per race angle and cage angle, which must
    tell the lattice's points apart; where the balls are alike a race order n is sampled on its own
    smaller grid (gain_grid([n]), the lines beyond its reach set to 0), unless ``per_order_grids`` is
    False; the spin angle's grid holds the ball orders and the lattice's spin orders (``gain_grid``)."""
    runtime = ensure_runtime()
    smooth = params.replace(waviness=Waviness()).with_values("operation", speed_rpm=float(speed_rpm))
    system = SystemModel.from_parameters(smooth)
    pre = solve_load_distribution([smooth], speed_rpm=[speed_rpm])
    if pre.status.values[0] != 0:
        raise RuntimeError(
            f"first_order_gains: the preload solve failed at {speed_rpm} rpm: {pre.status_message.values[0]}"
        )
    u_o = pre.displacement.values
    q_s, k_l, k_u, ok, _ = static_equilibrium([system], u_o, np.array([speed_rpm]))
    if not ok[0]:
        raise RuntimeError(f"first_order_gains: the static equilibrium failed at {speed_rpm} rpm")
    u_lower, u_upper = system.bearing_displacements(q_s[0], u_o[0])
    kin = ball_kinematics(smooth.bearing, smooth.material, speed_rpm)
    omega = rpm_to_rad_s(speed_rpm)
    lattice = np.asarray(lattice, int)
    lattice = np.concatenate([lattice, np.zeros((lattice.shape[0], 3 - lattice.shape[1]), int)], axis=1)
    # w = a omega_c + b omega_o + s omega_s (docs/model.md section 14) [rad/s]
    w = lattice[:, 0] * kin.cage_speed + lattice[:, 1] * (omega - kin.cage_speed) + lattice[:, 2] * kin.spin_speed
    # the positive-frequency line of a lattice point with w < 0 is the harmonic at (-p, -q, -s)
    lattice = np.where((w < 0)[:, None], -lattice, lattice)
    w = np.abs(w)
    k_b = system.bearing_stiffness_blocks(k_l[0], k_u[0])
    dynamic = (
        -(w[:, None, None] ** 2) * system.mass
        + 1j * w[:, None, None] * (system.damping + omega * system.gyroscopic)
        + system.stiffness
        + k_b
    )
    a_k, a_c = system.interface_matrices()
    k_fw = k_b[FLYWHEEL, FLYWHEEL]
    cases = [(surface, order, phase, sign) for surface, order, phase in harmonics for sign in (1.0, -1.0)]
    blocked = np.zeros((len(cases), lattice.shape[0], 5), complex)
    race = [i for i, c in enumerate(cases) if c[0] != "ball"]
    ball = [i for i, c in enumerate(cases) if c[0] == "ball"]
    # With every ball alike the held races' load distribution is axisymmetric (gravity is axial) and a
    # race harmonic of order n reaches only |p|, |q| <= n + 1: each order is sampled on its own grid
    # (gain_grid([n]); on the paper's wheel the lines beyond are 1e-11 of the largest on the full grid),
    # ~3x fewer points for orders 1-24. Balls of different sizes break the symmetry: one grid for all.
    alike = per_order_grids and len(set(smooth.bearing.ball_diameter_deviations)) <= 1
    groups = {}
    for i in race:
        groups.setdefault(min(grid, gain_grid([cases[i][1]])) if alike else grid, []).append(i)
    for n_grid, members in groups.items():
        theta = 2 * math.pi * np.arange(n_grid) / n_grid
        tc, to = np.meshgrid(theta, theta, indexing="ij")
        part = _blocked(
            smooth,
            speed_rpm,
            [cases[i] for i in members],
            u_lower,
            u_upper,
            system,
            (tc.ravel(), to.ravel(), 0.0),
            (n_grid, n_grid),
            (lattice[:, 0] % n_grid, lattice[:, 1] % n_grid),
            runtime,
        )
        if n_grid < grid:  # the lattice points this grid cannot tell apart are beyond the order's reach
            reach = np.array([cases[i][1] + 1 for i in members])[:, None]
            part = np.where((np.abs(lattice[None, :, :2]).max(axis=2) <= reach)[..., None], part, 0.0)
        blocked[members] = np.where((lattice[:, 2] == 0)[None, :, None], part, 0.0)
    if ball:
        theta = 2 * math.pi * np.arange(grid) / grid
        n_spin = gain_grid(np.r_[[cases[i][1] for i in ball], np.abs(lattice[:, 2])])
        tc, ts = np.meshgrid(theta, 2 * math.pi * np.arange(n_spin) / n_spin, indexing="ij")
        bins = (lattice[:, 0] % grid, lattice[:, 2] % n_spin)
        part = _blocked(
            smooth,
            speed_rpm,
            [cases[i] for i in ball],
            u_lower,
            u_upper,
            system,
            (tc.ravel(), 0.0, ts.ravel()),
            (grid, n_spin),
            bins,
            runtime,
        )
        blocked[ball] = np.where((lattice[:, 1] == 0)[None, :, None], part, 0.0)
    # central difference: -A is the harmonic with psi + pi; the smooth force cancels
    blocked = (blocked[0::2] - blocked[1::2]) / (2 * DIFFERENCE_AMPLITUDE)
    force = np.zeros(blocked.shape[:2] + (13,), complex)
    force[..., FLYWHEEL], force[..., SPINDLE] = blocked, -blocked
    q = np.linalg.solve(dynamic[None], force[..., None])[..., 0]
    bearing = blocked - np.einsum("ij,hmj->hmi", k_fw, q[..., FLYWHEEL] - q[..., SPINDLE])
    interface = np.einsum("ij,hmj->hmi", a_k, q) + 1j * w[None, :, None] * np.einsum("ij,hmj->hmi", a_c, q)
    lines = 2 * np.concatenate([bearing, interface], axis=2)
    return lines, w / (2 * math.pi)

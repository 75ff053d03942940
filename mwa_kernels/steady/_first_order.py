"""First-order line gains of the race waviness: the linearised wheel driven by the blocked waviness force.

About the static equilibrium under gravity q_s (dynamics.static_equilibrium), one race harmonic
A cos(n x + psi) (docs/model.md section 3, paper Eqs. 6-11; x the surface's angle in the configuration's
phase convention) perturbs the bearing force, at first order in A, by the blocked force F_blk: the
force with the races held at q_s and the waviness running, minus the smooth force. It lives on the
torus (theta_c, theta_o) (_torus.py) and is found there by a central difference in A, sampled on an
N x N grid by the kernels and FFT'd. The wheel linearised at q_s answers each torus harmonic with
Q_ab = (D_ab + K_B)^{-1} [F_blk,ab; -F_blk,ab; 0] (paper Eq. 32 with Eqs. 43-45, K_B the static bearing
stiffness, D_ab as in _balance.py); the channels are f_L + f_U = F_blk - K_fw (Q_fw - Q_s) and the
interface loads (A_K + i w A_C) Q.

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
from ..system import SystemModel
from ..system._model import FLYWHEEL, SPINDLE
from ._torus import TorusBearings

RACE_SURFACES = tuple(s for s in Waviness.SURFACES if s != "ball")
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


def harmonic_responses(
    params: Parameters, speed_rpm: float, harmonics: list[tuple[str, int, float]], lattice: np.ndarray, grid: int
):
    """Complex channel amplitudes (H, m, 10) of the positive-frequency lines at the ``lattice`` points
    (m, 2) for each harmonic (surface, order, phase [rad]) of unit amplitude [per m], at first order
    about the static equilibrium of ``params`` (without its waviness) at ``speed_rpm``; and the signed
    line frequencies (m,) [Hz] (>= 0). (module docstring)."""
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
    w = lattice[:, 0] * kin.cage_speed + lattice[:, 1] * (omega - kin.cage_speed)  # [rad/s]
    # the positive-frequency line of a lattice point with w < 0 is the harmonic at (-p, -q)
    lattice = np.where((w < 0)[:, None], -lattice, lattice)
    w = np.abs(w)
    a, b = lattice[:, 0] % grid, lattice[:, 1] % grid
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
    per_batch = max(1, MAX_ROWS // (grid * grid))
    blocked = np.zeros((len(cases), lattice.shape[0], 5), complex)
    for first in range(0, len(cases), per_batch):
        part = cases[first : first + per_batch]
        plist = [
            smooth.replace(
                waviness=Waviness(**{s: (Harmonic(n, DIFFERENCE_AMPLITUDE, ph + (0 if sg > 0 else math.pi)),)})
            )
            for s, n, ph, sg in part
        ]
        torus = TorusBearings(plist, np.full(len(plist), speed_rpm), grid, runtime.dtype, runtime.precision)
        shape = (len(plist), grid * grid, 5)
        (f_l, f_u), _, status, _ = torus.evaluate(np.broadcast_to(u_lower, shape), np.broadcast_to(u_upper, shape))
        if status.any():
            raise RuntimeError(f"first_order_gains: a ball equilibrium failed at {speed_rpm} rpm")
        fb = f_l @ system.lower + f_u @ system.upper  # Eqs. 28-29
        spectrum = np.fft.fft2(fb.reshape(len(plist), grid, grid, 5), axes=(1, 2)) / grid**2
        blocked[first : first + len(part)] = spectrum[:, a, b]
    # central difference: -A is the harmonic with psi + pi; the smooth force cancels
    blocked = (blocked[0::2] - blocked[1::2]) / (2 * DIFFERENCE_AMPLITUDE)
    force = np.zeros(blocked.shape[:2] + (13,), complex)
    force[..., FLYWHEEL], force[..., SPINDLE] = blocked, -blocked
    q = np.linalg.solve(dynamic[None], force[..., None])[..., 0]
    bearing = blocked - np.einsum("ij,hmj->hmi", k_fw, q[..., FLYWHEEL] - q[..., SPINDLE])
    interface = np.einsum("ij,hmj->hmi", a_k, q) + 1j * w[None, :, None] * np.einsum("ij,hmj->hmi", a_c, q)
    lines = 2 * np.concatenate([bearing, interface], axis=2)
    return lines, w / (2 * math.pi)

"""System matrices and load vectors of the wheel (docs/model.md section 5, paper Eqs. 25-40).

One place for them: the linear analysis and the time integrator both build on ``SystemModel``.
Generalised coordinates q = [u_fw, v_fw, w_fw, theta_u_fw, theta_v_fw, u_s, v_s, w_s,
theta_u_s, theta_v_s, u_f, v_f, w_f] (m, rad), as the state layout defines them (system/_layout.py,
``WHEEL_LAYOUT``). A point at height z on a body moves by
(u + z theta_v, v - z theta_u).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._errors import InputError
from .._params import Parameters
from ._layout import WHEEL_LAYOUT, StateLayout
from ._structure import StructureModel, couple

# The sizes and index groups below come from the state layout (system/_layout.py), the one definition.
DOF_NAMES = WHEEL_LAYOUT.dof_names
DOF_UNITS = WHEEL_LAYOUT.dof_units
N_DOF = WHEEL_LAYOUT.n_dof
FLYWHEEL = WHEEL_LAYOUT.group("flywheel")
SPINDLE = WHEEL_LAYOUT.group("spindle")
BRACKET = WHEEL_LAYOUT.group("bracket")
#: The recorded channels of a time response, in the integrator's order, and their units.
CHANNELS = WHEEL_LAYOUT.channels
CHANNEL_UNITS = WHEEL_LAYOUT.channel_units


def bearing_transforms(lower_offset: float, upper_offset: float, formulation: str = "consistent"):
    """(T_L, T_U): outer-race displacement of the lower / upper bearing from the relative
    flywheel-spindle displacement, u_b = T (q_fw - q_s) + u_o (Eqs. 25-27).

    Rigid-body transforms by default; the upper bearing frame is turned half a turn about X (the
    face-to-face pair). ``formulation="paper"`` adds the paper's Eq. 27 entries T_L[3,1] = -1/l1,
    T_L[4,0] = 1/l1, T_U[3,1] = 1/l2, T_U[4,0] = 1/l2, which tilt a bearing under a pure translation.

    Parameters
    ----------
    lower_offset : float
        l1 [m], the lower bearing below the flywheel centre.
    upper_offset : float
        l2 [m], the upper bearing above it.
    formulation : str
        'consistent' (rigid-body transforms) or 'paper' (with Eq. 27's entries).

    Returns
    -------
    tuple of ndarray
        (T_L, T_U), each 5 x 5.

    Raises
    ------
    ValueError
        an unknown formulation.
    """
    l1, l2 = lower_offset, upper_offset
    lower = np.array([[1, 0, 0, 0, -l1], [0, 1, 0, l1, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]], float)
    upper = np.array([[1, 0, 0, 0, l2], [0, -1, 0, l2, 0], [0, 0, -1, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, -1]], float)
    if formulation == "paper":
        lower[3, 1], lower[4, 0] = -1.0 / l1, 1.0 / l1
        upper[3, 1], upper[4, 0] = 1.0 / l2, 1.0 / l2
    elif formulation != "consistent":
        raise InputError(f"formulation = {formulation!r} is invalid: must be 'consistent' or 'paper'")
    return lower, upper


def _structural_stiffness(w) -> np.ndarray:
    """K1 of Eqs. 34, 37-39 (docs/model.md section 5): spindle and bracket; the bearings couple the flywheel."""
    k = np.zeros((N_DOF, N_DOF))
    l1, l2 = w.lower_bearing_offset, w.upper_bearing_offset
    kx1, ky1, kx2, ky2 = w.spindle_stiffness_x1, w.spindle_stiffness_y1, w.spindle_stiffness_x2, w.spindle_stiffness_y2
    kz = w.spindle_axial_stiffness
    entries = {
        (5, 5): kx1 + kx2,
        (5, 9): kx2 * l2 - kx1 * l1,
        (5, 7): -w.spindle_coupling_xz,
        (5, 10): -kx1,
        (6, 6): ky1 + ky2,
        (6, 8): ky1 * l1 - ky2 * l2,
        (6, 7): -w.spindle_coupling_yz,
        (6, 11): -ky1,
        (7, 7): kz,
        (7, 12): -kz,
        (8, 8): ky1 * l1**2 + ky2 * l2**2,
        (8, 11): -ky1 * l1,
        (9, 9): kx1 * l1**2 + kx2 * l2**2,
        (9, 10): kx1 * l1,
        (10, 10): kx1 + w.bracket_stiffness_x,
        (11, 11): ky1 + w.bracket_stiffness_y,
        (12, 12): kz + w.bracket_stiffness_z,
    }
    for (i, j), value in entries.items():
        k[i, j] = k[j, i] = value
    return k


def interface_reference_z(wheel) -> float:
    """Height [m] of the interface-moment reference point (the interface point of a structure) above the
    flywheel centre: the mounting plane z = -l1 plus wheel.interface_reference_height.

    Parameters
    ----------
    wheel : Wheel
        the wheel section of the Parameters.

    Returns
    -------
    float
        z_ref [m].
    """
    return -wheel.lower_bearing_offset + wheel.interface_reference_height


def rigid_body_modes(lower_offset: float, reference_z: float) -> np.ndarray:
    """(13, 5) rigid-body motions of the whole assembly (flywheel, spindle, bracket together): unit
    translations along X, Y, Z and unit rotations about X and Y through the point (0, 0, reference_z)
    [m] on the axis (docs/model.md, Interface loads).

    Flywheel and spindle have their origins at z = 0, the bracket (translations only) sits where the
    spindle meets it, z = -l1 (``lower_offset``). A point at height z moves by (u + z theta_v,
    v - z theta_u): a rotation theta about X through z_ref moves it by v = -(z - z_ref) theta, one about
    Y by u = (z - z_ref) theta. Every spring and damper between two bodies (bearings, spindle to
    bracket) is unstrained by these motions; the ones to the base are not.

    Parameters
    ----------
    lower_offset : float
        l1 [m]: the bracket sits at z = -l1.
    reference_z : float
        height [m] of the rotations' reference point above the flywheel centre.

    Returns
    -------
    ndarray
        (13, 5): translations X, Y, Z and rotations about X, Y, one per column.
    """
    modes = np.zeros((N_DOF, 5))
    for body in (FLYWHEEL.start, SPINDLE.start):
        for axis in range(3):
            modes[body + axis, axis] = 1.0
        modes[body + 1, 3], modes[body + 3, 3] = reference_z, 1.0  # rotation about X
        modes[body + 0, 4], modes[body + 4, 4] = -reference_z, 1.0  # rotation about Y
    bracket = BRACKET.start
    for axis in range(3):
        modes[bracket + axis, axis] = 1.0
    modes[bracket + 1, 3] = lower_offset + reference_z  # bracket at z = -l1: v = -(-l1 - z_ref)
    modes[bracket + 0, 4] = -lower_offset - reference_z
    return modes


@dataclass(frozen=True)
class SystemModel:
    """Matrices of M q'' + (C1 + Omega G) q' + K1 q = F_b + F_e + F_g (Eq. 32), SI units.

    ``mass`` M, ``stiffness`` K1 [N/m, N/rad], ``damping`` C1 = varsigma K1 [N s/m],
    ``gyroscopic`` G (G[3,4] = I_p, G[4,3] = -I_p) [kg m^2]; ``lower``/``upper`` the bearing
    transforms T_L, T_U; ``gravity`` g [m/s^2] along -Z. ``layout`` the state layout: the wheel's 13
    coordinates, or with a mounting structure (params.structure, docs/model.md section 17) the wheel's
    then the structure's, the matrices coupled (system/_structure.py) and ``structure`` its model.
    """

    params: Parameters
    gravity: float
    formulation: str
    mass: np.ndarray = field(repr=False)
    stiffness: np.ndarray = field(repr=False)
    damping: np.ndarray = field(repr=False)
    gyroscopic: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    layout: StateLayout = WHEEL_LAYOUT
    structure: StructureModel | None = None

    @classmethod
    def from_parameters(
        cls, params: Parameters | None = None, *, gravity: float | None = None, formulation: str | None = None
    ) -> "SystemModel":
        """The model of ``params`` (default: ``Parameters()``, the paper's wheel); ``gravity`` [m/s^2]
        defaults to operation.gravity (9.81 ground test, 0 in orbit), ``formulation`` to model.formulation."""
        params = params or Parameters()
        w = params.wheel
        g = params.operation.gravity if gravity is None else float(gravity)
        if not (np.isfinite(g) and g >= 0):
            raise InputError(f"gravity = {g} m/s^2 is out of range: must be finite and >= 0")
        formulation = formulation or params.model.formulation
        mass = np.diag(
            [w.flywheel_mass] * 3
            + [w.flywheel_diametral_inertia] * 2
            + [w.spindle_mass] * 3
            + [w.spindle_inertia] * 2
            + [w.bracket_mass] * 3
        )
        k1 = _structural_stiffness(w)
        gyro = np.zeros((N_DOF, N_DOF))
        gyro[3, 4], gyro[4, 3] = w.flywheel_polar_inertia, -w.flywheel_polar_inertia  # Eq. 1
        lower, upper = bearing_transforms(w.lower_bearing_offset, w.upper_bearing_offset, formulation)
        damping = w.damping_coefficient * k1
        structure = StructureModel.from_structure(params.structure)
        if structure is None:
            return cls(params, g, formulation, mass, k1, damping, gyro, lower, upper)
        modes = rigid_body_modes(w.lower_bearing_offset, interface_reference_z(w))
        mass, damping, k1, gyro, _ = couple(mass, damping, k1, gyro, modes, structure)
        layout = structure.layout(WHEEL_LAYOUT)
        return cls(params, g, formulation, mass, k1, damping, gyro, lower, upper, layout, structure)

    @property
    def n_dof(self) -> int:
        """Length of q: 13, plus the structure's coordinates where there is one."""
        return self.layout.n_dof

    @property
    def is_free(self) -> bool:
        """True on a free structure (a rigid-body part): the stiffness is singular in the 5 rigid motions."""
        return self.structure is not None and self.structure.structure.is_free

    @property
    def frequency_response(self):
        """The structure's receptance table (``Structure.frf``) on a structure of kind "frf", else None:
        a structure known by its frequency response has no coordinates, it enters the frequency-domain
        analyses through ``base_correction`` and ``interface_operator``."""
        structure = self.params.structure
        return structure.frf if structure.kind == "frf" else None

    def _frf_terms(self, frequency_rad_s):
        """(B R, R^T B, R, T) at w (...): B = K1 + i w C1, T = (I + H R^T B R)^-1 H R^T B (5 x 13), the
        interface motion per unit wheel motion on a structure of receptance H (docs/model.md section 17)."""
        w = np.asarray(frequency_rad_s, float)
        h = self.frequency_response.receptance(w / (2 * np.pi))  # (..., 5, 5)
        b = self.stiffness + 1j * w[..., None, None] * self.damping  # (..., 13, 13)
        r = rigid_body_modes(self.params.wheel.lower_bearing_offset, self.interface_reference_z)
        br, rtb = b @ r, r.T @ b
        t = np.linalg.solve(np.eye(5) + h @ (r.T @ br), h @ rtb)
        return br, rtb, r, t

    def base_correction(self, frequency_rad_s) -> np.ndarray:
        """(..., n_dof, n_dof) complex: what the moving base adds to the dynamic stiffness at w (...) [rad/s]
        on a structure known by its receptance H (kind "frf"): the wheel's springs to the base pull it by
        B R u, u = T q (``_frf_terms``), so D_eff = D - B R T; zero on any other (a modal structure's
        coordinates are in the matrices). Every frequency-domain analysis adds it (docs/model.md section 17)."""
        w = np.asarray(frequency_rad_s, float)
        if self.frequency_response is None:
            return np.zeros(w.shape + (self.n_dof, self.n_dof), complex)
        br, _, _, t = self._frf_terms(w)
        return -(br @ t)

    def interface_operator(self, frequency_rad_s) -> np.ndarray:
        """(..., 5, n_dof) complex: the interface loads' harmonic at w (...) [rad/s] per unit harmonic of q,
        A_K + i w A_C (``interface_matrices``); on a structure known by its receptance R^T B (I - R T), the
        springs' strain relative to the moving base (``_frf_terms``)."""
        w = np.asarray(frequency_rad_s, float)
        if self.frequency_response is None:
            a_k, a_c = self.interface_matrices()
            return a_k + 1j * w[..., None, None] * a_c
        _, rtb, r, t = self._frf_terms(w)
        return rtb - rtb @ r @ t

    def check_time_domain(self, what: str) -> None:
        """Refuse ``what`` (an analysis that needs the structure's equations in time, or its modes) on a
        structure known only by its receptance, naming what to do instead."""
        if self.frequency_response is not None:
            raise InputError(
                f"{what} needs the structure's equations (structure.kind = 'frf' is a receptance table, for the "
                "frequency-domain analyses: the linear harmonic response, the first-order gains and lines): fit modes "
                "to it (kind = 'modal') for the time response, the Campbell diagram and the harmonic balance"
            )

    def rigid_motions(self) -> np.ndarray:
        """(n_dof, 5) the rigid-body motions of wheel and structure together (a unit interface motion
        x, y, z, rx, ry: the wheel by R, the structure's rigid part by the unit, its modes at rest); only
        a free structure has them as motions the springs do not resist."""
        modes = self._pad(rigid_body_modes(self.params.wheel.lower_bearing_offset, self.interface_reference_z))
        if self.is_free:
            modes[N_DOF : N_DOF + 5] = np.eye(5)  # the rigid-body coordinates come first (system/_structure.py)
        return modes

    def rigid_anchor(self) -> np.ndarray:
        """(n_dof, n_dof): zero, except on a free structure w_a^2 M V (V^T M V)^-1 V^T M, V the rigid
        motions (``rigid_motions``), w_a = 2 pi x 1 Hz: a stiffness in the rigid motions alone, which the
        static solves add so that the mean position is defined (at rest). Nothing loads the rigid
        motions there (no gravity on a free body, the bearing loads internal), so it changes nothing
        else: the equilibrium is the one with the rigid motions at zero."""
        if not self.is_free:
            return np.zeros((self.n_dof, self.n_dof))
        mv = self.mass @ self.rigid_motions()
        return (2 * np.pi) ** 2 * mv @ np.linalg.solve(self.rigid_motions().T @ mv, mv.T)

    def _pad(self, wheel_part: np.ndarray) -> np.ndarray:
        """(n_dof, ...) ``wheel_part`` (13, ...) with zeros on the structure's coordinates."""
        out = np.zeros((self.n_dof,) + wheel_part.shape[1:], wheel_part.dtype)
        out[:N_DOF] = wheel_part
        return out

    @property
    def interface_reference_z(self) -> float:
        """Height [m] of the interface-moment reference point relative to the flywheel centre:
        the mounting plane z = -l1 plus wheel.interface_reference_height."""
        return interface_reference_z(self.params.wheel)

    def interface_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_K, A_C), each (5, 13): the interface loads [Fx, Fy, Fz, Mx, My] [N, N m] that the wheel
        applies to the fixed base at state (q, q') are A_K q + A_C q' = R^T (K1 q + C1 q'), R the
        rigid-body modes (``rigid_body_modes``; docs/model.md, Interface loads). The bearing loads are
        internal (R^T F_b = 0), so this sums every spring and damper that K1 and C1 tie to the base:
        the bracket springs, the housing springs at z = +l2 and the spindle's coupling terms.
        Projecting Eq. 32 on R gives the momentum balance R^T M q'' + Omega R^T G q' =
        R^T (F_e + F_g) - (A_K q + A_C q').

        On a structure (docs/model.md section 17) the same sum with R zero on the structure's coordinates,
        (5, n_dof) each: R^T K (q, z) = R^T K1 (q - B z), the springs' strain relative to the moving
        interface point."""
        modes = self._pad(rigid_body_modes(self.params.wheel.lower_bearing_offset, self.interface_reference_z))
        return modes.T @ self.stiffness, modes.T @ self.damping

    def output_matrices(self) -> np.ndarray:
        """(n_channels - 5, 3 n_dof): every channel after the bearing-pair load as a linear function of
        [q, q', q''] (the kernels record them so): the interface loads [A_K, A_C, 0]; on a structure also
        the interface point's accelerations [0, 0, S] and each response point's [0, 0, P]
        (docs/model.md section 17)."""
        n = self.n_dof
        a_k, a_c = self.interface_matrices()
        rows = [np.hstack([a_k, a_c, np.zeros((5, n))])]
        if self.structure is not None:
            for shape in (self.structure.interface_shape, *(s for _, s in self.structure.points)):
                row = np.zeros((5, 3 * n))
                row[:, 2 * n + N_DOF :] = shape
                rows.append(row)
        return np.vstack(rows)

    def interface_load(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Interface loads (..., 5) [N, N m] at states q, q' (..., n_dof) (``interface_matrices``)."""
        a_k, a_c = self.interface_matrices()
        return np.asarray(q) @ a_k.T + np.asarray(v) @ a_c.T

    def bearing_stiffness_blocks(
        self, bearing_stiffness: np.ndarray, upper_stiffness: np.ndarray | None = None
    ) -> np.ndarray:
        """13x13 contribution of the bearing pair for a bearing stiffness K_b (5x5, or (..., 5, 5)):
        [[K_fw, -K_fw], [-K_fw, K_fw]] on (flywheel, spindle), K_fw = T_L^T K_b T_L + T_U^T K_b T_U
        (Eqs. 43-45); ``upper_stiffness`` gives the upper bearing its own K_b (e.g. under gravity)."""
        kb = np.asarray(bearing_stiffness, float)
        ku = kb if upper_stiffness is None else np.asarray(upper_stiffness, float)
        k_fw = self.lower.T @ kb @ self.lower + self.upper.T @ ku @ self.upper
        out = np.zeros(k_fw.shape[:-2] + (self.n_dof, self.n_dof))
        out[..., FLYWHEEL, FLYWHEEL] = k_fw
        out[..., FLYWHEEL, SPINDLE] = -k_fw
        out[..., SPINDLE, FLYWHEEL] = -k_fw
        out[..., SPINDLE, SPINDLE] = k_fw
        return out

    def bearing_displacements(self, q: np.ndarray, pre_deflection: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u_L, u_U): outer-race displacements of the two bearings at state q (..., n_dof) (Eqs. 25-26)."""
        rel = np.asarray(q)[..., FLYWHEEL] - np.asarray(q)[..., SPINDLE]
        return rel @ self.lower.T + pre_deflection, rel @ self.upper.T + pre_deflection

    def bearing_load(self, f_lower: np.ndarray, f_upper: np.ndarray) -> np.ndarray:
        """F_b (..., n_dof): f_L + f_U = T_L^T f(u_L) + T_U^T f(u_U) on the flywheel, the opposite on the
        spindle (Eqs. 28-32)."""
        fb = np.asarray(f_lower) @ self.lower + np.asarray(f_upper) @ self.upper
        out = np.zeros(fb.shape[:-1] + (self.n_dof,))
        out[..., FLYWHEEL] = fb
        out[..., SPINDLE] = -fb
        return out

    def gravity_load(self) -> np.ndarray:
        """F_g = -g [0, 0, m_fw, 0, 0, 0, 0, m_s, 0, 0, 0, 0, m_f] [N] (Eq. 32)."""
        w = self.params.wheel
        f = np.zeros(self.n_dof)  # the structure's own weight is in its static state, not in its modes
        f[2], f[7], f[12] = (
            -self.gravity * w.flywheel_mass,
            -self.gravity * w.spindle_mass,
            -self.gravity * w.bracket_mass,
        )
        return f

    def imbalance_amplitude(self, speed_rad_s: float) -> np.ndarray:
        """Complex amplitude F of the imbalance load at ``speed_rad_s`` Omega [rad/s] (``imbalance_load``)."""
        return imbalance_load(self.params.wheel, speed_rad_s, self.n_dof)


def imbalance_load(wheel, speed_rad_s: float, n_dof: int = N_DOF) -> np.ndarray:
    """Complex amplitude F of the imbalance load F_e(t) = Re(F e^{i Omega t}) (Eqs. 2-3, 36; docs/model.md
    section 5): Omega^2 [U_s e^{i phi_s}, -i U_s e^{i phi_s}, 0, U_d e^{i phi_d}, -i U_d e^{i phi_d}, 0, ...].
    It needs the wheel's imbalance alone, not a SystemModel (a first-order study sums it over thousands
    of wheels).

    Parameters
    ----------
    wheel : Wheel
        the wheel section of the Parameters (its imbalances U_s [kg m], U_d [kg m^2] and phases [rad]).
    speed_rad_s : float
        the wheel speed Omega [rad/s].
    n_dof : int
        the length of q (13; more on a structure, whose coordinates take no imbalance load).

    Returns
    -------
    numpy.ndarray
        (n_dof,) complex, per DOF [N, N m].
    """
    f = np.zeros(n_dof, complex)
    s = wheel.static_imbalance * np.exp(1j * wheel.static_imbalance_phase)
    d = wheel.dynamic_imbalance * np.exp(1j * wheel.dynamic_imbalance_phase)
    f[0], f[1], f[3], f[4] = s, -1j * s, d, -1j * d
    return speed_rad_s**2 * f


def common_layout(systems) -> StateLayout:
    """The one state layout of a batch of SystemModels (the wheel's when empty); a batch mixing layouts
    (wheels on structures of other sizes) is refused: each layout has kernels and arrays of its own, so
    such configurations run as separate batches.

    Parameters
    ----------
    systems : iterable of SystemModel
        the batch's models.

    Returns
    -------
    StateLayout
        their layout.

    Raises
    ------
    ValueError
        two or more layouts, named by their sizes.
    """
    layouts = {s.layout for s in systems}
    if len(layouts) > 1:
        sizes = sorted(f"{lay.n_dof} coordinates / {lay.n_channels} channels" for lay in layouts)
        raise InputError(
            f"the configurations have {len(layouts)} state layouts ({', '.join(sizes)}): a batch needs one "
            "[structure] layout (the same kind, number of modes and response points): run them as separate batches"
        )
    return layouts.pop() if layouts else WHEEL_LAYOUT

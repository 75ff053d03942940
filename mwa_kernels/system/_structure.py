"""The mounting structure's equations and its coupling to the wheel (docs/model.md section 17).

The structure's coordinates z (n_s) move the interface point by u_I = S z (x, y, z [m], rx, ry [rad] at
the interface reference point, the moments' point of the interface loads): a rigid-body part r (5, kind
"mass" or a free-free modal model) and the modal coordinates eta (one per mode), S = [I_5 | shapes].
Their equations, M_z z'' + C_z z' + K_z z = S^T F_I, are driven by the interface loads F_I the wheel
applies (docs/model.md section 9). Every spring and damper that ties the wheel to the ground in the rigid
model (K1, C1: bracket, housing, spindle coupling) ties it to the interface point: its strain is that of
q - R u_I, R the assembly's rigid-body motions (``rigid_body_modes``), since a rigid motion of wheel and
base together strains nothing. So with B = R S the coupled matrices are

    K = [[K1, -K1 B], [-B^T K1, B^T K1 B + K_z]],  C likewise with C1 and C_z,  M = diag(M, M_z),

G unchanged on the wheel's coordinates, and F_I = R^T K1 (q - B z) + R^T C1 (q' - B z').
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._params_structure import INTERFACE_MOTIONS, Structure
from ._layout import StateLayout

#: The rigid-body coordinates of a free structure: the interface point's motions (system layout names).
RIGID_COORDINATES = tuple(f"{m}_b" for m in INTERFACE_MOTIONS)
_RIGID_UNITS = ("m", "m", "m", "rad", "rad")
#: The interface point's acceleration channels (translations [m/s^2], rotations [rad/s^2]); a response
#: point's are the same with its name for "interface".
_ACCELERATIONS = tuple(f"a{m}" for m in INTERFACE_MOTIONS)
_ACCELERATION_UNITS = ("m/s^2", "m/s^2", "m/s^2", "rad/s^2", "rad/s^2")


def motion_channels(prefix: str) -> tuple[str, ...]:
    """The five acceleration channels of a point: ``<prefix>_ax`` ... ``<prefix>_ary``.

    Parameters
    ----------
    prefix : str
        ``interface``, or a response point's name.

    Returns
    -------
    tuple of str
        the channel names, translations [m/s^2] then rotations [rad/s^2].
    """
    return tuple(f"{prefix}_{a}" for a in _ACCELERATIONS)


def _rigid_transform(position) -> np.ndarray:
    """(5, 5): a point at ``position`` (X, Y, Z) [m] from the interface point, moved by the rigid motion
    [x, y, z, rx, ry] there: translation plus theta x p with theta = (rx, ry, 0), rotations the same."""
    px, py, pz = position
    t = np.eye(5)
    t[0, 4] = pz  # x += ry pz
    t[1, 3] = -pz  # y -= rx pz
    t[2, 3], t[2, 4] = py, -px  # z += rx py - ry px
    return t


@dataclass(frozen=True)
class StructureModel:
    """The structure's matrices on its coordinates z (SI): ``mass`` M_z, ``damping`` C_z, ``stiffness``
    K_z (n_s, n_s); ``interface_shape`` S (5, n_s), the interface motion per unit z; ``points`` the
    response points' names and their shapes (5, n_s) each; ``names``, ``units`` the coordinates."""

    structure: Structure
    names: tuple[str, ...]
    units: tuple[str, ...]
    mass: np.ndarray = field(repr=False)
    damping: np.ndarray = field(repr=False)
    stiffness: np.ndarray = field(repr=False)
    interface_shape: np.ndarray = field(repr=False)
    points: tuple[tuple[str, np.ndarray], ...] = field(repr=False)

    @classmethod
    def from_structure(cls, structure: Structure) -> "StructureModel | None":
        """The model of ``structure``; None for kind = "rigid" (nothing is coupled) and "frf" (a receptance
        table has no coordinates: ``SystemModel.base_correction`` carries it)."""
        if structure.kind in ("rigid", "frf"):
            return None
        modes = structure.modes_used
        free = structure.is_free
        n_rigid = len(RIGID_COORDINATES) if free else 0
        n = n_rigid + len(modes)
        mass, damping, stiffness = np.zeros(n), np.zeros(n), np.zeros(n)
        shape = np.zeros((5, n))
        if free:
            ix, iy, _ = structure.inertia  # no torsion: the model has no moment about the spin axis
            mass[:n_rigid] = [structure.mass] * 3 + [ix, iy]
            shape[:, :n_rigid] = np.eye(5)
        for j, mode in enumerate(modes):
            w = mode.angular_frequency
            mass[n_rigid + j] = mode.modal_mass
            damping[n_rigid + j] = 2.0 * mode.damping_ratio * w * mode.modal_mass
            stiffness[n_rigid + j] = w * w * mode.modal_mass
            shape[:, n_rigid + j] = mode.shape
        points = []
        for p in structure.point:
            s = np.zeros((5, n))
            if free:
                s[:, :n_rigid] = _rigid_transform(p.position)
            for j, row in enumerate(p.shapes):
                s[:, n_rigid + j] = row
            points.append((p.name, s))
        names = (RIGID_COORDINATES if free else ()) + tuple(f"eta_{j + 1}" for j in range(len(modes)))
        units = (_RIGID_UNITS if free else ()) + ("m",) * len(modes)
        return cls(structure, names, units, np.diag(mass), np.diag(damping), np.diag(stiffness), shape, tuple(points))

    @property
    def n_coordinates(self) -> int:
        """n_s, the structure's coordinates."""
        return len(self.names)

    def receptance(self, frequency_rad_s: float) -> np.ndarray:
        """H_L (5, 5) complex: the interface motion per unit interface load at ``frequency_rad_s`` w,
        u = H_L F, S (K_z + i w C_z - w^2 M_z)^-1 S^T (the structure alone, the wheel removed)."""
        w = float(frequency_rad_s)
        dynamic = self.stiffness + 1j * w * self.damping - w * w * self.mass
        return self.interface_shape @ np.linalg.solve(dynamic, self.interface_shape.T.astype(complex))

    def layout(self, wheel: StateLayout) -> StateLayout:
        """The coupled layout: the wheel's coordinates and channels, then the structure's coordinates (group
        "structure") and the interface point's and response points' accelerations (channel groups
        "interface_motion" and one per point, ``point_<name>``)."""
        pairs = ((0, 1), (3, 4)) if self.structure.is_free else ()
        layout = wheel.with_coordinates("structure", self.names, self.units, pairs)
        layout = layout.with_channels("interface_motion", motion_channels("interface"), _ACCELERATION_UNITS)
        for name, _ in self.points:
            layout = layout.with_channels(f"point_{name}", motion_channels(name), _ACCELERATION_UNITS)
        return layout


def couple(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    gyroscopic: np.ndarray,
    rigid_modes: np.ndarray,
    structure: StructureModel,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K, G, B) of the wheel (``mass`` ... ``gyroscopic``, n_w x n_w) on ``structure``, B = R S
    (n_w, n_s) the wheel's motion per unit structure coordinate, ``rigid_modes`` R (n_w, 5) at the
    interface reference point (module docstring)."""
    n_w, n_s = mass.shape[0], structure.n_coordinates
    b = rigid_modes @ structure.interface_shape

    def tie(wheel_part, own):
        out = np.zeros((n_w + n_s, n_w + n_s))
        out[:n_w, :n_w] = wheel_part
        out[:n_w, n_w:] = -wheel_part @ b
        out[n_w:, :n_w] = -b.T @ wheel_part
        out[n_w:, n_w:] = b.T @ wheel_part @ b + own
        return out

    m = np.zeros((n_w + n_s, n_w + n_s))
    m[:n_w, :n_w], m[n_w:, n_w:] = mass, structure.mass
    g = np.zeros_like(m)
    g[:n_w, :n_w] = gyroscopic
    return m, tie(damping, structure.damping), tie(stiffness, structure.stiffness), g, b


def structure_attrs(structures) -> dict[str, str]:
    """The attributes a result records of the structures of its configurations (``Structure`` each):
    ``structure_kind`` (rigid, mass, modal; "mixed" where they differ), ``structure_mode_frequency_hz``
    (the modes' natural frequencies with the wheel removed, comma-separated; "" without modes or where the
    configurations' differ) and ``structure_points`` (the response points' names). ``mwa disturbance``
    reads the modes to name the speeds at which a line crosses one.

    Parameters
    ----------
    structures : iterable of Structure
        the configurations' ``params.structure``.

    Returns
    -------
    dict
        the three attributes, strings.
    """
    structures = list(structures)
    kinds = {s.kind for s in structures}
    modes = {tuple(m.frequency_hz for m in s.modes_used) for s in structures}
    points = {tuple(p.name for p in s.point) if s.kind != "rigid" else () for s in structures}
    return {
        "structure_kind": kinds.pop() if len(kinds) == 1 else "mixed",
        "structure_mode_frequency_hz": ",".join(f"{f:.6g}" for f in modes.pop()) if len(modes) == 1 else "",
        "structure_points": ",".join(points.pop()) if len(points) == 1 else "",
    }

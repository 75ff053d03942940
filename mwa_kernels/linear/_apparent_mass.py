"""The linearised wheel seen from its interface (docs/model.md sections 9 and 17): its blocked force and its
interface impedance / apparent mass, what the coupling of a source to a load structure needs (Elias and
Miller's coupled method; force limiting, e.g. pyyeti's ``frclim``).

At frequency w the wheel's interface (the point of the interface loads, z_ref) moving by u (x, y, z [m],
rx, ry [rad]) strains the springs to the base by q - R u (R the rigid-body motions, section 9): the wheel
answers D q = B R u (D = -w^2 M + i w (C1 + Omega G) + K, the bearings linearised; B = K1 + i w C1), and
its load on the interface is F = R^T B (q - R u) = -Z_S u. The apparent mass is AM_S = -Z_S / w^2 (the
load the interface must apply per unit of its acceleration a = -w^2 u, with the sign of F_I: the load on
the structure is F_blocked + w^2 AM_S u). The blocked force is F_I with u = 0 (section 9).
"""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ..system import rigid_body_modes
from ._linearize import LinearSystem


def interface_impedance(linear: LinearSystem, index: int, frequency_rad_s: float) -> np.ndarray:
    """Z_S (5, 5) complex [N/m, N/rad, N m/m, N m/rad]: the load the linearised wheel (at speed ``index`` of
    ``linear``, on the rigid base) puts into its interface per unit interface motion at ``frequency_rad_s``,
    F = -Z_S u (module docstring).

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel on the rigid base (linearize).
    index : int
        the speed of ``linear``.
    frequency_rad_s : float
        w [rad/s].

    Returns
    -------
    ndarray
        (5, 5) complex Z_S, rows the loads Fx, Fy, Fz, Mx, My, columns the motions x, y, z, rx, ry.

    Raises
    ------
    ValueError
        a wheel already on a structure (its interface is the structure's, not a free end).
    """
    system = linear.system
    if system.params.structure.kind != "rigid":
        raise InputError(
            "linear is a wheel on a structure: the interface impedance is the wheel's own, on the rigid base "
            "(structure.kind = 'rigid')"
        )
    w = float(frequency_rad_s)
    d = -(w * w) * system.mass + 1j * w * linear.damping(index) + linear.stiffness[index]
    b = system.stiffness + 1j * w * system.damping
    r = rigid_body_modes(system.params.wheel.lower_bearing_offset, system.interface_reference_z)
    return -(r.T @ b @ (np.linalg.solve(d, b @ r) - r))


def apparent_mass(linear: LinearSystem, index: int, frequency_rad_s: float) -> np.ndarray:
    """AM_S = -Z_S / w^2 (5, 5) complex [kg, kg m, kg m^2]: the wheel's apparent mass at its interface
    (``interface_impedance``; w > 0).

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel on the rigid base (linearize).
    index : int
        the speed of ``linear``.
    frequency_rad_s : float
        w > 0 [rad/s].

    Returns
    -------
    ndarray
        (5, 5) complex AM_S; far below the wheel's modes the rigid mass R^T M R.
    """
    w = float(frequency_rad_s)
    if not w > 0:
        raise InputError(
            f"frequency_rad_s = {w!r} is out of range: must be > 0 (the apparent mass at w = 0 is infinite)"
        )
    return -interface_impedance(linear, index, w) / (w * w)


def coupled_interface_load(
    linear: LinearSystem, index: int, frequency_rad_s: float, blocked: np.ndarray, receptance: np.ndarray
) -> np.ndarray:
    """The interface load (5,) complex of the wheel on a structure of interface receptance ``receptance``
    H_L (5, 5) [m/N ...] (u = H_L F), from its blocked force ``blocked`` (5,) at ``frequency_rad_s``:
    F = (I + Z_S H_L)^-1 F_blocked, the apparent-mass coupling F = AM_L (AM_S + AM_L)^-1 AM_S A_S in the
    receptance form, which holds where AM_L is singular (a structure of fewer than 5 modes).

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel on the rigid base (linearize).
    index : int
        the speed of ``linear``.
    frequency_rad_s : float
        w [rad/s].
    blocked : ndarray
        (5,) complex blocked interface load F_blocked [N, N m] (the wheel on the rigid base).
    receptance : ndarray
        (5, 5) complex H_L of the structure at w.

    Returns
    -------
    ndarray
        (5,) complex coupled interface load [N, N m].
    """
    z = interface_impedance(linear, index, frequency_rad_s)
    return np.linalg.solve(np.eye(5) + z @ np.asarray(receptance, complex), np.asarray(blocked, complex))

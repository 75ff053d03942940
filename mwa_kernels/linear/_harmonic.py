"""Steady harmonic response of the linearised wheel (docs/model.md section 6; the start state of docs/model.md
section 7): X = (-w^2 M + i w (C1 + Omega G) + K)^-1 F for q(t) = Re(X e^{i w t})."""

from __future__ import annotations

import numpy as np

from ..system import FLYWHEEL, SPINDLE
from ._linearize import LinearSystem


def harmonic_response(linear: LinearSystem, index: int, force: np.ndarray, frequency_rad_s: float) -> np.ndarray:
    """Complex amplitude X (n_dof,) of the response to F(t) = Re(force e^{i w t}) at speed ``index`` of
    ``linear``, w = ``frequency_rad_s`` [rad/s]; ``force`` (n_dof,) complex [N, N m] (n_dof: 13, or with a
    mounting structure's coordinates; a structure known by its receptance adds its base correction).

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel (linearize).
    index : int
        the speed of ``linear`` to use.
    force : ndarray
        (n_dof,) complex load amplitude [N, N m].
    frequency_rad_s : float
        excitation frequency w [rad/s].

    Returns
    -------
    ndarray
        (n_dof,) complex response amplitude X [m, rad].
    """
    system = linear.system
    w = float(frequency_rad_s)
    dynamic = -w * w * system.mass + 1j * w * linear.damping(index) + linear.stiffness[index]
    dynamic = dynamic + system.base_correction(w)  # a structure known by its receptance (docs/model.md 17)
    return np.linalg.solve(dynamic, np.asarray(force, complex))


def imbalance_response(linear: LinearSystem) -> dict[str, np.ndarray]:
    """Steady response to the static and dynamic imbalance at every speed of ``linear`` (w = Omega).

    Returns ``q`` (n, n_dof) complex amplitudes [m, rad] and ``bearing_force`` (n, 5) complex amplitudes
    of the linearised total bearing force on the flywheel, -K_fw (q_fw - q_s) [N, N m].

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel over its speeds.

    Returns
    -------
    dict
        ``q`` (n, n_dof) and ``bearing_force`` (n, 5), complex amplitudes.
    """
    system = linear.system
    q = np.array(
        [harmonic_response(linear, i, system.imbalance_amplitude(w), w) for i, w in enumerate(linear.speeds_rad_s)]
    )
    k_fw = linear.stiffness[:, FLYWHEEL, FLYWHEEL] - system.stiffness[None, FLYWHEEL, FLYWHEEL]
    force = -np.einsum("nij,nj->ni", k_fw, q[:, FLYWHEEL] - q[:, SPINDLE])
    return {"q": q, "bearing_force": force}

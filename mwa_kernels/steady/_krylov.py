"""The exact Newton step of the harmonic balance, by GMRES with the mean-stiffness preconditioner.

The mean-stiffness Jacobian (block diagonal per harmonic, _balance.py) ignores how the bearing
stiffness varies over the torus; where the waviness modulates it strongly, or near a lightly damped
mode, that fixed-point iteration contracts slowly or not at all. The exact Jacobian of
R_ab = D_ab Q_ab - F_ab(Q) couples the harmonics through the grid stiffness K_L(theta), K_U(theta)
(the kernels return it with the force): J dQ = D dQ + [G, -G, 0] with G the kept harmonics of
T_L^T K_L T_L drel + T_U^T K_U T_U drel on the grid, drel = dq_fw - dq_s (Eqs. 25-29, 43-45). It is
applied matrix-free with two FFTs (2-D on the torus (theta_c, theta_o), 3-D with the ball spin theta_s)
and solved by GMRES (scipy), preconditioned by the block-diagonal mean Jacobian. It is complex-linear and commutes with Q_ab -> conj Q_{-a,-b}, so the step of a real
response stays real.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import LinearOperator, gmres

from ..system import FLYWHEEL, SPINDLE

#: GMRES: relative residual of the linear solve (an inexact Newton step: the outer iteration corrects
#: it), the Krylov space size and the restarts (its Gram-Schmidt on 13 K unknowns dominates the cost).
KRYLOV_RTOL = 1e-3
KRYLOV_RESTART = 20
KRYLOV_MAXITER = 2


def newton_step(
    dynamic: np.ndarray,
    inverse: np.ndarray,
    k_lower: np.ndarray,
    k_upper: np.ndarray,
    t_lower: np.ndarray,
    t_upper: np.ndarray,
    residual: np.ndarray,
    bins: np.ndarray,
    grid: int,
    start: np.ndarray,
    spin_grid: int = 1,
) -> tuple[np.ndarray, int]:
    """dQ (K, 13) with J dQ = -R for one configuration, and GMRES's info (0 converged).

    ``dynamic`` (K, 13, 13) D_ab; ``inverse`` (K, 13, 13) (D_ab + K_B)^-1 (the preconditioner);
    ``k_lower``, ``k_upper`` (P, 5, 5) the grid stiffnesses [N/m, ...] (P = N*N*N_s points);
    ``t_lower``, ``t_upper`` (5, 5) T_L, T_U; ``residual`` (K, 13) R_ab; ``bins`` (K,) the kept
    harmonics' flat FFT bins; ``start`` (K, 13) the first guess (the mean-stiffness step); ``grid``,
    ``spin_grid`` N and N_s (1: the 2-torus).
    """
    k_count, n_dof = dynamic.shape[:2]
    points = grid * grid * spin_grid
    shape = (grid, grid) if spin_grid == 1 else (grid, grid, spin_grid)
    axes = tuple(range(len(shape)))
    # T^T K T per grid point: the relative displacement to the flywheel force, both bearings (matmul,
    # not einsum: einsum does not use BLAS for these batched products)
    stiff = t_lower.T @ k_lower @ t_lower + t_upper.T @ k_upper @ t_upper

    def matvec(x):
        x = np.asarray(x).reshape(k_count, n_dof)
        spectrum = np.zeros((points, 5), complex)
        spectrum[bins] = x[:, FLYWHEEL] - x[:, SPINDLE]
        rel = np.fft.ifftn(spectrum.reshape(*shape, 5), axes=axes).reshape(points, 5) * points
        g = np.fft.fftn((stiff @ rel[..., None]).reshape(*shape, 5), axes=axes).reshape(points, 5)[bins] / points
        out = (dynamic @ x[..., None])[..., 0]
        out[:, FLYWHEEL] += g
        out[:, SPINDLE] -= g
        return out.ravel()

    def precondition(x):
        return (inverse @ np.asarray(x).reshape(k_count, n_dof, 1)).ravel()

    size = n_dof * k_count
    a = LinearOperator((size, size), matvec=matvec, dtype=complex)
    m = LinearOperator((size, size), matvec=precondition, dtype=complex)
    x, info = gmres(
        a, -residual.ravel(), x0=start.ravel(), M=m, rtol=KRYLOV_RTOL, maxiter=KRYLOV_MAXITER, restart=KRYLOV_RESTART
    )
    return x.reshape(k_count, n_dof), int(info)

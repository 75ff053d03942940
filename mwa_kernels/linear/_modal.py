"""Modes of the linearised wheel: the quadratic eigenproblem (lambda^2 M + lambda (C + Omega G) + K) x = 0
by companion linearisation, whirl directions, and mode tracking by MAC (docs/model.md section 6, Eq. 46)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..system import WHEEL_LAYOUT

#: Relative gap below which two eigenvalues count as one degenerate whirl pair (at rest).
DEGENERATE_GAP = 1e-7

# Lateral coordinate pairs (x-like, y-like) of q and the index of their inertia on M's diagonal.
LATERAL_PAIRS = WHEEL_LAYOUT.lateral_pairs


def quadratic_eigen(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray):
    """All 2n eigenpairs of (lambda^2 M + lambda C + K) x = 0 (batched over leading axes).

    Companion form z' = A z, z = [x, x'], A = [[0, I], [-M^-1 K, -M^-1 C]]. Returns (lambda (..., 2n),
    x (..., n, 2n)) with each x column normalised to unit length and its largest component real.

    Parameters
    ----------
    mass : ndarray
        (n, n) M.
    damping : ndarray
        (..., n, n) C (C1 + Omega G).
    stiffness : ndarray
        (..., n, n) K.

    Returns
    -------
    tuple of ndarray
        (lambda (..., 2n), x (..., n, 2n)).
    """
    n = mass.shape[-1]
    m_inv = np.linalg.inv(mass)
    shape = np.broadcast_shapes(damping.shape[:-2], stiffness.shape[:-2])
    a = np.zeros(shape + (2 * n, 2 * n))
    a[..., :n, n:] = np.eye(n)
    a[..., n:, :n] = -m_inv @ stiffness
    a[..., n:, n:] = -m_inv @ damping
    lam, vec = np.linalg.eig(a)
    x = vec[..., :n, :]
    x = x / np.linalg.norm(x, axis=-2, keepdims=True)
    big = np.take_along_axis(x, np.argmax(np.abs(x), axis=-2)[..., None, :], axis=-2)
    return lam, x * (np.abs(big) / big)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion |a_i^H b_j|^2 / (|a_i|^2 |b_j|^2) between the columns of a and b.

    Parameters
    ----------
    a : ndarray
        (n, k) mode shapes, one per column.
    b : ndarray
        (n, l) mode shapes.

    Returns
    -------
    ndarray
        (k, l) MAC values in [0, 1].
    """
    num = np.abs(a.conj().T @ b) ** 2
    return num / np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))


def circularity(x: np.ndarray, mass_diagonal: np.ndarray, pairs=LATERAL_PAIRS) -> tuple[np.ndarray, np.ndarray]:
    """(c, lateral share) of mode shapes x (n, k); ``pairs`` the layout's lateral pairs (the wheel's by
    default; a free structure adds its own, docs/model.md section 17).

    c in [-1, 1]: +1 a forward circle (the orbit turns with Omega, counterclockwise about +Z:
    x-like ~ cos, y-like ~ sin), -1 backward, 0 planar; inertia-weighted over the lateral pairs
    (u, v) and (theta_u, theta_v) of flywheel, spindle and bracket. The lateral share is the
    lateral part of sum M_ii |x_i|^2 (near 0 for an axial mode).
    """
    sense = np.zeros(x.shape[-1])
    lateral = np.zeros(x.shape[-1])
    for i, j in pairs:
        m = mass_diagonal[i]
        # x_i = Re(a e^{i w t}), x_j = Re(b e^{i w t}); counterclockwise <=> Im(conj(a) b) < 0
        sense += -2.0 * m * np.imag(np.conj(x[i]) * x[j])
        lateral += m * (np.abs(x[i]) ** 2 + np.abs(x[j]) ** 2)
    total = np.sum(mass_diagonal[:, None] * np.abs(x) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(lateral > 0, sense / lateral, 0.0)
    return c, lateral / total


def whirl_labels(c: np.ndarray, lateral_share: np.ndarray, *, min_share: float = 0.01, min_circularity: float = 0.05):
    """'forward', 'backward' or 'none' (axial or planar modes) from circularity()."""
    labels = np.where(c > 0, "forward", "backward").astype(object)
    labels[(lateral_share < min_share) | (np.abs(c) < min_circularity)] = "none"
    return labels


def track_modes(shapes: list[np.ndarray]) -> list[np.ndarray]:
    """Order of the modes at each speed that follows them from the first speed on: at each step the
    assignment (Hungarian) maximising the summed MAC with the previous speed's shapes. ``shapes``
    are (n, k) arrays per speed, already sorted by frequency at the first speed."""
    orders = [np.arange(shapes[0].shape[1])]
    for prev, cur in zip(shapes[:-1], shapes[1:]):
        previous = prev[:, orders[-1]]
        rows, cols = linear_sum_assignment(-mac(previous, cur))
        orders.append(cols[np.argsort(rows)])
    return orders


def spin_operator(mass_diagonal: np.ndarray) -> np.ndarray:
    """Hermitian i J with J the inertia-weighted rotation of each lateral pair: x^H (i J) x is minus
    the sense of circularity() (unnormalised); its eigenvectors in a plane are the two circles."""
    n = len(mass_diagonal)
    j = np.zeros((n, n))
    for a, b in LATERAL_PAIRS:
        if b < n:
            j[a, b], j[b, a] = -mass_diagonal[a], mass_diagonal[a]
    return 1j * j


def circular_pairs(lam: np.ndarray, x: np.ndarray, mass_diagonal: np.ndarray):
    """Within each degenerate pair of eigenvalues (sorted, relative gap < DEGENERATE_GAP) the
    eigenvectors are any basis of a plane; replace them by the forward and backward circles of that
    plane (what the smallest speed would select), backward first. Returns (lam, x) reordered."""
    lam, x = lam.copy(), x.copy()
    op = spin_operator(mass_diagonal)
    k = 0
    while k < len(lam) - 1:
        if abs(lam[k + 1] - lam[k]) <= DEGENERATE_GAP * abs(lam[k]):
            pair = x[:, k : k + 2]
            _, vec = np.linalg.eigh(pair.conj().T @ op @ pair)
            circles = pair @ vec  # eigh sorts ascending: the first has the larger forward sense
            circles = circles / np.linalg.norm(circles, axis=0)
            big = circles[np.argmax(np.abs(circles), axis=0), [0, 1]]
            x[:, k : k + 2] = (circles * (np.abs(big) / big))[:, ::-1]  # backward first
            k += 2
        else:
            k += 1
    return lam, x

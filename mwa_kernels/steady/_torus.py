"""The two bearings evaluated on the torus of waviness angles, batched in the load-distribution kernel.

With race waviness the bearing force depends on time only through two angles: the cage angle
theta_c = omega_c t (the ball azimuths phi_j = theta_c + 2 pi j / N_b and the paper convention's inner
race phase) and the outer race's angle relative to the cage theta_o = (Omega - omega_c) t (docs/model.md
section 3, paper Eqs. 6-12); ball waviness adds the ball spin theta_s = omega_s t (the ball's contacts
read n omega_s t + theta_j). The kernels read time and speeds only through ``waviness_clock``
(kernels/_waviness.py), as the products omega_c t, Omega t and omega_s t. So a torus point
(theta_c, theta_o[, theta_s]) is the configuration's table row with TIME = 1 s, CAGE_SPEED = theta_c,
SPEED = theta_c + theta_o and SPIN_SPEED = theta_s (0 on the 2-torus, without ball waviness). The
centrifugal, gyroscopic and film terms have their own precomputed slots, so they keep the
configuration's speed.
"""

from __future__ import annotations

import math

import numpy as np

from .._params import Parameters
from .._status import Status
from ..bearing import RACE_RESIDUAL_TOLERANCE, pack_batch
from ..kernels import _layout as L

#: Waviness scales of the continuation that re-solves a failed cold start (``TorusBearings._continuation``).
CONTINUATION = (0.25, 0.5, 0.75, 1.0)


def torus_angles(grid: int, spin_grid: int | None = None) -> tuple[np.ndarray, ...]:
    """(theta_c, theta_o) [rad], each (grid * grid,): the N x N grid 2 pi (i, k) / N, theta_c along the
    first axis (row-major, the layout of ``numpy.fft.fft2`` on a (N, N) array); with ``spin_grid``
    (theta_c, theta_o, theta_s), each (N * N * N_s,), the N x N x N_s grid, theta_s along the last axis
    (the layout of ``numpy.fft.fftn`` on a (N, N, N_s) array).

    Parameters
    ----------
    grid : int
        N, the grid points per race angle.
    spin_grid : int or None
        N_s, the grid points along the spin angle; None: the 2-torus.

    Returns
    -------
    tuple of numpy.ndarray
        (theta_c, theta_o) [rad], each (N * N,), or (theta_c, theta_o, theta_s), each (N * N * N_s,).
    """
    theta = 2 * math.pi * np.arange(grid) / grid
    if spin_grid is None:
        tc, to = np.meshgrid(theta, theta, indexing="ij")
        return tc.ravel(), to.ravel()
    spin = 2 * math.pi * np.arange(spin_grid) / spin_grid
    tc, to, ts = np.meshgrid(theta, theta, spin, indexing="ij")
    return tc.ravel(), to.ravel(), ts.ravel()


class TorusBearings:
    """Both bearings of a batch of configurations at every point of an N x N (x N_s) torus grid.

    One kernel row per (configuration, grid point); each bearing keeps its own ball warm starts
    between calls of ``evaluate`` (the next harmonic-balance iterate is close to the last).

    Parameters
    ----------
    params : list of Parameters
        The configurations (each at its operation.speed_rpm); waviness as configured.
    speeds_rpm : array (n,)
        Wheel speeds [rpm].
    grid : int
        N, grid points per race angle.
    dtype, precision :
        The runtime's float type and precision name (``mwa_kernels._runtime.ensure_runtime``).
    spin_grid : int
        N_s, grid points along the spin angle; 1: the 2-torus (SPIN_SPEED = 0, no ball waviness).
    angles : tuple of arrays, optional
        (theta_c, theta_o, theta_s) [rad], each (P,): explicit torus points instead of the grid
        (the first-order ball gains, whose blocked force does not depend on theta_o).
    """

    def __init__(
        self,
        params: list[Parameters],
        speeds_rpm: np.ndarray,
        grid: int,
        dtype,
        precision: str,
        spin_grid: int = 1,
        angles: tuple | None = None,
    ):
        n = len(params)
        points = grid * grid * spin_grid if angles is None else int(np.size(angles[0]))
        self.n_configs, self.points, self.grid, self.spin_grid = n, points, grid, spin_grid
        preloads = np.array([[0.0, 0.0, p.operation.preload, 0.0, 0.0] for p in params])
        # the same tables (and tolerances) as the time integrator's (dynamics/_simulate.py)
        batch = pack_batch(
            params,
            preloads,
            np.asarray(speeds_rpm, float),
            np.zeros(n),
            np.zeros(n, bool),
            RACE_RESIDUAL_TOLERANCE[precision],
            np.float64,
            precision,
            starts=False,  # the races are held at the torus's displacements
        )
        self.n_balls = batch.n_balls_max
        if angles is not None:
            tc, to, ts = (np.broadcast_to(np.asarray(x, float), (points,)) for x in angles)
            ts = np.tile(ts, n)
        elif spin_grid == 1:
            tc, to = torus_angles(grid)
            ts = 0.0
        else:
            tc, to, ts = torus_angles(grid, spin_grid)
            ts = np.tile(ts, n)
        table = np.repeat(batch.table, points, axis=0)
        table[:, L.TIME] = 1.0
        table[:, L.CAGE_SPEED] = np.tile(tc, n)
        table[:, L.SPEED] = np.tile(tc + to, n)
        table[:, L.SPIN_SPEED] = ts
        self.table = np.ascontiguousarray(table, dtype)
        self.harmonics = np.ascontiguousarray(np.repeat(batch.harmonics, points, axis=0), dtype)
        self.ball_phase = np.ascontiguousarray(np.repeat(batch.ball_phase, points, axis=0), dtype)
        rows = n * points
        self.dtype = dtype
        self._balls = [np.zeros((rows, self.n_balls, L.N_WARM), dtype) for _ in range(2)]
        self._ball_out = np.zeros((rows, self.n_balls, L.N_BALL_OUTPUTS), dtype)
        self._warm = False

    @property
    def ball_states(self) -> list[np.ndarray]:
        """The balls' last states (lower, upper), each (n * P, balls, layout.N_WARM): the next warm start."""
        return self._balls

    def start_from(self, balls: list[np.ndarray]) -> None:
        """Warm-start the next ``evaluate`` from given ball states: (lower, upper), each (n * P, balls,
        layout.N_WARM), another TorusBearings' ball states of the same rows (e.g. the smooth wheel's, for
        a small waviness)."""
        for mine, given in zip(self._balls, balls):
            mine[:] = given
        self._warm = True

    def evaluate(self, u_lower: np.ndarray, u_upper: np.ndarray):
        """Restoring forces and stiffnesses of both bearings at outer-race displacements u_L, u_U
        (n, P, 5) [m, rad] (Eqs. 23, 25-26), P = N*N*N_s the grid points: returns (f_L, f_U) (n, P, 5)
        [N, N m], (K_L, K_U) (n, P, 5, 5) [N/m, ...], status (n,) (Status.BALL_FAILED where a ball did
        not converge at any point) and the most balls with a lost contact (both bearings, any point)
        (n,)."""
        from ..kernels import load_distribution_kernels

        kernels = load_distribution_kernels()
        rows = self.n_configs * self.points
        forces, stiffnesses = [], []
        status = np.full(self.n_configs, Status.CONVERGED, np.int32)
        lost = np.zeros(self.n_configs, np.int64)
        for b, u in enumerate((u_lower, u_upper)):
            force = np.zeros((rows, 5), self.dtype)
            stiffness = np.zeros((rows, 5, 5), self.dtype)
            codes = np.zeros(rows, np.int32)
            unloaded = np.zeros(rows, np.int32)
            residual = np.zeros(rows, self.dtype)
            u_rows = np.ascontiguousarray(np.reshape(u, (rows, 5)), self.dtype)
            kernels.evaluate(
                self.table,
                self.harmonics,
                self.ball_phase,
                self._balls[b],
                self._ball_out,
                u_rows,
                int(self._warm),
                force,
                stiffness,
                codes,
                unloaded,
                residual,
            )
            if not self._warm and (codes != Status.CONVERGED).any():
                self._continuation(b, u_rows, force, stiffness, codes, unloaded)
            forces.append(force.reshape(self.n_configs, self.points, 5).astype(float))
            stiffnesses.append(stiffness.reshape(self.n_configs, self.points, 5, 5).astype(float))
            bad = (codes != Status.CONVERGED).reshape(self.n_configs, self.points).any(axis=1)
            status[bad] = Status.BALL_FAILED
            lost += unloaded.reshape(self.n_configs, self.points).max(axis=1)
        self._warm = True
        return forces, stiffnesses, status, lost

    def _continuation(self, b, u_rows, force, stiffness, codes, unloaded):
        """Re-solve the rows whose cold start failed with the waviness raised in steps (a homotopy from
        a quarter of its amplitude): each step warm-starts the balls from the last."""
        from ..kernels import load_distribution_kernels

        rows = np.flatnonzero(codes != Status.CONVERGED)
        table, ball_phase, u = self.table[rows], self.ball_phase[rows], u_rows[rows]
        balls = np.zeros((rows.size, self.n_balls, L.N_WARM), self.dtype)
        out = [
            np.zeros((rows.size, 5), self.dtype),
            np.zeros((rows.size, 5, 5), self.dtype),
            np.zeros(rows.size, np.int32),
            np.zeros(rows.size, np.int32),
            np.zeros(rows.size, self.dtype),
        ]
        for step, scale in enumerate(CONTINUATION):
            harm = self.harmonics[rows].copy()
            harm[..., 1:] *= scale  # (order, A cos psi, A sin psi): scale the amplitude
            load_distribution_kernels().evaluate(
                table,
                np.ascontiguousarray(harm),
                ball_phase,
                balls,
                np.zeros((rows.size, self.n_balls, L.N_BALL_OUTPUTS), self.dtype),
                u,
                int(step > 0),
                *out,
            )
        self._balls[b][rows] = balls
        force[rows], stiffness[rows], codes[rows], unloaded[rows] = out[0], out[1], out[2], out[3]

"""The wheel linearised about the preloaded bearings at each speed (docs/model.md section 6, Eqs. 41-45)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._status import Status
from ..bearing import rpm_to_rad_s, solve_load_distribution
from ..system import SystemModel

#: Most speeds of one linearisation (a Campbell grid): a diagram resolves its crossings with a few hundred;
#: each speed costs a load distribution, a quadratic eigenproblem (~1 ms) and the mode tracking, and
#: keeps its mode shapes (26 modes x 13 DOFs, complex): 1e4 speeds is ~10 s and ~100 MB.
MAX_SPEEDS = 10_000


@dataclass(frozen=True)
class LinearSystem:
    """M, C1, G and the speed-dependent K = K1 + bearing blocks, for a grid of speeds.

    ``speeds_rpm`` (n,); ``stiffness`` (n, 13, 13) [N/m, N/rad]; ``bearing`` the load-distribution
    dataset behind it (one configuration per speed); ``system`` the SystemModel.
    """

    system: SystemModel
    speeds_rpm: np.ndarray
    stiffness: np.ndarray = field(repr=False)
    bearing: xr.Dataset = field(repr=False)

    @property
    def speeds_rad_s(self) -> np.ndarray:
        """Omega [rad/s] per speed."""
        return np.array([rpm_to_rad_s(s) for s in self.speeds_rpm])

    def damping(self, index: int) -> np.ndarray:
        """C1 + Omega G at speed ``index`` [N s/m]."""
        return self.system.damping + self.speeds_rad_s[index] * self.system.gyroscopic


def linearize(
    params: Parameters | None = None,
    speeds_rpm: Sequence[float] | np.ndarray = (0.0, 5000.0),
    *,
    preload: float | None = None,
    formulation: str | None = None,
) -> LinearSystem:
    """Linearise the wheel at each speed: K_b = -df/du of one bearing at its preloaded state u_o
    (centrifugal and gyroscopic ball loads and film at that speed), the full 5x5 matrix under
    ``consistent`` and its finite-difference diagonal under ``paper`` (docs/model.md section 6), put
    into K1 through both bearing transforms. Gravity does not enter: the linearisation is about
    the preload state, as in the paper.

    Parameters
    ----------
    params : Parameters, optional
        the wheel (default: ``Parameters()``, the paper's wheel; waviness does not enter the linear model).
    speeds_rpm : sequence of float
        the speeds [rpm] to linearise at.
    preload : float, optional
        overrides operation.preload [N].
    formulation : str, optional
        overrides model.formulation.

    Returns
    -------
    LinearSystem
        M, C1, G and the speed-dependent stiffness K (n, 13, 13), with the bearing solutions behind
        it.

    Raises
    ------
    ValueError
        an empty or multi-dimensional speed list.
    RuntimeError
        a bearing load distribution that does not converge at some speed.
    """
    params = params or Parameters()
    params = params.with_values("model", formulation=formulation).with_values("operation", preload=preload)
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    if speeds.ndim != 1 or speeds.size == 0:
        raise InputError(f"speeds_rpm has shape {speeds.shape}: must be a non-empty list of speeds")
    if speeds.size > MAX_SPEEDS:
        raise InputError(f"speeds_rpm has {speeds.size} speeds: more than the limit of {MAX_SPEEDS} (MAX_SPEEDS)")
    bearing = solve_load_distribution(params, speed_rpm=speeds)
    failed = np.nonzero(bearing.status.values != Status.CONVERGED)[0]
    if failed.size:
        raise RuntimeError(
            f"bearing load distribution failed at {speeds[failed]} rpm: {bearing.status_message.values[failed[0]]}"
        )
    system = SystemModel.from_parameters(params)
    stiffness = system.stiffness[None] + system.bearing_stiffness_blocks(bearing.linear_stiffness.values)
    return LinearSystem(system, speeds, stiffness, bearing)

"""The load distribution's kernels launched on a tiny case, registered with the compile phase
(_progress.compile_phase), which names Taichi's compilation before a run's first launch."""

from __future__ import annotations

from .._progress import register_kernel_set
from ._load_distribution import bearing_force, solve_load_distribution


def _warm_load_distribution() -> None:
    solved = solve_load_distribution(load=[0.0, 0.0, 50.0, 0.0, 0.0])  # the solve kernel
    bearing_force(solved.displacement.values[0])  # the evaluate kernel


register_kernel_set("load_distribution", _warm_load_distribution)

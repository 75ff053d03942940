"""The integrator's kernels launched on a tiny case, one set per inner-solve mode, registered with the
compile phase (_progress.compile_phase), which names Taichi's compilation before a run's first launch."""

from __future__ import annotations

import functools

from .._progress import register_kernel_set
from ._simulate import simulate


def _warm_integrator(inner_solves: str) -> None:
    # one sample of the default wheel: the screen's and the integrator's kernels
    simulate(t_end=1e-4, sample_rate=1e4, steady_start_state=False, inner_solves=inner_solves)


for _mode in ("one-step", "converged"):
    register_kernel_set(f"integrator {_mode}", functools.partial(_warm_integrator, _mode))

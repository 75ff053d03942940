"""``ti``, imported only after the runtime is up (see mwa_kernels._runtime)."""

from .._runtime import ensure_runtime

ensure_runtime()

import taichi as ti  # noqa: E402  (after the runtime, on purpose)

__all__ = ["ti"]

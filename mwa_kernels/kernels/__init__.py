"""Taichi kernels and functions (the production path).

Importing this subpackage starts the Taichi runtime (mwa_kernels._runtime.ensure_runtime): the
structs below are typed with the runtime's float type at definition, so they must not be built
before ti.init. The top-level package never imports it at import time; the host API does, lazily,
at the first solve.
"""

from .._runtime import ensure_runtime as _ensure_runtime

_ensure_runtime()

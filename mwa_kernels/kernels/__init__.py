"""Taichi kernels and functions (the production path).

Every module here but ``_layout`` imports Taichi through ``_taichi``, which starts the runtime first:
the structs are typed with the runtime's float type when they are defined, so they must not be
built before ti.init. The host API imports them lazily, at the first solve: the public names below
are resolved at first access (``from ..kernels import load_distribution_kernels`` inside the function
that solves), so importing this package starts nothing.
"""

import importlib as _importlib

__all__ = ["load_distribution_kernels"]

# public name -> the kernel module that defines it, imported at the first access (module docstring)
_LAZY = {"load_distribution_kernels": "_load_distribution"}


def __getattr__(name: str):
    """A public name of the kernels, its module imported (and Taichi started) at the first access."""
    if name in _LAZY:
        return getattr(_importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

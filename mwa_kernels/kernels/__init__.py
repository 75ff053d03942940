"""Taichi kernels and functions (the production path).

Every module here but ``_layout`` imports Taichi through ``_taichi``, which starts the runtime first:
the structs are typed with the runtime's float type when they are defined, so they must not be
built before ti.init. The host API imports them lazily, at the first solve.
"""

"""Nonlinear time response of the wheel (docs/model.md section 7), its settings' validation and the
physical screen every entry point uses."""

from ..system import CHANNELS  # the wheel's channels (a structure's layout adds its own after them)
from . import _warm_up  # noqa: F401  (registers the kernel sets with the compile phase)
from ._screen import SCREEN_INSTANTS, ScreenResult, physical_screen
from ._settings import MAX_DT, MAX_STEPS, MEMORY_BUDGET, MIN_DT, check_structure_step, check_time_settings
from ._simulate import DEFAULT_DT, simulate
from ._start import STATIC_TOLERANCE, solve_static, static_equilibrium, steady_start

__all__ = [
    "CHANNELS",
    "DEFAULT_DT",
    "MAX_DT",
    "MAX_STEPS",
    "MEMORY_BUDGET",
    "MIN_DT",
    "SCREEN_INSTANTS",
    "STATIC_TOLERANCE",
    "ScreenResult",
    "check_structure_step",
    "check_time_settings",
    "physical_screen",
    "simulate",
    "solve_static",
    "static_equilibrium",
    "steady_start",
]

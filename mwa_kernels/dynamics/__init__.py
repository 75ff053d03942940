"""Nonlinear time response of the wheel (MODEL.md section 7)."""

from ._simulate import CHANNELS, DEFAULT_DT, simulate
from ._start import static_equilibrium, steady_start

__all__ = ["CHANNELS", "DEFAULT_DT", "simulate", "static_equilibrium", "steady_start"]

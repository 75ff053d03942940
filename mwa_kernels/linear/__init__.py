"""Linearised wheel: Campbell diagram, whirl, critical speeds, harmonic response, the interface's
impedance and apparent mass (docs/model.md sections 6 and 17)."""

from ._apparent_mass import apparent_mass, coupled_interface_load, interface_impedance
from ._campbell import (
    Campbell,
    excitation_lines,
    line_multiples,
    modal_analysis,
    wheel_excitation_lines,
    wheel_line_names,
)
from ._harmonic import harmonic_response, imbalance_response
from ._linearize import MAX_SPEEDS, LinearSystem, linearize
from ._modal import mac, quadratic_eigen

__all__ = [
    "Campbell",
    "LinearSystem",
    "MAX_SPEEDS",
    "apparent_mass",
    "coupled_interface_load",
    "excitation_lines",
    "harmonic_response",
    "imbalance_response",
    "interface_impedance",
    "line_multiples",
    "linearize",
    "mac",
    "modal_analysis",
    "quadratic_eigen",
    "wheel_excitation_lines",
    "wheel_line_names",
]

"""Steady-state line amplitudes without time integration (docs: mwa_kernels/steady/_balance.py).

``harmonic_balance``: the quasi-periodic response of the nonlinear wheel with waviness on the torus of the
cage and outer-race angles, and the ball spin as a third angle where a ball is wavy; ``steady_lines``: its
catalogue lines in the layout of the study's ``response`` analysis; ``first_order_gains`` and
``first_order_lines``: the line gains per unit amplitude of each race or ball harmonic about the static
equilibrium, and their sum over many wheels (tolerance design).
"""

from ._balance import DEFAULT_BALANCE_TOLERANCE, DEFAULT_MAX_ITERATIONS, SteadyState, harmonic_balance
from ._gains import (
    first_order_gains,
    first_order_lattice,
    first_order_lines,
    first_order_study_lines,
    lines_named,
    named_points,
    wheel_first_order_lines,
)
from ._lattice import (
    choose_grid,
    choose_harmonics,
    choose_spin_grid,
    choose_spin_harmonics,
    harmonic_indices,
    torus_harmonics,
)
from ._lines import line_harmonics, steady_lines
from ._torus import TorusBearings, torus_angles

__all__ = [
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_BALANCE_TOLERANCE",
    "SteadyState",
    "TorusBearings",
    "choose_grid",
    "choose_spin_grid",
    "choose_spin_harmonics",
    "first_order_gains",
    "first_order_lattice",
    "lines_named",
    "named_points",
    "wheel_first_order_lines",
    "first_order_lines",
    "first_order_study_lines",
    "choose_harmonics",
    "harmonic_balance",
    "harmonic_indices",
    "line_harmonics",
    "steady_lines",
    "torus_angles",
    "torus_harmonics",
]

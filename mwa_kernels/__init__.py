"""mwa_kernels: nonlinear vibration analysis of moment wheel assemblies on ball bearings.

The model is that of Wang, Han, Luo and Qing (J. Sound Vib. 406, 2017), restated in MODEL.md.
Importing the package does not start Taichi; the first solve does (see ``ensure_runtime``).
"""

from ._config_io import dump_parameters, load_parameters, parameters_from_toml, parameters_to_toml
from ._params import (BearingGeometry, Harmonic, Lubricant, Material, ModelOptions, Operation, Parameters,
                      Waviness, Wheel)
from ._runtime import ensure_runtime, runtime_info
from .bearing import (ball_kinematics, bearing_force, film_coefficient, hertz_contact, solve_load_distribution)

__version__ = "0.1.0"

__all__ = [
    "BearingGeometry", "Harmonic", "Lubricant", "Material", "ModelOptions", "Operation", "Parameters",
    "Waviness", "Wheel", "dump_parameters", "load_parameters", "parameters_from_toml", "parameters_to_toml",
    "ensure_runtime", "runtime_info", "ball_kinematics", "film_coefficient", "hertz_contact",
    "solve_load_distribution", "bearing_force", "__version__",
]

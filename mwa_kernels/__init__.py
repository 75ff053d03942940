"""mwa_kernels: nonlinear vibration analysis of moment wheel assemblies on ball bearings.

The model is that of Wang, Han, Luo and Qing (J. Sound Vib. 406, 2017), restated in docs/model.md.
Importing the package does not start Taichi; the first solve does (see ``ensure_runtime``).

The subpackages are attributes of the package, imported at first use: ``mk.bearing`` (per-ball
bearing physics), ``mk.system`` (the 13-DOF matrices, interface loads), ``mk.linear`` (Campbell
diagram, harmonic response), ``mk.dynamics`` (time integration), ``mk.spectra`` (spectra, line
catalogue, line fit, PSD), ``mk.study`` (study files, runs, sensitivity and tolerance statistics),
``mk.io`` (NetCDF and tables), ``mk.disturbance`` (the harmonic disturbance model), ``mk.plotting``
(figures), ``mk.steady`` (steady-state line amplitudes by harmonic balance), ``mk.tolerance``
(tolerance design), ``mk.identify`` (a wheel from a test campaign), ``mk.export`` (the wheel model for
Basilisk, s2e-core, 42, ROSS and as a plain table) and ``mk.report`` (a self-contained HTML report of a
result). None of them starts Taichi when imported.
"""

import importlib as _importlib

from ._config_io import dump_parameters, load_parameters, parameters_from_toml, parameters_to_toml
from ._errors import InputError
from ._params import (
    BearingGeometry,
    Harmonic,
    Lubricant,
    Material,
    ModelOptions,
    Operation,
    Parameters,
    ResponsePoint,
    Structure,
    StructureMode,
    Waviness,
    Wheel,
)
from ._runtime import ensure_runtime, runtime_info
from ._status import Status
from ._version import __version__
from .bearing import ball_kinematics, bearing_force, film_coefficient, hertz_contact, solve_load_distribution

#: The public subpackages, imported lazily on first attribute access (``mk.linear``).
SUBPACKAGES = (
    "bearing",
    "system",
    "linear",
    "dynamics",
    "spectra",
    "study",
    "io",
    "disturbance",
    "plotting",
    "steady",
    "tolerance",
    "identify",
    "export",
    "report",
)

__all__ = [
    "InputError",
    "BearingGeometry",
    "Harmonic",
    "Lubricant",
    "Material",
    "ModelOptions",
    "Operation",
    "Parameters",
    "ResponsePoint",
    "Structure",
    "StructureMode",
    "Waviness",
    "Wheel",
    "dump_parameters",
    "load_parameters",
    "parameters_from_toml",
    "parameters_to_toml",
    "ensure_runtime",
    "runtime_info",
    "ball_kinematics",
    "film_coefficient",
    "hertz_contact",
    "solve_load_distribution",
    "bearing_force",
    "Status",
    "__version__",
    *SUBPACKAGES,  # imported at first use
]


def __getattr__(name: str):
    """``mk.linear`` and the other subpackages, imported on first use (none of them starts Taichi)."""
    if name in SUBPACKAGES:
        module = _importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(SUBPACKAGES))

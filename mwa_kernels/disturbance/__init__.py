"""The empirical harmonic disturbance model of a reaction wheel (Masterson, Miller and Grogan,
J. Sound Vib. 249(3), 2002), fitted to a simulated run-up; docs/model.md section "Interface loads and
disturbance model". Pure numpy/xarray: no Taichi, no file I/O."""

from ._harmonic_model import (
    AMPLITUDE_UNITS,
    COEFFICIENT_UNITS,
    FAMILIES,
    RATIO_RTOL,
    TABLE_COLUMNS,
    DisturbanceModel,
    fit_disturbance_model,
    is_disturbance_model,
)

__all__ = [
    "AMPLITUDE_UNITS",
    "COEFFICIENT_UNITS",
    "FAMILIES",
    "RATIO_RTOL",
    "TABLE_COLUMNS",
    "DisturbanceModel",
    "fit_disturbance_model",
    "is_disturbance_model",
]

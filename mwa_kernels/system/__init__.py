"""The 13-DOF flywheel / spindle / bracket model (docs/model.md sections 5-6, paper Eqs. 25-40) and the
interface loads it puts into the fixed base."""

from ._model import (
    BEARING_CHANNELS,
    CHANNEL_UNITS,
    CHANNELS,
    DOF_NAMES,
    DOF_UNITS,
    FLYWHEEL,
    INTERFACE_CHANNELS,
    SPINDLE,
    SystemModel,
    bearing_transforms,
    imbalance_load,
    rigid_body_modes,
)

__all__ = [
    "BEARING_CHANNELS",
    "CHANNELS",
    "CHANNEL_UNITS",
    "DOF_NAMES",
    "DOF_UNITS",
    "FLYWHEEL",
    "INTERFACE_CHANNELS",
    "SPINDLE",
    "SystemModel",
    "bearing_transforms",
    "imbalance_load",
    "rigid_body_modes",
]

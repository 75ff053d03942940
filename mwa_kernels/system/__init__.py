"""The 13-DOF flywheel / spindle / bracket model (docs/model.md sections 5-6, paper Eqs. 25-40) and the
interface loads it puts into the fixed base. Its coordinates, channels and record, and every size that
follows from them, are the state layout's (``StateLayout``, ``WHEEL_LAYOUT``: system/_layout.py)."""

from ._layout import BEARING_CHANNELS, INTERFACE_CHANNELS, RECORD_PARTS, WHEEL_LAYOUT, StateLayout
from ._model import (
    CHANNEL_UNITS,
    CHANNELS,
    DOF_NAMES,
    DOF_UNITS,
    FLYWHEEL,
    SPINDLE,
    SystemModel,
    bearing_transforms,
    common_layout,
    imbalance_load,
    interface_reference_z,
    rigid_body_modes,
)
from ._structure import StructureModel, motion_channels, structure_attrs

__all__ = [
    "BEARING_CHANNELS",
    "CHANNELS",
    "CHANNEL_UNITS",
    "DOF_NAMES",
    "DOF_UNITS",
    "FLYWHEEL",
    "INTERFACE_CHANNELS",
    "RECORD_PARTS",
    "SPINDLE",
    "StateLayout",
    "SystemModel",
    "WHEEL_LAYOUT",
    "StructureModel",
    "bearing_transforms",
    "common_layout",
    "interface_reference_z",
    "motion_channels",
    "imbalance_load",
    "rigid_body_modes",
    "structure_attrs",
]

"""The 13-DOF flywheel / spindle / bracket model (MODEL.md section 5, paper Eqs. 25-40)."""

from ._model import DOF_NAMES, SystemModel, bearing_transforms

__all__ = ["DOF_NAMES", "SystemModel", "bearing_transforms"]

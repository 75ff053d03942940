"""Physical screening of a study's configurations before the time integration (hostile inputs):
the physical screen every entry point uses (dynamics/_screen.py: the quasi-static preload, the
waviness frozen over a cage revolution, the static equilibrium under gravity), run over the study's
valid configurations in blocks, its findings reported like an invalid input."""

from __future__ import annotations

from .._errors import InputError
from ..dynamics import SCREEN_INSTANTS, physical_screen
from ._design import Design

__all__ = ["SCREEN_BLOCK", "SCREEN_INSTANTS", "screen"]

#: Configurations screened together: SCREEN_INSTANTS kernel rows each (~33,000, a few MB), and the fewer
#: the blocks, the fewer the repeats of the preload and static solves that a block's wheels share.
SCREEN_BLOCK = 4096


def screen(design: Design, *, block: int = SCREEN_BLOCK, waviness: bool = True) -> dict[int, str]:
    """config -> reason for every configuration (not already invalid) that fails the physical screen
    (``physical_screen``; ``waviness``: the study runs with its waviness), in blocks of ``block``
    configurations so that memory stays bounded for any study size."""
    if block < 1:
        raise InputError(f"block = {block!r} is out of range: must be >= 1")
    index = [c for c in range(len(design.params)) if c not in design.invalid]
    found: dict[int, str] = {}
    for first in range(0, len(index), block):
        members = index[first : first + block]
        result = physical_screen([design.params[c] for c in members], waviness=waviness)
        found.update({members[k]: reason for k, reason in result.reasons.items()})
    return found

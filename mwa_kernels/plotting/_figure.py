"""The one way a figure is saved (save_figure). Which figure a result dataset gets by kind (``mwa plot``),
and the reductions it needs (a sensitivity map, tolerance statistics: the study layer's), is the command
line's (_cli_plot.py): plotting draws what it is given and imports no analysis layer."""

from __future__ import annotations

import os
from pathlib import Path

_DPI = 120


def save_figure(fig, path: str | os.PathLike, dpi: int = _DPI) -> Path:
    """Save ``fig`` (a Figure, or a SubFigure: through its parent) to ``path`` as every file of the package
    is written (io.atomic_output: under a temporary name renamed at the end, nothing but a regular file
    replaced, a full disk said and no partial file left); the format is the extension's (PNG without
    one), since the temporary name has none: the figure writer of the output registry (io.write_figure)."""
    from ..io import write_figure

    return write_figure(fig, path, dpi)

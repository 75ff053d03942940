"""Exports of a wheel model into the tools that consume one: Basilisk's reaction-wheel parameters, s2e-core's
RW jitter tables, 42's wheel file, ROSS's bearing elements, and a plain table with units (docs/export.md).
Each format is an entry of the one writer registry (io.writers, registered when this package is imported);
each writes an ``ExportSource`` (export_source: a run-up result, a disturbance dataset, or a parameter
file with speeds), and every file it writes states the wheel, the speeds, the model version and the unit
of every quantity, and warns of the lines whose C_i was fitted across a resonance."""

from __future__ import annotations

import os
from pathlib import Path

from .._errors import InputError
from ..io import register_writer
from . import _basilisk, _fortytwo, _ross, _s2e, _table
from ._files import MARK, ExportFormat
from ._source import ExportSource, export_source

#: The export formats, by name (``mwa export --to``).
FORMATS: dict[str, ExportFormat] = {
    f.name: f for f in (_basilisk.FORMAT, _s2e.FORMAT, _fortytwo.FORMAT, _ross.FORMAT, _table.FORMAT)
}


def _is_source(obj) -> bool:
    return isinstance(obj, ExportSource)


for _format in FORMATS.values():
    if _format.name != "csv":  # the registry's csv writer takes an export source (its to_table) already
        register_writer(
            _format.name,
            suffixes=(),
            accepts=("an export source (export.export_source)", _is_source),
            write=_format.write,
            description=_format.description,
        )


def export(source: ExportSource, format: str, path: str | os.PathLike) -> tuple[Path, ...]:
    """Write ``source`` in ``format`` to ``path`` through the writer registry (io.write).

    Parameters
    ----------
    source : ExportSource
        what to export (export_source).
    format : str
        one of FORMATS.
    path : str or os.PathLike
        the file to write (a directory for s2e); companion files go beside it.

    Returns
    -------
    tuple of pathlib.Path
        every file written, the named one (or the directory's first file) first.

    Raises
    ------
    ValueError
        an unknown format, a source the format cannot write, or a companion file in the way.
    """
    from ..io import write

    if format not in FORMATS:
        raise InputError(f"--to {format!r} is not an export format: must be one of {list(FORMATS)}")
    if not isinstance(source, ExportSource):
        raise InputError(f"source is a {type(source).__name__}: must be an ExportSource (export_source)")
    path = Path(path)
    write(source, path, format=format)
    return FORMATS[format].files(path)


__all__ = ["FORMATS", "MARK", "ExportFormat", "ExportSource", "export", "export_source"]

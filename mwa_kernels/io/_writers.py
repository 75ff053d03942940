"""The one registry of output writers: each format (a name, the file suffixes it owns, what it writes and
its write function) is one entry, and whatever writes a result file picks its writer here, by the path's
suffix (``writer_for``) or by the format's name (``write(obj, path, format=...)``). Every writer writes as
every file of the package is written (io.atomic_output: under a temporary name renamed at the end).

Adding a format (the exports to Basilisk, s2e-core, 42 and ROSS, export/, and the HTML report, report/,
are entries of this kind): write ``write(obj, path) -> pathlib.Path`` in a module of its own (under io/,
or in the layer whose objects it exports, which then registers it on import), and register it::

    register_writer(
        "ross",
        suffixes=(".ross.json",),  # the suffixes it owns; () where it shares one: then chosen by name only
        accepts=("xarray.Dataset", lambda obj: isinstance(obj, xr.Dataset)),
        write=write_ross,
        description="the rotor model as ROSS reads it",
    )

A suffix belongs to one writer (a second registration is refused); a compound suffix (".ross.json") is
matched before its last part (".json"). ``write(obj, path, format="ross")`` then writes it, and a command
that takes an output path asks ``writer_for(path)`` which format that path means.

The layers above io register their writers when imported; so that every lookup sees them all, the registry
first imports the modules named by the entry points of the group ``mwa_kernels.writers`` (pyproject.toml:
this package's export and report layers, and any other installed package's writers).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .._errors import InputError


@dataclasses.dataclass(frozen=True)
class Writer:
    """One output format.

    Attributes
    ----------
    name : str
        the format's name ("netcdf", "csv", "figure", ...).
    suffixes : tuple of str
        the file suffixes it owns, lower case with the dot (the first is its usual one); () for a format
        chosen by name only.
    what : str
        what it writes, for messages ("an xarray.Dataset").
    accepts : callable
        ``accepts(obj)``: whether it can write ``obj``.
    write : callable
        ``write(obj, path)`` -> pathlib.Path, the path written.
    description : str
        the format in a line.
    """

    name: str
    suffixes: tuple[str, ...]
    what: str
    accepts: Callable[[Any], bool]
    write: Callable[[Any, Path], Path]
    description: str = ""


_WRITERS: dict[str, Writer] = {}
#: The entry-point group whose modules register writers when imported (the layers above io).
PLUGIN_GROUP = "mwa_kernels.writers"
_PLUGINS_LOADED = False


def _load_plugins() -> None:
    """Import the modules of the ``PLUGIN_GROUP`` entry points once: each registers its writers. An
    entry point is discovery, not a dependency of io: the registry stays the one place formats are listed
    while the code that writes them stays in the layer of the objects it writes."""
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    from importlib.metadata import entry_points

    for point in entry_points(group=PLUGIN_GROUP):
        point.load()


def register_writer(
    name: str,
    *,
    suffixes: tuple[str, ...],
    accepts: tuple[str, Callable[[Any], bool]],
    write: Callable[[Any, Path], Path],
    description: str = "",
) -> Writer:
    """Add the output format ``name`` to the registry.

    Parameters
    ----------
    name : str
        the format's name.
    suffixes : tuple of str
        the file suffixes it owns (".nc"; compound ones such as ".ross.json" allowed).
    accepts : tuple
        (what it writes, for messages; ``accepts(obj)`` -> bool).
    write : callable
        ``write(obj, path)`` -> pathlib.Path.
    description : str
        the format in a line.

    Returns
    -------
    Writer
        the entry.

    Raises
    ------
    ValueError
        a name already registered, a suffix without its leading dot, or one another writer owns.
    """
    if name in _WRITERS:
        raise InputError(f"writer {name!r} is registered already")
    suffixes = tuple(s.lower() for s in suffixes)
    for suffix in suffixes:
        if not suffix.startswith(".") or len(suffix) < 2:
            raise InputError(f"writer {name!r}: suffix {suffix!r} must start with a dot, e.g. '.nc'")
        owner = next((w.name for w in _WRITERS.values() if suffix in w.suffixes), None)
        if owner is not None:
            raise InputError(f"writer {name!r}: suffix {suffix!r} is the {owner!r} writer's already")
    what, test = accepts
    entry = Writer(name, suffixes, what, test, write, description)
    _WRITERS[name] = entry
    return entry


def writers() -> tuple[Writer, ...]:
    """Every registered writer, in the order of registration.

    Returns
    -------
    tuple of Writer
        the registry's entries.
    """
    _load_plugins()
    return tuple(_WRITERS.values())


def writer(name: str) -> Writer:
    """The writer of the format ``name``.

    Parameters
    ----------
    name : str
        a registered format's name.

    Returns
    -------
    Writer
        its entry.

    Raises
    ------
    ValueError
        no such format, naming the registered ones.
    """
    _load_plugins()
    if name not in _WRITERS:
        raise InputError(f"format = {name!r} is not an output format: must be one of {sorted(_WRITERS)}")
    return _WRITERS[name]


def writer_for(path: str | os.PathLike) -> Writer | None:
    """The writer whose suffix ``path`` ends in (case-insensitive; the longest suffix that matches), or None.

    Parameters
    ----------
    path : str or os.PathLike
        an output path.

    Returns
    -------
    Writer or None
        the writer that owns the path's suffix; None if none does.
    """
    _load_plugins()
    name = Path(path).name.lower()
    matches = [(len(s), w) for w in _WRITERS.values() for s in w.suffixes if name.endswith(s) and len(name) > len(s)]
    return max(matches, key=lambda m: m[0])[1] if matches else None


def write(obj: Any, path: str | os.PathLike, format: str | None = None) -> Path:
    """Write ``obj`` to ``path`` with the writer of ``format`` (default: the one the path's suffix names).

    Parameters
    ----------
    obj : Any
        what to write (a Dataset, a DataFrame, a Figure, ...: the writer's).
    path : str or os.PathLike
        the file.
    format : str, optional
        a registered format's name.

    Returns
    -------
    pathlib.Path
        the path written.

    Raises
    ------
    ValueError
        an unknown format, a path whose suffix no writer owns (without ``format``), or ``obj`` that the
        writer does not write.
    """
    path = Path(path)
    _load_plugins()
    entry = writer(format) if format is not None else writer_for(path)
    if entry is None:
        known = ", ".join(f"{w.name} ({' '.join(w.suffixes)})" for w in _WRITERS.values() if w.suffixes)
        raise InputError(
            f"{path}: no output format has the suffix {path.suffix!r}: use one of {known}, or name the format"
        )
    if not entry.accepts(obj):
        raise InputError(f"{path}: the {entry.name} writer writes {entry.what}, not a {type(obj).__name__}")
    return entry.write(obj, path)


def _is_dataset(obj: Any) -> bool:
    import xarray as xr

    return isinstance(obj, xr.Dataset)


def _is_table(obj: Any) -> bool:
    """A DataFrame, or an object that gives one (``to_table()``: an export source, export.ExportSource)."""
    import pandas as pd

    return isinstance(obj, pd.DataFrame) or callable(getattr(obj, "to_table", None))


def _is_figure(obj: Any) -> bool:
    return callable(getattr(getattr(obj, "figure", obj), "savefig", None))


def write_figure(fig, path: str | os.PathLike, dpi: int = 120) -> Path:
    """Save ``fig`` (a matplotlib Figure, or a SubFigure: through its parent) to ``path`` as every file of
    the package is written (atomic_output: under a temporary name renamed at the end, nothing but a
    regular file replaced, a full disk said and no partial file left); the format is the extension's
    (matplotlib's default, PNG, without one), since the temporary name has none.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        the figure.
    path : str or os.PathLike
        the file.
    dpi : int
        resolution of raster formats [dots per inch].

    Returns
    -------
    pathlib.Path
        the path written.
    """
    from matplotlib import rcParams

    from ._netcdf import atomic_output

    path = Path(path)
    fmt = path.suffix[1:].lower() or rcParams["savefig.format"]
    with atomic_output(path) as tmp:
        getattr(fig, "figure", fig).savefig(tmp, dpi=dpi, format=fmt)
    return path


def _write_netcdf(ds, path: Path) -> Path:
    from ._netcdf import write_dataset

    return write_dataset(ds, path)


def _write_csv(table, path: Path) -> Path:
    import pandas as pd

    from ._tables import write_table

    return write_table(table if isinstance(table, pd.DataFrame) else table.to_table(), path)


register_writer(
    "netcdf",
    suffixes=(".nc", ".nc4", ".netcdf"),
    accepts=("an xarray.Dataset", _is_dataset),
    write=_write_netcdf,
    description="CF-1.8 NetCDF-4 (io.write_dataset): result datasets",
)
register_writer(
    "csv",
    suffixes=(".csv",),
    accepts=("a pandas.DataFrame (or an object with to_table())", _is_table),
    write=_write_csv,
    description="CSV (io.write_table): result tables, and an export's harmonic disturbance table with its units "
    "(mwa export --to csv)",
)
register_writer(
    "figure",
    suffixes=(".png", ".pdf", ".svg", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp"),
    accepts=("a matplotlib Figure", _is_figure),
    write=write_figure,
    description="a figure in the format its suffix names (matplotlib's savefig)",
)

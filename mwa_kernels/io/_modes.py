"""Read a mounting structure's modes at the interface point from a table (docs/model.md section 17):
CSV with one header row, or NetCDF, columns ``frequency_hz``, ``damping_ratio``, ``modal_mass``
(optional, default 1: mass-normalised shapes) and the shape ``x, y, z, rx, ry`` (interface motion per
unit modal coordinate [m, rad]). An FE model's modes reach the package this way: its eigenvectors at the
interface grid, one row per mode. The rows become ``structure.mode`` tables, which the parameter objects
check (their ranges, the shape's length); here only the file's form is checked."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .._errors import InputError

#: The columns of a modes table: the mode's own values, then its shape at the interface point.
MODE_COLUMNS = ("frequency_hz", "damping_ratio", "modal_mass")
SHAPE_COLUMNS = ("x", "y", "z", "rx", "ry")
_REQUIRED = ("frequency_hz", "damping_ratio") + SHAPE_COLUMNS
#: Most modes a table may hold: a structure's modes at one interface up to a few kHz are tens to a few
#: hundred; each is a coordinate of the coupled model's state.
MAX_MODES = 500


def read_modes(path: str | Path, label: str = "modes_file") -> list[dict]:
    """The modes of the table at ``path`` as ``{frequency_hz, damping_ratio, modal_mass, shape}`` dicts,
    one per row (CSV: any delimiter the csv module sniffs; ``.nc``: a variable per column, one dimension).

    Parameters
    ----------
    path : str or Path
        the CSV or NetCDF table.
    label : str
        what the file is, in the messages (the parameter file's key).

    Returns
    -------
    list of dict
        one ``{frequency_hz [Hz], damping_ratio, modal_mass [kg], shape [x, y, z (m), rx, ry (rad)]}`` per mode.

    Raises
    ------
    FileNotFoundError
        no file at ``path``.
    ValueError
        a missing column, a cell that is not a number, no rows or more than MAX_MODES, naming ``label``,
        the file and the column.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{label} = {str(path)!r}: no such file")
    columns = _read_netcdf(path, label) if path.suffix.lower() in (".nc", ".nc4", ".cdf") else _read_csv(path, label)
    missing = [c for c in _REQUIRED if c not in columns]
    if missing:
        raise InputError(
            f"{label} {path.name}: missing column(s) {', '.join(missing)} (has {', '.join(columns) or 'none'}; "
            f"needs {', '.join(_REQUIRED)}, optionally modal_mass)"
        )
    n = len(columns["frequency_hz"])
    if not 1 <= n <= MAX_MODES:
        raise InputError(f"{label} {path.name}: {n} modes: must hold 1 to {MAX_MODES}")
    modal_mass = columns.get("modal_mass", np.ones(n))
    return [
        {
            "frequency_hz": float(columns["frequency_hz"][j]),
            "damping_ratio": float(columns["damping_ratio"][j]),
            "modal_mass": float(modal_mass[j]),
            "shape": [float(columns[c][j]) for c in SHAPE_COLUMNS],
        }
        for j in range(n)
    ]


def _read_csv(path: Path, label: str) -> dict[str, np.ndarray]:
    text = path.read_text(encoding="utf-8-sig")
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{label} {path.name}: empty (needs a header row and one row per mode)")
    try:
        dialect = csv.Sniffer().sniff(lines[0], delimiters=",;\t ")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(lines, dialect))
    header = [h.strip() for h in rows[0]]
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        values = []
        for i, row in enumerate(rows[1:], start=2):
            cell = row[k].strip() if k < len(row) else ""
            try:
                values.append(float(cell))
            except ValueError:
                raise InputError(f"{label} {path.name}: row {i}, column {name!r} = {cell!r} is not a number") from None
        out[name] = np.array(values)
    return out


def _read_netcdf(path: Path, label: str) -> dict[str, np.ndarray]:
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            out = {}
            for name, var in ds.variables.items():
                if var.ndim == 1 and np.issubdtype(var.dtype, np.number):
                    out[str(name)] = np.asarray(var.values, float)
            return out
    except (OSError, ValueError) as exc:
        raise InputError(f"{label} {path.name}: not a readable NetCDF file ({exc})") from None

"""Reading and writing measured time records (a test campaign's interface loads, docs/campaign.md): named
columns of samples from a CSV, NetCDF, MATLAB .mat (v5 or v7.3) or plain HDF5 file, as stored (no unit
conversion: ``UNITS`` and ``unit_scale`` give the factors the caller applies), and the unit tables of the
campaign channels. File formats only: what a campaign makes of its records is identify/_campaign.py.

Formats (``RECORD_FORMATS``; from the suffix unless given: .csv .txt .dat csv, .nc netcdf, .mat mat,
.h5 .hdf5 hdf5):

- **csv**: text (UTF-8, with or without the byte-order mark of Excel's "CSV UTF-8"; else read as Latin-1),
  one header row naming the columns (names stripped of surrounding whitespace, matched exactly), then one
  sample per row. ``#`` comment lines and blank lines may stand anywhere (a test bench writes its settings
  above the header). The delimiter is the one csv.Sniffer finds among comma, semicolon, tab and space (a
  space means any run of whitespace, so aligned columns read); a file of one column has none. With a
  delimiter other than the comma, numbers written with a decimal comma (``0,25``) read too. An empty field
  reads as NaN.
- **netcdf**: one variable per column, all along one dimension (any name; usually time), read with
  netCDF4 as plain numbers (no time decoding; packing with scale_factor/add_offset undone, fill values and
  values outside valid_range read as NaN).
- **mat**: MATLAB v5 (or v4), through scipy.io.loadmat, or v7.3 (HDF5, through h5py), told apart by the
  file itself (an HDF5 file is v7.3), not by its suffix; one variable per column, a row or column vector.
- **hdf5**: one dataset per column, at the root of the file; a file whose root holds no dataset but a
  single group has its columns in that group (named without it); one whose root holds only groups, the
  datasets of those groups, named by their paths. Any dataset may be named by its path (``"group/name"``).

Every error is an InputError whose message starts with ``record <path>:`` and says what is wrong: no
such file, a file that cannot be read as the format tried (and where the format came from), a column
missing (with the columns the record holds), not numeric, not a vector, columns of different lengths, no
samples.
"""

from __future__ import annotations

import csv
import datetime
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._checks import check_choice
from .._errors import InputError
from ._netcdf import atomic_output
from ._tables import write_table

__all__ = [
    "RECORD_FORMATS",
    "UNITS",
    "record_format",
    "record_columns",
    "read_record_columns",
    "write_record_columns",
    "unit_scale",
]

#: The record file formats (the ``format`` of a campaign and of the functions here).
RECORD_FORMATS = ("csv", "netcdf", "mat", "hdf5")
_SUFFIXES = {
    ".csv": "csv",
    ".txt": "csv",
    ".dat": "csv",
    ".nc": "netcdf",
    ".mat": "mat",
    ".h5": "hdf5",
    ".hdf5": "hdf5",
}
_FORMAT_NAMES = {"csv": "CSV", "netcdf": "NetCDF", "mat": "a MATLAB .mat file", "hdf5": "HDF5"}

#: The units of the campaign channels, per kind: the factor from the unit to the package's unit (time s,
#: force N, moment N m, speed rpm).
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "moment": {"N m": 1.0, "N mm": 1e-3, "mN m": 1e-3},
    "speed": {"rpm": 1.0, "Hz": 60.0, "rad/s": 60.0 / (2.0 * math.pi)},
}

_MAT_VERSIONS = ("5", "7.3")
#: MATLAB's rule for a variable name (namelengthmax = 63).
_MATLAB_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
#: The first 128 bytes of a MATLAB v7.3 file's 512-byte user block (the HDF5 file follows it): 116 bytes
#: of text, space-padded; 8 bytes of subsystem-data offset (none: zeros); version 0x0200 and the endian
#: indicator "IM", little-endian. The layout hdf5storage writes and MATLAB's own reader accepts.
_MAT73_USERBLOCK = 512
_MAT73_TAIL = bytes(8) + b"\x00\x02IM"
#: Lines a CSV's delimiter is sniffed on (after the header).
_SNIFF_LINES = 20
_DELIMITERS = ",;\t "


def unit_scale(kind: str, unit: str, *, name: str) -> float:
    """The factor that takes a value in ``unit`` to the package's unit of its ``kind`` (``UNITS``): time
    to s, force to N, moment to N m, speed to rpm.

    Parameters
    ----------
    kind : str
        ``time``, ``force``, ``moment`` or ``speed``.
    unit : str
        the unit, one of ``UNITS[kind]`` (e.g. ``N mm`` for a moment).
    name : str
        the caller's name of the unit, for the message (``campaign.channels.interface_Mx.unit``).

    Returns
    -------
    float
        the factor: a value in ``unit`` times it is the value in s, N, N m or rpm.

    Raises
    ------
    ValueError
        (InputError) an unknown ``kind``, or a ``unit`` not among its units (naming ``name``, the unit and
        the valid ones).
    """
    check_choice("kind", kind, tuple(UNITS))
    return UNITS[kind][check_choice(name, unit, tuple(UNITS[kind]))]


def record_format(path: str | os.PathLike, format: str | None = None) -> str:
    """The format of the record at ``path``: ``format`` where given, else from the file's suffix (.csv
    .txt .dat: csv; .nc: netcdf; .mat: mat; .h5 .hdf5: hdf5; any case).

    Parameters
    ----------
    path : str or os.PathLike
        the record file (it need not exist).
    format : str, optional
        one of RECORD_FORMATS, overriding the suffix.

    Returns
    -------
    str
        one of RECORD_FORMATS.

    Raises
    ------
    ValueError
        (InputError) a ``format`` not among RECORD_FORMATS, or no ``format`` and a suffix that names none.
    """
    if format is not None:
        return check_choice("format", format, RECORD_FORMATS)
    suffix = Path(path).suffix.lower()
    if suffix in _SUFFIXES:
        return _SUFFIXES[suffix]
    known = ", ".join(f"{s} ({f})" for s, f in _SUFFIXES.items())
    raise InputError(
        f"record {os.fspath(path)}: the suffix {suffix or '(none)'!r} names no record format: give the format "
        f"(one of {', '.join(RECORD_FORMATS)}) or use a suffix {known}"
    )


def record_columns(path: str | os.PathLike, *, format: str | None = None) -> tuple[str, ...]:
    """The names of the columns the record at ``path`` holds, in the file's order (CSV: the header; NetCDF:
    the variables; MATLAB: the variables; HDF5: the datasets at the root, or in its single group, or in its
    groups as ``group/name``; in the order of creation where the file keeps it, else by name).

    Parameters
    ----------
    path : str or os.PathLike
        the record file.
    format : str, optional
        one of RECORD_FORMATS; default from the suffix (record_format).

    Returns
    -------
    tuple of str
        the column names.

    Raises
    ------
    ValueError
        (InputError) no such file, or a file that cannot be read as the format.
    """
    return _open(path, format).names


def read_record_columns(
    path: str | os.PathLike, columns: Sequence[str], *, format: str | None = None
) -> dict[str, np.ndarray]:
    """The columns named ``columns`` of the record at ``path``, as stored (no unit conversion): each a
    1-D float64 array, all of one length (a MATLAB or HDF5 row or column vector is flattened). NaN and
    infinite samples are returned as they are (the caller checks them).

    Parameters
    ----------
    path : str or os.PathLike
        the record file.
    columns : sequence of str
        the names of the columns to read (CSV: the header names; else the variable or dataset names).
    format : str, optional
        one of RECORD_FORMATS; default from the suffix (record_format).

    Returns
    -------
    dict of str to numpy.ndarray
        each name of ``columns`` (in their order, each once) to its samples.

    Raises
    ------
    ValueError
        (InputError, each message starting ``record <path>:``) no such file; a file that cannot be read as
        the format; a column that is missing (the message lists the columns the record holds), not
        numeric, or not a vector; columns of different lengths; no samples.
    """
    if (
        isinstance(columns, str)
        or not isinstance(columns, Sequence)
        or not columns
        or not all(isinstance(c, str) for c in columns)
    ):
        raise InputError(f"columns = {columns!r} is not valid: must be a non-empty sequence of column names (str)")
    wanted = list(dict.fromkeys(columns))
    record = _open(path, format)
    missing = [c for c in wanted if c not in record.names and not record.reachable(c)]
    if missing:
        held = f"it holds: {', '.join(record.names)}" if record.names else "it holds no columns"
        quoted = ", ".join(repr(c) for c in missing)
        what = f"column {quoted} is" if len(missing) == 1 else f"columns {quoted} are"
        raise InputError(f"{record.label}: {what} missing ({held})")
    raw = record.read(wanted)
    out = {c: _vector(record.label, c, raw[c]) for c in wanted}
    lengths = {c: a.size for c, a in out.items()}
    if len(set(lengths.values())) > 1:
        said = ", ".join(f"{c} {n}" for c, n in lengths.items())
        raise InputError(f"{record.label}: the columns have different lengths ({said} samples): must be equal")
    if not next(iter(lengths.values())):
        what = f"column {wanted[0]} is" if len(wanted) == 1 else f"columns {', '.join(wanted)} are"
        raise InputError(f"{record.label}: the record holds no samples ({what} empty)")
    return out


def write_record_columns(
    path: str | os.PathLike,
    columns: Mapping[str, Any],
    *,
    format: str | None = None,
    mat_version: str = "5",
) -> Path:
    """Write ``columns`` as a record that read_record_columns reads back to the same float64 arrays, bit
    for bit: CSV (a header row, comma-delimited, shortest exact decimals, NaN as ``NaN``); NetCDF (a
    float64 variable per column along the dimension ``time``); MATLAB (a double column vector per
    variable: v5 through scipy.io.savemat, v7.3 in MATLAB's own layout, so MATLAB's ``load`` reads it: the
    512-byte user block with the ``MATLAB 7.3 MAT-file`` header, then HDF5 datasets stored transposed as
    MATLAB stores them, each with ``MATLAB_class = "double"``); HDF5 (a float64 dataset per column at the
    root, or in the group a ``"group/name"`` says). Written to a temporary name and renamed
    (atomic_output).

    Parameters
    ----------
    path : str or os.PathLike
        the record file.
    columns : mapping of str to array_like
        column name to its samples (1-D, real numbers, all of one length, at least one sample; written as
        float64). A name has no surrounding whitespace nor control characters; CSV: no comma nor double
        quote, not starting with ``#``; NetCDF: no ``/``; MATLAB: a MATLAB variable name (a letter, then
        letters, digits, underscores; at most 63).
    format : str, optional
        one of RECORD_FORMATS; default from the suffix (record_format).
    mat_version : str, optional
        ``"5"`` (default) or ``"7.3"``: the MATLAB file version (for the mat format only).

    Returns
    -------
    pathlib.Path
        the path written.

    Raises
    ------
    ValueError
        (InputError) a bad format, version, column name or column; something other than a writable regular
        file at ``path`` (atomic_output).
    OSError
        a folder that cannot be written, or a full disk.
    """
    fmt = record_format(path, format)
    check_choice("mat_version", mat_version, _MAT_VERSIONS)
    if not isinstance(columns, Mapping) or not columns:
        raise InputError(f"columns is a {type(columns).__name__}: must be a non-empty mapping of name to samples")
    data = {_writable_name(name, fmt): _writable_column(name, values) for name, values in columns.items()}
    lengths = {name: a.size for name, a in data.items()}
    if len(set(lengths.values())) > 1:
        said = ", ".join(f"{c} {n}" for c, n in lengths.items())
        raise InputError(f"columns have different lengths ({said} samples): must be equal")
    path = Path(path)
    if fmt == "csv":
        write_table(pd.DataFrame(data), path)  # through atomic_output itself
        return path
    writer = _write_mat73 if fmt == "mat" and mat_version == "7.3" else _WRITERS[fmt]
    with atomic_output(path) as tmp:
        writer(Path(tmp), data)
    return path


# ---- reading ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Record:
    """An opened record: its ``label`` for messages, the column ``names`` it lists, ``read(names)`` -> each
    name to its raw array (or a text saying what a non-array is), ``reachable(name)``: a name not listed
    that the file still resolves (an HDF5 path)."""

    label: str
    names: tuple[str, ...]
    read: Callable[[list[str]], dict[str, Any]]
    reachable: Callable[[str], bool]


def _open(path: str | os.PathLike, format: str | None) -> _Record:
    """The record at ``path`` opened as its format; the errors of a file that is not there or unreadable."""
    fmt = record_format(path, format)
    label = f"record {os.fspath(path)}"
    path = Path(path)
    if not path.exists():
        raise InputError(f"{label}: no such file")
    if not path.is_file():
        raise InputError(f"{label}: is not a file")
    if path.stat().st_size == 0:
        raise InputError(f"{label}: the file is empty")
    origin = f"format {format!r}" if format is not None else f"format from the suffix {path.suffix}"
    tried = _FORMAT_NAMES[fmt]
    if fmt == "mat":
        tried = "a MATLAB v7.3 .mat file (HDF5)" if _is_hdf5(path) else "a MATLAB v5 .mat file"
    opener = {"csv": _open_csv, "netcdf": _open_netcdf, "mat": _open_mat, "hdf5": _open_hdf5}[fmt]
    return _opened(label, tried, origin, opener, path)


def _opened(label: str, tried: str, origin: str, opener: Callable, path: Path) -> _Record:
    """``opener(path, label)`` -> (names, read, reachable) as a _Record, a library's failure to parse the
    file (on opening or on reading) said as the record's error naming the format tried."""
    names, read, reachable = _unreadable(label, tried, origin, lambda: opener(path, label))
    return _Record(
        label, tuple(names), lambda wanted: _unreadable(label, tried, origin, lambda: read(wanted)), reachable
    )


def _unreadable(label: str, tried: str, origin: str, call: Callable[[], Any]) -> Any:
    """``call()``, its failure (other than an InputError of its own) said as a record that cannot be read."""
    try:
        return call()
    except (InputError, MemoryError):
        raise
    except Exception as exc:  # pandas, netCDF4, scipy.io and h5py fail in many ways on a damaged file: one line
        detail = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise InputError(f"{label}: cannot be read as {tried} ({origin}): {detail}") from None


def _is_hdf5(path: Path) -> bool:
    import h5py

    return bool(h5py.is_hdf5(path))


def _vector(label: str, name: str, value: Any) -> np.ndarray:
    """``value`` (a column as read) as a 1-D float64 array, or the error of a column that is not one."""
    if not isinstance(value, np.ndarray):
        raise InputError(f"{label}: column {name!r} is not numeric (it holds {value})")
    kind = value.dtype.kind
    if kind not in "iuf":
        what = {
            "U": "text",
            "S": "text",
            "O": "text or objects",
            "V": "a structure",
            "b": "booleans",
            "c": "complex numbers",
        }
        raise InputError(f"{label}: column {name!r} is not numeric (it holds {what.get(kind, value.dtype)})")
    if value.ndim == 0:
        raise InputError(f"{label}: column {name!r} holds a single value, not a column of samples")
    if sum(n > 1 for n in value.shape) > 1:
        shape = " x ".join(str(n) for n in value.shape)
        raise InputError(f"{label}: column {name!r} is not a vector (shape {shape}): must be one column of samples")
    return np.ascontiguousarray(value.reshape(-1), dtype=np.float64)


# -- CSV


def _open_csv(path: Path, label: str):
    """(names, read, reachable) of a CSV record: the header and dialect found from the file's first lines;
    the data read by pandas' C parser."""
    encoding, head = _csv_head(path)
    header_index, header, data_lines = _header(head)
    if header is None:
        raise InputError(f"{label}: the file holds no header row (only comments and blank lines)")
    sep, delimiter = _delimiter(label, header, data_lines)
    names = _header_names(header, delimiter)
    seen: dict[str, int] = {}
    for k, name in enumerate(names):
        if name and name in seen:
            raise InputError(f"{label}: the header names column {name!r} twice (columns {seen[name] + 1} and {k + 1})")
        seen[name] = k
    sample = "".join(data_lines)
    decimal = "," if delimiter != "," and "," in sample and "." not in sample else "."

    def read(wanted: list[str]) -> dict[str, Any]:
        if not data_lines:  # a header and nothing after it
            return {c: np.empty(0) for c in wanted}
        # every column is read (not usecols): pandas then refuses a line of more fields than the first. Its
        # default float parser gives the correctly rounded double of each decimal (write_table writes the
        # shortest exact one), so the columns come back bit for bit.
        table = pd.read_csv(
            path,
            sep=sep,
            header=None,
            skiprows=header_index + 1,
            comment="#",
            skip_blank_lines=True,
            skipinitialspace=True,
            decimal=decimal,
            encoding=encoding,
            low_memory=False,
            engine="c",
        )
        if table.shape[1] == len(names) + 1 and table[len(names)].isna().all():
            table = table.drop(columns=len(names))  # a delimiter at the end of each data line, not the header
        if table.shape[1] != len(names):
            raise InputError(
                f"{label}: the header has {len(names)} fields but the first data line {table.shape[1]}: must match"
            )
        out = {}
        for c in wanted:
            column = table[seen[c]]
            if not pd.api.types.is_numeric_dtype(column) or pd.api.types.is_bool_dtype(column):
                _not_numeric_csv(label, path, encoding, header_index, c, column)
            out[c] = column.to_numpy(dtype=np.float64, copy=True)
        return out

    return tuple(n for n in names if n), read, lambda name: False


def _csv_head(path: Path) -> tuple[str, list[str]]:
    """The file's encoding (utf-8-sig, else latin-1: a Windows bench's export) and its first lines, enough
    to find the header and sniff the delimiter."""
    with open(path, "rb") as f:
        raw = f.read(1 << 16)
    if b"\x00" in raw:
        raise ValueError("a binary file, not text")
    encoding = "utf-8-sig"
    try:
        raw.decode(encoding)
    except UnicodeDecodeError as exc:
        # a cut in the middle of a multi-byte character at the end of the chunk is not a wrong encoding
        if exc.start < len(raw) - 4:
            encoding = "latin-1"
    lines: list[str] = []
    data = 0
    with open(path, encoding=encoding, errors="strict", newline="") as f:
        for line in f:
            lines.append(line)
            data += _is_data(line)
            if data > _SNIFF_LINES + 1:  # the header and the lines to sniff
                break
    return encoding, lines


def _is_data(line: str) -> bool:
    """A line that is neither blank nor a ``#`` comment."""
    s = line.strip()
    return bool(s) and not s.startswith("#")


def _header(lines: list[str]) -> tuple[int, str | None, list[str]]:
    """(index of the header line, the header, the data lines after it, at most _SNIFF_LINES)."""
    for k, line in enumerate(lines):
        if _is_data(line):
            return k, line.rstrip("\r\n"), [x.rstrip("\r\n") for x in lines[k + 1 :] if _is_data(x)][:_SNIFF_LINES]
    return len(lines), None, []


def _delimiter(label: str, header: str, data_lines: list[str]) -> tuple[str, str]:
    """(pandas' sep, the delimiter; '' for one column) of a CSV: csv.Sniffer's among comma, semicolon, tab
    and space (a space meaning any run of whitespace, so that aligned columns read)."""
    lines = [header, *data_lines]
    try:
        delimiter = csv.Sniffer().sniff("\n".join(lines), delimiters=_DELIMITERS).delimiter
    except csv.Error:
        # the sniffer wants a delimiter the same number of times on every line: a ragged line (which
        # pandas then names), aligned columns (runs of spaces of varying length) and one column defeat it
        present = [d for d in ",;\t" if all(d in x for x in lines)]
        widths = {len(x.split()) for x in lines}
        if present:
            delimiter = present[0]
        elif not any(d in header for d in ",;\t") and len(widths) == 1 and widths != {1}:
            delimiter = " "
        elif not any(d in header for d in ",;\t") and all(len(x.split()) == 1 for x in data_lines):
            delimiter = ""  # one column (whose name may have spaces in it)
        else:
            raise InputError(
                f"{label}: cannot tell the delimiter of the CSV (comma, semicolon, tab or space) from its header "
                f"and first lines: {header[:80]!r}"
            ) from None
    if delimiter == " ":
        return r"\s+", " "
    # one column: a separator that no number holds, so that a decimal comma still reads
    return (delimiter or "\x1f"), delimiter


def _header_names(header: str, delimiter: str) -> list[str]:
    """The column names of the header row, stripped."""
    if not delimiter:
        return [header.strip().strip('"').strip()]
    if delimiter == " ":
        return [n.strip('"') for n in header.split()]
    return [n.strip() for n in next(csv.reader([header], delimiter=delimiter, skipinitialspace=True))]


def _not_numeric_csv(label: str, path: Path, encoding: str, header_index: int, name: str, column) -> None:
    """Raise the error of a CSV column that does not read as numbers, naming the first such line."""
    numbers = pd.to_numeric(column, errors="coerce")
    bad = np.flatnonzero(numbers.isna().to_numpy() & column.notna().to_numpy())
    if bad.size == 0:  # booleans
        raise InputError(f"{label}: column {name!r} is not numeric (it holds {column.dtype})")
    row = int(bad[0])
    line = None
    with open(path, encoding=encoding, newline="") as f:
        data_row = -1
        for k, text in enumerate(f):
            if k > header_index and _is_data(text):
                data_row += 1
                if data_row == row:
                    line = k + 1
                    break
    where = f"line {line}" if line is not None else f"data row {row + 1}"
    raise InputError(f"{label}: column {name!r} is not numeric ({where} holds {column.iloc[row]!r})")


# -- NetCDF


def _open_netcdf(path: Path, label: str):
    """(names, read, reachable) of a NetCDF record: its variables."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        names = tuple(nc.variables)

    def read(wanted: list[str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        with netCDF4.Dataset(path) as nc:
            dims = {c: nc.variables[c].dimensions for c in wanted}
            for c, d in dims.items():
                if len(d) > 1 and sum(nc.dimensions[x].size > 1 for x in d) > 1:
                    shape = " x ".join(f"{x} {nc.dimensions[x].size}" for x in d)
                    raise InputError(f"{label}: column {c!r} is not a vector (dimensions {shape}): must be 1-D")
            on = {d for d in dims.values() if len(d) == 1}
            if len(on) > 1:
                said = ", ".join(f"{c} ({', '.join(d)})" for c, d in dims.items())
                raise InputError(f"{label}: the columns are on different dimensions: {said}: must share one")
            for c in wanted:
                value = nc.variables[c][...]
                if np.ma.isMaskedArray(value):
                    value = value.astype(np.float64).filled(np.nan) if value.dtype.kind in "iuf" else value.data
                out[c] = np.asarray(value)
        return out

    return names, read, lambda name: False


# -- MATLAB


def _open_mat(path: Path, label: str):
    """(names, read, reachable) of a MATLAB record: v7.3 (an HDF5 file) through h5py, else v5 through
    scipy.io."""
    if _is_hdf5(path):
        return _open_h5(path, label, matlab=True)
    import scipy.io

    names = tuple(name for name, _, _ in scipy.io.whosmat(path))

    def read(wanted: list[str]) -> dict[str, Any]:
        loaded = scipy.io.loadmat(path, squeeze_me=True, variable_names=wanted)
        out: dict[str, Any] = {}
        for c in wanted:
            value = loaded[c]
            if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
                value = np.asarray(value)
            if isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and value.ndim == 0:
                value = value.reshape(1)  # a 1 x 1 MATLAB array is a column of one sample, squeezed
            out[c] = value if isinstance(value, np.ndarray) else "text" if isinstance(value, str) else "a structure"
        return out

    return names, read, lambda name: False


# -- HDF5 (plain, and MATLAB v7.3)


def _open_h5(path: Path, label: str, *, matlab: bool = False):
    """(names, read, reachable) of an HDF5 record: the datasets at the root (MATLAB v7.3: its variables,
    not the ``#refs#`` and ``#subsystem#`` groups); plain HDF5 whose root holds no dataset but one group:
    that group's datasets. Any dataset by its path ``group/name`` too."""
    import h5py

    with h5py.File(path, "r") as f:
        root = [k for k in f if not k.startswith("#")]
        datasets = [k for k in root if isinstance(f.get(k), h5py.Dataset)]
        groups = [k for k in root if isinstance(f.get(k), h5py.Group)]
        prefix = ""
        if matlab:
            names = tuple(root)  # a group is a MATLAB struct or cell: a variable, though not a column
        elif not datasets and len(groups) == 1:
            prefix = f"{groups[0]}/"
            names = tuple(k for k in f[groups[0]] if isinstance(f[groups[0]].get(k), h5py.Dataset))
        elif not datasets:  # several groups: their datasets, by path
            names = tuple(f"{g}/{k}" for g in groups for k in f[g] if isinstance(f[g].get(k), h5py.Dataset))
        else:
            names = tuple(datasets)

    def where(name: str) -> str:
        return f"{prefix}{name}" if name in names else name

    def reachable(name: str) -> bool:
        if "/" not in name.strip("/"):
            return False
        with h5py.File(path, "r") as f:
            return isinstance(f.get(name), h5py.Dataset)

    def read(wanted: list[str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        with h5py.File(path, "r") as f:
            for c in wanted:
                item = f[where(c)]
                cls = item.attrs.get("MATLAB_class") if matlab else None
                cls = cls.decode() if isinstance(cls, bytes) else cls
                if not isinstance(item, h5py.Dataset):
                    out[c] = f"a MATLAB {cls}" if cls else "a group"
                elif cls in ("char", "cell", "struct", "function_handle", "logical"):
                    out[c] = {"char": "text", "logical": "booleans"}.get(cls, f"a MATLAB {cls}")
                elif matlab and item.attrs.get("MATLAB_empty", 0):
                    out[c] = np.empty(0)  # MATLAB stores an empty array's size as its data
                else:
                    out[c] = np.asarray(item[()])  # a scalar dataset reads as a numpy scalar
        return out

    return names, read, reachable


def _open_hdf5(path: Path, label: str):
    """(names, read, reachable) of a plain HDF5 record (_open_h5)."""
    return _open_h5(path, label)


# ---- writing ----------------------------------------------------------------------------------------


def _writable_name(name: Any, fmt: str) -> str:
    """``name`` after checking that the format can hold it and give it back."""
    if not isinstance(name, str) or not name or name != name.strip() or any(ord(ch) < 32 for ch in name):
        raise InputError(
            f"column name {name!r} is not valid: must be a non-empty str without surrounding whitespace or control "
            "characters"
        )
    rules = {
        "csv": (name[0] != "#" and not any(ch in name for ch in ',"'), "no comma or double quote, not starting with #"),
        "netcdf": ("/" not in name, "no /"),
        "mat": (bool(_MATLAB_NAME.match(name)), "a MATLAB variable name: a letter, then letters, digits, _ (<= 63)"),
        "hdf5": (all(name.split("/")), "no empty part between / separators"),
    }
    ok, valid = rules[fmt]
    if not ok:
        raise InputError(f"column name {name!r} is not valid in a {fmt} record: must have {valid}")
    return name


def _writable_column(name: str, values: Any) -> np.ndarray:
    """The samples of column ``name`` as a 1-D float64 array, checked."""
    a = np.asarray(values)
    if a.dtype.kind not in "iuf":
        raise InputError(f"column {name!r} holds {a.dtype}: must be real numbers")
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"column {name!r} has shape {a.shape}: must be 1-D with at least one sample")
    return np.ascontiguousarray(a, dtype=np.float64)


def _write_netcdf(path: Path, data: dict[str, np.ndarray]) -> None:
    import netCDF4

    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        nc.createDimension("time", next(iter(data.values())).size)
        for name, values in data.items():
            nc.createVariable(name, "f8", ("time",), fill_value=False)[:] = values


def _write_mat5(path: Path, data: dict[str, np.ndarray]) -> None:
    import scipy.io

    with open(path, "wb") as f:  # a file object: savemat would add .mat to the temporary name
        scipy.io.savemat(f, {k: v.reshape(-1, 1) for k, v in data.items()}, format="5", do_compression=False)


def _write_mat73(path: Path, data: dict[str, np.ndarray]) -> None:
    import h5py

    with h5py.File(path, "w", userblock_size=_MAT73_USERBLOCK, libver="earliest") as f:
        for name, values in data.items():
            # MATLAB is column-major: its n x 1 column vector is an HDF5 dataset of shape (1, n)
            dataset = f.create_dataset(name, data=values.reshape(1, -1))
            dataset.attrs["MATLAB_class"] = np.bytes_("double")
    created = datetime.datetime.now().strftime("%a %b %d %H:%M:%S %Y")
    text = f"MATLAB 7.3 MAT-file, Platform: mwa_kernels, Created on: {created} HDF5 schema 1.00 ."
    with open(path, "r+b") as f:  # the user block is the file's first bytes, which HDF5 leaves alone
        f.write(text.encode("ascii").ljust(128 - len(_MAT73_TAIL), b" ") + _MAT73_TAIL)


def _write_hdf5(path: Path, data: dict[str, np.ndarray]) -> None:
    import h5py

    with h5py.File(path, "w", track_order=True) as f:  # the columns listed in the order given
        for name, values in data.items():
            f.create_dataset(name, data=values)


_WRITERS = {"netcdf": _write_netcdf, "mat": _write_mat5, "hdf5": _write_hdf5}

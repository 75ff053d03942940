"""Reading measured waviness profiles: the radial (or axial) deviation of a surface against the angle
around it, from a CSV or NetCDF file (docs/model.md, Measured waviness). File formats only: the
Fourier fit that turns a profile into harmonics is bearing/_profile.py.

CSV (UTF-8, with or without the byte-order mark of Excel's "CSV UTF-8"): ``#`` comment lines and blank
lines anywhere; the first other line is the header, then one point per line. Delimiter: comma, else semicolon, else whitespace. The angle column is the one named ``angle``
(or ``theta``), the deviation column the one named ``deviation`` (or ``radius``), unless named by
option; each carries its unit in the header (``angle [deg]``, ``angle (rad)``, ``deviation_um``) or as
an option. NetCDF: a variable ``deviation`` (or the only data variable) along one dimension, the angle
its coordinate (or a variable ``angle``), each with a ``units`` attribute or the option.

Angles may be equally or unequally spaced, in any order and any number of turns (they are taken modulo
one turn); a closing point at 360 deg repeating the first is dropped. Angle units: rad, deg; length
units: m, mm, um (µm, micron), nm; angles that cannot be in the unit given (a profile in degrees declared
in rad, or the reverse) are refused. At most MAX_PROFILE_POINTS points. Every error names the file and the
line (CSV) or the variable and index (NetCDF).
"""

from __future__ import annotations

import array
import contextlib
import contextvars
import csv
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._errors import InputError

__all__ = [
    "Profile",
    "read_profile",
    "resolve_profile_path",
    "profile_directory",
    "ANGLE_UNITS",
    "LENGTH_UNITS",
    "MAX_PROFILE_POINTS",
]

#: Angle units [rad per unit].
ANGLE_UNITS = {
    "rad": 1.0,
    "radian": 1.0,
    "radians": 1.0,
    "deg": math.pi / 180.0,
    "degree": math.pi / 180.0,
    "degrees": math.pi / 180.0,
    "°": math.pi / 180.0,
}
#: Length units [m per unit].
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "micron": 1e-6, "microns": 1e-6, "nm": 1e-9}
_ANGLE_NAMES = ("angle", "theta")
_DEVIATION_NAMES = ("deviation", "radius")
_UNIT_IN_NAME = re.compile(r"^\s*(?P<name>[^\[\(]*?)\s*(?:[\[\(]\s*(?P<unit>[^\]\)]*?)\s*[\]\)])\s*$")
_TURN = 2.0 * math.pi
#: Most points a profile may have: a roundness instrument gives 10^3-10^5 a turn; reading 10^7 takes
#: a few hundred MB and the fit (bearing/_profile.py) is memory-bounded, beyond that a file is not a
#: profile of one surface (or takes minutes to read).
MAX_PROFILE_POINTS = 10_000_000

# Directory that relative profile paths are resolved against (a TOML or study file's own directory).
_DIRECTORY: contextvars.ContextVar[str | None] = contextvars.ContextVar("mwa_profile_directory", default=None)


@contextlib.contextmanager
def profile_directory(directory: str | os.PathLike) -> Iterator[None]:
    """Within this context relative profile paths are taken relative to ``directory`` (the directory of
    the TOML file that names them).

    Parameters
    ----------
    directory : str or os.PathLike
        the directory relative profile paths are taken relative to.

    Returns
    -------
    contextlib.AbstractContextManager
        the context (it yields None); leaving it restores the directory in force before.
    """
    token = _DIRECTORY.set(os.fspath(directory))
    try:
        yield
    finally:
        _DIRECTORY.reset(token)


def resolve_profile_path(path: str | os.PathLike) -> Path:
    """``path`` as given if absolute, else relative to the current profile_directory (or the working
    directory outside one): how a parameter or study file's relative paths (profiles, modes and FRF files)
    are found.

    Parameters
    ----------
    path : str or os.PathLike
        the path as the file gives it.

    Returns
    -------
    Path
        the path to open.
    """
    path = Path(path)
    base = _DIRECTORY.get()
    return path if path.is_absolute() or base is None else Path(base) / path


class _Where(Sequence):
    """Where each point of a profile is in its file (``line 12``, ``deviation[3]``), each text made when
    a message asks for it: a tuple of 10^7 strings would take 0.7 GB."""

    def __init__(self, prefix: str, index: np.ndarray, suffix: str = ""):
        self._prefix, self._index, self._suffix = prefix, np.asarray(index, np.int64), suffix

    def __len__(self) -> int:
        return int(self._index.size)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        return f"{self._prefix}{int(self._index[k])}{self._suffix}"

    def subset(self, keep: np.ndarray) -> _Where:
        """The points where ``keep`` (a boolean mask) is true."""
        return _Where(self._prefix, self._index[keep], self._suffix)


@dataclass(frozen=True)
class Profile:
    """A measured profile: ``angle`` [rad] in [0, 2 pi), ``deviation`` [m] at each, in the file's order;
    ``source`` the file; ``where`` the line (CSV) or index (NetCDF) of each point, for messages."""

    angle: np.ndarray
    deviation: np.ndarray
    source: str
    where: Sequence[str]

    @property
    def equally_spaced(self) -> bool:
        """True when the sorted angles step by one turn / (number of points), to 1e-9 rad."""
        a = np.sort(self.angle)
        step = np.diff(np.concatenate([a, [a[0] + _TURN]]))
        return bool(np.all(np.abs(step - _TURN / a.size) <= 1e-9))


def _split_unit(cell: str) -> tuple[str, str | None]:
    """('angle', 'deg') from 'angle [deg]', 'angle (deg)' or 'angle_deg'; (name, None) without a unit."""
    cell = cell.strip()
    m = _UNIT_IN_NAME.match(cell)
    if m:
        return m.group("name").strip().lower(), m.group("unit").strip()
    if "_" in cell:
        head, tail = cell.rsplit("_", 1)
        if tail in ANGLE_UNITS or tail in LENGTH_UNITS:
            return head.strip().lower(), tail
    return cell.lower(), None


def _unit_factor(
    source: str,
    where: str,
    column: str,
    header_unit: str | None,
    option_unit: str | None,
    units: dict[str, float],
    kind: str,
    option: str,
) -> float:
    """The unit factor of ``column`` from its header and the option (they must agree if both are given)."""
    if header_unit is not None and option_unit is not None and header_unit != option_unit:
        raise InputError(
            f"{source}: {where}: column {column!r} is in {header_unit!r} by its header but "
            f"{option} = {option_unit!r}: give one or make them agree"
        )
    unit = header_unit if header_unit is not None else option_unit
    if unit is None:
        raise InputError(
            f"{source}: {where}: column {column!r} has no unit: give it in the header "
            f"(e.g. '{column} [{'deg' if kind == 'angle' else 'um'}]') or as {option}"
        )
    if unit not in units:
        raise InputError(
            f"{source}: {where}: column {column!r} has the unit {unit!r}, which is not a {kind} unit "
            f"(valid: {', '.join(units)})"
        )
    return units[unit]


def _check_angle_unit(
    source: str,
    where: str,
    column: str,
    header_unit: str | None,
    option_unit: str | None,
    raw: np.ndarray,
    netcdf: bool = False,
) -> None:
    """Refuse angles that cannot be in their unit: a profile in degrees taken as rad spans some hundred
    "radians" (fitted, its points would scatter over 50 turns and the fit explain almost nothing of it),
    one in rad taken as degrees spans a few "degrees"."""
    if raw.size < 3:
        return
    unit = header_unit if header_unit is not None else option_unit
    declared = "its units attribute" if netcdf else "its header"
    given = f"is in {unit!r} by {declared}" if header_unit is not None else f"is taken as {unit!r} (angle_unit)"
    low, high = float(np.min(raw)), float(np.max(raw))
    span, factor = high - low, ANGLE_UNITS[unit]
    if factor == 1.0 and 180.0 <= span <= 1.01 * 360.0:
        slip, other = f"{span / _TURN:.0f} turns in rad, one turn in degrees", "deg"
    elif factor != 1.0 and span <= 1.01 * _TURN:
        slip, other = f"{span:.3g} degrees, one turn in rad", "rad"
    else:
        return
    raise InputError(
        f"{source}: {where}: column {column!r} {given}, but its values span {low:g} .. {high:g} ({slip}): "
        f"likely a profile in {other}; "
        + (f"give it units = {other!r}" if netcdf else f"declare it '{column} [{other}]' in the header")
        + f" (or angle_unit = {other!r})"
    )


def _find_column(
    source: str, where: str, names: list[str], wanted: str | None, defaults: tuple[str, ...], what: str, option: str
) -> int:
    candidates = [wanted.lower()] if wanted is not None else list(defaults)
    for cand in candidates:
        if cand in names:
            return names.index(cand)
    hint = f"a column named {' or '.join(repr(c) for c in candidates)}"
    raise InputError(
        f"{source}: {where}: no {what} column: the header has {', '.join(repr(n) for n in names)}; "
        f"expected {hint} (or name it with {option})"
    )


def _delimiter(header: str) -> str | None:
    return "," if "," in header else ";" if ";" in header else "\t" if "\t" in header else None


def _read_csv(path: Path, angle_unit, deviation_unit, angle_column, deviation_column):
    source = str(path)
    # utf-8-sig: Excel's "CSV UTF-8" starts the file with a byte-order mark, which is not part of the
    # header; read line by line, into arrays of numbers (a list of 10^7 lines or floats takes GBs)
    with open(path, encoding="utf-8-sig", newline="") as fh:
        lines = ((n, text.rstrip("\r\n")) for n, text in enumerate(fh, start=1))
        rows = ((n, text) for n, text in lines if text.strip() and not text.lstrip().startswith("#"))
        first = next(rows, None)
        if first is None:
            raise InputError(
                f"{source}: no header and no data (expected a header line such as 'angle [deg], deviation [um]')"
            )
        header_line, header = first
        delimiter = _delimiter(header)

        def split(text: str) -> list[str]:
            if delimiter is None:
                return text.split()
            if '"' not in text:  # the csv module only for quoted fields: it is slow line by line
                return text.split(delimiter)
            return next(csv.reader([text], delimiter=delimiter, skipinitialspace=True))

        cells = [_split_unit(c) for c in split(header)]
        names = [c[0] for c in cells]
        where = f"line {header_line}"
        ia = _find_column(source, where, names, angle_column, _ANGLE_NAMES, "angle", "angle_column")
        idev = _find_column(source, where, names, deviation_column, _DEVIATION_NAMES, "deviation", "deviation_column")
        fa = _unit_factor(source, where, names[ia], cells[ia][1], angle_unit, ANGLE_UNITS, "angle", "angle_unit")
        fd = _unit_factor(
            source, where, names[idev], cells[idev][1], deviation_unit, LENGTH_UNITS, "length", "deviation_unit"
        )
        angle, deviation, at = array.array("d"), array.array("d"), array.array("q")
        for number, text in rows:
            if len(at) >= MAX_PROFILE_POINTS:
                raise InputError(
                    f"{source}: line {number}: more than {MAX_PROFILE_POINTS} points (MAX_PROFILE_POINTS): "
                    "a profile of one surface has fewer; resample it"
                )
            fields = split(text)
            values = []
            for index, column in ((ia, names[ia]), (idev, names[idev])):
                if index >= len(fields) or not fields[index].strip():
                    raise InputError(
                        f"{source}: line {number}: missing the {column!r} value "
                        f"(the header at line {header_line} has {len(names)} columns, this line {len(fields)})"
                    )
                try:
                    value = float(fields[index])
                except ValueError:
                    raise InputError(
                        f"{source}: line {number}: {column} = {fields[index].strip()!r} is not a number"
                    ) from None
                if not math.isfinite(value):
                    raise InputError(f"{source}: line {number}: {column} = {fields[index].strip()} is not finite")
                values.append(value)
            angle.append(values[0])
            deviation.append(values[1])
            at.append(number)
    raw = np.frombuffer(angle, dtype=float)
    _check_angle_unit(source, where, names[ia], cells[ia][1], angle_unit, raw)
    return raw * fa, np.frombuffer(deviation, dtype=float) * fd, _Where("line ", np.frombuffer(at, dtype=np.int64))


def _read_netcdf(path: Path, angle_unit, deviation_unit, angle_column, deviation_column):
    import xarray as xr

    source = str(path)
    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{source}: cannot be read as a NetCDF profile ({exc})") from None
    with ds:
        name = deviation_column or ("deviation" if "deviation" in ds.data_vars else None)
        if name is None:
            if len(ds.data_vars) != 1:
                raise InputError(
                    f"{source}: no variable 'deviation' (it has {', '.join(map(str, ds.data_vars)) or 'none'}); "
                    "name it with deviation_column"
                )
            name = str(next(iter(ds.data_vars)))
        if name not in ds.variables:
            raise InputError(f"{source}: no variable {name!r}")
        dev = ds[name]
        if dev.ndim != 1:
            raise InputError(f"{source}: variable {name!r} has dimensions {dev.dims}: must be one-dimensional")
        angle_name = angle_column or ("angle" if "angle" in ds.variables else str(dev.dims[0]))
        if angle_name not in ds.variables:
            raise InputError(f"{source}: no angle variable {angle_name!r} (name it with angle_column)")
        ang = ds[angle_name]
        if ang.shape != dev.shape:
            raise InputError(
                f"{source}: variable {angle_name!r} has shape {ang.shape}, {name!r} {dev.shape}: must match"
            )
        if dev.size > MAX_PROFILE_POINTS:
            raise InputError(
                f"{source}: variable {name!r} has {dev.size} points, more than {MAX_PROFILE_POINTS} "
                "(MAX_PROFILE_POINTS): a profile of one surface has fewer; resample it"
            )
        fa = _unit_factor(
            source,
            f"variable {angle_name!r}",
            angle_name,
            ang.attrs.get("units"),
            angle_unit,
            ANGLE_UNITS,
            "angle",
            "angle_unit",
        )
        fd = _unit_factor(
            source,
            f"variable {name!r}",
            name,
            dev.attrs.get("units"),
            deviation_unit,
            LENGTH_UNITS,
            "length",
            "deviation_unit",
        )
        a, d = np.asarray(ang.values, float), np.asarray(dev.values, float)
        header_unit = ang.attrs.get("units")
    for values, label in ((a, angle_name), (d, name)):
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{source}: variable {label!r}[{i}] = {values[i]} is not finite")
    _check_angle_unit(source, f"variable {angle_name!r}", angle_name, header_unit, angle_unit, a, netcdf=True)
    return a * fa, d * fd, _Where(f"{name}[", np.arange(a.size), "]")


def read_profile(
    path: str | os.PathLike,
    *,
    angle_unit: str | None = None,
    deviation_unit: str | None = None,
    angle_column: str | None = None,
    deviation_column: str | None = None,
) -> Profile:
    """The profile in the CSV or NetCDF (``.nc``) file at ``path`` (relative paths: see
    ``profile_directory``). ``angle_unit``, ``deviation_unit`` give units the file does not (or must
    match those it does); ``angle_column``, ``deviation_column`` name the columns (CSV) or variables
    (NetCDF) when they are not called angle and deviation. Errors name the file and line.

    Parameters
    ----------
    path : str or os.PathLike
        the CSV or NetCDF (``.nc``, ``.nc4``, ``.netcdf``) file; relative: see ``profile_directory``.
    angle_unit : str or None
        the unit of the angles where the file gives none (or the one it must give); None: the file's.
    deviation_unit : str or None
        the unit of the deviations, likewise.
    angle_column : str or None
        the column (CSV) or variable (NetCDF) of the angles; None: angle.
    deviation_column : str or None
        the column (CSV) or variable (NetCDF) of the deviations; None: deviation.

    Returns
    -------
    Profile
        the angles [rad] wrapped to [0, 2 pi) and sorted, the deviations [m], the file and where in it
        each point is (a closing point repeating the first dropped).

    Raises
    ------
    FileNotFoundError
        no file at ``path``.
    ValueError
        a file that cannot be read as a profile (named with the line), fewer than 3 or more than
        MAX_PROFILE_POINTS points, an angle repeated modulo one turn, or angles that cannot be in their
        unit (a span of some hundred rad: degrees; of a few degrees: rad).
    """
    path = resolve_profile_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such profile file")
    reader = _read_netcdf if path.suffix.lower() in (".nc", ".nc4", ".netcdf") else _read_csv
    angle, deviation, where = reader(path, angle_unit, deviation_unit, angle_column, deviation_column)
    source = str(path)
    if angle.size < 3:
        raise InputError(
            f"{source}: {angle.size} point{'s' if angle.size != 1 else ''}: a profile needs at least 3 "
            "(and 2 n + 1 to fit order n)"
        )
    wrapped = np.mod(angle, _TURN)
    wrapped[wrapped >= _TURN] = 0.0  # mod can round up to one full turn
    keep = np.ones(wrapped.size, bool)
    # a closing point one turn after the first (0 ... 360 deg) repeats it: drop it if it agrees
    last_same = math.isclose(wrapped[-1], wrapped[0], abs_tol=1e-12) or math.isclose(
        abs(wrapped[-1] - wrapped[0]), _TURN, abs_tol=1e-12
    )
    if last_same and math.isclose(deviation[-1], deviation[0], rel_tol=1e-9, abs_tol=1e-15):
        keep[-1] = False
    order = np.argsort(wrapped[keep], kind="stable")
    kept = np.flatnonzero(keep)[order]
    diffs = np.diff(wrapped[kept])
    if np.any(diffs <= 1e-12):
        k = int(np.argmax(diffs <= 1e-12))
        first, second = sorted((int(kept[k]), int(kept[k + 1])))
        raise InputError(
            f"{source}: {where[second]}: the angle {angle[second]:.9g} rad repeats that of {where[first]} "
            "(modulo one turn): each angle once"
        )
    return Profile(wrapped[keep], deviation[keep], source, where.subset(keep))

"""Read and write :class:`Parameters` as commented TOML (and as nested plain dicts).

The dict and TOML shapes are the same: one table per section, one key per field; a waviness
surface is a list of ``{order, amplitude, phase}`` tables, ``ball_phase_offsets`` a list of
floats. Writing is done by hand (tomllib only reads) and floats are written with ``repr`` so
that a dump-load round trip gives an equal ``Parameters``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from collections.abc import Mapping
from typing import Any

from ._errors import InputError
from ._params import Harmonic, Parameters, Waviness
from .bearing._profile import harmonics_from_profile_table
from .io import profile_directory, read_frf, read_modes, resolve_profile_path

__all__ = [
    "parameters_to_dict",
    "parameters_from_dict",
    "parameters_to_toml",
    "parameters_from_toml",
    "load_parameters",
    "dump_parameters",
]

_HEADER = """\
# mwa_kernels parameters: moment wheel on nonlinear ball bearings
# (Wang, Han, Luo, Qing, J. Sound Vib. 406 (2017) 124-145; docs/model.md section 1).
# SI units unless a comment says otherwise. The default wheel is the paper's (Tables 1-2,
# calibrated preload) with smooth races and balls and the geometric phase convention;
# `mwa config --dump --paper` writes the paper's case (its section 4.1 waviness and
# phase convention). Any subset of these keys may be given (`--config FILE`): the rest
# keep the defaults (with `--paper`, the paper's case). A waviness surface given
# replaces that surface's whole list of harmonics.
"""


def _harmonic_dict(h: Harmonic) -> dict[str, Any]:
    return {f.name: getattr(h, f.name) for f in dataclasses.fields(h)}


def _table_dict(item: Any) -> dict[str, Any]:
    """A structure mode or response point as a plain table (tuples as lists, nested ones too)."""

    def plain(value):
        return [plain(v) for v in value] if isinstance(value, tuple) else value

    return {f.name: plain(getattr(item, f.name)) for f in dataclasses.fields(item)}


def parameters_to_dict(params: Parameters) -> dict[str, dict[str, Any]]:
    """Nested plain dicts (section -> key -> value), the same shape as the TOML file."""
    out: dict[str, dict[str, Any]] = {}
    for sec in dataclasses.fields(params):
        obj = getattr(params, sec.name)
        table: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.metadata.get("kind") == "harmonics":
                value = [_harmonic_dict(h) for h in value]
            elif f.metadata.get("kind") == "ball_harmonics":  # one surface per ball
                value = [[_harmonic_dict(h) for h in surface] for surface in value]
            elif f.metadata.get("kind") in ("modes", "points"):  # structure.mode, structure.point: tables
                value = [_table_dict(item) for item in value]
            elif f.metadata.get("kind") == "frf" and value is not None:  # structure.frf: one table
                value = _table_dict(value)
            elif isinstance(value, tuple):
                value = list(value)
            table[f.name] = value
        out[sec.name] = table
    return out


def _fit_profile_tables(data: Mapping[str, Any], current: Waviness) -> Mapping[str, Any]:
    """``data`` with each measured-profile table of its waviness (``inner_radial = {profile = "file.csv",
    ...}``, an entry of ``balls`` too) replaced by the harmonics fitted to the file (bearing/_profile.py),
    and those surfaces listed in ``waviness.profile_surfaces`` after the ones of ``current`` (the base's
    waviness) that the table does not replace. Here and not in :class:`Waviness`: the parameter objects
    read no files, the readers of parameter and study files do."""
    table = data.get("waviness") if isinstance(data, Mapping) else None
    if not isinstance(table, Mapping):
        return data
    table = dict(table)
    measured = [name for name in Waviness.SURFACES if isinstance(table.get(name), Mapping)]
    for name in measured:
        table[name] = harmonics_from_profile_table(f"waviness.{name}", table[name])
    balls = table.get("balls")
    if isinstance(balls, (list, tuple)) and any(isinstance(b, Mapping) for b in balls):
        table["balls"] = [
            harmonics_from_profile_table(f"waviness.balls[{j}]", b) if isinstance(b, Mapping) else b
            for j, b in enumerate(balls)
        ]
    if measured:
        # as Parameters.with_overrides: a surface given replaces the base's, measured or not
        listed = table.get("profile_surfaces", [n for n in current.profile_surfaces if n not in table])
        if isinstance(listed, (list, tuple)):  # anything else: Waviness names the bad value
            table["profile_surfaces"] = [*listed, *measured]
    return {**data, "waviness": table}


def parameters_from_dict(data: Mapping[str, Any], base: Parameters | None = None) -> Parameters:
    """``base`` with the keys of ``data`` overridden; a waviness surface given as a measured-profile table
    (``{"profile": "file.csv", "orders": [2, 60], ...}``, relative paths from the current
    ``io.profile_directory``) is fitted to its file here and listed in ``waviness.profile_surfaces``.

    Parameters
    ----------
    data : Mapping
        section -> key -> value, the shape of a parameter file (any subset of its keys).
    base : Parameters, optional
        the parameters ``data`` overrides (default: ``Parameters()``, the default wheel).

    Returns
    -------
    Parameters
        ``base`` with the values of ``data``, validated.

    Raises
    ------
    ValueError
        an unknown section or key (naming the full key path), an invalid value, or a profile that
        cannot be read or fitted (naming the key path and the file).
    FileNotFoundError
        a profile table naming no file.
    """
    base = Parameters() if base is None else base
    return base.with_overrides(_read_modes_file(_fit_profile_tables(data, base.waviness)))


def _read_modes_file(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """``data`` with ``structure.modes_file`` (a CSV or NetCDF table of modes) and ``structure.frf_file`` (a
    NetCDF receptance, accelerance or apparent mass), relative paths from the current
    ``io.profile_directory`` (the parameter file's), replaced by what they hold (``structure.mode``,
    ``structure.frf``); a file and its table together are refused. Here and not in :class:`Structure`: the
    parameter objects read no files."""
    table = data.get("structure") if isinstance(data, Mapping) else None
    if not isinstance(table, Mapping) or not {"modes_file", "frf_file"} & set(table):
        return data
    table = dict(table)
    for key, field_name, reader, what in (
        ("modes_file", "mode", read_modes, "a CSV or NetCDF table of modes"),
        ("frf_file", "frf", read_frf, "a NetCDF file of the receptance, accelerance or apparent mass"),
    ):
        if key not in table:
            continue
        path = table.pop(key)
        if field_name in table:
            raise InputError(f"structure.{key} and structure.{field_name} are both given: give them one way")
        if not isinstance(path, str) or not path:
            raise InputError(f"structure.{key} = {path!r} is not valid: must be the path of {what}")
        table[field_name] = reader(resolve_profile_path(path), f"structure.{key}")
    return {**data, "structure": table}


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        # repr is the shortest exact form; it always has '.', 'e' or is inf/nan (rejected
        # by validation), so tomllib reads it back as the same float.
        if not math.isfinite(value):
            raise InputError(f"cannot write the non-finite float {value!r} to TOML")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON escapes are valid TOML escapes
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write a {type(value).__name__} to TOML")


def _comment(meta: Mapping[str, Any]) -> str:
    return f"  # {meta.get('doc', '')} [{meta.get('unit', '-')}]"


def parameters_to_toml(params: Parameters) -> str:
    """A complete TOML document for ``params``, every key commented with its doc and unit.

    Parameters
    ----------
    params : Parameters
        the parameters to write.

    Returns
    -------
    str
        the TOML text; parameters_from_toml reads it back to equal parameters.
    """
    lines = [_HEADER]
    data = parameters_to_dict(params)
    for sec in dataclasses.fields(params):
        obj = getattr(params, sec.name)
        lines.append(f"[{sec.name}]  # {sec.metadata['doc']}")
        if isinstance(obj, Waviness):
            lines.append("# order [-], amplitude [m], phase [rad]; phase convention: [model].waviness_phase")
        for f in dataclasses.fields(obj):
            value = data[sec.name][f.name]
            if value is None:  # an optional key not set (TOML has no null): shown, commented out
                lines.append(f"# {f.name} = (not set){_comment(f.metadata)}")
            elif f.metadata.get("kind") == "ball_harmonics" and value:
                lines.append(f"{f.name} = [{_comment(f.metadata)}")
                lines.extend(f"    {_toml_value(surface)}," for surface in value)
                lines.append("]")
            elif f.metadata.get("kind") in ("harmonics", "modes", "points") and value:
                # One harmonic per line: a multi-line array, commented after its '['.
                lines.append(f"{f.name} = [{_comment(f.metadata)}")
                lines.extend(f"    {_toml_value(h)}," for h in value)
                lines.append("]")
            else:
                lines.append(f"{f.name} = {_toml_value(value)}{_comment(f.metadata)}")
        lines.append("")
    return "\n".join(lines)


def parameters_from_toml(text: str, base: Parameters | None = None) -> Parameters:
    """Parse TOML ``text`` and override ``base`` (default ``Parameters()``, the default wheel) with it.

    A TOML syntax error raises ValueError carrying tomllib's message.

    Parameters
    ----------
    text : str
        TOML text with any subset of the parameter tables.
    base : Parameters, optional
        the parameters the text overrides (default: ``Parameters()``; :meth:`Parameters.paper` for
        the paper's case).

    Returns
    -------
    Parameters
        ``base`` with the text's values, validated.

    Raises
    ------
    ValueError
        a TOML syntax error, an unknown key (named by its full path) or an invalid value.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"invalid TOML: {exc}") from exc
    except RecursionError:  # tomllib recurses once per nesting level of arrays and inline tables
        raise InputError("invalid TOML: nested too deeply (arrays or inline tables)") from None
    return parameters_from_dict(data, base)


def read_toml_text(path: str | os.PathLike[str]) -> str:
    """The text of a TOML file: UTF-8, a byte-order mark (as some editors write) accepted; a file that
    is not UTF-8 text is a ValueError naming it."""
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{os.fspath(path)}: not a UTF-8 text file (byte {exc.start}: {exc.reason})") from None


def load_parameters(path: str | os.PathLike[str], *, base: Parameters | None = None) -> Parameters:
    """Read a TOML parameter file (UTF-8, a byte-order mark accepted); missing keys keep ``base``'s
    values (the default wheel, ``Parameters()``, unless given). An error in the file is a ValueError
    naming it.

    Parameters
    ----------
    path : str or os.PathLike
        a TOML file with any subset of the tables of `mwa config --dump`.
    base : Parameters, optional
        the parameters the file overrides (default: ``Parameters()``; :meth:`Parameters.paper` for
        the paper's case).

    Returns
    -------
    Parameters
        ``base`` with the file's values, validated.

    Raises
    ------
    ValueError
        a syntax error, an unknown key or an invalid value, naming the file and the key path.
    FileNotFoundError
        no file at ``path``.
    """
    text = read_toml_text(path)
    # measured waviness profiles named in the file are found relative to the file itself
    with profile_directory(os.path.dirname(os.path.abspath(path))):
        try:
            return parameters_from_toml(text, base)
        except ValueError as exc:
            raise InputError(f"{os.fspath(path)}: {exc}") from None


def dump_parameters(params: Parameters, path: str | os.PathLike[str]) -> None:
    """Write ``params`` as a complete, commented TOML file (UTF-8).

    Parameters
    ----------
    params : Parameters
        the parameters to write.
    path : str or os.PathLike
        the file to write.

    Returns
    -------
    None
        the file is written (replaced where it exists).
    """
    from .io import atomic_output  # as every file the package writes: whole or not at all, no device replaced

    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(parameters_to_toml(params))

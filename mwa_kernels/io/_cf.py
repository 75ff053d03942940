"""The CF layout of the files the package writes, in one place: the attributes every file carries
(``STANDARD_ATTRS``, the global ``Conventions``, ``source``, ``references``, ``history`` and the ACDD-1.3
discovery attributes: ``summary``, ``keywords``, ``date_created``, ``license``, the creator where
configured) and the
mapping between a dataset in memory and in its file (``encode`` on write, ``decode`` on read), so
that every writer gives a CF-1.8 file and reading it back gives the dataset that was written.

In memory, a variable whose entries along a dimension D have different units (the load channels: N
and N m) has no ``units`` attribute but ``units_by_D`` naming the coordinate along D that holds each
entry's unit (``units_by_channel = "channel_unit"``). In the file (docs/studies.md, The result
dataset):

- such a variable X is split by unit: ``X_force`` [N] over the dimension ``force_channel``,
  ``X_moment`` [N m] over ``moment_channel`` (``length``/``angle`` for m and rad, ``unit0``, ... for
  others), each with its valid ``units``, ``part_of_variable = "X"`` and the ``units_by_D`` pointer;
  the coordinate ``force_channel`` holds the positions of those entries along D (integers, with
  ``part_of_dimension = "D"``) and ``force_channel_label`` their names;
- a text dimension coordinate (``channel``, ``peak``, ``dof``) becomes the label variable
  ``channel_label`` (CF coordinate variables are numeric) with ``label_of_dimension``;
- text is stored as NetCDF char arrays (UTF-8, ``_Encoding``), booleans as int8 0/1 with
  ``flag_values = 0, 1`` and ``flag_meanings = "false true"``;
- the attributes the writer adds (the table below, a ``long_name`` on every variable without one,
  the global attributes) are listed with their values before in the global attribute
  ``mwa_added_attributes`` (JSON), which ``decode`` undoes.
"""

from __future__ import annotations

import datetime
import functools
import json
import shlex
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from .._errors import InputError

#: The conventions of the files: CF 1.8, the newest that the CF checker (cfchecker 4.1) checks against,
#: and the Attribute Convention for Data Discovery 1.3 for their global attributes (``ACDD``).
CF_VERSION = "CF-1.8"
CONVENTIONS = f"{CF_VERSION}, ACDD-1.3"
#: The paper the model restates (the global ``references`` attribute).
REFERENCES = (
    "Wang, Han, Luo and Qing, Dynamic modeling of moment wheel assemblies with nonlinear rolling bearing "
    "supports, J. Sound Vib. 406 (2017) 124-145"
)
#: ACDD-1.3 ``keywords`` of every file (free text: no controlled vocabulary covers wheel micro-vibration).
KEYWORDS = (
    "reaction wheel, moment wheel assembly, ball bearing, micro-vibration, jitter, disturbance, rotordynamics, "
    "waviness, imbalance, spacecraft"
)
#: The ACDD attributes of the file's creator, each set from an environment variable where configured
#: (none is invented): {attribute: variable}.
CREATOR_VARIABLES = {
    "creator_name": "MWA_CREATOR_NAME",
    "creator_email": "MWA_CREATOR_EMAIL",
    "creator_url": "MWA_CREATOR_URL",
    "creator_institution": "MWA_CREATOR_INSTITUTION",
    "institution": "MWA_CREATOR_INSTITUTION",
    "project": "MWA_PROJECT",
    "license": "MWA_LICENSE",
}
#: The ``license`` of a file whose creator has not configured one (MWA_LICENSE).
DEFAULT_LICENSE = (
    "not stated by the creator of the data (set MWA_LICENSE); mwa_kernels, the software that wrote it, is MIT-licensed"
)
#: The global attribute that lists what the writer added: {variable or "": {attribute: value before or null}}.
RECORD = "mwa_added_attributes"
UNITS_BY = "units_by_"
PART_OF_VARIABLE = "part_of_variable"
PART_OF_DIMENSION = "part_of_dimension"
LABEL_OF_DIMENSION = "label_of_dimension"
_BOOL_FLAGS = "false true"
#: Names of the parts of a split variable by their unit.
_KINDS = {
    "N": "force",
    "N m": "moment",
    "m": "length",
    "rad": "angle",
    "kg m": "imbalance",
    # a structure's interface and response-point accelerations (docs/model.md section 17)
    "m/s^2": "acceleration",
    "rad/s^2": "angular_acceleration",
}

#: long_name and units of the coordinates and status variables the package writes, where a dataset
#: lacks them (variables with a parameter's name take its description, see ``_parameter_docs``).
STANDARD_ATTRS: dict[str, dict[str, str]] = {
    "config": {"long_name": "configuration number (the order of the design)", "units": "1"},
    "channel": {
        "long_name": "output channel: bearing_* the bearing-pair load on the flywheel, interface_* the load "
        "on the fixed base"
    },
    "channel_unit": {"long_name": "unit of each channel (UDUNITS)"},
    "dof": {"long_name": "degree of freedom of the wheel model (docs/model.md)"},
    "dof_unit": {"long_name": "unit of each degree of freedom (UDUNITS)"},
    "status_message": {"long_name": "status of the configuration in words: converged, or why it failed"},
    "ball_failures": {"units": "1"},
    "balls_lost_contact": {"units": "1"},
    "time": {"long_name": "simulated time"},
    "mode": {"long_name": "mode number", "units": "1"},
    "speed": {"long_name": "speed number", "units": "1"},
    "formulation": {"long_name": "bearing model formulation: consistent (docs/model.md) or paper"},
    "waviness_phase": {"long_name": "waviness phase convention: paper or geometric"},
}


@functools.cache
def _parameter_docs() -> dict[str, str]:
    """{field: "description (section.field)"} of the parameters whose name is unique among the
    sections: the long_name of an input coordinate named after its parameter (speed_rpm, preload)."""
    import dataclasses

    from .._params import Parameters

    found: dict[str, list[str]] = {}
    for section in dataclasses.fields(Parameters):
        for f in dataclasses.fields(section.metadata["type"]):
            if f.metadata.get("doc"):
                found.setdefault(f.name, []).append(f"{f.metadata['doc']} ({section.name}.{f.name})")
    return {name: docs[0] for name, docs in found.items() if len(docs) == 1}


def standard_attrs(name: str, var: xr.Variable, is_coordinate: bool = False) -> dict:
    """The standard attributes of a variable ``name`` (``STANDARD_ATTRS``, a parameter's description,
    else a long_name from its name; units 1 on an integer coordinate), to be set where it lacks them.

    Parameters
    ----------
    name : str
        the variable's name.
    var : xarray.Variable
        the variable.
    is_coordinate : bool
        whether it is a coordinate.

    Returns
    -------
    dict
        attribute -> value.
    """
    if name == "status" and var.dtype.kind in "iu":  # a configuration status code (a tolerance's is text)
        from .._status import status_attrs

        out = status_attrs()
        out["flag_values"] = out["flag_values"].astype(var.dtype)  # CF: the variable's own type
        return out
    out = dict(STANDARD_ATTRS.get(name, {})) if name != "status" else {}
    if "long_name" not in out and name in _parameter_docs() and var.dims == ("config",):
        out["long_name"] = _parameter_docs()[name]
    out.setdefault("long_name", name.replace("_", " "))
    if is_coordinate and var.dtype.kind in "iu" and "flag_values" not in var.attrs:
        out.setdefault("units", "1")  # integer coordinates are numbers, orders, counts: CF wants units
    return out


def _command(history: str | None) -> str:
    """What wrote the file, for its history: ``history`` if given, else the ``mwa`` command line when
    the console script (or ``cli.main`` in-process) runs, else the package function that called the
    writer (the writers are called from many places, so they find it here rather than have it passed
    down through each)."""
    if history:
        return history
    frame = sys._getframe(1)
    caller = None  # the outermost package function: run_study_to_file rather than the part store under it
    while frame is not None:
        module = frame.f_globals.get("__name__", "")
        if module == "mwa_kernels.cli" and frame.f_code.co_name == "main":
            argv = frame.f_locals.get("argv")
            if isinstance(argv, list):
                return "mwa " + shlex.join(map(str, argv))
        if module.startswith("mwa_kernels.") and not module.startswith("mwa_kernels.io"):
            public = ".".join(p for p in module.split(".") if not p.startswith("_"))
            caller = f"{public}.{frame.f_code.co_qualname}"
        frame = frame.f_back
    if Path(sys.argv[0]).name == "mwa":
        return "mwa " + shlex.join(sys.argv[1:])
    return caller or "mwa_kernels.io.write_dataset"


def _global_attrs(attrs: dict, record: dict, history: str | None) -> None:
    from .._version import __version__

    changes = record.setdefault("", {})

    def put(key, value):
        if key not in changes:
            changes[key] = attrs.get(key)
        attrs[key] = value

    if attrs.get("Conventions") != CONVENTIONS:
        put("Conventions", CONVENTIONS)
    if "title" not in attrs:
        put("title", "mwa_kernels dataset")
    _acdd_attrs(attrs, put)
    # the package and the paper on every file: before what a dataset says there already (the
    # disturbance model's source names the empirical model's paper)
    for key, value in (("source", f"mwa_kernels {__version__}"), ("references", REFERENCES)):
        before = attrs.get(key)
        if before is None or str(before) == "":
            put(key, value)
        elif value not in str(before):
            put(key, f"{value}; {before}")
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    line = f"{now} {_command(history)} (mwa_kernels {__version__})"
    before = attrs.get("history")
    put("history", f"{str(before).rstrip()}\n{line}" if before else line)
    if not changes:
        del record[""]


def _acdd_attrs(attrs: dict, put) -> None:
    """The ACDD-1.3 global attributes a dataset lacks (``put(key, value)`` sets and records one): its
    summary (the dataset's own where its producer wrote one, else its title and the package), keywords,
    creation date (a study's ``created``, else now), the creator where configured (CREATOR_VARIABLES),
    license, product version and processing level."""
    import os

    from .._version import __version__

    if not str(attrs.get("summary", "")).strip():
        put("summary", f"{attrs['title']}, written by mwa_kernels {__version__}")
    if "keywords" not in attrs:
        put("keywords", KEYWORDS)
    if "date_created" not in attrs:
        created = str(attrs.get("created", "")).strip()
        now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        put("date_created", created or now)
    for key, variable in CREATOR_VARIABLES.items():
        value = os.environ.get(variable, "").strip()
        if key not in attrs and value:
            put(key, value)
    if "license" not in attrs:
        put("license", DEFAULT_LICENSE)
    if "product_version" not in attrs:
        put("product_version", str(attrs.get("package_version") or __version__))
    if "processing_level" not in attrs:
        put("processing_level", "model output: computed by mwa_kernels from the parameters it states")


def _split(variables: dict, coords: set, name: str) -> None:
    """Replace the mixed-unit variable ``name`` by one part per unit (module docstring)."""
    var = variables[name]
    keys = [k for k in var.attrs if k.startswith(UNITS_BY)]
    if len(keys) != 1:
        raise InputError(f"variable {name!r} has {len(keys)} units_by_* attributes: must have one")
    dim, pointer = keys[0][len(UNITS_BY) :], var.attrs[keys[0]]
    if dim not in var.dims or pointer not in variables or variables[pointer].dims != (dim,):
        raise InputError(
            f"variable {name!r}: {keys[0]} = {pointer!r} must name a coordinate along {dim!r}, one of its dimensions"
        )
    units = np.asarray(variables[pointer].values).astype(str)
    own = variables.get(f"{dim}_unit")  # the dimension's own units name the parts (force, moment)
    kinds_by = np.asarray(own.values).astype(str) if own is not None and own.dims == (dim,) else units
    distinct = list(dict.fromkeys(kinds_by.tolist()))
    axis = var.dims.index(dim)
    for k, unit_key in enumerate(distinct):
        positions = np.flatnonzero(kinds_by == unit_key)
        unit = set(units[positions].tolist())
        if len(unit) != 1:
            raise InputError(f"variable {name!r}: {pointer} is not one unit for each {unit_key!r} entry of {dim!r}")
        kind = _KINDS.get(unit_key, f"unit{k}")
        part_dim, part_name = f"{kind}_{dim}", f"{name}_{kind}"
        if part_name in variables:
            raise InputError(f"variable {name!r} cannot be written: its part {part_name!r} is another variable")
        if part_dim not in variables:
            variables[part_dim] = xr.Variable(
                part_dim,
                positions.astype(np.int32),
                {"long_name": f"position along {dim} of the {kind} entries", "units": "1", PART_OF_DIMENSION: dim},
            )
            coords.add(part_dim)
            if dim in variables and variables[dim].dtype.kind in "UOS":
                variables[f"{part_dim}_label"] = xr.Variable(
                    part_dim, np.asarray(variables[dim].values)[positions], {"long_name": f"{kind} {dim} names"}
                )
                coords.add(f"{part_dim}_label")
        elif not np.array_equal(variables[part_dim].values, positions):
            raise InputError(f"variable {name!r}: its {kind} entries of {dim!r} differ from the others'")
        dims = tuple(part_dim if d == dim else d for d in var.dims)
        attrs = {**var.attrs, "units": unit.pop(), PART_OF_VARIABLE: name}
        variables[part_name] = xr.Variable(dims, np.take(np.asarray(var.values), positions, axis=axis), attrs)
    del variables[name]


def _text(values) -> bool:
    values = np.asarray(values)
    if values.dtype.kind != "O":
        return values.dtype.kind == "U"
    # str.join takes str (and its subclasses) only: one C loop over a study's millions of (config, peak)
    # values, where a type check per value in Python is ten times slower
    try:
        "".join(values.ravel().tolist())
    except TypeError:
        return False
    return True


def _utf8_parts(values: np.ndarray) -> tuple[np.ndarray, bytes, np.ndarray, int]:
    """The non-empty text ``values`` (str, or object of str) in UTF-8: (their flat positions, their bytes
    joined, the byte length of each, the width of all: the longest, at least 1).

    One join and one encode for the whole array, not one per value: a study's (config, peak) text has
    millions of values, nearly all empty (numpy's str casts, ``np.strings.encode`` and ``str_len`` are
    slower than a Python loop on those)."""
    flat = values.ravel()
    text = "".join(flat.tolist())  # an empty value adds nothing: only the non-empty ones are in text
    if not text:
        return np.empty(0, np.intp), b"", np.empty(0, np.intp), 1
    filled = np.flatnonzero(flat != "")
    n_chars = np.fromiter(map(len, flat[filled].tolist()), dtype=np.intp, count=filled.size)
    if text.isascii():
        return filled, text.encode("ascii"), n_chars, max(1, int(n_chars.max()))
    data = text.encode("utf-8")
    raw = np.frombuffer(data, np.uint8)
    # every byte but a continuation byte (0b10xxxxxx) starts a character: the byte offsets of the characters,
    # looked up at each value's first and past-last character (len counts characters, not bytes)
    offsets = np.append(np.flatnonzero((raw & 0xC0) != 0x80), raw.size)
    ends = np.cumsum(n_chars)
    lengths = offsets[ends] - offsets[ends - n_chars]
    return filled, data, lengths, max(1, int(lengths.max()))


def _utf8(values) -> np.ndarray:
    """Text ``values`` (str, or object of str) as UTF-8 bytes, ``S`` of the longest value's width (at least 1)."""
    values = np.asarray(values)
    filled, data, lengths, width = _utf8_parts(values)
    rows = np.zeros((filled.size, width), np.uint8)
    # row-major, the first ``length`` bytes of each row are where the joined bytes go, in their order
    rows[np.arange(width) < lengths[:, None]] = np.frombuffer(data, np.uint8)
    rows = rows.view(f"S{width}")[:, 0]
    if filled.size == values.size:
        return rows.reshape(values.shape)
    out = np.zeros(values.size, f"S{width}")
    out[filled] = rows
    return out.reshape(values.shape)


def encode(
    ds: xr.Dataset,
    *,
    history: str | None = None,
    attributes: bool = True,
    string_widths: Mapping[str, int] | None = None,
) -> tuple[xr.Dataset, dict]:
    """``ds`` in the file layout (module docstring) and the per-variable encoding of its text.

    Parameters
    ----------
    ds : xarray.Dataset
        the dataset in memory.
    history : str, optional
        what writes it (default: the ``mwa`` command or the calling function).
    attributes : bool
        add the standard and global attributes (False: only the layout, for appending).
    string_widths : mapping, optional
        the least width [bytes] of text variables by their name in memory.

    Returns
    -------
    tuple
        (the dataset to write, {name: encoding} of its text variables).
    """
    if RECORD in ds.attrs:
        raise InputError(
            f"the dataset has the attribute {RECORD}: it is a file's layout, not a dataset (read it with "
            "mwa_kernels.io.read_dataset)"
        )
    variables = {name: xr.Variable(v.dims, v.data, dict(v.attrs)) for name, v in ds.variables.items()}
    coords = set(ds.coords)
    gattrs = dict(ds.attrs)
    record: dict[str, dict] = {}
    if attributes:
        for name, var in variables.items():
            for key, value in standard_attrs(name, var, name in coords).items():
                if key not in var.attrs:
                    record.setdefault(name, {})[key] = None
                    var.attrs[key] = value
        _global_attrs(gattrs, record, history)
    for owner, attrs in [("", gattrs), *((n, v.attrs) for n, v in variables.items())]:
        for key, value in attrs.items():
            # netCDF reads a one-element list attribute back as a number: record the list to restore it
            if (
                isinstance(value, (list, tuple, np.ndarray))
                and np.size(value) == 1
                and key not in (record.get(owner, {}))
            ):
                record.setdefault(owner, {})[key] = np.asarray(value).tolist()
    for name, var in list(variables.items()):
        # a units attribute is one unit for all entries: a units_by_* beside it (left by arithmetic with a
        # mixed variable, xarray keeps the attributes that do not conflict) is written as it is
        if name not in coords and "units" not in var.attrs and any(k.startswith(UNITS_BY) for k in var.attrs):
            _split(variables, coords, name)
    for name, var in list(variables.items()):
        if var.dtype == bool:
            if "flag_values" in var.attrs or "flag_meanings" in var.attrs:
                raise InputError(f"boolean variable {name!r} has flag attributes: the file's would replace them")
            attrs = {**var.attrs, "flag_values": np.array([0, 1], np.int8), "flag_meanings": _BOOL_FLAGS}
            variables[name] = xr.Variable(var.dims, np.asarray(var.values).astype(np.int8), attrs)
    in_memory = {}  # file name -> name in memory (a label variable is its dimension in memory)
    for dim in ds.dims:
        if dim in variables and variables[dim].dims == (dim,) and _text(variables[dim].values):
            label = f"{dim}_label"
            if label in variables:
                raise InputError(f"dimension {dim!r} cannot be written: its label {label!r} is another variable")
            var = variables.pop(dim)
            var.attrs[LABEL_OF_DIMENSION] = dim
            variables[label] = var
            coords.discard(dim)
            coords.add(label)
            in_memory[label] = dim
    encoding = {}
    widths = dict(string_widths or {})
    for name, var in variables.items():
        if var.dtype.kind in "UO" and _text(var.values):
            raw = _utf8(var.values)
            data = raw.astype(f"S{max(raw.dtype.itemsize, widths.get(in_memory.get(name, name), 1))}")
            variables[name] = xr.Variable(var.dims, data, {**var.attrs, "_Encoding": "utf-8"})
            # xarray reads the last number in a char dimension's name as the text's width (and warns where it
            # differs): a name with digits (record_sha256) gets its width as that number
            strlen = f"{name}_strlen{data.dtype.itemsize}" if any(c.isdigit() for c in name) else f"{name}_strlen"
            encoding[name] = {"dtype": "S1", "char_dim_name": strlen}
    if record:
        gattrs[RECORD] = json.dumps(record, sort_keys=True)
    out = xr.Dataset(
        {n: v for n, v in variables.items() if n not in coords},
        coords={n: v for n, v in variables.items() if n in coords},
        attrs=gattrs,
    )
    return out, encoding


def string_widths(ds: xr.Dataset) -> dict[str, int]:
    """The width [bytes, UTF-8] of each text variable of ``ds`` (its longest value), by name.

    Parameters
    ----------
    ds : xarray.Dataset
        a dataset in memory.

    Returns
    -------
    dict
        name -> width.
    """
    out = {}
    for name, var in ds.variables.items():
        if var.dtype.kind in "UO" and _text(var.values):
            out[name] = _utf8_parts(np.asarray(var.values))[3]
    return out


def decode(ds: xr.Dataset, source: str = "the dataset") -> xr.Dataset:
    """The dataset in memory of a file in the layout ``encode`` writes (a file without its marks is
    returned as it is, text as str).

    Parameters
    ----------
    ds : xarray.Dataset
        the file's dataset, loaded (xarray has decoded the char arrays to text).
    source : str
        the file, for messages.

    Returns
    -------
    xarray.Dataset
        the dataset that was written.
    """
    variables = {name: xr.Variable(v.dims, v.data, dict(v.attrs)) for name, v in ds.variables.items()}
    coords = set(ds.coords)
    gattrs = dict(ds.attrs)
    for name, var in variables.items():
        # netCDF returns vlen text of other writers as object arrays of bytes; char arrays arrive as str
        if var.dtype.kind == "O" and var.size and isinstance(var.values.flat[0], bytes):
            variables[name] = xr.Variable(var.dims, var.values.astype(str), var.attrs)
    for name in [n for n, v in variables.items() if LABEL_OF_DIMENSION in v.attrs]:
        var = variables.pop(name)
        dim = var.attrs.pop(LABEL_OF_DIMENSION)
        variables[dim] = var
        coords.discard(name)
        coords.add(dim)
    for name, var in list(variables.items()):
        flags = var.attrs.get("flag_values")
        if (
            var.dtype == np.int8
            and var.attrs.get("flag_meanings") == _BOOL_FLAGS
            and np.array_equal(np.asarray(flags).ravel(), [0, 1])
        ):
            attrs = {k: v for k, v in var.attrs.items() if k not in ("flag_values", "flag_meanings")}
            variables[name] = xr.Variable(var.dims, np.asarray(var.values) != 0, attrs)
    parts: dict[str, list[str]] = {}
    for name, var in variables.items():
        if PART_OF_VARIABLE in var.attrs:
            parts.setdefault(str(var.attrs[PART_OF_VARIABLE]), []).append(name)
    part_dims = {n for n, v in variables.items() if PART_OF_DIMENSION in v.attrs and v.dims == (n,)}
    for target, names in parts.items():
        first = variables[names[0]]
        part_dim = next((d for d in first.dims if d in part_dims), None)
        if part_dim is None:
            raise InputError(f"{source}: variable {names[0]!r} is part of {target!r} but has no part dimension")
        dim = str(variables[part_dim].attrs[PART_OF_DIMENSION])
        axis = first.dims.index(part_dim)
        size = ds.sizes.get(dim, 0)
        shape = list(first.shape)
        shape[axis] = size
        data = np.empty(shape, dtype=np.result_type(*(variables[n].dtype for n in names)))
        covered = np.zeros(size, int)
        for n in names:
            var = variables.pop(n)
            this = next(d for d in var.dims if d in part_dims)
            positions = np.asarray(variables[this].values, dtype=int)
            if positions.size and (positions.min() < 0 or positions.max() >= size):
                raise InputError(f"{source}: {this} has positions outside the dimension {dim!r}")
            index = [slice(None)] * data.ndim
            index[axis] = positions
            data[tuple(index)] = np.moveaxis(np.asarray(var.values), var.dims.index(this), axis)
            covered[positions] += 1
        if not np.all(covered == 1):
            raise InputError(f"{source}: the parts of {target!r} do not cover {dim!r} once")
        attrs = {k: v for k, v in first.attrs.items() if k not in ("units", PART_OF_VARIABLE)}
        dims = tuple(dim if d == part_dim else d for d in first.dims)
        variables[target] = xr.Variable(dims, data, attrs)
    for name in [n for n, v in variables.items() if part_dims & set(v.dims)]:
        del variables[name]
        coords.discard(name)
    try:
        record = json.loads(gattrs.pop(RECORD, "{}"))
    except ValueError:
        raise InputError(f"{source}: the attribute {RECORD} is not JSON") from None
    for owner, changes in record.items():
        attrs = gattrs if owner == "" else variables[owner].attrs if owner in variables else None
        if attrs is None:
            continue
        for key, before in changes.items():
            if before is None:
                attrs.pop(key, None)
            else:
                attrs[key] = before
    return xr.Dataset(
        {n: v for n, v in variables.items() if n not in coords},
        coords={n: v for n, v in variables.items() if n in coords},
        attrs=gattrs,
    )

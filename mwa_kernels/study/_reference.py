"""The study-file reference and its JSON Schema, generated from the key table (``_keys.py``) and the
parameters' own metadata (``_params.py``), so that neither can drift from what the validator accepts.

``study_reference_markdown()`` is the generated part of docs/studies.md; ``study_json_schema()`` is
docs/study.schema.json (tests/test_study_reference.py checks both against the committed files and
rewrites them with ``python tests/test_study_reference.py``).
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .._params import Harmonic, Parameters
from . import _keys as K

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

# Rules of the parameters that are not in a field's own range metadata (_params.py's cross-field checks).
_PARAMETER_RULES = {
    "bearing.pitch_diameter": "> ball_diameter",
    "bearing.inner_groove_radius": "> ball_diameter / 2",
    "bearing.outer_groove_radius": "> ball_diameter / 2",
    "waviness.ball_phase_offsets": "empty or one per ball (bearing.n_balls)",
    "structure.mass": "with inertia: kind = mass, or a free-free modal model (then operation.gravity = 0)",
    "structure.inertia": "3 values > 0, with mass",
    "structure.mode": "frequency_hz > 0 [Hz], damping_ratio in [0, 1), modal_mass > 0 [kg] (default 1), shape 5 values",
    "structure.point": "name an identifier; shapes one 5-value list per mode; position 3 values [m]",
    "structure.frf": "frequencies > 0 ascending [Hz]; real and imaginary parts, one 5 x 5 matrix per frequency",
}
_RANGE_TEXT = {"min": ">=", "min_exclusive": ">", "max": "<=", "max_exclusive": "<"}
_HARMONICS = {"type": "array", "items": {"$ref": "#/$defs/harmonic"}}
# The composite parameter kinds (_params.py metadata "kind"): their type in words and their schema.
_COMPOSITE = {
    # a surface: harmonics {order, amplitude, phase}, or a measured profile (a table) fitted to them
    "harmonics": (
        "array of tables {order, amplitude, phase}, or a table (a measured profile)",
        {"anyOf": [_HARMONICS, {"type": "object"}]},
    ),
    "ball_harmonics": (
        "array, one per ball: an array of tables {order, amplitude, phase}, or a table",
        {"type": "array", "items": {"anyOf": [_HARMONICS, {"type": "object"}]}},
    ),
    "floats": ("array of numbers", {"type": "array", "items": {"type": "number"}}),
    # the [structure] section's receptance table, modes and response points (docs/model.md section 17)
    "frf": (
        "table {frequency_hz, receptance_real, receptance_imag}",
        {
            "type": "object",
            "required": ["frequency_hz", "receptance_real", "receptance_imag"],
            "properties": {
                "frequency_hz": {"type": "array", "items": {"type": "number"}},
                "receptance_real": {"type": "array"},
                "receptance_imag": {"type": "array"},
            },
            "additionalProperties": False,
        },
    ),
    "modes": (
        "array of tables {frequency_hz, damping_ratio, modal_mass, shape}",
        {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["frequency_hz"],
                "properties": {
                    "frequency_hz": {"type": "number", "exclusiveMinimum": 0},
                    "damping_ratio": {"type": "number", "minimum": 0, "exclusiveMaximum": 1},
                    "modal_mass": {"type": "number", "exclusiveMinimum": 0},
                    "shape": {"type": "array", "items": {"type": "number"}, "minItems": 5, "maxItems": 5},
                },
                "additionalProperties": False,
            },
        },
    ),
    "points": (
        "array of tables {name, shapes, position}",
        {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["name"],
                "properties": {
                    "name": {"type": "string"},
                    "shapes": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                    "position": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                },
                "additionalProperties": False,
            },
        },
    ),
    "names": ("array of strings", {"type": "array", "items": {"type": "string"}}),
}


# ----------------------------------------------------------------------------- text helpers


def _literal(value: Any) -> str:
    """``value`` as a TOML literal (what one writes in a study file)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        if value != 0 and not 1e-3 <= abs(value) < 1e6:  # 2.075e+11, not 207500000000.0
            mantissa, exponent = f"{value:.15e}".split("e")
            return f"{mantissa.rstrip('0').rstrip('.')}e{exponent}"
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_literal(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_literal(v)}" for k, v in value.items()) + "}"
    return str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _number_text(x: float) -> str:
    if isinstance(x, int):
        return str(x)
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else repr(float(x))


def _default_text(key: K.StudyKey) -> str:
    if key.default is K.REQUIRED:
        return "required"
    if key.default is K.DERIVED:
        return "see description"
    if key.type in ("table", "array of tables"):
        return f"`{_literal(key.default)}`" if key.default else "-"
    return f"`{_literal(key.default)}`"


def _allowed_text(key: K.StudyKey) -> str:
    parts = []
    if key.choices:
        parts.append(", ".join(f"`{_literal(c)}`" for c in key.choices))
    if key.minimum is not None:
        parts.append(f"{'>' if key.exclusive_minimum else '>='} {_number_text(key.minimum)}")
    if key.maximum is not None:
        parts.append(f"<= {_number_text(key.maximum)}")
    if key.allowed:
        parts.append(key.allowed)
    return "; ".join(parts)


def _type_text(key: K.StudyKey) -> str:
    if key.type == "array":
        inner = (
            f" of {key.items}s"
            if key.items and " or " not in key.items
            else (f" of {key.items.replace(' or ', 's or ')}s" if key.items else "")
        )
        return f"array{inner}" + (f" ({key.length})" if key.length else "")
    if key.type in ("table", "array of tables") and key.contains:
        target = (
            "parameter tables"
            if key.contains == "parameters"
            else ("distribution" if key.contains == "distribution" else K.TABLES[key.contains])
        )
        return f"{key.type}: {target}"
    return key.type


def _paper_text(kind: str, value) -> str:
    """A parameter value of the paper's case as the reference shows it (harmonics summarised)."""
    if kind == "harmonics":
        return f"orders {value[0].order}-{value[-1].order}, {value[0].amplitude:g} m, phase 0"
    return f"`{_literal(value)}`"


def _parameter_rows() -> list[tuple[str, str, str, str, str, str]]:
    """(key, type, unit, default, allowed, description) of every parameter, as [base] takes them: the
    default wheel's value, and the paper's case's where it differs (study.wheel = "paper")."""
    default_wheel, paper = Parameters(), Parameters.paper()
    rows = []
    for section in dataclasses.fields(Parameters):
        current, paper_section = getattr(default_wheel, section.name), getattr(paper, section.name)
        for f in dataclasses.fields(section.metadata["type"]):
            meta, value = f.metadata, getattr(current, f.name)
            kind, path = meta.get("kind", "float"), f"{section.name}.{f.name}"
            unit = "" if meta.get("unit", "-") == "-" else meta["unit"]
            rules = [f"{_RANGE_TEXT[r]} {_number_text(meta[r])}" for r in _RANGE_TEXT if r in meta]
            if kind == "choice":
                rules.insert(0, ", ".join(f"`{_literal(c)}`" for c in meta["choices"]))
            if path in _PARAMETER_RULES:
                rules.append(_PARAMETER_RULES[path])
            if kind == "harmonics":
                type_ = _COMPOSITE[kind][0]
                default = _paper_text(kind, value) if value else "`[]`"
                rules.append("order an integer >= 1, amplitude >= 0 [m], phase [rad] (default 0)")
            elif kind in _COMPOSITE:
                type_ = _COMPOSITE[kind][0]
                default = (
                    "not given" if value is None else (f"`{_literal(list(value))}`" if not value else "see description")
                )
            elif kind == "optional":  # a number that may be left out: the class says what stands in for it
                type_ = "number (optional)"
                default = "not given" if f.default is None else f"`{_literal(f.default)}`"
            else:
                type_ = {"float": "number", "int": "integer", "choice": "string"}.get(kind, kind)
                default = f"`{_literal(value)}`"
            paper_value = getattr(paper_section, f.name)
            if paper_value != value:
                default += ' (`wheel = "paper"`: ' + _paper_text(kind, paper_value) + ")"
            rows.append((path, type_, unit, default, "; ".join(rules), meta.get("doc", "")))
        for name, (unit, doc) in getattr(section.metadata["type"], "FILE_KEYS", {}).items():
            rows.append((f"{section.name}.{name}", "string", unit, "not given", "a path, relative to the file", doc))
    return rows


def study_reference_markdown() -> str:
    """The reference of every key of a study file, as markdown tables (the generated part of
    docs/studies.md).

    Returns
    -------
    str
        One table per study table (key, type, unit, default, allowed values, description), then the
        parameters that ``[base]`` and ``[[design.config]]`` take.
    """
    out = []
    for table, title in K.TABLES.items():
        heading = (
            "Top level"
            if table == ""
            else (title[0].upper() + title[1:] if not title.startswith("[") else f"`{title}`")
        )
        out += [f"### {heading}", ""]
        out += ["| key | type | unit | default | allowed | description |", "|---|---|---|---|---|---|"]
        for key in K.keys_of(table):
            out.append(
                "| "
                + " | ".join(
                    _cell(x)
                    for x in (
                        f"`{key.name}`",
                        _type_text(key),
                        key.unit,
                        _default_text(key),
                        _allowed_text(key),
                        key.description,
                    )
                )
                + " |"
            )
        out.append("")
    out += [
        "### Parameters (`[base.<section>]` and `[[design.config]]`)",
        "",
        "The tables of `mwa config --dump`; a key given replaces that value of the study's wheel "
        "(`study.wheel`: the default wheel, or the paper's case where the default column says so), "
        "a waviness surface given replaces that whole surface. An input path `section.key` of "
        "`[[design.input]]` names one of these.",
        "",
        "| key | type | unit | default | allowed | description |",
        "|---|---|---|---|---|---|",
    ]
    for row in _parameter_rows():
        path, *rest = row
        out.append("| " + " | ".join(_cell(x) for x in (f"`{path}`", *rest)) + " |")
    out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------- JSON Schema


def _description(text: str, unit: str = "", allowed: str = "") -> str:
    extra = [f"[{unit}]"] if unit and unit != "1" else []
    if allowed:
        extra.append(f"({allowed})")
    return " ".join([text, *extra]).strip()


def _scalar_schema(type_: str) -> dict:
    return {
        "number": {"type": "number"},
        "integer": {"type": "integer"},
        "string": {"type": "string"},
        "boolean": {"type": "boolean"},
        "number or string": {"type": ["number", "string"]},
    }[type_]


def _key_schema(key: K.StudyKey) -> dict:
    if key.contains:
        ref = {"$ref": f"#/$defs/{_def_name(key.contains)}"}
        node = {"type": "array", "items": ref} if key.type == "array of tables" else dict(ref)
    elif key.type == "array":
        node = {"type": "array", "items": _scalar_schema(key.items or "number")}
        if key.length:
            node.update(minItems=key.length, maxItems=key.length)
        else:
            node["minItems"] = 1
    elif key.path == "simulation.window":
        node = {"anyOf": [{"type": "number", "exclusiveMinimum": 0}, {"const": "separate"}]}
    else:
        node = _scalar_schema(key.type)
        if key.choices:
            node["enum"] = list(key.choices)
        if key.minimum is not None:
            node["exclusiveMinimum" if key.exclusive_minimum else "minimum"] = key.minimum
        if key.maximum is not None:
            node["maximum"] = key.maximum
    node["description"] = _description(key.description, key.unit, key.allowed)
    if key.default is not K.REQUIRED and key.default is not K.DERIVED and not key.contains:
        node["default"] = key.default
    return node


def _def_name(table: str) -> str:
    return {"": "study_file", "parameters": "parameters"}.get(table, table.replace("[]", "").replace(".", "_"))


def _table_schema(table: str) -> dict:
    keys = K.keys_of(table)
    node = {"type": "object", "additionalProperties": False, "properties": {k.name: _key_schema(k) for k in keys}}
    if any(k.required for k in keys):
        node["required"] = [k.name for k in keys if k.required]
    if table == "distribution":
        node["allOf"] = [
            {
                "if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]},
                "then": {"required": list(need), "propertyNames": {"enum": ["kind", *need, *optional]}},
            }
            for kind, (need, optional) in K.DISTRIBUTIONS.items()
        ]
    return node


def _parameters_schema() -> dict:
    sections = {}
    for section in dataclasses.fields(Parameters):
        props = {}
        for f in dataclasses.fields(section.metadata["type"]):
            meta = f.metadata
            kind, unit = meta.get("kind", "float"), meta.get("unit", "-")
            if kind in _COMPOSITE:
                node = dict(_COMPOSITE[kind][1])
            elif kind == "choice":
                node = {"type": "string", "enum": list(meta["choices"])}
            elif kind in ("float", "int", "optional"):  # optional: a number that may be left out
                node = {"type": "integer" if kind == "int" else "number"}
                for rule, word in (
                    ("min", "minimum"),
                    ("min_exclusive", "exclusiveMinimum"),
                    ("max", "maximum"),
                    ("max_exclusive", "exclusiveMaximum"),
                ):
                    if rule in meta:
                        node[word] = meta[rule]
            else:  # a kind this schema does not know: no constraint but the description
                node = {}
            default = f.default if f.default is not dataclasses.MISSING else None
            if default is not None and kind not in _COMPOSITE:
                node["default"] = default
            node["description"] = _description(
                meta.get("doc", ""), "" if unit == "-" else unit, _PARAMETER_RULES.get(f"{section.name}.{f.name}", "")
            )
            props[f.name] = node
        for name, (_, doc) in getattr(section.metadata["type"], "FILE_KEYS", {}).items():
            props[name] = {"type": "string", "description": doc}  # read by the file readers (_config_io.py)
        sections[section.name] = {
            "type": "object",
            "additionalProperties": False,
            "properties": props,
            "description": section.metadata.get("doc", ""),
        }
    return {
        "type": "object",
        "additionalProperties": False,
        "properties": sections,
        "description": "parameter overrides: the tables of `mwa config --dump`",
    }


def _harmonic_schema() -> dict:
    props = {}
    for f in dataclasses.fields(Harmonic):
        meta = f.metadata
        node = {"type": "integer" if meta.get("kind") == "int" else "number"}
        if "min" in meta:
            node["minimum"] = meta["min"]
        if f.default is not dataclasses.MISSING:
            node["default"] = f.default
        node["description"] = _description(meta.get("doc", ""), "" if meta.get("unit") == "-" else meta["unit"])
        props[f.name] = node
    return {"type": "object", "additionalProperties": False, "required": ["order", "amplitude"], "properties": props}


def study_json_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a study file, for editors (e.g. a TOML language server).

    It states every key, its type, range and default; the validator (``parse_study``) checks more
    (cross-key rules such as settle < t_end, and that every configuration is a valid wheel).

    Returns
    -------
    dict
        The schema, as written to docs/study.schema.json.
    """
    defs = {_def_name(t): _table_schema(t) for t in K.TABLES if t != ""}
    defs["parameters"] = _parameters_schema()
    defs["harmonic"] = _harmonic_schema()
    top = _table_schema("")
    schema = {
        "$schema": SCHEMA_DIALECT,
        "title": "mwa_kernels study file",
        "description": "A study: the base wheel, the analysis, its settings and what varies (docs/studies.md).",
        **top,
        "$defs": defs,
    }
    json.dumps(schema, allow_nan=False)  # finite and serialisable
    return schema

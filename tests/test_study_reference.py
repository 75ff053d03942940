"""The study-file reference (docs/studies.md) and its JSON Schema (docs/study.schema.json) are generated
from the validator's key table and cannot drift from it: the committed files are the generated ones, each
table of the reference lists exactly the keys the validator accepts there, the documented defaults are the
validator's, and the shipped studies validate against the schema.

Regenerate both files with ``python tests/test_study_reference.py``.
"""

import json
import re
import sys
import tomllib
from pathlib import Path

import pytest

from mwa_kernels.study import STUDY_KEYS, load_study, parse_study, study_json_schema, study_reference_markdown
from mwa_kernels.study import _keys as K

ROOT = Path(__file__).resolve().parents[1]
STUDIES_MD = ROOT / "docs" / "studies.md"
SCHEMA_JSON = ROOT / "docs" / "study.schema.json"
BEGIN = "<!-- BEGIN GENERATED: study keys (python tests/test_study_reference.py rewrites it) -->"
END = "<!-- END GENERATED: study keys -->"


def _with_reference(text: str) -> str:
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{study_reference_markdown()}{END}{tail}"


def _schema_text() -> str:
    return json.dumps(study_json_schema(), indent=2) + "\n"


def test_the_committed_reference_is_the_generated_one():
    text = STUDIES_MD.read_text(encoding="utf-8")
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    assert text == _with_reference(text), "docs/studies.md is stale: run python tests/test_study_reference.py"


def test_the_committed_schema_is_the_generated_one():
    assert SCHEMA_JSON.read_text(encoding="utf-8") == _schema_text(), (
        "docs/study.schema.json is stale: run python tests/test_study_reference.py"
    )


# A minimal valid study that reaches each table, with {zzz} where an unknown key goes in it, and the
# reader that validates it. A table added to the key table needs its line here.
_HEAD = '[study]\nname = "t"\n'
_TOLERANCE = (
    "[tolerance]\n{zzz}speeds_rpm = [5000.0]\n[[tolerance.requirement]]\n{zzz_requirement}"
    'lines = ["IF_4"]\nchannel = "bearing_Fy"\nlimit = 1.0\n[[tolerance.surface]]\n{zzz_surface}'
    'surface = "inner_radial"\norders = [1, 12]\ntolerance_bounds = [1e-8, 1e-6]\n'
)
_REACH = {
    "": ("study", "{zzz}" + _HEAD),
    "study": ("study", _HEAD + "{zzz}"),
    "simulation": ("study", _HEAD + "[simulation]\n{zzz}"),
    "spectrum": ("study", _HEAD + "[spectrum]\n{zzz}"),
    "campbell": ("study", _HEAD + "[campbell]\n{zzz}"),
    "harmonic_balance": ("study", _HEAD + 'analysis = "lines"\n[harmonic_balance]\n{zzz}'),
    "design": ("study", _HEAD + '[design]\nkind = "single"\n{zzz}'),
    "design.input[]": (
        "study",
        _HEAD + '[design]\nkind = "grid"\n[[design.input]]\npath = "operation.preload"\nvalues = [80.0]\n{zzz}',
    ),
    "distribution": (
        "study",
        _HEAD + '[design]\nkind = "random"\n[[design.input]]\npath = "operation.preload"\n'
        '[design.input.distribution]\nkind = "uniform"\nlow = 70.0\nhigh = 90.0\n{zzz}',
    ),
    "design.waviness[]": (
        "study",
        _HEAD + '[design]\nkind = "random"\n[[design.waviness]]\nsurface = "ball"\n'
        "count = 1\norders = [1, 2]\n"
        'amplitude = {{kind = "uniform", low = 0.0, high = 1e-8}}\n{zzz}',
    ),
    "design.ball_size": ("study", _HEAD + '[design]\nkind = "random"\n[design.ball_size]\ngrade = "G10"\n{zzz}'),
    "design.waviness_spectrum[]": (
        "study",
        _HEAD + '[design]\nkind = "random"\n[[design.waviness_spectrum]]\n'
        'surface = "inner_radial"\norders = [1, 12]\n'
        "reference_amplitude = 5e-8\nexponent = 1.0\n{zzz}",
    ),
    "tolerance": ("tolerance", _HEAD + _TOLERANCE),
    "tolerance.requirement[]": ("tolerance", _HEAD + _TOLERANCE),
    "tolerance.surface[]": ("tolerance", _HEAD + _TOLERANCE),
}
_SLOT = {"tolerance.requirement[]": "zzz_requirement", "tolerance.surface[]": "zzz_surface"}


def _reach(table: str, unknown: bool) -> tuple:
    if table not in _REACH:
        pytest.fail(f"no study reaches table {table!r}: add one to _REACH in {Path(__file__).name}")
    reader, text = _REACH[table]
    slots = {"zzz": "", "zzz_requirement": "", "zzz_surface": ""}
    if unknown:
        slots[_SLOT.get(table, "zzz")] = "zzz = 1\n"
    if reader == "tolerance":
        from mwa_kernels.tolerance import parse_tolerance_study as parse
    else:
        parse = parse_study
    return parse, text.format(**slots)


@pytest.mark.parametrize("table", list(K.TABLES))
def test_each_table_accepts_exactly_the_documented_keys(table):
    parse, text = _reach(table, unknown=True)
    with pytest.raises(ValueError, match=r"zzz: unknown key \(valid: ") as error:
        parse(text)
    valid = re.search(r"\(valid: ([^)]*)\)", str(error.value)).group(1).split(", ")
    assert valid == [k.name for k in STUDY_KEYS if k.table == table]
    parse(_reach(table, unknown=False)[1])  # without the unknown key the study is valid


@pytest.mark.parametrize("table", ["simulation", "spectrum", "campbell"])
def test_the_documented_defaults_are_the_validators(table):
    from mwa_kernels.study._reference import _literal

    spec = parse_study(_HEAD)
    given = [k for k in K.keys_of(table) if k.default is not K.DERIVED]
    written = parse_study(_HEAD + f"[{table}]\n" + "".join(f"{k.name} = {_literal(k.default)}\n" for k in given))
    for k in given:
        assert getattr(spec, table)[k.name] == k.default == getattr(written, table)[k.name], k.path


def test_study_table_defaults_and_required_keys():
    spec = parse_study(_HEAD)
    for k in K.keys_of("study"):
        if not k.required:
            assert getattr(spec, k.name) == k.default, k.path
    with pytest.raises(ValueError, match=r"study\.name: is required"):
        parse_study("[study]\n")
    assert spec.design == K.key("design", "kind").default and spec.n == K.key("design", "n").default
    assert spec.levels == K.key("design", "levels").default


def _validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = study_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", sorted((ROOT / "studies").glob("*.toml")), ids=lambda p: p.name)
def test_the_shipped_studies_validate_against_the_schema(path):
    validator = _validator()
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    errors = [e.message for e in validator.iter_errors(data)]
    assert not errors, errors
    load_study(path)  # its files (a structure's modes table) relative to the study file, as `mwa run` reads it


@pytest.mark.parametrize(
    "body, where",
    [
        ("[simulation]\ntt_end = 1.0\n", "tt_end"),
        ("[base.wheel]\nfly_mass = 3.0\n", "fly_mass"),
        ('[simulation]\ninner_solves = "fast"\n', "fast"),
        (
            '[design]\nkind = "random"\n[[design.input]]\npath = "operation.preload"\n'
            'distribution = {kind = "normal", mean = 80.0}\n',
            "std",
        ),
        ("[spectrum]\ninner_orders = 0\n", "0"),
    ],
)
def test_the_schema_rejects_what_the_validator_rejects(body, where):
    validator = _validator()
    errors = [e.message for e in validator.iter_errors(tomllib.loads(_HEAD + body))]
    assert errors and any(where in e for e in errors), errors
    with pytest.raises(ValueError):
        parse_study(_HEAD + body)


def main() -> None:
    STUDIES_MD.write_text(_with_reference(STUDIES_MD.read_text(encoding="utf-8")), encoding="utf-8")
    SCHEMA_JSON.write_text(_schema_text(), encoding="utf-8")
    print(f"wrote {STUDIES_MD.relative_to(ROOT)} and {SCHEMA_JSON.relative_to(ROOT)}")


if __name__ == "__main__":
    sys.exit(main())

"""Fixtures shared by the test modules.

``mwa``: the command line in this process, ``mwa(*args)`` -> (exit code, stdout, stderr);
``small_study``: the text of the small three-speed grid study the fault tests run (test_faults.py,
test_faults_inputs.py); ``write_study``: a study file under the test's tmp_path; ``without_created``:
a result without its creation time, to compare two runs of one study.

The study files that several tests share live in tests/data/ (each says who reads it); ``study_toml(name,
changes)`` gives one's text with some keys changed (a module that needs the text at import time imports
it: ``from conftest import study_toml``). A study only one test runs stays inline in that test.
"""

import json
import tomllib
from pathlib import Path

import pytest

from mwa_kernels.cli import main

DATA = Path(__file__).resolve().parent / "data"
SMALL_SPEEDS = (3000.0, 4000.0, 5000.0)


def study_toml(name: str, changes: dict | None = None) -> str:
    """The TOML text of tests/data/``name``.toml; with ``changes``, ``{"table.key": value}`` sets each key
    (a new key goes to the end of its table, a new table to the end of the file) and a value None removes
    the key, and the text is written anew from the parsed file (its comments dropped)."""
    text = (DATA / f"{name}.toml").read_text(encoding="utf-8")
    if not changes:
        return text
    data = tomllib.loads(text)
    for dotted, value in changes.items():
        *tables, key = dotted.split(".")
        table = data
        for t in tables:
            table = table.setdefault(t, {})
        if value is None:
            table.pop(key, None)
        else:
            table[key] = value
    return "\n".join(_toml_lines(data, "")) + "\n"


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"{value!r} has no TOML form here")


def _toml_lines(table: dict, prefix: str) -> list[str]:
    def is_array_of_tables(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)

    lines = [
        f"{k} = {_toml_value(v)}" for k, v in table.items() if not isinstance(v, dict) and not is_array_of_tables(v)
    ]
    for k, v in table.items():
        if isinstance(v, dict):
            lines += [f"[{prefix}{k}]", *_toml_lines(v, f"{prefix}{k}.")]
        elif is_array_of_tables(v):
            for item in v:
                lines += [f"[[{prefix}{k}]]", *_toml_lines(item, f"{prefix}{k}.")]
    return lines


@pytest.fixture
def mwa(capsys):
    """``mwa(*args)``: runs ``mwa ARGS`` in this process (each argument as str), returns (exit code,
    stdout, stderr) and clears what it printed."""

    def run(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture(scope="session")
def small_study():
    """``small_study(name, seed=None, speeds=SMALL_SPEEDS)``: the TOML text of tests/data/small_grid_study.toml
    (the paper's case, spectra to 600 Hz, no natural frequencies) named ``name``, over ``speeds`` [rpm];
    without a ``seed`` the text has no seed line (the default seed)."""

    def text(name: str, seed: int | None = None, speeds=SMALL_SPEEDS) -> str:
        inputs = [{"path": "operation.speed_rpm", "values": [float(s) for s in speeds]}]
        return study_toml("small_grid_study", {"study.name": name, "study.seed": seed, "design.input": inputs})

    return text


@pytest.fixture
def write_study(tmp_path):
    """``write_study(text, name="study.toml")``: writes ``text`` to tmp_path / name, returns the path."""

    def write(text: str, name: str = "study.toml"):
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(scope="session")
def without_created():
    """``without_created(ds)``: a copy of a result without its ``created`` and ``run_wall_time_s``
    attributes, the things two runs of one study differ in."""

    def strip(ds):
        ds = ds.copy()
        ds.attrs.pop("created", None)
        ds.attrs.pop("run_wall_time_s", None)
        return ds

    return strip


@pytest.fixture(scope="session")
def export_runup():
    """A run-up result for the exports (tests/test_export*.py): test_disturbance's synthetic run-up (its
    lines' C_i known, Omega+IF_2 amplified x4 at 2400-2800 rpm), with its floor and the provenance a study result has
    and the study file of the paper wheel's run-up (studies/runup_disturbance.toml), whose wheel it names."""
    from test_disturbance import FLOOR, runup

    study = Path(__file__).resolve().parents[1] / "studies" / "runup_disturbance.toml"
    ds = runup()
    # the run-up's floor, as a study result has it: the lines a channel does not carry are left out
    ds["peak_above_floor"] = ds["peak_amplitude"] / FLOOR
    return ds.assign_attrs(
        study_name="runup_disturbance",
        study_file=study.read_text(encoding="utf-8"),
        package_version="0.0.test",
        git_commit="0123456789abcdef0123456789abcdef01234567",
        formulation="consistent",
    )


@pytest.fixture(scope="session")
def export_source(export_runup):
    """export.export_source of ``export_runup``: the paper wheel, its fitted disturbance model, 39 speeds."""
    from mwa_kernels.export import export_source as source

    return source(export_runup)

"""The shared study files of tests/data and conftest.study_toml, which the tests read them through: each file
is a valid study, and a changed text is the file's data with exactly those changes."""

import tomllib

import pytest
from conftest import DATA, study_toml

from mwa_kernels.study import parse_study


@pytest.mark.parametrize("path", sorted(DATA.glob("*.toml")), ids=lambda p: p.stem)
def test_every_shared_study_file_is_a_valid_study_and_its_text_is_the_file(path):
    assert study_toml(path.stem) == path.read_text(encoding="utf-8")
    spec = parse_study(study_toml(path.stem), path.name)
    assert spec.name == tomllib.loads(path.read_text(encoding="utf-8"))["study"]["name"]


def test_a_changed_study_text_is_the_file_with_those_keys_set_added_and_removed():
    original = tomllib.loads((DATA / "two_speed_list_study.toml").read_text(encoding="utf-8"))
    changes = {
        "study.name": "changed",  # set
        "study.seed": 2**63 - 1,  # added to its table
        "study.wheel": None,  # removed
        "study.chunk": None,  # absent: nothing to remove
        "harmonic_balance.method": "first_order",  # a new table
        "design.config": [{"operation": {"speed_rpm": 1e3}, "waviness": {"inner_radial": [{"order": 3}]}}],
    }
    changed = tomllib.loads(study_toml("two_speed_list_study", changes))
    original["study"].update(name="changed", seed=2**63 - 1)
    del original["study"]["wheel"]
    original["harmonic_balance"] = {"method": "first_order"}
    original["design"]["config"] = changes["design.config"]
    assert changed == original
    assert parse_study(study_toml("small_grid_study", {"spectrum.psd": True, "study.seed": 4})).seed == 4

"""The part store's assembly (study/_store.py): the parts hold their configurations labelled, each copied
into the final file as it is stored, the text widths recorded as each part is written; the file is the
study in memory, the invalid configurations' longer messages in a later part than the first included."""

import json

import netCDF4
import numpy as np
import pytest
import xarray as xr

from mwa_kernels.io import read_dataset
from mwa_kernels.study import _store, parse_study, run_study
from mwa_kernels.study._run import chunk_members, prepare_design, run_study_to_file

# large waviness: the screen fails a wheel of a later part than the first (a long "invalid configuration,
# skipped: ..." message)
_STUDY = """
[study]
name = "store"
analysis = "lines"
seed = 7
wheel = "default"
chunk_size = 4

[spectrum]
natural_frequencies = false

[design]
kind = "random"
n = 16

[[design.waviness]]
surface = "inner_radial"
count = 2
orders = [1, 8]
amplitude = {kind = "lognormal", median = 2e-6, sigma = 1.0}

[harmonic_balance]
method = "first_order"
"""


@pytest.mark.slow  # a study run: the kernels' compile, the screen, the gains
def test_the_assembled_file_is_the_study_in_memory(tmp_path, monkeypatch, without_created):
    spec = parse_study(_STUDY)
    design = prepare_design(spec, skip_invalid=True)
    assert design.invalid and min(design.invalid) > chunk_members(spec, design)[0][-1]  # not in the first part
    manifests = []
    assemble = _store.PartStore.assemble

    def recorded(self, attrs=None):  # the manifest as the assembly finds it
        manifests.append(json.loads(self.manifest_path.read_text()))
        return assemble(self, attrs)

    monkeypatch.setattr(_store.PartStore, "assemble", recorded)
    out = run_study_to_file(spec, tmp_path / "s.nc", design=design)
    xr.testing.assert_identical(without_created(read_dataset(out)), without_created(run_study(spec, design=design)))
    parts = manifests[0]["parts"]
    widths = [part["widths"]["status_message"] for _, part in sorted(parts.items(), key=lambda kv: int(kv[0]))]
    assert max(widths) > widths[0]  # a later part's text is the widest: the file has its width
    with netCDF4.Dataset(out) as nc:
        assert nc.dimensions["status_message_strlen"].size == max(widths)
        assert all(nc.variables[n].chunking()[0] > 1 for n in ("status", "spectrum_force", "peak_found"))
    assert not out.with_name(out.name + ".parts").exists()
    assert np.array_equal(read_dataset(out).config.values, np.arange(16))

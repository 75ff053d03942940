"""One status enumeration (kernels/_layout.py): every code has a message and a name, and every status
variable the package writes carries it as CF flag attributes through NetCDF."""

import numpy as np

import mwa_kernels as mk
from mwa_kernels.dynamics import simulate
from mwa_kernels.io import read_dataset, write_dataset
from mwa_kernels.kernels import _layout as L


def test_every_code_has_a_message_and_a_name():
    codes = {v for k, v in vars(L).items() if k.startswith("STATUS_") and isinstance(v, int)}
    assert codes == set(L.STATUS_MESSAGES) == set(L.STATUS_NAMES)
    assert all(" " not in name for name in L.STATUS_NAMES.values())


def test_status_variables_carry_the_flags_through_netcdf(tmp_path):
    datasets = {
        "simulate": simulate(speed_rpm=[3000.0], t_end=0.002),
        "bearing": mk.solve_load_distribution(load=[0.0, 0.0, 50.0, 0.0, 0.0]),
    }
    for name, ds in datasets.items():
        path = write_dataset(ds.drop_vars(["channels"], errors="ignore"), tmp_path / f"{name}.nc")
        attrs = read_dataset(path).status.attrs
        np.testing.assert_array_equal(attrs["flag_values"], sorted(L.STATUS_NAMES))
        meanings = attrs["flag_meanings"].split()
        assert meanings[0] == "converged" and len(meanings) == len(L.STATUS_NAMES), name
        assert attrs["units"] == "1"

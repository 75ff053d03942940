"""One status enumeration (mwa_kernels/_status.py, ``mk.Status``): every code has a flag name and a message,
the numbers saved files carry never change, a code read from a file is described whatever it is, the
kernels write the members, and every status variable the package writes carries them as CF flag
attributes through NetCDF."""

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels import InputError, Status
from mwa_kernels._status import RETIRED, status_attrs
from mwa_kernels.dynamics import simulate
from mwa_kernels.io import read_dataset, write_dataset

# The file format: these numbers are in saved datasets, so a code keeps its number and name forever.
SAVED = {
    0: "converged",
    1: "load_distribution_not_converged",
    2: "ball_equilibrium_not_converged",
    3: "stiffness_singular",
    4: "non_finite",
    5: "static_equilibrium_failed",
    6: "every_ball_lost_contact",
    7: "invalid_skipped",
    8: "harmonic_balance_not_converged",
    10: "fails_physical_screen",
    11: "contact_angle_implausible",
}


def test_every_code_has_its_saved_number_a_flag_name_and_a_message():
    assert {int(s): s.flag_name for s in Status} == SAVED
    assert mk.Status is Status and "Status" in mk.__all__
    assert all(s.flag_name.isidentifier() and s.flag_name.islower() for s in Status)  # one word of flag_meanings
    assert all(len(s.message) > 5 for s in Status)
    assert len({s.message for s in Status}) == len(Status)


def test_a_retired_code_is_never_reused():
    assert RETIRED.keys() == {9} and not RETIRED.keys() & set(map(int, Status))
    with pytest.raises(ValueError):
        Status(9)


def test_describe_answers_for_every_code_a_file_may_hold():
    assert Status.describe(Status.SCREENED) == f"10 fails_physical_screen: {Status.SCREENED.message}"
    assert Status.describe(np.int32(1)) == Status.describe(1) == Status.describe(Status.MAX_ITERATIONS)
    retired = Status.describe(9)
    assert retired.startswith("9 harmonic_balance_unsupported: retired") and "ball waviness" in retired
    unknown = Status.describe(42)
    assert unknown.startswith("42: not a status code of this version") and "newer version" in unknown
    for bad in (1.0, "1", None):
        with pytest.raises(InputError, match="is not a status code: must be an integer"):
            Status.describe(bad)


def test_messages_are_the_members_messages_in_order():
    codes = np.array([0, 4, 0], np.int32)
    assert Status.messages(codes) == [Status.CONVERGED.message, Status.NON_FINITE.message, "converged"]
    with pytest.raises(ValueError):
        Status.messages([9])


def test_status_attrs_list_every_member_once():
    attrs = status_attrs()
    assert attrs["flag_values"].dtype == np.int32 and list(attrs["flag_values"]) == sorted(SAVED)
    assert attrs["flag_meanings"].split() == [SAVED[c] for c in sorted(SAVED)]
    assert attrs["comment"] == "; ".join(Status.describe(c) for c in sorted(SAVED))


def test_the_kernels_write_the_members_and_the_flags_decode_them_after_netcdf(tmp_path):
    """The load distribution and integrator kernels compare and assign Status members inside Taichi scope
    (an IntEnum member compiles as a constant): converged, the iteration limit (a tolerance no solve
    reaches) and a non-finite state (a 1 mg bracket diverges); the files decode them by their flags."""
    p = mk.Parameters()
    datasets = {
        "simulate": simulate([p, p.with_values("wheel", bracket_mass=1e-6)], speed_rpm=[3000.0] * 2, t_end=0.002),
        "bearing": mk.solve_load_distribution(load=[0.0, 0.0, 50.0, 0.0, 0.0]),
        "bearing_limit": mk.solve_load_distribution(load=[0.0, 0.0, 50.0, 0.0, 0.0], tolerance=1e-30),
    }
    expected = {
        "simulate": [Status.CONVERGED, Status.NON_FINITE],
        "bearing": [Status.CONVERGED],
        "bearing_limit": [Status.MAX_ITERATIONS],
    }
    for name, ds in datasets.items():
        assert list(ds.status.values) == expected[name], name
        assert list(ds.status_message.values) == Status.messages(expected[name]), name
        path = write_dataset(ds.drop_vars(["channels"], errors="ignore"), tmp_path / f"{name}.nc")
        back = read_dataset(path).status
        assert back.attrs["units"] == "1"
        flags = dict(zip(back.attrs["flag_values"].tolist(), back.attrs["flag_meanings"].split()))
        assert flags == SAVED, name
        assert [flags[int(c)] for c in back.values] == [s.flag_name for s in expected[name]], name

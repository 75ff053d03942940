"""The state layout (system/_layout.py): the one definition of the wheel's coordinates, channels and record,
the sizes the package takes from it, and the seam that appends a structure's coordinates."""

import numpy as np
import pytest

from mwa_kernels import Parameters, system
from mwa_kernels._errors import InputError
from mwa_kernels.dynamics._settings import time_series_bytes
from mwa_kernels.system import WHEEL_LAYOUT, StateLayout, SystemModel


def test_the_wheel_layout_is_the_13_dofs_10_channels_and_a_record_of_q_dq_ddq():
    layout = StateLayout.wheel()
    assert layout == WHEEL_LAYOUT
    assert (layout.n_dof, layout.n_state, layout.n_channels, layout.n_record) == (13, 26, 10, 39)
    assert layout.dof_names[:5] == ("u_fw", "v_fw", "w_fw", "theta_u_fw", "theta_v_fw")
    assert layout.dof_names[10:] == ("u_f", "v_f", "w_f")
    assert [layout.dof_units[i] for i in (0, 3, 10)] == ["m", "rad", "m"]
    assert layout.group("flywheel") == slice(0, 5)
    assert layout.group("spindle") == slice(5, 10)
    assert layout.group("bracket") == slice(10, 13)
    assert layout.channels[layout.channel_group("bearing")] == system.BEARING_CHANNELS
    assert layout.channels[layout.channel_group("interface")] == system.INTERFACE_CHANNELS
    assert [layout.record(p) for p in system.RECORD_PARTS] == [slice(0, 13), slice(13, 26), slice(26, 39)]
    # every (x, y) pair is a u/v or theta_u/theta_v pair of one body
    for i, j in layout.lateral_pairs:
        x, y = layout.dof_names[i], layout.dof_names[j]
        assert (x.replace("u", "v", 1), x.split("_")[-1]) == (y, y.split("_")[-1])


def test_the_public_names_and_the_model_are_sized_by_the_layout():
    assert system.DOF_NAMES == WHEEL_LAYOUT.dof_names and system.DOF_UNITS == WHEEL_LAYOUT.dof_units
    assert system.CHANNELS == WHEEL_LAYOUT.channels and system.CHANNEL_UNITS == WHEEL_LAYOUT.channel_units
    assert system.FLYWHEEL == WHEEL_LAYOUT.group("flywheel") and system.SPINDLE == WHEEL_LAYOUT.group("spindle")
    s = SystemModel.from_parameters(Parameters())
    n = WHEEL_LAYOUT.n_dof
    for matrix in (s.mass, s.stiffness, s.damping, s.gyroscopic):
        assert matrix.shape == (n, n)
    assert s.gravity_load().shape == s.imbalance_amplitude(1.0).shape == (n,)
    a_k, a_c = s.interface_matrices()
    assert np.hstack([a_k, a_c]).shape == (len(system.INTERFACE_CHANNELS), WHEEL_LAYOUT.n_state)
    # the bracket's rigid-body translations are its own group's coordinates
    modes = system.rigid_body_modes(0.02, 0.0)
    np.testing.assert_array_equal(modes[WHEEL_LAYOUT.group("bracket"), :3], np.eye(3))


def test_the_memory_limit_counts_the_layouts_channels_and_record():
    per_sample = WHEEL_LAYOUT.n_channels + WHEEL_LAYOUT.n_record
    assert time_series_bytes(3, 7) == 3 * 7 * 10 * 8
    assert time_series_bytes(3, 7, record_dofs=True) == 3 * 7 * per_sample * 8 == 3 * 7 * 49 * 8


def test_appended_coordinates_come_after_the_wheels_which_keep_their_indices():
    mount = WHEEL_LAYOUT.with_coordinates(
        "mount", ("eta_1", "eta_2", "eta_3"), ("m", "m", "m"), lateral_pairs=((0, 1),)
    )
    assert mount.n_dof == 16 and mount.n_state == 32 and mount.n_record == 48
    assert mount.group("mount") == slice(13, 16)
    for g in ("flywheel", "spindle", "bracket"):
        assert mount.group(g) == WHEEL_LAYOUT.group(g)
    assert mount.dof_names[:13] == WHEEL_LAYOUT.dof_names and mount.dof_names[13:] == ("eta_1", "eta_2", "eta_3")
    assert mount.lateral_pairs == WHEEL_LAYOUT.lateral_pairs + ((13, 14),)
    assert mount.record("velocity") == slice(16, 32) and mount.record("acceleration") == slice(32, 48)
    assert mount.channels == WHEEL_LAYOUT.channels
    assert WHEEL_LAYOUT.n_dof == 13  # the wheel's own layout is untouched (frozen)


@pytest.mark.parametrize(
    "group, names, units, message",
    [
        ("spindle", ("eta_1",), ("m",), "group = 'spindle' is already in the layout"),
        ("mount", (), (), "names of group 'mount' is empty"),
        ("mount", ("eta_1", "eta_2"), ("m",), "dof units: 14 for 15 dofs: must be one per dof"),
        ("mount", ("u_fw",), ("m",), "repeat a name"),
    ],
)
def test_a_bad_appended_group_is_refused(group, names, units, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        WHEEL_LAYOUT.with_coordinates(group, names, units)


def test_unknown_groups_and_record_parts_are_refused_by_name():
    with pytest.raises(InputError, match="group = 'hub' is not in the layout: must be one of"):
        WHEEL_LAYOUT.group("hub")
    with pytest.raises(InputError, match="channel group = 'axial' is not in the layout"):
        WHEEL_LAYOUT.channel_group("axial")
    with pytest.raises(InputError, match="part = 'jerk' is not in the record"):
        WHEEL_LAYOUT.record("jerk")
    with pytest.raises(InputError, match="dof group 'b' = \\[4, 13\\) is invalid: must start at 5"):
        StateLayout(
            WHEEL_LAYOUT.dof_names,
            WHEEL_LAYOUT.dof_units,
            (("a", 0, 5), ("b", 4, 13)),
            (),
            WHEEL_LAYOUT.channels,
            WHEEL_LAYOUT.channel_units,
            WHEEL_LAYOUT.channel_groups,
        )


def test_the_integrator_is_typed_from_the_layout():
    from mwa_kernels._runtime import ensure_runtime

    ensure_runtime()
    from mwa_kernels.kernels import _integrator as K

    assert K.N_DOF == WHEEL_LAYOUT.n_dof and K.vecq.n == WHEEL_LAYOUT.n_dof
    assert K.N_DRIVE == K.GRAVITY + WHEEL_LAYOUT.n_dof  # the gravity load fills the drive table's last slots

"""Friction at a contact that opens (issue 13, part 4; docs/model.md, Friction): the raceway-control
terms lambda M_g / d_b of Eqs. 20-21 limited by the traction mu Q the contact can carry, so that an
opened contact carries neither load nor friction while the paper's loaded contacts keep their results."""

import numpy as np
import pytest
from reference_bearing import reference_load_distribution
from test_clearance import deep_groove
from test_kernel_vs_reference import compare, reference_input

import mwa_kernels as mk
from mwa_kernels import bearing_force, solve_load_distribution
from mwa_kernels.bearing import OPENED_CONTACT_FRACTION, contact_opened

P = mk.Parameters.paper()
LITERAL = P.replace(lubricant=mk.Lubricant(traction_coefficient=1e9))  # mu Q >> m at any loaded contact

# Computed before the friction limit (the code of commit 7ebcd69): the paper case's bearing stiffness
# diagonal [N/m, N/m, N/m, N m/rad, N m/rad] at the calibrated preload, and the largest line amplitudes
# [N, N m] of 0.3 s of the paper case at 5000 rpm (settled from 0.1 s, line catalogue fit).
STIFFNESS_BEFORE = {
    0.0: [99305607.53481816, 99305607.53481819, 19734554.44985835, 2341.159136728264, 2341.159136728263],
    5000.0: [98290888.76520233, 98290888.7652024, 19388416.987341754, 2300.0959911176747, 2300.095991117672],
}
LINES_BEFORE = {
    "bearing_Fy": {
        "IF_4": 7.430728481533712,
        "Omega-OF_9": 4.05684017990675,
        "IF_5": 2.100647749316863,
        "Omega-OF_10": 1.5235310970867681,
        "Omega": 1.4966151428214203,
    },
    "bearing_Mx": {"Omega": 0.5779397953522832, "IF_4": 0.37733637577621865, "IF_1": 0.19781285022836828},
}


def test_the_traction_coefficient_is_a_validated_parameter():
    assert mk.Lubricant().traction_coefficient == 0.1
    with pytest.raises(ValueError, match="lubricant.traction_coefficient = 0 is out of range: must be > 0"):
        mk.Lubricant(traction_coefficient=0.0)


@pytest.mark.parametrize("speed", [0.0, 5000.0])
def test_the_paper_case_stiffness_is_unchanged(speed):
    ds = solve_load_distribution([P, LITERAL], speed_rpm=speed, waviness_time=[0.0123, 0.0123])
    smooth = solve_load_distribution(P, speed_rpm=speed).isel(config=0)
    np.testing.assert_allclose(np.diag(smooth.stiffness.values), STIFFNESS_BEFORE[speed], rtol=1e-6)
    k, k_literal = ds.stiffness.values
    assert np.abs(k - k_literal).max() <= 1e-12 * np.abs(k_literal).max()
    # every contact of the paper case carries far more than m / mu: the friction is m exactly
    m = mk.ball_kinematics(P.bearing, P.material, speed).gyroscopic_moment / P.bearing.ball_diameter
    assert np.all(ds.friction_inner.values == m) and np.all(ds.friction_outer.values == m)


def test_the_paper_case_line_amplitudes_are_unchanged():
    from mwa_kernels.dynamics import simulate
    from mwa_kernels.spectra import analyse_lines, wheel_line_catalogue

    sim = simulate(P, t_end=0.3, sample_rate=5000.0)
    settled = sim.channels.sel(time=slice(0.1 - 1e-12, None))
    settled.attrs = sim.channels.attrs
    lines = analyse_lines(settled, wheel_line_catalogue([P]), max_frequency_hz=1000.0).peak_amplitude.isel(config=0)
    for channel, expected in LINES_BEFORE.items():
        for line, amplitude in expected.items():
            assert float(lines.sel(channel=channel, peak=line)) == pytest.approx(amplitude, rel=1e-6), (channel, line)


def test_an_opened_contact_carries_no_load_and_no_friction():
    # a deep-groove bearing with clearance at speed under a radial load: opposite the load the balls
    # leave the inner race and ride on the outer one, held there by their centrifugal force
    p = deep_groove()
    ds = solve_load_distribution(p, load=[1000, 0, 0, 0, 0], speed_rpm=5000.0).isel(config=0)
    assert int(ds.status) == 0
    m = float(ds.gyroscopic_moment) / p.bearing.ball_diameter
    q_i, f_i = ds.Q_inner.values, ds.friction_inner.values
    opened = contact_opened(q_i, float(ds.load_scale))
    assert opened.sum() >= 2
    assert np.all(q_i[opened] == 0.0) and np.all(f_i[opened] == 0.0)  # exactly: delta <= 0
    assert np.all(ds.delta_inner.values[opened] < 0)
    # the outer contacts of those balls carry F_c, ~15 N: their friction is m (mu Q / m = 6.5, tanh = 1 - 4e-6)
    assert np.all(ds.Q_outer.values[opened] == pytest.approx(float(ds.centrifugal_force), rel=1e-3))
    # a lightly loaded contact carries the limited friction m tanh(mu Q / m) <= min(m, mu Q)
    light = (q_i > 0) & (0.1 * q_i < 5 * m)
    assert light.any()
    np.testing.assert_allclose(f_i[light], m * np.tanh(0.1 * q_i[light] / m), rtol=1e-12)
    assert np.all(f_i <= np.minimum(m, 0.1 * q_i) + 1e-15)
    loaded = 0.1 * q_i > 20 * m
    assert np.all(f_i[loaded] == m)


def test_the_opened_case_matches_the_reference_and_its_stiffness_is_the_derivative():
    p = deep_groove()
    kw = dict(speed_rpm=5000.0)
    kernel = solve_load_distribution(p, load=[1000, 0, 0, 0, 0], **kw).isel(config=0)
    inputs = reference_input(p, np.array([1000.0, 0, 0, 0, 0]), 5000.0, 0.0)
    n = p.bearing.n_balls
    ref = reference_load_distribution(
        inputs,
        x0={
            "displacement": kernel.displacement.values,
            "v": np.column_stack([kernel.ball_v_y.values[:n], kernel.ball_v_z.values[:n]]),
        },
    )
    compare(kernel, ref, float(kernel.load_scale), "opened contacts")
    # the friction as accurate as the loads it follows (dF/dQ <= mu; loads to 1e-9 F_s)
    np.testing.assert_allclose(
        kernel.friction_inner.values, ref["friction_inner"], rtol=0, atol=1e-9 * 0.1 * float(kernel.load_scale)
    )
    # the stiffness, with the friction's slope where it is not saturated (Q_theta = r_go F_o included)
    u = kernel.displacement.values
    r_o = p.bearing.outer_groove_centre_radius
    steps = np.array([1e-9, 1e-9, 1e-9, 1e-9 / r_o, 1e-9 / r_o])
    shifted = np.array([u + s * steps[k] * np.eye(5)[k] for k in range(5) for s in (1.0, -1.0)])
    f = bearing_force(shifted, p, **kw).restoring_force.values
    k_fd = np.array([-(f[2 * k] - f[2 * k + 1]) / (2 * steps[k]) for k in range(5)]).T
    k = kernel.stiffness.values
    scale = np.sqrt(np.outer(np.abs(np.diag(k)), np.abs(np.diag(k))))
    assert np.abs(k_fd - k).max() / scale.max() < 1e-6


def test_the_tilt_moment_of_an_unloaded_contact_vanishes_with_its_friction():
    # a bearing held at a displacement where one ball's outer contact is open at speed: no Q_theta from it
    p = deep_groove()
    kin = mk.ball_kinematics(p.bearing, p.material, 5000.0)
    m = kin.gyroscopic_moment / p.bearing.ball_diameter
    # rings moved apart radially, axially centred: the balls on the far side touch only the outer race,
    # those near the load direction both; at u = 0 (centred) every ball rides on the outer race alone
    centred = [0, 0, -p.bearing.centred_offset, 0, 0]
    ds = bearing_force(centred, p, speed_rpm=5000.0).isel(config=0)
    assert np.all(ds.Q_inner.values == 0.0) and np.all(ds.friction_inner.values == 0.0)
    np.testing.assert_allclose(ds.friction_outer.values, m * np.tanh(0.1 * ds.Q_outer.values / m), rtol=1e-12)
    # no net force or moment: the balls alike around the bearing; the axial force is the outer friction's
    f = ds.restoring_force.values
    assert np.abs(f[[0, 1, 3, 4]]).max() < 1e-9
    beta = ds.beta_outer.values
    q_z = -ds.Q_outer.values * np.sin(beta) + ds.friction_outer.values * np.cos(beta)
    assert f[2] == pytest.approx(q_z.sum(), rel=1e-12) and abs(f[2]) < 1e-9 * abs(ds.Q_outer.values).max()


def test_the_screen_criterion_is_a_zero_load():
    # the paper bearing at speed with waviness strong enough to open contacts under the preload
    strong = mk.Waviness.paper_case(amplitude=1e-6)
    p = P.replace(waviness=strong)
    pre = solve_load_distribution(P, speed_rpm=5000.0).displacement.values[0]
    times = np.linspace(0.0, 0.02, 17)
    ds = bearing_force(np.tile(pre, (times.size, 1)), p, speed_rpm=5000.0, waviness_time=times)
    q = np.minimum(ds.Q_inner.values, ds.Q_outer.values)
    opened = contact_opened(q, ds.load_scale.values[:, None])
    assert opened.any() and not opened.all()
    # an opened contact reads exactly zero, with no friction, where the literal friction kept ~0.1 N on it
    assert np.all(q[opened] == 0.0)
    assert np.all(ds.friction_inner.values[contact_opened(ds.Q_inner.values, ds.load_scale.values[:, None])] == 0.0)
    assert OPENED_CONTACT_FRACTION == 1e-6
    assert not contact_opened(np.nan, 1.0)

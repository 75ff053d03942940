"""The batched time integrator (groundwork of the nonlinear response, MODEL.md sections 5 and 7)."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

import mwa_kernels as mk
from mwa_kernels.dynamics import simulate

P = mk.Parameters.paper()
QUIET = P.replace(wheel=dataclasses.replace(P.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))
# without the spindle's axial-transversal coupling (a spring from the spindle's lateral to its axial
# motion with no counterpart on the ground side) the axial chain is a pure series of springs and the
# bracket springs carry the whole weight
ISOTROPIC = QUIET.replace(wheel=dataclasses.replace(QUIET.wheel, spindle_coupling_xz=0.0, spindle_coupling_yz=0.0))


def test_without_excitation_the_wheel_stays_at_its_static_equilibrium():
    ds = simulate(ISOTROPIC, speed_rpm=[0.0, 3000.0], t_end=0.01, waviness=False, record_dofs=True)
    assert (ds.status == 0).all() and (ds.ball_failures == 0).all()
    drift = np.abs(ds.dofs.values - ds.q_static.values[:, None, :]).max()
    assert drift < 1e-12  # m, rad: no drift from the equilibrium over 1000 steps
    weight = 9.81 * (5.2 + 1.5 + 1.5)
    np.testing.assert_allclose(ds.channels.sel(channel="ground_Fz").values, -weight, rtol=1e-9)
    np.testing.assert_allclose(ds.channels.sel(channel="bearing_Fz").values, 9.81 * 5.2, rtol=1e-9)


def test_axial_sag_under_gravity_matches_the_series_stiffness():
    ds = simulate(ISOTROPIC, speed_rpm=0.0, t_end=1e-3, waviness=False)
    q = ds.q_static.values[0]
    w = P.wheel
    g = 9.81
    # bracket on k_fz carries everything, spindle-bracket spring k_z1 carries flywheel and spindle
    w_f = -(w.flywheel_mass + w.spindle_mass + w.bracket_mass) * g / w.bracket_stiffness_z
    w_s = w_f - (w.flywheel_mass + w.spindle_mass) * g / w.spindle_axial_stiffness
    assert q[12] == pytest.approx(w_f, rel=1e-9) and q[7] == pytest.approx(w_s, rel=1e-9)
    # the flywheel on the preloaded pair: one bearing gains what the other loses, by the bearing's
    # own nonlinear axial law f_w(w), solved by hand here
    u_o = mk.solve_load_distribution(speed_rpm=0.0).displacement.values[0]

    def axial(w_rel):
        f = mk.bearing_force(np.array([u_o + [0, 0, w_rel, 0, 0], u_o - [0, 0, w_rel, 0, 0]]), speed_rpm=0.0)
        f_w = f.restoring_force.values[:, 2]
        return -(f_w[1] - f_w[0]) - w.flywheel_mass * g  # lower gains w_rel... upper (flipped) loses it

    sag = brentq(lambda x: axial(x), -5e-6, 5e-6, xtol=1e-18)
    assert q[2] - q[7] == pytest.approx(-abs(sag), rel=1e-6)


def test_batch_independence_and_determinism():
    speeds = np.array([5000.0, 1200.0, 3300.0, 4100.0])
    many = simulate(speed_rpm=speeds, t_end=2e-3)
    alone = simulate(speed_rpm=speeds[2], t_end=2e-3)
    np.testing.assert_array_equal(alone.channels.values[0], many.channels.values[2])
    again = simulate(speed_rpm=speeds, t_end=2e-3)
    np.testing.assert_array_equal(again.channels.values, many.channels.values)


@pytest.mark.parametrize("kwargs, message", [
    (dict(dt=2e-4), "dt = 0.0002 s is out of range"),
    (dict(sample_rate=3000.0), "must divide"),
    (dict(t_end=-1.0), "t_end = -1.0"),
    (dict(speed_rpm=[1.0, float("nan")]), "speed_rpm must be a finite scalar"),
])
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        simulate(**kwargs)

"""Unit slips refused as such (issue 20, section 4): a bearing typed in mm, an imbalance in g mm, and a load
distribution whose solved contact angle no groove can have, each with a message naming the parameter, its
value and the likely slip, before any work."""

import dataclasses
import math

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels._params import MAX_IMBALANCE_FRACTION, BearingGeometry, Wheel


@pytest.mark.parametrize(
    "given, message",
    [
        # the case: the ball in mm, the rest as it was
        ({"ball_diameter": 6}, ["bearing.ball_diameter = 6 m", "larger than the pitch diameter", "did you give mm?"]),
        # the whole bearing in mm: consistent with itself, out of scale
        (
            {"ball_diameter": 6, "pitch_diameter": 31, "inner_groove_radius": 3.1, "outer_groove_radius": 3.1},
            ["bearing.ball_diameter = 6 m", "at most 0.1 m", "did you give mm? the unit is m"],
        ),
        ({"pitch_diameter": 31}, ["bearing.pitch_diameter = 31 m", "at most 1 m", "did you give mm?"]),
        (
            {"inner_groove_radius": 3.1},
            ["bearing.inner_groove_radius = 3.1 m", "<= ball_diameter = 0.006 m", "r_g / d_b of 516.7", "mm?"],
        ),
        (
            {"pitch_diameter": 5e-3},
            ["bearing.pitch_diameter = 0.005 m", "> ball_diameter = 0.006 m", "inside the races"],
        ),
    ],
)
def test_a_bearing_out_of_scale_is_refused_naming_the_slip(given, message):
    with pytest.raises(ValueError) as error:
        BearingGeometry(**given)
    for text in message:
        assert text in str(error.value)


def test_the_papers_and_real_bearings_pass():
    BearingGeometry()  # the paper's B7004C
    BearingGeometry(n_balls=7, ball_diameter=11.5e-3, pitch_diameter=43.5e-3, inner_groove_radius=0.52 * 11.5e-3,
                    outer_groove_radius=0.53 * 11.5e-3)  # fmt: skip
    BearingGeometry(ball_diameter=0.09, pitch_diameter=0.9, inner_groove_radius=0.0468, outer_groove_radius=0.0468)


def test_an_imbalance_beyond_the_flywheels_size_is_refused_naming_the_slip():
    wheel = Wheel()
    radius = math.sqrt(2 * wheel.flywheel_polar_inertia / wheel.flywheel_mass)  # a disc of m_fw and I_p
    assert wheel.flywheel_radius == pytest.approx(radius) == pytest.approx(0.164, abs=1e-3)
    bound = MAX_IMBALANCE_FRACTION * wheel.flywheel_mass * radius
    # the paper's 5e-6 kg m and 4e-6 kg m^2 pass with a margin of more than 30
    assert wheel.static_imbalance * 100 < bound and wheel.dynamic_imbalance * 30 < bound * radius
    Wheel(static_imbalance=0.9 * bound)
    with pytest.raises(ValueError) as error:
        Wheel(static_imbalance=2.0)  # the 2 kg m: 2 g mm meant
    text = str(error.value)
    for part in ("wheel.static_imbalance = 2 kg m", f"{bound:.3g} kg m", "m_fw = 5.2 kg", "did you give g mm"):
        assert part in text, text
    with pytest.raises(ValueError, match=r"wheel.dynamic_imbalance = 40 kg m\^2 .*did you give g cm\^2"):
        Wheel(dynamic_imbalance=40.0)
    # the bound follows the flywheel: a lighter, smaller one allows less
    small = dict(flywheel_mass=0.5, flywheel_polar_inertia=1e-4)
    with pytest.raises(ValueError, match="static_imbalance = 0.0001 kg m"):
        Wheel(static_imbalance=1e-4, **small)


def test_an_imbalance_slip_is_refused_before_any_work(tmp_path, mwa):
    wheel = tmp_path / "wheel.toml"
    wheel.write_text("[wheel]\nstatic_imbalance = 2.0\n")
    code, out, err = mwa("simulate", "--config", wheel, "--json")
    assert code == 2 and out == ""
    assert err.startswith("mwa: error: ") and "wheel.static_imbalance = 2 kg m is out of range" in err
    assert len(err.strip().splitlines()) == 1 and "contact" not in err  # not a lost contact, later
    wheel.write_text("[bearing]\nball_diameter = 6\n")
    code, _, err = mwa("bearing", "--config", wheel)
    assert code == 2 and "bearing.ball_diameter = 6 m" in err and "did you give mm?" in err


def test_a_solved_contact_angle_beyond_90_degrees_is_a_failure_not_a_result():
    params = mk.Parameters()
    # 300 kN radially on the 6 mm balls of the paper's bearing: the solve lands with balls on the far side of
    # their grooves (beta 180 deg), which it reported converged
    ds = mk.solve_load_distribution(
        params, load=[[3e5, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, -50.0, 0.0, 0.0]], speed_rpm=0.0
    )
    assert int(ds.status[0]) == mk.Status.ANGLE_IMPLAUSIBLE
    message = str(ds.status_message.values[0])
    assert "at or beyond 90 deg" in message and "beta_i = 180 deg" in message
    assert ds.attrs["failed"] == 1 and ds.attrs["converged"] == 1
    # a reversed axial load puts the balls on the other flank: beta < 0, a bearing's solution
    assert int(ds.status[1]) == mk.Status.CONVERGED
    beta = np.degrees(ds.beta_inner.values[1, : params.bearing.n_balls])
    assert np.all(beta < -10.0) and np.all(beta > -90.0)


def test_a_pure_radial_load_on_a_deep_groove_bearing_is_not_flagged():
    d_w = 11.5e-3
    geometry = BearingGeometry(
        n_balls=7,
        ball_diameter=d_w,
        pitch_diameter=43.5e-3,
        inner_groove_radius=0.52 * d_w,
        outer_groove_radius=0.53 * d_w,
        diametral_clearance=10e-6,
    )
    params = dataclasses.replace(mk.Parameters(), bearing=geometry)
    ds = mk.solve_load_distribution(params, load=[1000.0, 0.0, 0.0, 0.0, 0.0], speed_rpm=0.0)
    assert int(ds.status[0]) == mk.Status.CONVERGED  # its loaded balls sit at the groove bottom, beta = 0
    loaded = ds.ball_loaded.values[0]
    assert loaded.any() and np.allclose(ds.beta_inner.values[0][loaded], 0.0, atol=1e-12)

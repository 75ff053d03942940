"""Bearings with a diametral clearance and bearing-only load cases (issue 13, part 1; docs/model.md,
Clearance): the free contact angle and the axial play of a clearance, displacements from the
free-contact and the centred position, and the load distribution of any load, none axial included."""

import json
import math

import numpy as np
import pytest
from reference_bearing import reference_load_distribution
from test_kernel_vs_reference import compare, reference_input

import mwa_kernels as mk
from mwa_kernels import bearing_force, solve_load_distribution
from mwa_kernels.bearing import contact_opened
from mwa_kernels.cli import main

D_W = 11.5e-3  # the deep-groove bearing of the issue: 7 balls, groove radii 0.52 and 0.53 D_w
STEEL = mk.Material(elastic_modulus=210e9, poisson_ratio=0.3)


def deep_groove(clearance=10e-6, n_balls=7, **extra) -> mk.Parameters:
    geometry = mk.BearingGeometry(
        n_balls=n_balls,
        ball_diameter=D_W,
        pitch_diameter=43.5e-3,
        inner_groove_radius=0.52 * D_W,
        outer_groove_radius=0.53 * D_W,
        diametral_clearance=clearance,
        **extra,
    )
    return mk.Parameters.paper().replace(bearing=geometry, material=STEEL, waviness=mk.Waviness())


# --------------------------------------------------------------------------- geometry


def test_free_contact_angle_and_axial_play_by_hand():
    g = deep_groove().bearing
    a0 = (0.52 + 0.53 - 1.0) * D_W  # A_0 = r_gi + r_go - d_b = 0.575 mm
    assert g.groove_centre_distance == pytest.approx(a0, rel=1e-13)
    # centred, the groove centres are A_0 - P_d / 2 apart radially; the ball touches both when the outer
    # ring is moved axially until they are A_0 apart: cos beta_f = (A_0 - P_d / 2) / A_0
    assert math.cos(g.contact_angle) == pytest.approx(1 - 10e-6 / (2 * a0), rel=1e-15)
    assert g.free_contact_angle_deg == pytest.approx(7.56143, abs=1e-5)
    # that axial move, to either side: P_e = 2 sqrt(A_0^2 - (A_0 - P_d/2)^2) = 151.33 um
    play = 2 * math.sqrt(a0**2 - (a0 - 5e-6) ** 2)
    assert g.axial_play == pytest.approx(play, rel=1e-12) and g.axial_play == pytest.approx(151.33e-6, abs=0.01e-6)
    assert g.centred_offset == pytest.approx(play / 2, rel=1e-12)
    assert g.clearance == 10e-6 and g.contact_angle_deg is None


def test_the_kernel_sees_exactly_the_axial_play():
    # at rest, moving the outer ring axially from the free-contact position (w = 0) to the one on the
    # other flank (w = -P_e) the balls are free; just outside they touch
    p = deep_groove()
    play = p.bearing.axial_play
    inside = [-1e-9, -0.5 * play, -play + 1e-9]
    outside = [1e-8, -play - 1e-8]
    disp = np.array([[0, 0, w, 0, 0] for w in inside + outside], float)
    f = bearing_force(disp, p, speed_rpm=0.0).restoring_force.values
    assert np.all(f[:3] == 0.0)
    assert f[3, 2] < 0.0 < f[4, 2]  # pushed back from either side


def test_contact_angle_and_clearance_are_alternatives():
    with pytest.raises(ValueError) as info:
        mk.BearingGeometry(contact_angle_deg=10.0, diametral_clearance=1e-5)
    assert "contact_angle_deg = 10 deg" in str(info.value) and "diametral_clearance = 1e-05 m" in str(info.value)
    with pytest.raises(ValueError) as info:
        mk.BearingGeometry(diametral_clearance=2e-4)  # the paper's grooves: A_0 = 0.2 mm
    text = str(info.value)
    assert "diametral_clearance = 0.0002 m does not fit" in text and "contact_angle_deg" in text and "< 0.00011" in text
    with pytest.raises(ValueError, match="diametral_clearance = -1e-06 m is out of range"):
        mk.BearingGeometry(diametral_clearance=-1e-6)
    # an override gives one: it replaces the other
    p = mk.Parameters.paper().with_overrides({"bearing": {"diametral_clearance": 1e-5}})
    assert p.bearing.contact_angle_deg is None and p.bearing.diametral_clearance == 1e-5
    q = p.with_overrides({"bearing": {"contact_angle_deg": 20.0}})
    assert q.bearing.diametral_clearance is None and q.bearing.free_contact_angle_deg == 20.0
    with pytest.raises(ValueError, match="both given"):
        p.with_overrides({"bearing": {"contact_angle_deg": 20.0, "diametral_clearance": 2e-5}})
    # a contact angle has its equivalent clearance, and back
    b = mk.BearingGeometry(contact_angle_deg=15.0)
    assert mk.BearingGeometry(diametral_clearance=b.clearance).free_contact_angle_deg == pytest.approx(15.0, rel=1e-12)


def test_clearance_round_trips_through_toml(tmp_path):
    p = deep_groove()
    text = mk.parameters_to_toml(p)
    assert "diametral_clearance = 1e-05" in text and "# contact_angle_deg = (not set)" in text
    assert mk.parameters_from_toml(text) == p
    path = tmp_path / "dg.toml"
    mk.dump_parameters(p, path)
    assert mk.load_parameters(path) == p


# --------------------------------------------------------------------------- load cases


def test_displacements_from_both_reference_positions():
    p = deep_groove()
    # the radial load towards ball 0 (F_u < 0 loads the balls about phi = 0): three balls carry it
    ds = solve_load_distribution(p, load=[[-1000, 0, 0, 0, 0], [0, 0, 1000, 0, 0]], speed_rpm=0.0)
    assert (ds.status == 0).all()
    shift = ds.displacement_centred.values - ds.displacement.values
    np.testing.assert_allclose(shift, [[0, 0, p.bearing.centred_offset, 0, 0]] * 2, rtol=0, atol=1e-18)
    radial = ds.isel(config=0)
    # a radial load alone leaves the rings coplanar (the grooves are symmetric), balls at beta = 0
    assert abs(float(radial.displacement_centred[2])) < 1e-15 and int(radial.balls_loaded) == 3
    loaded = radial.ball_loaded.values
    np.testing.assert_allclose(radial.beta_outer.values[loaded], 0.0, atol=1e-12)
    # the rigid-ring approach of a loaded ball: its radial displacement past the radial clearance
    phi = 2 * np.pi * np.arange(7) / 7
    u = float(radial.displacement_centred[0])
    approach = -u * np.cos(phi) - 5e-6  # zeta_j = u cos(phi_j) > 0 unloads ball j
    deflection = radial.delta_inner.values + radial.delta_outer.values
    np.testing.assert_allclose(deflection[loaded], approach[loaded], rtol=1e-9)
    assert np.all(approach[~loaded] < 0)


@pytest.mark.parametrize("speed", [0.0, 5000.0])
def test_deep_groove_with_clearance_converges_under_every_kind_of_load(speed):
    p = deep_groove()
    loads = np.array(
        [
            [1000, 0, 0, 0, 0],
            [0, 0, 1000, 0, 0],
            [1000, 0, 1000, 0, 0],
            [0, 0, 0, 0, 1.0],
            [0, -300, -500, 0.5, 0],
            [0, 0, 0, 2.0, 0],
        ],
        float,
    )
    ds = solve_load_distribution(p, load=loads, speed_rpm=speed)
    assert (ds.status == 0).all(), ds.status_message.values
    r_o = p.bearing.outer_groove_centre_radius
    scale = np.array([1, 1, 1, 1 / r_o, 1 / r_o])
    balance = (ds.external_load.values + ds.restoring_force.values) * scale
    assert np.abs(balance).max() <= 1e-9 * np.abs(loads * scale).max()
    # the balls that carry no load are reported: a radial load or a moment leaves some free
    free = ~ds.ball_loaded.values
    assert free[0].sum() > 0 and free[3].sum() > 0 and free[1].sum() == 0
    assert np.all(ds.balls_loaded.values == 7 - free.sum(axis=1))
    if speed == 0.0:  # no centrifugal force: a free ball touches neither race (to the solver's tolerance)
        scale = ds.load_scale.values[:, None] + 0 * ds.Q_inner.values
        assert np.all(contact_opened(ds.Q_inner.values, scale)[free])
        assert np.all(contact_opened(ds.Q_outer.values, scale)[free])


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.0, 4000.0])
@pytest.mark.parametrize("load", [[-1000, 0, 0, 0, 0], [600, 0, 800, 0, 0], [0, 0, 0, 0, 1.0]])
def test_clearance_bearing_matches_the_reference(load, speed):
    # (a radial load between two balls, +F_u on this 7-ball set, loads two balls only: at rest their
    # deflections fix w - R_o cos(phi) theta_v but not w and theta_v apart, a family of solutions, of
    # which the kernel returns the coplanar one; towards a ball, three carry it and the solution is unique)
    p = deep_groove()
    kernel = solve_load_distribution(p, load=load, speed_rpm=speed).isel(config=0)
    assert int(kernel.status) == 0
    inputs = reference_input(p, np.array(load, float), speed, 0.0)
    assert inputs["diametral_clearance"] == 10e-6 and inputs["contact_angle_deg"] is None
    ref = reference_load_distribution(inputs)  # from its own start: an independent solution
    assert ref["success"]
    assert ref["contact_angle"] == pytest.approx(p.bearing.contact_angle, rel=1e-15)
    compare(kernel, ref, float(kernel.load_scale), f"deep groove, {load}, {speed:g} rpm")


def test_radial_load_zone_shrinks_as_the_clearance_grows():
    clearances = [0.0, 5e-6, 10e-6, 20e-6, 40e-6]
    params = [deep_groove(c, n_balls=15) for c in clearances]
    ds = solve_load_distribution(params, load=[1000, 0, 0, 0, 0], speed_rpm=0.0)
    assert (ds.status == 0).all()
    # the rigid rings' load-zone half angle: cos psi_l = (P_d / 2) / u (u from the centred position)
    u = ds.displacement_centred.values[:, 0]
    psi = np.degrees(np.arccos(np.array(clearances) / 2 / u))
    assert psi[0] == pytest.approx(90.0) and np.all(np.diff(psi) < 0)
    loaded = ds.balls_loaded.values
    assert np.all(np.diff(loaded) <= 0) and loaded[-1] < loaded[0]
    q_max = ds.Q_outer.max("ball").values
    assert np.all(np.diff(q_max) > 0)  # fewer balls, each carrying more
    # the ball in the load line: between Stribeck's 5 F_r / N_b (zero clearance: 4.37 for 15 balls)
    # and the rigid single-ball limit
    assert 4.0 < q_max[0] * 15 / 1000 < 4.6 and q_max[-1] < 1000


def test_clearance_to_zero_gives_the_zero_clearance_results():
    loads = [[1000, 0, 0, 0, 0], [500, 0, 500, 0, 0], [0, 0, 0, 0, 2.0]]
    zero_angle = deep_groove(None, contact_angle_deg=0.0)
    exact = solve_load_distribution([deep_groove(0.0)] * 3, load=loads, speed_rpm=0.0)
    angle = solve_load_distribution([zero_angle] * 3, load=loads, speed_rpm=0.0)
    np.testing.assert_array_equal(exact.displacement.values, angle.displacement.values)
    errors = []
    for clearance in (1e-9, 1e-11, 1e-13):
        ds = solve_load_distribution([deep_groove(clearance)] * 3, load=loads, speed_rpm=0.0)
        assert (ds.status == 0).all()
        k, k0 = ds.stiffness.values, angle.stiffness.values
        u, u0 = ds.displacement_centred.values, angle.displacement_centred.values
        scale = np.array([1, 1, 1, 20e-3, 20e-3])
        errors.append(
            max(
                np.abs((u - u0) * scale).max() / np.abs(u0 * scale).max(),
                np.abs(ds.Q_outer.values - angle.Q_outer.values).max() / 1000,
            )
        )
        assert np.all(np.abs(np.diagonal(k - k0, axis1=1, axis2=2)) <= 1e-3 * np.abs(np.diagonal(k0, axis1=1, axis2=2)))
    # the results approach the zero-clearance ones as the clearance vanishes (like sqrt(P_d), the angle)
    assert errors[0] < 1e-3 and errors[1] < errors[0] / 5 and errors[2] < errors[1] / 5


# --------------------------------------------------------------------------- command line


def test_bearing_command_takes_any_load_and_a_clearance(tmp_path, capsys):
    cfg = tmp_path / "dg.toml"
    mk.dump_parameters(deep_groove(), cfg)
    code = main(
        [
            "bearing",
            "--config",
            str(cfg),
            "--preload",
            "0",
            "--radial",
            "-1000",
            "--speed",
            "0",
            "--json",
            "--allow-contact-loss",
        ]
    )
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["status"] == "converged"
    assert report["contact_angle_deg"] == pytest.approx(7.56143, abs=1e-5) and report["balls_loaded"] == 3
    assert report["displacement_centred"][2] == pytest.approx(0.0, abs=1e-15)
    assert report["load"] == [-1000.0, 0.0, 0.0, 0.0, 0.0]
    assert [b["loaded"] for b in report["balls"]] == [True, True, False, False, False, False, True]
    # the paper's bearing with a clearance given on the command line, and a whole load vector
    code = main(["bearing", "--clearance", "1e-5", "--load", "0,0,0,0,1", "--speed", "0", "--allow-contact-loss"])
    out = capsys.readouterr().out
    assert code == 0 and "displacement from the centred position" in out and "no load" in out
    assert main(["bearing", "--load", "1,2,3", "--speed", "0"]) == 2
    assert "five" in capsys.readouterr().err

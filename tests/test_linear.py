"""Linearised wheel: eigenproblem, whirl, closed-form rocking, MAC tracking, harmonic response
(docs/model.md sections 5-6), the Campbell command and the preload calibration."""

import dataclasses
import json
import math
import sys

import numpy as np
import pytest

import mwa_kernels as mk
import mwa_kernels.linear
from mwa_kernels.cli import main
from mwa_kernels.linear import harmonic_response, imbalance_response, linearize, modal_analysis, quadratic_eigen
from mwa_kernels.system import SystemModel

P = mk.Parameters.paper()


def variant(**wheel_or_bearing):
    wheel = {k: v for k, v in wheel_or_bearing.items() if hasattr(P.wheel, k)}
    bearing = {k: v for k, v in wheel_or_bearing.items() if hasattr(P.bearing, k)}
    return P.replace(wheel=dataclasses.replace(P.wheel, **wheel), bearing=dataclasses.replace(P.bearing, **bearing))


FRICTIONLESS = variant(raceway_control_inner=0.0, raceway_control_outer=0.0)
ISOTROPIC = variant(spindle_coupling_xz=0.0, spindle_coupling_yz=0.0)


@pytest.mark.parametrize("speed", [0.0, 5000.0])
def test_undamped_conservative_eigenvalues_are_imaginary_conjugate_pairs(speed):
    # without ball friction moments the bearing stiffness is symmetric (a potential), so the undamped
    # gyroscopic system is conservative
    lin = linearize(FRICTIONLESS, [speed])
    k = lin.stiffness[0]
    assert np.abs(k - k.T).max() <= 1e-9 * np.abs(k).max()
    lam, _ = quadratic_eigen(lin.system.mass, speed * 2 * np.pi / 60 * lin.system.gyroscopic, k)
    assert np.abs(lam.real).max() <= 1e-9 * np.abs(lam).max()
    upper = np.sort(lam[lam.imag > 0].imag)
    lower = np.sort(-lam[lam.imag < 0].imag)
    np.testing.assert_allclose(upper, lower, rtol=1e-9)
    assert upper.size == 13


def test_whirl_pairs_coincide_at_rest_and_split_with_speed():
    campbell = modal_analysis(linearize(ISOTROPIC, [0.0, 2500.0, 5000.0]))
    ds = campbell.dataset
    f, whirl = ds.frequency_hz.values, ds.whirl.values
    # rocking pair (modes 0, 1): backward then forward, equal at rest, split at speed
    assert f[0, 1] == pytest.approx(f[0, 0], rel=1e-9)
    assert list(whirl[0, :2]) == ["backward", "forward"] and list(whirl[-1, :2]) == ["backward", "forward"]
    assert f[-1, 0] < f[0, 0] < f[-1, 1]
    assert whirl[0, 4] == "none"  # the axial mode


@pytest.mark.parametrize("formulation", ["paper", "consistent"])
def test_rigid_flywheel_rocking_follows_the_closed_form(formulation):
    speeds = np.array([0.0, 1000.0, 3000.0, 5000.0])
    lin = linearize(ISOTROPIC, speeds, formulation=formulation)
    ds = modal_analysis(lin, rigid_spindle=True, undamped=True).dataset
    w = P.wheel
    for s, rpm in enumerate(speeds):
        omega = rpm * 2 * math.pi / 60
        k_tilt = lin.stiffness[s, 3, 3]
        assert lin.stiffness[s, 4, 4] == pytest.approx(k_tilt, rel=1e-9)
        # tilt decoupled from the translations for l1 = l2
        assert np.abs(lin.stiffness[s, 3, [0, 1, 2]]).max() <= 1e-9 * k_tilt / 30e-3
        a = w.flywheel_polar_inertia * omega / (2 * w.flywheel_diametral_inertia)
        w0 = math.sqrt(k_tilt / w.flywheel_diametral_inertia)
        backward, forward = -a + math.sqrt(a * a + w0 * w0), a + math.sqrt(a * a + w0 * w0)
        rocking = ds.frequency_hz.values[s][ds.lateral_share.values[s] > 0.5] * 2 * math.pi
        circ = ds.circularity.values[s][ds.lateral_share.values[s] > 0.5]
        tilt = np.abs(ds.mode_shape_real.values[s, 3] + 1j * ds.mode_shape_imag.values[s, 3])
        tilt = tilt[ds.lateral_share.values[s] > 0.5]
        pair = np.argsort(-tilt)[:2]  # the two most tilting modes
        found = np.sort(rocking[pair])
        np.testing.assert_allclose(found, [backward, forward], rtol=1e-9)
        if rpm > 0:
            assert circ[pair][np.argmin(rocking[pair])] < -0.99 and circ[pair][np.argmax(rocking[pair])] > 0.99


def test_eigenvectors_satisfy_the_quadratic_eigenproblem():
    lin = linearize(P, [0.0, 3000.0, 5000.0])
    ds = modal_analysis(lin).dataset
    m = lin.system.mass
    for s in range(3):
        c = lin.damping(s)
        k = lin.stiffness[s]
        for mode in range(13):
            lam = ds.eigenvalue_real.values[s, mode] + 1j * ds.eigenvalue_imag.values[s, mode]
            x = ds.mode_shape_real.values[s, :, mode] + 1j * ds.mode_shape_imag.values[s, :, mode]
            residual = (lam * lam * m + lam * c + k) @ x
            scale = (abs(lam) ** 2 * np.abs(m).max() + abs(lam) * np.abs(c).max() + np.abs(k).max()) * np.linalg.norm(x)
            assert np.linalg.norm(residual) <= 1e-8 * scale


def test_modes_are_tracked_through_a_crossing_without_swaps():
    # the forward lateral mode that leaves the ~233 Hz pair (mode 4) rises through the axial mode
    # (mode 5, ~345 Hz) near 10,000 rpm; without the spindle's axial-transversal coupling, lateral
    # and axial motion do not couple, so they cross (with it they veer narrowly)
    speeds = np.linspace(0.0, 14000.0, 57)
    ds = modal_analysis(linearize(ISOTROPIC, speeds)).dataset
    f, share = ds.frequency_hz.values, ds.lateral_share.values
    gap = f[:, 3] - f[:, 4]
    assert gap[0] < 0 < gap[-1] and np.count_nonzero(np.diff(np.sign(gap))) == 1
    assert np.all(share[:, 3] > 0.9) and np.all(share[:, 4] < 0.05)
    assert set(ds.whirl.values[1:, 3]) == {"forward"} and set(ds.whirl.values[:, 4]) == {"none"}
    shape = ds.mode_shape_real.values + 1j * ds.mode_shape_imag.values
    for m in (3, 4):  # each tracked mode keeps its shape from one speed to the next (mode 4 veers
        # with the rocking mode near 6000 rpm, so its shape turns, but gradually)
        for k in range(1, len(speeds) - 1):
            assert mk.linear.mac(shape[k, :, [m]].T, shape[k + 1, :, [m]].T)[0, 0] > 0.8
    # sorting by frequency instead would have swapped them
    assert np.any(np.sort(f[:, 3:5], axis=1)[:, 0] != f[:, 3])


def test_critical_speeds_are_where_mode_and_line_meet():
    speeds = np.linspace(0.0, 5000.0, 26)
    campbell = modal_analysis(linearize(P, speeds))
    found = [c for c in campbell.crossings() if c["mode"] == 0 and c["line"] == "Omega"]
    assert len(found) == 1
    c = found[0]
    exact = modal_analysis(linearize(P, [c["speed_rpm"]])).dataset.frequency_hz.values[0, 0]
    assert exact == pytest.approx(c["speed_rpm"] / 60, rel=2e-3)  # linear interpolation on a 200 rpm grid
    assert c["whirl"] == "backward"


def test_campbell_lines_are_the_spectra_catalogue_lines_of_the_same_names():
    """Campbell's excitation lines, the spectra's catalogue and the ball kinematics take IF_n and OF_m
    from one lattice (bearing.kinematic_lines, docs/model.md section 10) and name them alike."""
    rpm = 4321.0
    kin = mk.ball_kinematics(P.bearing, P.material, rpm)
    hz = 1 / (2 * math.pi)
    catalogue = mk.spectra.line_catalogue(kin.speed_rad_s * hz, kin.cage_speed_rad_s * hz, kin.spin_speed_rad_s * hz)
    expected = catalogue.line_frequency.isel(config=0)
    lines = mk.linear.excitation_lines(P.bearing.gamma, inner_orders=range(1, 13), outer_orders=range(1, 13))
    assert list(lines) == ["Omega", "2Omega", *(f"IF_{n}" for n in range(1, 13)), *(f"OF_{m}" for m in range(1, 13))]
    for name, multiple in lines.items():
        assert multiple * rpm / 60.0 == pytest.approx(float(expected.sel(peak=name)), rel=1e-12), name
    for n in range(1, 13):
        assert kin.inner_frequency(n) == pytest.approx(float(expected.sel(peak=f"IF_{n}")), rel=1e-12)
        assert kin.outer_frequency(n) == pytest.approx(float(expected.sel(peak=f"OF_{n}")), rel=1e-12)
    default = mk.linear.excitation_lines(P.bearing.gamma)
    assert list(default) == ["Omega", "2Omega", *(f"IF_{n}" for n in range(1, 8)), "OF_3", "OF_8"]
    campbell = modal_analysis(linearize(P, [0.0, 2500.0, 5000.0]))
    # the wheel's own lines (ball-pass lines up to 2 N_b = 24 included) are catalogue lines, at their frequencies
    wide = mk.spectra.line_catalogue(
        kin.speed_rad_s * hz, kin.cage_speed_rad_s * hz, kin.spin_speed_rad_s * hz, inner_orders=24, outer_orders=24
    ).line_frequency.isel(config=0)
    assert {c["line"] for c in campbell.crossings()} <= set(campbell.lines()) <= set(wide.peak.values)
    for name, multiple in campbell.lines().items():
        assert multiple * rpm / 60.0 == pytest.approx(float(wide.sel(peak=name)), rel=1e-12), name
    with pytest.raises(ValueError, match="inner_orders"):
        mk.linear.excitation_lines(P.bearing.gamma, inner_orders=[0, 3])


def test_campbell_lines_are_the_wheels_own_bearing_and_sources():
    """Issue 20: a 10-ball bearing's Campbell draws and crosses its ball-pass line BPFI = IF_10 (the paper's
    fixed IF_1..7, OF_3, OF_8 did not), and the lines of its own waviness (spectra.source_patterns): a ball
    order 2 makes BS_2 in the axial force; an inner order 8 makes IF_7 in the paper's phase convention
    only (its a = 1, nu = 7 omega_c), the geometric one putting it on the ball-pass lines."""
    wavy = mk.Waviness(ball=[{"order": 2, "amplitude": 1e-7}], inner_radial=[{"order": 8, "amplitude": 1e-7}])
    ten = variant(n_balls=10).replace(waviness=wavy).with_values("model", waviness_phase="geometric")
    names = mk.linear.wheel_line_names(ten)
    ball_pass = [f"{side}_{k}" for k in (10, 20) for side in ("IF", "OF")]
    assert {"Omega", "2Omega", *ball_pass, "Omega+IF_10", "Omega-OF_20", "BS_2"} <= set(names)
    assert "IF_7" not in names and "IF_12" not in names  # no line of a 12-ball bearing
    assert "IF_7" in mk.linear.wheel_line_names(ten.with_values("model", waviness_phase="paper"))
    speeds = np.linspace(0.0, 5000.0, 26)
    campbell = modal_analysis(linearize(ten, speeds))
    bpfi = [c for c in campbell.crossings() if c["line"] == "IF_10"]
    assert bpfi, "the ball-pass line IF_10 crosses no mode"
    multiple = campbell.lines()["IF_10"]  # IF_10 = 10 (1 + gamma) / 2 of the wheel frequency
    assert multiple == pytest.approx(10 * (1 + ten.bearing.gamma) / 2, rel=1e-12)
    f = campbell.dataset.frequency_hz.values
    for c in bpfi:  # each where the mode's frequency meets the line, between two grid speeds
        k = np.searchsorted(speeds, c["speed_rpm"])
        gap = f[k - 1 : k + 1, c["mode"]] - multiple * speeds[k - 1 : k + 1] / 60.0
        assert gap[0] * gap[1] <= 0 and c["frequency_hz"] == pytest.approx(multiple * c["speed_rpm"] / 60.0)
    # the lines travel with a result written and read back (a study's campbell dataset)
    assert mk.linear.Campbell(campbell.dataset.copy()).lines() == campbell.lines()
    # a result written before the lines were recorded keeps the paper's set
    old = campbell.dataset.copy()
    old.attrs.pop("excitation_lines")
    assert mk.linear.Campbell(old).lines() == mk.linear.excitation_lines(ten.bearing.gamma)


def test_campbell_lines_option_chooses_the_lines_and_their_crossings(mwa):
    chosen = modal_analysis(linearize(variant(n_balls=10), [0.0, 2500.0, 5000.0]), lines=["IF_10", "OF_10"])
    assert list(chosen.lines()) == ["IF_10", "OF_10"]
    assert {c["line"] for c in chosen.crossings()} == {"IF_10", "OF_10"}
    with pytest.raises(ValueError, match="IF_x.*not valid"):
        modal_analysis(linearize(P, [0.0]), lines=["IF_x"])
    code, out, _ = mwa("campbell", "--speeds", "0:5000:11", "--lines", "IF_12,Omega", "--json")
    report = json.loads(out)
    assert code == 0 and list(report["excitation_lines"]) == ["IF_12", "Omega"]
    assert report["crossings"] and {c["line"] for c in report["crossings"]} <= {"IF_12", "Omega"}
    code, out, err = mwa("campbell", "--speeds", "0:5000:11", "--lines", "IF_12,XF_3")
    assert code == 2 and out == "" and "--lines IF_12,XF_3" in err and "XF_3" in err


def test_harmonic_response_equals_a_direct_real_solve():
    lin = linearize(P, [3000.0])
    rng = np.random.default_rng(3)
    force = rng.normal(size=13) + 1j * rng.normal(size=13)
    w = 2 * np.pi * 140.0
    x = harmonic_response(lin, 0, force, w)
    k, m, c = lin.stiffness[0], lin.system.mass, lin.damping(0)
    big = np.block([[k - w * w * m, -w * c], [w * c, k - w * w * m]])
    real = np.linalg.solve(big, np.concatenate([force.real, force.imag]))
    np.testing.assert_allclose(x, real[:13] + 1j * real[13:], rtol=1e-10, atol=1e-12 * np.abs(x).max())


def test_imbalance_response_grows_with_speed_and_follows_the_imbalance():
    lin = linearize(P, [1000.0, 3000.0, 5000.0])
    out = imbalance_response(lin)
    force = np.abs(out["bearing_force"])
    assert np.all(np.diff(force[:, 0]) > 0)
    # forward circular: the Y component lags X by a quarter turn
    ratio = out["bearing_force"][:, 1] / out["bearing_force"][:, 0]
    np.testing.assert_allclose(ratio, -1j, atol=0.05)
    doubled = imbalance_response(linearize(variant(static_imbalance=1e-5, dynamic_imbalance=8e-6), [3000.0]))
    np.testing.assert_allclose(doubled["q"][0], 2 * out["q"][1], rtol=1e-9)


def test_system_matrices():
    sm = SystemModel.from_parameters(P)
    assert np.allclose(sm.stiffness, sm.stiffness.T)
    assert np.all(np.linalg.eigvalsh(sm.stiffness[5:, 5:]) > 0)
    assert sm.gyroscopic[3, 4] == P.wheel.flywheel_polar_inertia == -sm.gyroscopic[4, 3]
    assert sm.gravity_load()[2] == pytest.approx(-9.81 * 5.2)
    assert SystemModel.from_parameters(P, gravity=0.0).gravity_load().any() == False  # noqa: E712
    # at q = 0 the two preloads cancel: T_L^T f + T_U^T f = 0 for f = [0, 0, -F_a, 0, 0]
    f = np.array([0.0, 0.0, -80.0, 0.0, 0.0])
    for formulation in ("consistent", "paper"):
        sm = SystemModel.from_parameters(P, formulation=formulation)
        np.testing.assert_allclose(sm.lower.T @ f + sm.upper.T @ f, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="gravity = -1"):
        SystemModel.from_parameters(P, gravity=-1.0)


def test_campbell_command_json(capsys):
    code = main(["campbell", "--speeds", "0,2500,5000", "--json", "--modes", "5"])
    out = capsys.readouterr().out
    assert code == 0
    report = json.loads(out)
    assert report["speed_rpm"] == [0.0, 2500.0, 5000.0]
    assert np.array(report["frequency_hz"]).shape == (3, 5)
    assert np.array(report["damping_ratio"]).shape == (3, 5)
    assert {w for row in report["whirl"] for w in row} <= {"forward", "backward", "none"}
    assert report["frequency_hz"][0] == sorted(report["frequency_hz"][0])
    assert report["whirl"][2][:2] == ["backward", "forward"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["campbell", "--speeds", "0:5000"], "--speeds '0:5000' is invalid"),
        (["campbell", "--speeds", "0,-5"], "--speeds = -5 rpm is out of range: must be in [0, 100000] rpm"),
        (["campbell", "--modes", "0"], "--modes = 0"),
    ],
)
def test_campbell_command_rejects_bad_arguments(capsys, argv, message):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and message in err


def test_campbell_plot(tmp_path):
    path = tmp_path / "campbell.png"
    modal_analysis(linearize(P, np.linspace(0, 5000, 11))).plot(path, n_modes=5)
    assert path.stat().st_size > 10_000


@pytest.mark.slow
def test_default_preload_is_the_calibrated_one():
    sys.path.insert(0, "studies")
    try:
        from calibrate_preload import calibrate
    finally:
        sys.path.pop(0)
    best, error = calibrate("consistent")
    assert P.operation.preload == pytest.approx(best, abs=0.5)
    assert error < 0.1

"""The batched time integrator (groundwork of the nonlinear response, docs/model.md sections 5 and 7)."""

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
    np.testing.assert_allclose(ds.channels.sel(channel="interface_Fz").values, -weight, rtol=1e-9)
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


@pytest.mark.slow
def test_batch_independence_and_determinism():
    # one configuration alone or among 1000 others (their own speeds) gives the same trajectory, bit for bit
    speeds = np.linspace(500.0, 6000.0, 1001)
    many = simulate(P, speed_rpm=speeds, t_end=1e-3, sample_rate=5000.0)
    for c in (0, 600):
        alone = simulate(P, speed_rpm=speeds[c], t_end=1e-3, sample_rate=5000.0)
        np.testing.assert_array_equal(alone.channels.values[0], many.channels.values[c])
    again = simulate(P, speed_rpm=speeds[:4], t_end=1e-3, sample_rate=5000.0)
    np.testing.assert_array_equal(again.channels.values, many.channels.values[:4])


def test_balls_that_lose_contact_are_counted():
    light = P.replace(
        wheel=dataclasses.replace(P.wheel, static_imbalance=3e-4),
        operation=mk.Operation(speed_rpm=5000.0, preload=10.0, gravity=9.81),
    )
    ds = simulate([P, light], t_end=5e-3, waviness=False)
    assert list(ds.status.values) == [0, 0]
    assert int(ds.balls_lost_contact[0]) == 0 and int(ds.balls_lost_contact[1]) > 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(dt=2e-4), "dt = 0.0002 s is out of range"),
        (dict(sample_rate=3000.0), "must divide"),
        (dict(t_end=-1.0), "t_end = -1.0"),
        (dict(speed_rpm=[1.0, float("nan")]), "speed_rpm must be a finite scalar"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        simulate(**kwargs)


def _bearing_potential(u_points, u_o, params):
    """V(u) - V(u_o) = -int f . du along the straight path from u_o (Gauss-Legendre, 8 points)."""
    nodes, weights = np.polynomial.legendre.leggauss(8)
    s = 0.5 * (nodes + 1.0)
    path = u_o + s[None, :, None] * (u_points - u_o)[:, None, :]
    f = mk.bearing_force(path.reshape(-1, 5), params, speed_rpm=0.0).restoring_force.values.reshape(path.shape)
    return -0.5 * np.einsum("k,nki,ni->n", weights, f, u_points - u_o)


def test_energy_is_conserved_without_damping_speed_gravity_or_excitation():
    conservative = P.replace(
        wheel=dataclasses.replace(P.wheel, static_imbalance=0.0, dynamic_imbalance=0.0, damping_coefficient=0.0),
        operation=mk.Operation(speed_rpm=0.0, preload=P.operation.preload, gravity=0.0),
    )
    q0 = np.zeros(13)
    q0[[0, 1, 2, 3, 5, 11]] = [2e-7, -1e-7, 3e-7, 4e-6, -1e-7, 5e-8]
    from mwa_kernels.system import SystemModel

    system = SystemModel.from_parameters(conservative)
    u_o = mk.solve_load_distribution(conservative, speed_rpm=0.0).displacement.values[0]
    drift = {}
    for dt in (1e-5, 5e-6):
        ds = simulate(
            conservative,
            t_end=0.05,
            dt=dt,
            sample_rate=500.0,
            waviness=False,
            record_dofs=True,
            initial_state=(q0, np.zeros(13)),
        )
        assert int(ds.status[0]) == 0
        q, v = ds.dofs.values[0], ds.velocities.values[0]
        u_l, u_u = system.bearing_displacements(q, u_o)
        energy = (
            0.5 * np.einsum("ni,ij,nj->n", v, system.mass, v)
            + 0.5 * np.einsum("ni,ij,nj->n", q, system.stiffness, q)
            + _bearing_potential(u_l, u_o, conservative)
            + _bearing_potential(u_u, u_o, conservative)
        )
        assert energy[0] > 0
        drift[dt] = np.ptp(energy) / energy[0]
    # over ~5 rocking periods and ~200 of the 4 kHz mode the only loss is RK4's own amplitude error,
    # (omega dt)^6 / 144 per step: small, and falling ~32-fold per halving of the step (dt^5 in time)
    assert drift[1e-5] < 1e-3
    assert 16 < drift[1e-5] / drift[5e-6] < 64


def test_halving_the_step_cuts_the_error_sixteen_fold():
    finals = {}
    for dt in (2e-5, 1e-5, 5e-6, 2.5e-6):
        ds = simulate(P, speed_rpm=5000.0, t_end=0.004, dt=dt, sample_rate=2500.0, record_dofs=True)
        finals[dt] = ds.dofs.values[0, -1]
    # successive differences q(h) - q(h/2) ~ C h^4 (15/16): their ratio is 2^4 = 16 for a fourth-order
    # scheme (8 for third, 32 for fifth order); measured 17-18, higher-order terms included
    steps = (2e-5, 1e-5, 5e-6, 2.5e-6)
    diffs = [np.abs(finals[a] - finals[b]).max() for a, b in zip(steps[:-1], steps[1:])]
    for coarse, fine in zip(diffs[:-1], diffs[1:]):
        assert 14 < coarse / fine < 22


def _line_amplitude(signal, time, omega):
    """Complex amplitude A of A e^{i omega t} (real part) fitted with a constant, least squares."""
    basis = np.column_stack([np.cos(omega * time), -np.sin(omega * time), np.ones_like(time)])
    coef, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return coef[0] + 1j * coef[1]


def test_small_imbalance_matches_the_linear_harmonic_response():
    tiny = P.replace(wheel=dataclasses.replace(P.wheel, static_imbalance=5e-8, dynamic_imbalance=4e-8))
    speed = 3000.0
    ds = simulate(tiny, speed_rpm=speed, t_end=0.1, sample_rate=5000.0, waviness=False)
    omega = speed * 2 * np.pi / 60
    settled = ds.time.values > 0.02
    from mwa_kernels.dynamics import static_equilibrium
    from mwa_kernels.system import SystemModel

    system = SystemModel.from_parameters(tiny)
    u_o = mk.solve_load_distribution(tiny, speed_rpm=speed).displacement.values
    q_s, k_l, k_u, ok, _ = static_equilibrium([system], u_o, np.array([speed]))
    assert ok.all()
    k = system.stiffness + system.bearing_stiffness_blocks(k_l[0], k_u[0])
    dynamic = -(omega**2) * system.mass + 1j * omega * (system.damping + omega * system.gyroscopic) + k
    x = np.linalg.solve(dynamic, system.imbalance_amplitude(omega))
    k_fw = (k - system.stiffness)[:5, :5]
    linear = -k_fw @ (x[:5] - x[5:10])
    for i, name in enumerate(("bearing_Fx", "bearing_Fy", "bearing_Mx", "bearing_My")):
        component = [0, 1, 3, 4][i]
        amp = _line_amplitude(ds.channels.sel(channel=name).values[0][settled], ds.time.values[settled], omega)
        assert abs(amp) == pytest.approx(abs(linear[component]), rel=0.02), name


def test_simulate_command_writes_netcdf_and_a_json_summary(tmp_path, capsys):
    import json

    from mwa_kernels.cli import main
    from mwa_kernels.io import read_dataset  # the file splits the channels by unit (io/_cf.py)

    out = tmp_path / "run.nc"
    code = main(
        [
            "simulate",
            "--speed",
            "3000,5000",
            "--t-end",
            "0.02",
            "--settle",
            "0.005",
            "--smooth",
            "--json",
            "-o",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert code == 0
    summary = json.loads(captured.out)
    assert [c["speed_rpm"] for c in summary["configs"]] == [3000.0, 5000.0]
    for c in summary["configs"]:
        assert c["status"] == "converged"
        assert set(c["channels"]) == {
            "bearing_Fx",
            "bearing_Fy",
            "bearing_Fz",
            "bearing_Mx",
            "bearing_My",
            "interface_Fx",
            "interface_Fy",
            "interface_Fz",
            "interface_Mx",
            "interface_My",
        }
        assert c["channels"]["bearing_Fx"]["omega_amplitude"] > 0
    ds = read_dataset(out)
    assert ds.channels.dims == ("config", "time", "channel") and ds.sizes["time"] == 200
    assert "simulate:" in captured.err  # the progress line
    assert main(["simulate", "--settle", "2", "--t-end", "1"]) == 2


@pytest.mark.parametrize("steady", [True, False])
def test_the_steady_start_leaves_no_transient_worth_the_name(steady):
    # smooth bearings: after the settling interval the bearing force should be the Omega line alone
    speed = 5000.0
    ds = simulate(speed_rpm=speed, t_end=0.1, sample_rate=5000.0, waviness=False, steady_start_state=steady)
    omega = speed * 2 * np.pi / 60
    settled = ds.time.values >= 0.02
    t = ds.time.values[settled]
    x = ds.channels.sel(channel="bearing_Fx").values[0][settled]
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    left = np.sqrt(np.mean((x - basis @ coef) ** 2)) / np.hypot(coef[0], coef[1])
    if steady:
        assert left < 0.01  # what is left of the start-up transient: under 1 % of the Omega line
    else:
        assert left > 0.1  # a start from rest rings: the flywheel modes are barely damped


def test_a_failing_configuration_is_flagged_and_frozen_and_the_others_go_on():
    # a 1 mg bracket on its 1e9 N/m spring: omega dt ~ 600, far past RK4's stability limit
    unstable = P.replace(wheel=dataclasses.replace(P.wheel, bracket_mass=1e-6))
    ds = simulate([P, unstable, P], speed_rpm=[5000.0, 5000.0, 3000.0], t_end=2e-3)
    assert list(ds.status.values) == [0, 4, 0]
    assert "non-finite" in str(ds.status_message.values[1])
    alone = simulate(P, speed_rpm=3000.0, t_end=2e-3)
    np.testing.assert_array_equal(alone.channels.values[0], ds.channels.values[2])
    assert np.all(np.isfinite(ds.channels.values[[0, 2]]))


@pytest.mark.slow
def test_unconfirmed_first_steps_of_the_inner_solves_stay_below_a_millinewton():
    # the default ("one-step") lets each ball and film take a small first Newton step from its warm
    # start without confirming it; against iterating every solve to tolerance, on the paper's wavy
    # case at two speeds and in both formulations, the channels differ by < 1e-3 N (N m): measured
    # 4.6e-4 N at most, against an Omega line of 1.5 N and IF lines of several N at 5000 rpm
    configs = [P, P.with_values("model", formulation="paper")]
    kwargs = dict(speed_rpm=[5000.0, 1000.0], t_end=0.02, sample_rate=10_000.0)
    fast = simulate(configs, **kwargs)
    exact = simulate(configs, inner_solves="converged", **kwargs)
    assert fast.attrs["inner_solves"] == "one-step" and exact.attrs["inner_solves"] == "converged"
    assert list(fast.status.values) == [0, 0] and list(exact.status.values) == [0, 0]
    difference = np.abs(fast.channels.values - exact.channels.values)
    assert difference.max() < 1e-3
    assert 0.0 < difference.max()  # the two paths are really different


def test_inner_solves_setting_is_validated():
    with pytest.raises(ValueError, match="inner_solves = 'fast' is not valid: must be one of one-step, converged"):
        simulate(inner_solves="fast")

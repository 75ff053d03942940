"""Interface loads: the force and moment the wheel applies to the fixed base (docs/model.md, Interface
loads), checked by the momentum balance of the whole wheel, the quasi-static limit, the static weight,
the change of reference point and the linear harmonic response."""

import dataclasses

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels.dynamics import simulate, static_equilibrium
from mwa_kernels.system import INTERFACE_CHANNELS, SystemModel, rigid_body_modes

P = mk.Parameters.paper()
WEIGHT = 9.81 * (5.2 + 1.5 + 1.5)  # N: flywheel, spindle and bracket


def _line(signal, time, omega):
    """Complex amplitude X of the line Re(X e^{i omega t}) by least squares (with a constant)."""
    basis = np.column_stack([np.cos(omega * time), np.sin(omega * time), np.ones_like(time)])
    a, b, _ = np.linalg.lstsq(basis, signal, rcond=None)[0]
    return a - 1j * b


def _imbalance_load(system, omega):
    """Complex amplitudes (5,) of the imbalance load's net force and moment about the interface
    reference point: R^T F_e."""
    modes = rigid_body_modes(system.params.wheel.lower_bearing_offset, system.interface_reference_z)
    return modes.T @ system.imbalance_amplitude(omega)


def test_rigid_body_modes_leave_every_internal_spring_unstrained():
    system = SystemModel.from_parameters(P)
    modes = rigid_body_modes(P.wheel.lower_bearing_offset, system.interface_reference_z)
    # the bearings (any stiffness) couple flywheel and spindle only: no load along a rigid motion
    kb = np.random.default_rng(0).normal(size=(5, 5))
    assert np.abs(system.bearing_stiffness_blocks(kb) @ modes).max() < 1e-12
    # K1 acts on a rigid motion through the springs to the base only: the spindle rows carry the
    # housing springs at +l2 and the coupling terms, the bracket rows the bracket springs, the
    # flywheel rows nothing
    k_r = system.stiffness @ modes
    assert np.abs(k_r[:5]).max() == 0.0
    w = P.wheel
    assert k_r[5, 0] == pytest.approx(w.spindle_stiffness_x2) and k_r[10, 0] == pytest.approx(w.bracket_stiffness_x)
    assert k_r[7, 0] == pytest.approx(-w.spindle_coupling_xz)
    assert k_r[12, 2] == pytest.approx(w.bracket_stiffness_z)


@pytest.mark.parametrize("speed", [1000.0, 5000.0])
def test_momentum_balance_of_the_whole_wheel_at_every_sample(speed):
    """R^T M q'' + Omega R^T G q' = R^T (F_e + F_g) - interface load, forces and moments about the
    reference point, at every recorded sample of a run with waviness (bearing loads internal)."""
    ds = simulate(P, speed_rpm=speed, t_end=0.02, sample_rate=20_000.0, record_dofs=True)
    assert int(ds.status[0]) == 0
    system = SystemModel.from_parameters(P)
    modes = rigid_body_modes(P.wheel.lower_bearing_offset, system.interface_reference_z)
    omega = speed * 2 * np.pi / 60
    t = ds.time.values
    q, v, a = (ds[k].values[0] for k in ("dofs", "velocities", "accelerations"))
    interface = ds.channels.sel(channel=list(INTERFACE_CHANNELS)).values[0]
    imbalance = np.real(system.imbalance_amplitude(omega)[None, :] * np.exp(1j * omega * t)[:, None])
    inertia = a @ system.mass @ modes + omega * v @ system.gyroscopic.T @ modes
    external = (imbalance + system.gravity_load()) @ modes
    scale = P.wheel.static_imbalance * omega**2  # N
    np.testing.assert_allclose(inertia, external - interface, rtol=0, atol=1e-6 * scale)
    # and the interface channel is R^T (K1 q + C1 q') at the recorded state
    a_k, a_c = system.interface_matrices()
    np.testing.assert_allclose(interface, q @ a_k.T + v @ a_c.T, rtol=0, atol=1e-9 * scale)


def _smooth_run(params, speed, t_end=0.6, settle=0.2):
    ds = simulate(params, speed_rpm=speed, t_end=t_end, waviness=False, record_dofs=True)
    assert (ds.status == 0).all()
    keep = ds.time.values >= settle
    return ds.channels.values[:, keep], ds.time.values[keep], ds.dofs.values[:, keep]


def test_quasi_static_limit_force_is_the_static_imbalance_force_and_moment_the_imbalance_moment():
    speed = 1000.0
    omega = speed * 2 * np.pi / 60
    channels, t, q = _smooth_run(P, speed)
    names = list(mk.system.CHANNELS)
    system = SystemModel.from_parameters(P)
    expected = np.abs(_imbalance_load(system, omega))
    for k, name in enumerate(INTERFACE_CHANNELS):
        if name == "interface_Fz":
            continue
        amp = abs(_line(channels[0, :, names.index(name)], t, omega))
        # far below the first mode (90 Hz against 16.7 Hz) the base carries the imbalance load itself
        assert amp == pytest.approx(expected[k], rel=0.03), name
    # U_s Omega^2 itself
    assert expected[0] == pytest.approx(P.wheel.static_imbalance * omega**2, rel=1e-12)
    # the bracket springs alone (k_fx u_f, once read as "the force into the ground") carry one side of
    # the force couple that the dynamic imbalance makes between bracket and housing: many times the load
    bracket = abs(_line(P.wheel.bracket_stiffness_x * q[0, :, 10], t, omega))
    assert bracket > 5 * expected[0]


def test_interface_lines_match_the_linear_harmonic_response():
    """Omega lines of all five interface loads against (A_K + i Omega A_C) X of the linearised wheel
    (static equilibrium under gravity, Eq. 32), from the quasi-static 1000 rpm to the 5000 rpm case."""
    tiny = P.replace(wheel=dataclasses.replace(P.wheel, static_imbalance=5e-8, dynamic_imbalance=4e-8))
    speeds = np.array([1000.0, 5000.0])
    ds = simulate(tiny, speed_rpm=speeds, t_end=0.3, waviness=False)
    keep = ds.time.values >= 0.1
    t = ds.time.values[keep]
    system = SystemModel.from_parameters(tiny)
    u_o = mk.solve_load_distribution(tiny, speed_rpm=speeds).displacement.values
    _, k_l, k_u, ok, _ = static_equilibrium([system, system], u_o, speeds)
    assert ok.all()
    a_k, a_c = system.interface_matrices()
    for c, speed in enumerate(speeds):
        omega = speed * 2 * np.pi / 60
        k = system.stiffness + system.bearing_stiffness_blocks(k_l[c], k_u[c])
        dynamic = -(omega**2) * system.mass + 1j * omega * (system.damping + omega * system.gyroscopic) + k
        x = np.linalg.solve(dynamic, system.imbalance_amplitude(omega))
        linear = (a_k + 1j * omega * a_c) @ x
        for i, name in enumerate(INTERFACE_CHANNELS):
            if name == "interface_Fz":
                continue
            signal = ds.channels.sel(channel=name).values[c][keep]
            assert abs(_line(signal, t, omega)) == pytest.approx(abs(linear[i]), rel=0.02), (speed, name)


def test_static_interface_load_is_the_weight_and_moments_move_with_the_reference_point():
    speed = 3000.0
    low = P.replace(wheel=dataclasses.replace(P.wheel, interface_reference_height=0.0))
    high = P.replace(wheel=dataclasses.replace(P.wheel, interface_reference_height=0.25))
    ds = simulate([low, high], speed_rpm=[speed, speed], t_end=0.02)
    assert (ds.status == 0).all()
    names = list(mk.system.CHANNELS)
    ch = ds.channels.values
    fx, fy, fz, mx, my = (ch[:, :, names.index(n)] for n in INTERFACE_CHANNELS)
    # at the static equilibrium the wheel presses on the base with its weight (a force along -Z) and
    # nothing else; running, the axial load oscillates about it
    static = SystemModel.from_parameters(low).interface_load(ds.q_static.values[0], np.zeros(13))
    np.testing.assert_allclose(static, [0.0, 0.0, -WEIGHT, 0.0, 0.0], rtol=0, atol=1e-9 * WEIGHT)
    assert np.mean(fz[0]) == pytest.approx(-WEIGHT, rel=1e-3)
    np.testing.assert_allclose(ch[1, :, :8], ch[0, :, :8], rtol=0, atol=1e-12)  # same motion, same forces
    # M' = M + (P - P') x F with P - P' = (0, 0, -0.25 m): Mx' = Mx + d Fy, My' = My - d Fx
    d = 0.25
    np.testing.assert_allclose(mx[1], mx[0] + d * fy[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(my[1], my[0] - d * fx[0], rtol=0, atol=1e-9)
    assert ds.interface_reference_z.values == pytest.approx([-0.03, 0.22])

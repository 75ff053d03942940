"""The wheel on its mounting structure (docs/model.md section 17): the [structure] section, the coupled
matrices and layout, and the coupled time response, linear model and Campbell diagram against the
rigid limit, the free-body share of the imbalance force, momentum balance, the two-body and the
apparent-mass coupling formulas and the coupled modes' resonances (docs/validation.md)."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels._config_io import load_parameters, parameters_from_toml, parameters_to_toml
from mwa_kernels.dynamics import check_structure_step, simulate
from mwa_kernels.linear import apparent_mass, coupled_interface_load, harmonic_response, linearize, modal_analysis
from mwa_kernels.system import SystemModel, interface_reference_z, rigid_body_modes

sys.path.insert(0, str(Path(__file__).parents[1] / "studies"))
from structure_validation import free_decay_peak_hz  # noqa: E402

ORBIT = mk.Parameters().with_values("operation", gravity=0.0)
WHEEL = ORBIT.wheel
WHEEL_MASS = WHEEL.flywheel_mass + WHEEL.spindle_mass + WHEEL.bracket_mass
#: one grounded mode along X: 15 Hz, 2 %, 40 kg (the issue's example), and a star tracker on it
MODE = {"frequency_hz": 15.0, "damping_ratio": 0.02, "modal_mass": 40.0, "shape": [1.0, 0.0, 0.0, 0.0, 0.0]}
TRACKER = {"name": "star_tracker", "shapes": [[0.0, 0.8, 0.0, 0.0, 0.0]]}


def on_mode(p: mk.Parameters, mode: dict = MODE) -> mk.Parameters:
    return p.with_overrides({"structure": {"kind": "modal", "mode": [mode], "point": [TRACKER]}})


def on_body(p: mk.Parameters, mass: float, inertia=(12.0, 12.0, 15.0)) -> mk.Parameters:
    return p.with_overrides({"structure": {"kind": "mass", "mass": mass, "inertia": list(inertia)}})


def without_dynamic_imbalance(p: mk.Parameters) -> mk.Parameters:
    return p.replace(wheel=dataclasses.replace(p.wheel, dynamic_imbalance=0.0))


def line(signal: np.ndarray, t: np.ndarray, frequency_hz: float) -> np.ndarray:
    """Complex amplitude X of the line at ``frequency_hz`` in ``signal`` (..., time) (x ~ Re(X e^{i w t}),
    a least-squares fit with a constant: a plain reference, not the package's line fit)."""
    w = 2 * math.pi * frequency_hz
    design = np.stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)], axis=1)
    coef = np.linalg.lstsq(design, np.moveaxis(signal, -1, 0).reshape(len(t), -1), rcond=None)[0]
    return (coef[0] - 1j * coef[1]).reshape(signal.shape[:-1])


def interface_lines(ds, speeds_rpm, settle: float = 0.2) -> np.ndarray:
    """(config, 5) the interface loads' Omega lines of a run, after ``settle`` [s]."""
    keep = ds.time.values >= settle
    t = ds.time.values[keep]
    loads = ds.channels.sel(channel=list(mk.system.INTERFACE_CHANNELS)).values[:, keep]  # (config, time, 5)
    return np.array([line(loads[c].T, t, s / 60.0) for c, s in enumerate(speeds_rpm)])


# --- the section ----------------------------------------------------------------------------------


def test_the_section_round_trips_and_defaults_to_the_rigid_base():
    assert mk.Parameters().structure.kind == "rigid" and SystemModel.from_parameters(mk.Parameters()).n_dof == 13
    p = on_mode(ORBIT)
    assert parameters_from_toml(parameters_to_toml(p)) == p
    free = ORBIT.with_overrides(
        {
            "structure": {
                "kind": "modal",
                "mass": 80.0,
                "inertia": [12.0, 12.0, 15.0],
                "mode": [MODE],
                "point": [TRACKER],
            }
        }
    )
    assert parameters_from_toml(parameters_to_toml(free)) == free and free.structure.is_free
    assert "[structure]" in parameters_to_toml(mk.Parameters())


def test_a_modes_file_is_read_relative_to_the_parameter_file(tmp_path):
    (tmp_path / "panel.csv").write_text(
        "frequency_hz,damping_ratio,modal_mass,x,y,z,rx,ry\n15,0.02,40,1,0,0,0,0\n42.5;0.01;1;0;0.3;0;0.1;0\n".replace(
            ";", ","
        )
    )
    (tmp_path / "wheel.toml").write_text('[structure]\nkind = "modal"\nmodes_file = "panel.csv"\n')
    p = load_parameters(tmp_path / "wheel.toml")
    assert [m.frequency_hz for m in p.structure.mode] == [15.0, 42.5]
    assert p.structure.mode[1].shape == (0.0, 0.3, 0.0, 0.1, 0.0) and p.structure.mode[1].modal_mass == 1.0
    import xarray as xr

    xr.Dataset(
        {k: ("mode", v) for k, v in {"frequency_hz": [15.0], "damping_ratio": [0.02], "x": [1.0], "y": [0.0]}.items()}
        | {k: ("mode", [0.0]) for k in ("z", "rx", "ry")}
    ).to_netcdf(tmp_path / "panel.nc")
    (tmp_path / "nc.toml").write_text('[structure]\nkind = "modal"\nmodes_file = "panel.nc"\n')
    assert load_parameters(tmp_path / "nc.toml").structure.mode[0].shape == (1.0, 0.0, 0.0, 0.0, 0.0)
    (tmp_path / "bad.csv").write_text("frequency_hz,damping_ratio,x,y,z,rx\n15,0.02,1,0,0,0\n")
    (tmp_path / "bad.toml").write_text('[structure]\nkind = "modal"\nmodes_file = "bad.csv"\n')
    with pytest.raises(ValueError, match="missing column.*ry"):
        load_parameters(tmp_path / "bad.toml")


@pytest.mark.parametrize(
    "structure,gravity,message",
    [
        ({"kind": "mass", "mass": 80.0, "inertia": [1.0, 1.0, 1.0]}, 9.81, "operation.gravity = 9.81 .* must be 0"),
        ({"kind": "mass", "mass": 80.0}, 0.0, "needs structure.mass .* and structure.inertia"),
        ({"kind": "modal"}, 9.81, "needs at least one structure.mode"),
        ({"kind": "modal", "mode": [{**MODE, "frequency_hz": 0.0}]}, 9.81, r"mode\[0\].frequency_hz = 0 Hz .* > 0"),
        ({"kind": "modal", "mode": [{**MODE, "damping_ratio": 1.0}]}, 9.81, r"damping_ratio = 1 .* \[0, 1\)"),
        ({"kind": "modal", "mode": [{**MODE, "modal_mass": -1.0}]}, 9.81, r"modal_mass = -1 kg .* > 0"),
        (
            {"kind": "modal", "mode": [{**MODE, "shape": [1.0, 0.0]}]},
            9.81,
            r"mode\[0\].shape has 2 values: must have 5",
        ),
        ({"kind": "modal", "mode": [MODE], "point": [{"name": "p", "shapes": []}]}, 9.81, "shapes has 0 entries"),
        ({"kind": "modal", "mode": [MODE], "point": [{"name": "9x", "shapes": [[0] * 5]}]}, 9.81, "name = '9x'"),
        ({"kind": "modal", "mode": [MODE], "mass": 80.0}, 0.0, "mass and structure.inertia go together"),
        ({"kind": "solid"}, 9.81, "structure.kind = 'solid' is not valid"),
    ],
)
def test_bad_structures_are_refused_naming_the_key(structure, gravity, message):
    with pytest.raises(ValueError, match=message):
        mk.Parameters().with_values("operation", gravity=gravity).with_overrides({"structure": structure})


def test_a_step_the_structure_cannot_carry_is_refused_with_the_step_it_needs():
    stiff = on_mode(ORBIT, {**MODE, "frequency_hz": 8000.0, "modal_mass": 0.5})
    with pytest.raises(ValueError, match=r"dt = 5e-05 s .* mode at .* Hz \(structure.mode\[0\] at 8000 Hz.*dt <= "):
        check_structure_step(stiff, 5e-5)
    check_structure_step(on_mode(ORBIT), 5e-5)  # a 15 Hz mode: nothing to refuse
    with pytest.raises(ValueError, match="dt = 5e-05 s"):
        simulate(stiff, t_end=1e-3)  # before any work


def test_a_batch_of_two_structure_layouts_is_refused():
    with pytest.raises(ValueError, match="2 state layouts .* run them as separate batches"):
        simulate([ORBIT, on_mode(ORBIT)], t_end=1e-3)


# --- the coupled matrices -----------------------------------------------------------------------------


def test_the_coupled_layout_and_matrices():
    s = SystemModel.from_parameters(on_body(ORBIT, 80.0))
    assert s.n_dof == 18 and s.layout.dof_names[13:] == ("x_b", "y_b", "z_b", "rx_b", "ry_b")
    assert s.layout.channels[10:] == tuple(f"interface_{a}" for a in ("ax", "ay", "az", "arx", "ary"))
    for m in (s.stiffness, s.damping, s.mass):
        np.testing.assert_allclose(m, m.T, atol=1e-9 * np.abs(m).max())
    # a rigid motion of wheel and body together strains nothing: K V = 0, C V = 0, and the interface
    # loads of such a motion are zero
    v = s.rigid_motions()
    assert np.abs(s.stiffness @ v).max() < 1e-6 * np.abs(s.stiffness).max()
    assert np.abs(s.interface_matrices()[0] @ v).max() < 1e-6 * np.abs(s.stiffness).max()
    modal = SystemModel.from_parameters(on_mode(ORBIT))
    assert modal.n_dof == 14 and modal.layout.channels[-5:] == tuple(
        f"star_tracker_{a}" for a in ("ax", "ay", "az", "arx", "ary")
    )
    # a grounded structure's mode: K_z = (2 pi f)^2 m on its coordinate, minus the wheel's springs' share
    rigid = SystemModel.from_parameters(ORBIT)
    b = rigid_body_modes(WHEEL.lower_bearing_offset, interface_reference_z(WHEEL)) @ np.array(MODE["shape"])
    expected = (2 * math.pi * 15.0) ** 2 * 40.0 + b @ rigid.stiffness @ b
    assert modal.stiffness[13, 13] == pytest.approx(expected, rel=1e-12)


# --- the linear model -----------------------------------------------------------------------------------


def linear_interface(params, rpm: float) -> np.ndarray:
    """The linear model's interface loads at the Omega line (5,) complex [N, N m]."""
    lin = linearize(params, [rpm])
    s, w = lin.system, 2 * math.pi * rpm / 60
    x = harmonic_response(lin, 0, s.imbalance_amplitude(w), w)
    return s.interface_operator(w) @ x  # A_K + i w A_C; on a receptance R^T B (I - R T)


def structure_receptance(mode: dict, w: float) -> np.ndarray:
    """H_L (5, 5): the interface motion per unit interface load of a one-mode structure, u = H_L F (from the
    mode's values, not the package's structure model)."""
    wn, phi = 2 * math.pi * mode["frequency_hz"], np.array(mode["shape"])
    return np.outer(phi, phi) / (mode["modal_mass"] * (wn**2 - w**2 + 2j * mode["damping_ratio"] * wn * w))


def coupled_by_formula(blocked: np.ndarray, rpm: float, mode: dict = MODE) -> np.ndarray:
    """The apparent-mass coupling F = AM_L (AM_S + AM_L)^-1 AM_S A_S, AM_S A_S the blocked force, in its
    receptance form F = (I + Z_S H_L)^-1 F_blocked (linear.coupled_interface_load: the wheel's impedance from
    its rigid-base linear model, not from the coupled matrices)."""
    w = 2 * math.pi * rpm / 60
    return coupled_interface_load(linearize(ORBIT, [rpm]), 0, w, blocked, structure_receptance(mode, w))


def test_the_wheel_apparent_mass_far_below_its_modes_is_its_rigid_mass():
    """AM_S -> R^T M R as w -> 0: the wheel moves with its interface as one rigid body (m_wheel in
    translation), and the structure model's receptance is the mode's."""
    lin = linearize(ORBIT, [0.0])
    r = rigid_body_modes(WHEEL.lower_bearing_offset, interface_reference_z(WHEEL))
    rigid_mass = r.T @ lin.system.mass @ r
    am = apparent_mass(lin, 0, 2 * math.pi * 0.5)
    np.testing.assert_allclose(am.real, rigid_mass, rtol=2e-3, atol=2e-3 * WHEEL_MASS)
    assert rigid_mass[0, 0] == pytest.approx(WHEEL_MASS)
    structure = SystemModel.from_parameters(on_mode(ORBIT)).structure
    for w in (10.0, 2 * math.pi * 15.0, 900.0):
        np.testing.assert_allclose(structure.receptance(w), structure_receptance(MODE, w), rtol=1e-12)
    with pytest.raises(ValueError, match="the interface impedance is the wheel's own"):
        apparent_mass(linearize(on_mode(ORBIT), [0.0]), 0, 1.0)


def test_linear_rigid_limit_and_free_body_share():
    for rpm in (300.0, 3000.0):
        rigid = linear_interface(ORBIT, rpm)
        heavy = linear_interface(on_body(ORBIT, 1e6, (1e6, 1e6, 1e6)), rpm)
        np.testing.assert_allclose(heavy, rigid, rtol=1e-3, atol=1e-3 * np.abs(rigid).max())
    light = without_dynamic_imbalance(ORBIT)
    omega = 2 * math.pi * 300 / 60
    force = linear_interface(on_body(light, 80.0), 300.0)
    expected = WHEEL.static_imbalance * omega**2 * 80.0 / (80.0 + WHEEL_MASS)
    assert abs(force[0]) == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("rpm", [120.0, 300.0, 600.0, 900.0, 2150.0, 3000.0, 5000.0])
def test_linear_coupling_is_the_apparent_mass_formula_at_any_speed(rpm):
    blocked = linear_interface(ORBIT, rpm)
    coupled = linear_interface(on_mode(ORBIT), rpm)
    np.testing.assert_allclose(coupled, coupled_by_formula(blocked, rpm), rtol=1e-6, atol=1e-9 * abs(blocked).max())


@pytest.mark.parametrize("rpm", [120.0, 300.0, 600.0])
def test_linear_coupling_far_below_the_wheel_modes_is_the_two_body_formula(rpm):
    w = 2 * math.pi * rpm / 60
    wn = 2 * math.pi * MODE["frequency_hz"]
    z = MODE["modal_mass"] * (wn**2 - w**2 + 2j * MODE["damping_ratio"] * wn * w)
    blocked = linear_interface(ORBIT, rpm)[0]
    coupled = linear_interface(on_mode(ORBIT), rpm)[0]
    assert abs(coupled / (z / (z - WHEEL_MASS * w**2) * blocked) - 1) < 0.02


def test_coupled_campbell_rigid_limit_and_the_shifted_modes():
    speeds = [0.0, 3000.0, 6000.0]
    rigid = modal_analysis(linearize(ORBIT, speeds)).dataset
    heavy = modal_analysis(linearize(on_body(ORBIT, 1e6, (1e6, 1e6, 1e6)), speeds)).dataset
    assert heavy.sizes["mode"] == rigid.sizes["mode"] == 13  # the 5 rigid motions left out
    np.testing.assert_allclose(heavy.frequency_hz.values, rigid.frequency_hz.values, rtol=1e-4)
    modal = modal_analysis(linearize(on_mode(ORBIT), speeds)).dataset
    assert modal.sizes["mode"] == 14 and modal.sizes["dof"] == 14
    low = modal.frequency_hz.values[:, 0]
    assert (low < 15.0).all() and (low > 10.0).all()  # the wheel's 8.2 kg on the mode lowers it


# --- the coupled time response ------------------------------------------------------------------------

SPEEDS = [300.0, 600.0, 3000.0]


@pytest.fixture(scope="module")
def grounded():
    """The wheel on the one-mode structure and on the rigid base, at SPEEDS, 1.2 s each (f64)."""
    kw = dict(t_end=1.2, sample_rate=5000.0, waviness=False)
    rigid = simulate(ORBIT, speed_rpm=SPEEDS, **kw)
    coupled = simulate(on_mode(ORBIT), speed_rpm=SPEEDS, record_dofs=True, **kw)
    assert (rigid.status.values == 0).all() and (coupled.status.values == 0).all()
    return rigid, coupled


def test_time_response_two_body_and_apparent_mass_formulas(grounded):
    rigid, coupled = grounded
    blocked, found = interface_lines(rigid, SPEEDS), interface_lines(coupled, SPEEDS)
    for c, rpm in enumerate(SPEEDS):
        predicted = coupled_by_formula(blocked[c], rpm)
        np.testing.assert_allclose(found[c, :2], predicted[:2], rtol=0.01, err_msg=f"{rpm} rpm")
        if rpm <= 600:
            w, wn = 2 * math.pi * rpm / 60, 2 * math.pi * MODE["frequency_hz"]
            z = MODE["modal_mass"] * (wn**2 - w**2 + 2j * MODE["damping_ratio"] * wn * w)
            assert abs(found[c, 0] / (z / (z - WHEEL_MASS * w**2) * blocked[c, 0]) - 1) < 0.02


def test_time_response_records_the_interface_and_point_accelerations(grounded):
    _, coupled = grounded
    eta = coupled.accelerations.sel(dof="eta_1").values  # (config, time)
    for k, motion in enumerate(("ax", "ay", "az", "arx", "ary")):
        np.testing.assert_allclose(
            coupled.channels.sel(channel=f"interface_{motion}").values, MODE["shape"][k] * eta, atol=1e-12
        )
        np.testing.assert_allclose(
            coupled.channels.sel(channel=f"star_tracker_{motion}").values, TRACKER["shapes"][0][k] * eta, atol=1e-12
        )
    assert coupled.channel_unit.sel(channel="star_tracker_ay").item() == "m/s^2"


def test_coupled_campbell_against_the_coupled_free_decay():
    """The structure-dominated coupled mode at 3000 rpm from the Campbell diagram against the peak of the
    coupled time response's free decay after a kick of the modal coordinate (smooth, balanced wheel)."""
    p = on_mode(ORBIT.replace(wheel=dataclasses.replace(WHEEL, static_imbalance=0.0, dynamic_imbalance=0.0)))
    campbell = modal_analysis(linearize(p, [3000.0])).dataset
    expected = float(campbell.frequency_hz.values[0, 0])
    peak = free_decay_peak_hz(p, 3000.0)  # studies/structure_validation.py, which prints this figure
    assert peak == pytest.approx(expected, rel=5e-3)


@pytest.fixture(scope="module")
def free():
    """The wheel on a free 80 kg body (no dynamic imbalance) at 300 rpm and on a free 1e6 kg one with the
    paper's waviness at 3000 rpm, q, q', q'' recorded; and the rigid base's run of the second."""
    light = on_body(without_dynamic_imbalance(ORBIT), 80.0)
    paper = mk.Parameters.paper().with_values("operation", gravity=0.0)
    heavy = on_body(paper, 1e6, (1e6, 1e6, 1e6))
    kw = dict(t_end=1.0, sample_rate=5000.0)
    coupled = simulate([light, heavy], speed_rpm=[300.0, 3000.0], record_dofs=True, **kw)
    rigid = simulate(paper, speed_rpm=3000.0, **kw)
    assert (coupled.status.values == 0).all() and (rigid.status.values == 0).all()
    return coupled, rigid, (light, heavy)


def test_free_body_carries_its_share_of_the_imbalance_force(free):
    coupled, _, _ = free
    omega = 2 * math.pi * 300 / 60
    found = interface_lines(coupled.isel(config=[0]), [300.0])[0]
    expected = WHEEL.static_imbalance * omega**2 * 80.0 / (80.0 + WHEEL_MASS)
    assert abs(found[0]) == pytest.approx(expected, rel=0.02) and abs(found[1]) == pytest.approx(expected, rel=0.02)


def test_free_body_rigid_limit_is_the_rigid_base(free):
    coupled, rigid, _ = free
    a = coupled.channels.isel(config=1).sel(channel=list(mk.system.INTERFACE_CHANNELS)).values
    b = rigid.channels.isel(config=0).sel(channel=list(mk.system.INTERFACE_CHANNELS)).values
    keep = coupled.time.values >= 0.2
    # every interface load, the waviness lines included, within 0.1 % of the largest of its channel
    err = np.abs(a[keep] - b[keep]).max(axis=0) / np.abs(b[keep] - b[keep].mean(axis=0)).max(axis=0)
    assert (err < 1e-3).all(), err


def test_momentum_balance_of_wheel_and_free_body(free):
    """Projected on the rigid motions V of wheel and body, the equations leave V^T M Q'' + Omega V^T G Q' =
    V^T F_e at every sample: the bearing and interface loads are internal, the springs unstrained."""
    coupled, _, params = free
    for c, (p, rpm) in enumerate(zip(params, (300.0, 3000.0))):
        s = SystemModel.from_parameters(p)
        v = s.rigid_motions()
        omega = 2 * math.pi * rpm / 60
        t = coupled.time.values
        acc, vel = coupled.accelerations.values[c], coupled.velocities.values[c]
        lhs = acc @ (s.mass @ v) + omega * vel @ (s.gyroscopic.T @ v)
        fe = np.array([np.real(s.imbalance_amplitude(omega) * np.exp(1j * omega * ti)) for ti in t])
        rhs = fe @ v
        scale = np.abs(rhs).max(axis=0)
        assert (np.abs(lhs - rhs).max(axis=0) <= 1e-6 * scale.max()).all()


# --- the frequency-domain analyses ----------------------------------------------------------------------


def test_harmonic_balance_and_first_order_gains_run_coupled():
    """A 1 nm inner-race harmonic at 5000 rpm (its IF_10 line at 494.6 Hz) with a 470 Hz lateral mode under
    the wheel: the harmonic balance (the nonlinear model) and the first-order gains agree coupled as they
    do on the rigid base, the mode changes the line, and a free 1e6 kg body is the rigid base."""
    from mwa_kernels._params import Harmonic, Waviness
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import first_order_gains, first_order_lines, harmonic_balance, steady_lines

    p = mk.Parameters.paper().with_values("operation", speed_rpm=5000.0, gravity=0.0)
    p = p.replace(
        wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0),
        waviness=Waviness(inner_radial=(Harmonic(11, 1e-9, 0.7),)),
    )

    def balance(params):
        state = harmonic_balance(params)
        assert state.status[0] == 0
        hb = steady_lines(state, wheel_line_catalogue([params]))
        return (hb.peak_amplitude * np.exp(1j * hb.peak_phase)).isel(config=0).sel(peak="IF_10").values

    def first_order(params):
        gains = first_order_gains(params, [5000.0], surfaces=("inner_radial",), orders=[11])
        lines = first_order_lines(gains, np.full((1, 1, 1), 1e-9), np.full((1, 1, 1), 0.7))
        return lines.isel(wheel=0, speed_rpm=0).sel(peak="IF_10").values

    mode = {"frequency_hz": 470.0, "damping_ratio": 0.02, "modal_mass": 5.0, "shape": [1.0, 0.0, 0.0, 0.0, 0.0]}
    coupled = p.with_overrides({"structure": {"kind": "modal", "mode": [mode]}})
    rigid, on_panel = balance(p), balance(coupled)
    np.testing.assert_allclose(first_order(coupled), on_panel, rtol=1e-4)
    assert abs(on_panel[5]) > 1.3 * abs(rigid[5])  # interface_Fx: the mode below the line amplifies it
    heavy = balance(on_body(p, 1e6, (1e6, 1e6, 1e6)))
    np.testing.assert_allclose(heavy, rigid, rtol=1e-3)


# --- studies and results ------------------------------------------------------------------------------

PANEL_STUDY = """
[study]
name = "panel"
wheel = "default"

[base.operation]
gravity = 0.0

[base.structure]
kind = "modal"
modes_file = "modes.csv"

[[base.structure.point]]
name = "star_tracker"
shapes = [[0.0, 0.8, 0.0, 0.0, 0.0]]

[simulation]
t_end = 1.2
settle = 0.2
sample_rate = 5000.0
waviness = false

[design]
kind = "grid"

[[design.input]]
name = "speed_rpm"
path = "operation.speed_rpm"
values = [600.0, 3000.0]
"""


def test_a_study_runs_on_the_structure_of_its_base(tmp_path, grounded):
    from mwa_kernels.study import load_study, run_study

    (tmp_path / "modes.csv").write_text("frequency_hz,damping_ratio,modal_mass,x,y,z,rx,ry\n15,0.02,40,1,0,0,0,0\n")
    (tmp_path / "panel.toml").write_text(PANEL_STUDY)
    ds = run_study(load_study(tmp_path / "panel.toml"))
    assert (ds.status.values == 0).all()
    assert {"interface_ax", "star_tracker_ay"} <= set(ds.channel.values.tolist())
    assert ds.attrs["structure_kind"] == "modal" and ds.attrs["structure_mode_frequency_hz"] == "15"
    assert ds.attrs["structure_points"] == "star_tracker"
    # the Omega line of the study is the time response's (the grounded fixture, same wheel and structure)
    _, coupled = grounded
    assert coupled.attrs["structure_kind"] == "modal"
    omega = ds.peak_amplitude.sel(peak="Omega", channel="interface_Fx").values[0]
    ref = abs(interface_lines(coupled.isel(config=[1]), [600.0])[0, 0])
    assert omega == pytest.approx(ref, rel=0.02)


def test_a_design_over_two_structure_layouts_is_refused_before_any_work(tmp_path):
    from mwa_kernels.study import load_study, run_study

    (tmp_path / "modes.csv").write_text("frequency_hz,damping_ratio,modal_mass,x,y,z,rx,ry\n15,0.02,40,1,0,0,0,0\n")
    text = PANEL_STUDY.replace(
        '[design]\nkind = "grid"',
        '[design]\nkind = "list"\n\n[[design.config]]\nstructure = {kind = "rigid"}\n\n[[design.config]]\n'
        "operation = {speed_rpm = 600.0}",
    )
    text = text[: text.index("[[design.input]]")]
    (tmp_path / "mixed.toml").write_text(text)
    with pytest.raises(ValueError, match="design: the configurations have 2 state layouts"):
        run_study(load_study(tmp_path / "mixed.toml"))


# --- a structure known by its receptance (kind = "frf") ---------------------------------------------------


def receptance_table(mode: dict, frequencies_hz) -> dict:
    """The ``structure.frf`` table of a one-mode structure's receptance at ``frequencies_hz``."""
    h = np.array([structure_receptance(mode, 2 * math.pi * f) for f in frequencies_hz])
    return {
        "frequency_hz": list(map(float, frequencies_hz)),
        "receptance_real": h.real.tolist(),
        "receptance_imag": h.imag.tolist(),
    }


def on_frf(p: mk.Parameters, table: dict) -> mk.Parameters:
    return p.with_overrides({"structure": {"kind": "frf", "frf": table}})


def test_the_receptance_of_a_mode_gives_the_modal_models_linear_response():
    speeds = np.array([300.0, 900.0, 3000.0])
    frf = on_frf(ORBIT, receptance_table(MODE, speeds / 60))  # the table at the Omega lines: no interpolation
    modal = ORBIT.with_overrides({"structure": {"kind": "modal", "mode": [MODE]}})
    for rpm in speeds:
        np.testing.assert_allclose(linear_interface(frf, rpm), linear_interface(modal, rpm), rtol=1e-9)


def test_first_order_gains_on_a_receptance_are_the_modal_models():
    """The IF_10 line of a 1 nm inner harmonic over a 470 Hz mode (every direction): the gains with the
    mode's receptance tabulated every 0.15 Hz against the gains with the mode's coordinates (interpolated
    linearly between the table's frequencies: 1e-5 here)."""
    from mwa_kernels._params import Harmonic, Waviness
    from mwa_kernels.steady import first_order_gains, first_order_lines

    mode = {"frequency_hz": 470.0, "damping_ratio": 0.02, "modal_mass": 5.0, "shape": [1.0, 0.0, 0.2, 0.0, 0.5]}
    p = mk.Parameters.paper().with_values("operation", speed_rpm=5000.0, gravity=0.0)
    p = p.replace(
        wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0),
        waviness=Waviness(inner_radial=(Harmonic(11, 1e-9, 0.7),)),
    )

    def line_of(params):
        gains = first_order_gains(params, [5000.0], surfaces=("inner_radial",), orders=[11])
        lines = first_order_lines(gains, np.full((1, 1, 1), 1e-9), np.full((1, 1, 1), 0.7))
        return lines.isel(wheel=0, speed_rpm=0).sel(peak="IF_10").values

    modal = line_of(p.with_overrides({"structure": {"kind": "modal", "mode": [mode]}}))
    frf = line_of(on_frf(p, receptance_table(mode, np.linspace(1.0, 3000.0, 20000))))
    np.testing.assert_allclose(frf, modal, rtol=1e-4)
    assert abs(abs(modal[5]) / abs(line_of(p)[5]) - 1) > 0.1  # the mode changes the line (here: 0.8 of it)


def test_a_frf_file_of_accelerance_or_receptance_is_read(tmp_path):
    import xarray as xr

    freq = np.linspace(5.0, 200.0, 40)
    table = receptance_table(MODE, freq)
    h = np.asarray(table["receptance_real"]) + 1j * np.asarray(table["receptance_imag"])
    accelerance = -((2 * np.pi * freq)[:, None, None] ** 2) * h
    dims = ("frequency", "motion", "load")
    for name, value in (("receptance", h), ("accelerance", accelerance)):
        xr.Dataset(
            {
                "frequency_hz": ("frequency", freq),
                f"{name}_real": (dims, value.real),
                f"{name}_imag": (dims, value.imag),
            }
        ).to_netcdf(tmp_path / f"{name}.nc")
        (tmp_path / f"{name}.toml").write_text(f'[structure]\nkind = "frf"\nfrf_file = "{name}.nc"\n')
        frf = load_parameters(tmp_path / f"{name}.toml").structure.frf
        np.testing.assert_allclose(frf.receptance(freq), h, rtol=1e-12, atol=1e-15 * np.abs(h).max())
        np.testing.assert_allclose(frf.receptance(-freq[3]), np.conj(h[3]), rtol=1e-12)
    # a one-mode structure's apparent mass is singular: it cannot say the receptance
    am = np.where(np.abs(h) > 0, 1.0, 0.0) + 0j
    xr.Dataset(
        {
            "frequency_hz": ("frequency", freq),
            "apparent_mass_real": (dims, am.real),
            "apparent_mass_imag": (dims, am.imag),
        }
    ).to_netcdf(tmp_path / "am.nc")
    (tmp_path / "am.toml").write_text('[structure]\nkind = "frf"\nfrf_file = "am.nc"\n')
    with pytest.raises(ValueError, match="the apparent mass is singular"):
        load_parameters(tmp_path / "am.toml")


def test_a_receptance_is_refused_where_it_cannot_serve():
    frf = on_frf(ORBIT, receptance_table(MODE, [5.0, 10.0, 20.0]))
    with pytest.raises(ValueError, match="the time response needs the structure's equations"):
        simulate(frf, t_end=1e-3)
    with pytest.raises(ValueError, match="the Campbell diagram needs"):
        modal_analysis(linearize(frf, [0.0]))
    from mwa_kernels.steady import harmonic_balance

    with pytest.raises(ValueError, match="the harmonic balance needs"):
        harmonic_balance(frf)
    with pytest.raises(ValueError, match=r"structure.frf covers 5-20 Hz: a line at 50 Hz is outside it"):
        linear_interface(frf, 3000.0)
    bad = receptance_table(MODE, [10.0, 5.0])
    with pytest.raises(ValueError, match="strictly ascending"):
        on_frf(ORBIT, bad)
    with pytest.raises(ValueError, match=r"receptance_real has shape \(2, 5\)"):
        on_frf(ORBIT, {**receptance_table(MODE, [5.0, 10.0]), "receptance_real": [[0.0] * 5] * 2})
    with pytest.raises(ValueError, match="kind = 'frf' takes the receptance alone"):
        ORBIT.with_overrides({"structure": {"kind": "frf", "frf": receptance_table(MODE, [5.0, 10.0]), "mode": [MODE]}})
    assert parameters_from_toml(parameters_to_toml(frf)) == frf


def test_structures_of_other_sizes_share_one_kernel_size_class():
    """Coordinates padded to 13 + 8k and channels to 10 + 10k (kernels/_integrator.py): the one-mode
    structure with its point (14, 20) and the free body (18, 15) run on one compilation; the wheel alone on
    its own, unpadded. (Every coupled test here runs padded: the formulas above check what the padding
    leaves.)"""
    from mwa_kernels._runtime import ensure_runtime

    ensure_runtime()
    from mwa_kernels.kernels import _integrator as K

    one_mode = SystemModel.from_parameters(on_mode(ORBIT)).layout
    body = SystemModel.from_parameters(on_body(ORBIT, 80.0)).layout
    assert (one_mode.n_dof, one_mode.n_channels, body.n_dof, body.n_channels) == (14, 20, 18, 15)
    assert K.kernel_size(one_mode) == K.kernel_size(body) == (21, 20)
    assert K.kernel_size(mk.system.WHEEL_LAYOUT) == (13, 10)
    assert K.integrator_kernels(one_mode) is K.integrator_kernels(body)
    assert K.integrator_kernels(one_mode) is not K.integrator_kernels()

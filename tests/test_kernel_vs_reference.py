"""The Taichi load distribution against the independent plain reference (tests/reference_bearing.py,
scipy root finding on the whole 2 N_b + 5 system), on random configurations: both formulations,
both waviness conventions, random loads, speeds, contact angles and waviness on every surface."""

import math

import numpy as np
import pytest
from reference_bearing import reference_load_distribution

import mwa_kernels as mk

N_RANDOM = 200
SURFACES = ("inner_radial", "inner_axial", "outer_radial", "outer_axial", "ball")


def random_case(rng):
    n_balls = int(rng.integers(8, 15))
    geometry = mk.BearingGeometry(
        n_balls=n_balls,
        contact_angle_deg=float(rng.uniform(5, 35)),
        inner_groove_radius=float(rng.uniform(3.05e-3, 3.25e-3)),
        outer_groove_radius=float(rng.uniform(3.05e-3, 3.25e-3)),
    )
    waviness = {}
    for surface in SURFACES:
        orders = rng.choice(np.arange(1, 2 * n_balls + 2), size=int(rng.integers(0, 4)), replace=False)
        waviness[surface] = [
            mk.Harmonic(order=int(n), amplitude=float(rng.uniform(0, 5e-8)), phase=float(rng.uniform(0, 2 * np.pi)))
            for n in orders
        ]
    offsets = tuple(float(x) for x in rng.uniform(0, 2 * np.pi, n_balls)) if rng.random() < 0.5 else ()
    params = mk.Parameters.paper().replace(
        bearing=geometry,
        waviness=mk.Waviness(**waviness, ball_phase_offsets=offsets),
        model=mk.ModelOptions(
            formulation=str(rng.choice(["consistent", "paper"])),
            waviness_phase=str(rng.choice(["paper", "geometric"])),
            hertz=str(rng.choice(["exact", "hamrock-brewe"])),
        ),
    )
    load = np.array(
        [
            rng.uniform(-40, 40),
            rng.uniform(-40, 40),
            rng.uniform(30, 200),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
        ]
    )
    speed = float(rng.choice([0.0, rng.uniform(0, 6000)]))
    time = float(rng.uniform(0, 0.05))
    return params, load, speed, time


def reference_input(params: mk.Parameters, load, speed, time) -> dict:
    g, m, lub, w = params.bearing, params.material, params.lubricant, params.waviness
    return dict(
        n_balls=g.n_balls,
        ball_diameter=g.ball_diameter,
        pitch_diameter=g.pitch_diameter,
        contact_angle_deg=g.contact_angle_deg,
        diametral_clearance=g.diametral_clearance,
        ball_diameter_deviations=list(g.ball_diameter_deviations),
        traction_coefficient=lub.traction_coefficient,
        inner_groove_radius=g.inner_groove_radius,
        outer_groove_radius=g.outer_groove_radius,
        raceway_control_inner=g.raceway_control_inner,
        raceway_control_outer=g.raceway_control_outer,
        elastic_modulus=m.elastic_modulus,
        poisson_ratio=m.poisson_ratio,
        density=m.density,
        viscosity=lub.viscosity,
        pressure_viscosity=lub.pressure_viscosity,
        hertz=params.model.hertz,
        speed_rpm=speed,
        time=time,
        load=list(load),
        formulation=params.model.formulation,
        waviness_phase=params.model.waviness_phase,
        waviness={
            s: [(h.order, h.amplitude, h.phase) for h in w.surface_harmonics(s, params.model.waviness_phase)]
            for s in SURFACES
        },
        ball_phase_offsets=list(w.ball_phase_offsets),
        ball_own_waviness=[[(h.order, h.amplitude, h.phase) for h in own] for own in w.balls],
    )


@pytest.fixture(scope="module")
def cases():
    rng = np.random.default_rng(2017)
    cases = [random_case(rng) for _ in range(N_RANDOM)]
    params, loads, speeds, times = zip(*cases)
    ds = mk.solve_load_distribution(
        list(params), load=np.array(loads), speed_rpm=np.array(speeds), waviness_time=np.array(times)
    )
    return cases, ds


def compare(kernel, ref, scale, label):
    n = int(kernel.n_balls)
    assert ref["success"], f"{label}: reference did not converge ({ref['residual_max']:.2e})"
    r_o = ref["R_o"]
    u_scale = np.array([1, 1, 1, r_o, r_o])
    u_k, u_r = kernel.displacement.values, ref["displacement"]
    stiff = float(kernel.stiffness.values[2, 2])
    # displacements to 1e-9 of the axial deflection scale (forces to 1e-9 of F_s via the stiffness)
    tol_u = max(1e-9 * np.abs(u_r[:3]).max(), 1e-9 * scale / stiff)
    np.testing.assert_allclose(u_k * u_scale, u_r * u_scale, rtol=0, atol=tol_u, err_msg=f"{label}: displacement")
    for name in ("Q_inner", "Q_outer"):
        np.testing.assert_allclose(
            kernel[name].values[:n], ref[name], rtol=1e-9, atol=1e-9 * scale, err_msg=f"{label}: {name}"
        )
    loaded = (ref["Q_inner"] > 1e-6 * scale) & (ref["Q_outer"] > 1e-6 * scale)
    for name in ("beta_inner", "beta_outer", "delta_inner", "delta_outer", "film_inner", "film_outer"):
        k, r = kernel[name].values[:n][loaded], np.asarray(ref[name])[loaded]
        # an angle floor of 1e-12 rad: a deep-groove bearing's angles can all be zero
        floor = 1e-12 if name.startswith("beta") else 1e-300
        np.testing.assert_allclose(k, r, rtol=1e-8, atol=1e-9 * np.abs(r).max() + floor, err_msg=f"{label}: {name}")


@pytest.mark.slow
def test_kernel_matches_reference_on_random_configurations(cases):
    cases, ds = cases
    assert int((ds.status != 0).sum()) == 0, ds.status_message.values[ds.status.values != 0]
    own_start = 0
    for c, (params, load, speed, time) in enumerate(cases):
        kernel = ds.isel(config=c)
        inputs = reference_input(params, load, speed, time)
        ref = reference_load_distribution(inputs)
        if ref["success"]:
            own_start += 1
        else:  # the reference's own start failed: polish from the kernel's solution instead
            n = params.bearing.n_balls
            v = np.column_stack([kernel.ball_v_y.values[:n], kernel.ball_v_z.values[:n]])
            ref = reference_load_distribution(inputs, x0={"displacement": kernel.displacement.values, "v": v})
        compare(
            kernel,
            ref,
            float(kernel.load_scale),
            f"case {c} ({params.model.formulation}, {params.model.waviness_phase}, {speed:.0f} rpm)",
        )
    # the reference must stand on its own feet for nearly all of them
    assert own_start >= 0.9 * len(cases)


def test_hertz_constants_agree(cases):
    cases, ds = cases
    params, load, speed, time = cases[0]
    ref = reference_load_distribution(reference_input(params, load, speed, time))
    assert float(ds.K_inner[0]) == pytest.approx(ref["K_inner"], rel=1e-12)
    assert float(ds.K_outer[0]) == pytest.approx(ref["K_outer"], rel=1e-12)
    kin = mk.ball_kinematics(params.bearing, params.material, speed)
    assert kin.cage_speed_rad_s == pytest.approx(ref["omega_cage"], rel=1e-14)
    assert kin.centrifugal_force == pytest.approx(ref["F_c"], rel=1e-14)
    assert math.isclose(kin.gyroscopic_moment, ref["M_g"], rel_tol=1e-14, abs_tol=1e-300)

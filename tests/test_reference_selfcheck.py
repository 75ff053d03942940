"""Sanity checks of the plain-Python reference bearing model alone
(tests/reference_bearing.py, spec: docs/model.md sections 1-4).
Fast: well under 20 s in total."""

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from reference_bearing import reference_load_distribution  # noqa: E402

N_B = 12


def default_params(**overrides):
    """docs/model.md section 1 defaults (B7004C), 50 N axial preload, at rest."""
    p = dict(
        n_balls=N_B,
        ball_diameter=6e-3,
        pitch_diameter=31e-3,
        contact_angle_deg=15.0,
        inner_groove_radius=3.1e-3,
        outer_groove_radius=3.1e-3,
        raceway_control_inner=1.0,
        raceway_control_outer=1.0,
        elastic_modulus=2.075e11,
        poisson_ratio=0.3,
        density=7800.0,
        viscosity=1.2e-3,
        pressure_viscosity=2.2e-8,
        hertz="exact",
        speed_rpm=0.0,
        time=0.0,
        load=[0.0, 0.0, 50.0, 0.0, 0.0],
        formulation="consistent",
        waviness_phase="paper",
        waviness=dict(inner_radial=[], inner_axial=[], outer_radial=[], outer_axial=[], ball=[]),
        ball_phase_offsets=[],
    )
    p.update(overrides)
    return p


def paper_waviness(amplitude=1e-7):
    """docs/model.md section 1: radial waviness on both races, orders 1..N_b."""
    return dict(
        inner_radial=[(n, amplitude, 0.0) for n in range(1, N_B + 1)],
        outer_radial=[(n, amplitude, 0.0) for n in range(1, N_B + 1)],
        inner_axial=[],
        outer_axial=[],
        ball=[],
    )


@pytest.fixture(scope="module")
def axial_rest():
    return reference_load_distribution(default_params())


@pytest.fixture(scope="module")
def axial_5000():
    return reference_load_distribution(default_params(speed_rpm=5000.0))


# (a) pure axial preload at rest -------------------------------------------
def test_axial_preload_at_rest(axial_rest):
    r = axial_rest
    assert r["success"] and r["residual_max"] < 1e-13
    Q, beta = r["Q_outer"], r["beta_outer"]
    # all balls identical, both contacts equal (no centrifugal / gyroscopic load)
    for key in ("Q_inner", "Q_outer", "beta_inner", "beta_outer", "delta_inner", "delta_outer"):
        assert np.ptp(r[key]) <= 1e-12 * np.max(np.abs(r[key]))
    np.testing.assert_allclose(r["Q_inner"], Q, rtol=1e-12)
    np.testing.assert_allclose(r["beta_inner"], beta, rtol=1e-12)
    # F_w = N_b Q sin(beta)
    assert abs(N_B * Q[0] * math.sin(beta[0]) - 50.0) <= 1e-10 * 50.0
    # restoring force: axial -F_w, nothing else
    f = r["force"]
    assert abs(f[2] + 50.0) <= 1e-12 * 50.0
    assert np.all(np.abs(f[:2]) <= 1e-10 * 50.0)
    assert np.all(np.abs(f[3:]) <= 1e-10 * 50.0 * r["R_o"])
    assert np.all(np.abs(r["displacement"][[0, 1]]) < 1e-15)
    assert np.all(np.abs(r["displacement"][[3, 4]]) < 1e-12)
    assert np.all(r["film_inner"] == 0.0) and np.all(r["film_outer"] == 0.0)


def test_axial_preload_matches_closed_form(axial_rest):
    """Ball on the line of groove centres: delta_i + delta_o = |D| - L,
    D = (L c0, L s0 + w), L = (r_gi - r_b) + (r_go - r_b)."""
    r = axial_rest
    L = 0.1e-3 + 0.1e-3
    b0 = math.radians(15.0)
    w = r["displacement"][2]
    Dx, Dy = L * math.cos(b0), L * math.sin(b0) + w
    total = math.hypot(Dx, Dy) - L
    np.testing.assert_allclose(r["delta_inner"] + r["delta_outer"], total, rtol=1e-9)
    np.testing.assert_allclose(r["beta_outer"], math.atan2(Dy, Dx), rtol=1e-12)
    # K_i delta_i^1.5 = K_o delta_o^1.5
    np.testing.assert_allclose(
        r["K_inner"] * r["delta_inner"] ** 1.5, r["K_outer"] * r["delta_outer"] ** 1.5, rtol=1e-12
    )


# (b) 5000 rpm kinematics, centrifugal load, film --------------------------
def test_speed_5000(axial_5000):
    r = axial_5000
    assert r["success"] and r["residual_max"] < 1e-13
    assert r["omega_cage"] / (2 * math.pi) == pytest.approx(49.46, rel=1e-3)
    assert r["omega_spin"] / (2 * math.pi) == pytest.approx(207.8, rel=1e-3)
    assert r["F_c"] > 0.0 and r["M_g"] > 0.0
    assert np.all(r["Q_outer"] > r["Q_inner"])
    for h in (r["film_inner"], r["film_outer"]):
        assert np.all(h > 1e-8) and np.all(h < 1e-6)
    # still axially symmetric, and in outer-race equilibrium
    assert np.ptp(r["Q_inner"]) <= 1e-11 * r["Q_inner"].max()
    assert abs(r["force"][2] + 50.0) < 1e-11 * 50.0


def test_film_reduces_predeflection_only_in_consistent_form(axial_rest, axial_5000):
    """docs/model.md section 4: the film compresses the contacts in the consistent
    formulation; in the paper's literal reading it cancels to first order."""
    paper = reference_load_distribution(default_params(speed_rpm=5000.0, formulation="paper"))
    no_film = reference_load_distribution(default_params(speed_rpm=5000.0, viscosity=0.0))
    assert paper["success"] and no_film["success"]
    assert np.all(no_film["film_inner"] == 0.0)
    w_cons, w_paper, w_dry = (axial_5000["displacement"][2], paper["displacement"][2], no_film["displacement"][2])
    h = axial_5000["film_inner"][0] + axial_5000["film_outer"][0]
    # consistent: about h/sin(beta) less axial travel than without film
    assert w_dry - w_cons > 0.5 * h / math.sin(math.radians(15.0))
    assert abs(w_paper - w_dry) < 0.1 * (w_dry - w_cons)


# (c) radial load: some balls unloaded -------------------------------------
def test_radial_load_unloads_balls():
    r = reference_load_distribution(default_params(load=[200.0, 0.0, 50.0, 0.0, 0.0]))
    assert r["success"] and r["residual_max"] < 1e-13
    open_ = r["Q_inner"] == 0.0
    assert 0 < np.count_nonzero(open_) < N_B
    assert np.all(r["Q_outer"][open_] == 0.0)
    assert np.all(r["Q_inner"][~open_] > 0.0)
    # the load is along u: the distribution is symmetric, Q(phi) = Q(-phi)
    # (with the tilt free, the race also tilts about v: the unloaded balls sit
    # near phi = +-90 deg, not opposite the load)
    mirror = (-np.arange(N_B)) % N_B
    np.testing.assert_allclose(r["Q_inner"][mirror], r["Q_inner"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r["force"], [-200.0, 0.0, -50.0, 0.0, 0.0], atol=1e-11 * 200.0)


def test_radial_load_at_speed_keeps_all_contacts():
    """At Omega > 0 the film keeps every contact of this case loaded."""
    r = reference_load_distribution(default_params(load=[200.0, 0.0, 50.0, 0.0, 0.0], speed_rpm=5000.0))
    assert r["success"] and r["residual_max"] < 1e-13
    assert np.all(r["Q_inner"] > 0.0) and np.all(r["Q_outer"] > 0.0)
    assert np.all(r["delta_inner"] > 0.0)


# (d) Hamrock-Brewe vs exact Hertz ------------------------------------------
def test_hamrock_brewe_close_to_exact(axial_rest):
    hb = reference_load_distribution(default_params(hertz="hamrock-brewe"))
    for key in ("K_inner", "K_outer"):
        assert hb[key] == pytest.approx(axial_rest[key], rel=0.03)
    assert 1e10 < axial_rest["K_inner"] < 1e11


# extra consistency checks ------------------------------------------------
def test_formulations_agree_without_film_and_waviness(axial_rest):
    paper = reference_load_distribution(default_params(formulation="paper"))
    np.testing.assert_allclose(paper["displacement"], axial_rest["displacement"], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(paper["Q_inner"], axial_rest["Q_inner"], rtol=1e-12)


@pytest.mark.parametrize("phase", ["paper", "geometric"])
@pytest.mark.parametrize("formulation", ["consistent", "paper"])
def test_waviness_converges_and_warm_start_reproduces(phase, formulation):
    wav = paper_waviness()
    wav["ball"] = [(2, 5e-8, 0.3)]
    wav["inner_axial"] = [(N_B, 5e-8, 0.0)]
    p = default_params(
        speed_rpm=5000.0,
        time=0.0123,
        waviness=wav,
        waviness_phase=phase,
        formulation=formulation,
        ball_phase_offsets=list(np.linspace(0.0, 1.0, N_B)),
    )
    r = reference_load_distribution(p)
    assert r["success"] and r["residual_max"] < 1e-13
    assert np.any(r["p_i"] != 0.0) and np.any(r["w_o"] != 0.0)
    # warm start from a nearby solution converges to the same state
    p2 = dict(p, time=0.0124)
    cold = reference_load_distribution(p2)
    warm = reference_load_distribution(p2, x0=dict(displacement=r["displacement"], v=r["v"]))
    assert warm["success"] and cold["success"]
    np.testing.assert_allclose(warm["displacement"], cold["displacement"], rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(warm["Q_inner"], cold["Q_inner"], rtol=1e-9)


def test_stiffness_symmetric_at_rest(axial_rest):
    """At rest the contact forces derive from a potential, so the bearing
    stiffness -df/du (central differences of the load that holds the race at
    a displacement) is symmetric. Checked through the load-displacement map:
    perturb each load component and compare the compliance matrix."""
    base_load = np.array([0.0, 0.0, 50.0, 0.0, 0.0])
    R_o = axial_rest["R_o"]
    steps = np.array([1.0, 1.0, 1.0, R_o, R_o]) * 0.5  # N, N m
    x0 = dict(displacement=axial_rest["displacement"], v=axial_rest["v"])
    C = np.empty((5, 5))
    for k in range(5):
        du = []
        for sign in (1.0, -1.0):
            load = base_load.copy()
            load[k] += sign * steps[k]
            r = reference_load_distribution(default_params(load=list(load)), x0=x0)
            assert r["success"]
            du.append(r["displacement"])
        C[:, k] = (du[0] - du[1]) / (2.0 * steps[k])
    assert np.max(np.abs(C - C.T)) < 1e-3 * np.max(np.abs(C))

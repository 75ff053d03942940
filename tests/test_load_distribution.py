"""The batched load distribution (Taichi kernel) against the laws it must obey (docs/model.md sections 4 and 6)."""

import math

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels import bearing_force, solve_load_distribution

P = mk.Parameters.paper()
R_O = P.bearing.outer_groove_centre_radius


def with_angle(angle_deg: float) -> mk.Parameters:
    return P.replace(bearing=mk.BearingGeometry(contact_angle_deg=angle_deg))


@pytest.mark.parametrize("speed", [0.0, 5000.0])
@pytest.mark.parametrize("formulation", ["consistent", "paper"])
def test_pure_axial_preload_loads_all_balls_alike(speed, formulation):
    f_a = 50.0
    ds = solve_load_distribution(load=[0, 0, f_a, 0, 0], speed_rpm=speed, formulation=formulation).isel(config=0)
    assert int(ds.status) == 0
    for name in ("Q_inner", "Q_outer", "beta_inner", "beta_outer", "delta_inner", "delta_outer", "film_inner"):
        values = ds[name].values
        # identical to the solver's precision (ball residuals below 1e-12 F_s)
        assert np.ptp(values) <= 1e-10 * np.abs(values).max(), name
    f = ds.restoring_force.values
    assert np.abs(f[[0, 1]]).max() <= 1e-9 * f_a and np.abs(f[[3, 4]]).max() <= 1e-9 * f_a * R_O
    assert -f[2] == pytest.approx(f_a, rel=1e-10)
    assert float(ds.residual_ball) < 1e-9 and float(ds.residual_race) < 1e-9
    if speed == 0.0:
        # F_a = N_b Q sin(beta); both contacts alike without inertia loads or film
        q, beta = ds.Q_outer.values[0], ds.beta_outer.values[0]
        assert f_a == pytest.approx(P.bearing.n_balls * q * math.sin(beta), rel=1e-10)
        assert ds.Q_inner.values[0] == pytest.approx(q, rel=1e-10)
        assert float(ds.film_inner[0]) == 0.0
    else:
        # centrifugal load: the outer contact carries more, at a smaller angle
        assert np.all(ds.Q_outer > ds.Q_inner) and np.all(ds.beta_outer < ds.beta_inner)
        assert np.all(ds.film_inner > 0) and np.all(ds.film_outer > 0)


@pytest.mark.parametrize("wavy", [False, True])
@pytest.mark.parametrize("angle", [0.0, 5.0, 15.0, 25.0, 40.0])
def test_converges_from_deep_groove_to_40_degrees_under_combined_loads(angle, wavy):
    loads = np.array(
        [
            [0, 0, 50, 0, 0],
            [0, 0, 1, 0, 0],
            [100, 0, 50, 0, 0],
            [0, 300, 50, 0, 0],
            [30, -20, 50, 0.5, -0.3],
            [0, 0, 200, 2, 0],
        ],
        float,
    )
    n = len(loads)
    # smooth races and balls, or the paper's waviness frozen at two instants of a cage turn
    times = np.repeat([0.0, 0.0123], n) if wavy else None
    ds = solve_load_distribution(
        with_angle(angle), load=np.tile(loads, (2, 1)), speed_rpm=np.repeat([0.0, 5000.0], n), waviness_time=times
    )
    assert (ds.status == 0).all(), ds.status_message.values
    balance = ds.external_load.values + ds.restoring_force.values
    scale = np.array([1, 1, 1, 1 / R_O, 1 / R_O])
    assert np.abs(balance * scale).max() <= 1e-9 * np.abs(loads * scale).max()
    assert float(ds.residual_ball.max()) < 1e-9


def test_deep_groove_pure_axial_load_starts_from_zero_axial_stiffness():
    # At w = 0 a beta0 = 0 bearing has no axial stiffness at all; the solver must still find the load.
    ds = solve_load_distribution(with_angle(0.0), load=[0, 0, 30, 0, 0], speed_rpm=0.0).isel(config=0)
    assert int(ds.status) == 0
    q, beta = ds.Q_outer.values[0], ds.beta_outer.values[0]
    assert beta > math.radians(3)  # the load itself creates the contact angle
    assert 30 == pytest.approx(12 * q * math.sin(beta), rel=1e-10)


def test_radial_load_unloads_balls_and_reports_them():
    ds = solve_load_distribution(load=[0, 300, 50, 0, 0], speed_rpm=0.0).isel(config=0)
    assert int(ds.status) == 0
    lost = ds.contact_lost_inner.values | ds.contact_lost_outer.values
    assert 0 < lost.sum() < 12 and int(ds.balls_unloaded) == lost.sum()
    assert np.all(np.minimum(ds.Q_inner.values[lost], ds.Q_outer.values[lost]) <= 1e-6 * float(ds.load_scale))


@pytest.mark.parametrize("speed", [0.0, 5000.0])
def test_radial_load_turned_by_one_ball_turns_the_solution(speed):
    n_b = P.bearing.n_balls
    step = 2 * math.pi / n_b
    load = np.array([80.0, 30.0, 50.0, 0.4, -0.2])
    rot = np.array([[math.cos(step), -math.sin(step)], [math.sin(step), math.cos(step)]])
    turned = load.copy()
    turned[:2] = rot @ load[:2]
    turned[3:] = rot @ load[3:]
    ds = solve_load_distribution(load=np.stack([load, turned]), speed_rpm=speed)
    assert (ds.status == 0).all()
    a, b = ds.isel(config=0), ds.isel(config=1)
    # absolute floors: a ball barely touching is only defined to the residual tolerance (1e-12 F_s),
    # i.e. to ~1e-13 m of deflection
    floors = {"Q": 1e-9 * float(a.load_scale), "beta": 1e-9, "delta": 1e-12}
    for name in ("Q_inner", "Q_outer", "beta_inner", "beta_outer", "delta_inner", "delta_outer"):
        np.testing.assert_allclose(
            np.roll(a[name].values, 1), b[name].values, rtol=1e-9, atol=floors[name.split("_")[0]], err_msg=name
        )
    u = a.displacement.values
    np.testing.assert_allclose(b.displacement.values[:2], rot @ u[:2], rtol=1e-9, atol=1e-9 * np.abs(u[:2]).max())
    np.testing.assert_allclose(b.displacement.values[3:], rot @ u[3:], rtol=1e-9, atol=1e-9 * np.abs(u[3:]).max())
    assert b.displacement.values[2] == pytest.approx(u[2], rel=1e-9)


def _finite_difference_stiffness(u, **kwargs):
    steps = np.array([1e-9, 1e-9, 1e-9, 1e-9 / R_O, 1e-9 / R_O])
    shifted = np.array([u + s * steps[k] * np.eye(5)[k] for k in range(5) for s in (1.0, -1.0)])
    f = bearing_force(shifted, **kwargs).restoring_force.values
    return np.array([-(f[2 * k] - f[2 * k + 1]) / (2 * steps[k]) for k in range(5)]).T


@pytest.mark.parametrize("formulation", ["consistent", "paper"])
@pytest.mark.parametrize("speed", [0.0, 3000.0])
def test_stiffness_matrix_is_the_derivative_of_the_force(formulation, speed):
    kwargs = dict(params=P, speed_rpm=speed, waviness_time=0.0123, formulation=formulation)
    ds = solve_load_distribution(load=[20, 30, 50, 0.3, -0.2], **kwargs).isel(config=0)
    assert int(ds.status) == 0
    k = ds.stiffness.values
    k_fd = _finite_difference_stiffness(ds.displacement.values, **kwargs)
    scale = np.sqrt(np.outer(np.abs(np.diag(k)), np.abs(np.diag(k))))
    assert np.abs(k_fd - k).max() / scale.max() < 1e-6
    assert np.all(np.abs(k_fd - k) <= 1e-5 * scale)
    # the paper's variant: the diagonal by central differences inside the kernel
    np.testing.assert_allclose(ds.stiffness_fd_diagonal.values, np.diag(k), rtol=1e-5)
    linear = ds.linear_stiffness.values
    if formulation == "paper":
        np.testing.assert_array_equal(linear, np.diag(ds.stiffness_fd_diagonal.values))
    else:
        np.testing.assert_array_equal(linear, k)


def test_stiffness_is_symmetric_at_rest_and_not_at_speed():
    ds = solve_load_distribution(P, load=[20, 30, 50, 0.3, -0.2], speed_rpm=[0.0, 5000.0], waviness_time=0.01)
    for c, symmetric in ((0, True), (1, False)):
        k = ds.stiffness.values[c]
        scale = np.sqrt(np.outer(np.abs(np.diag(k)), np.abs(np.diag(k))))
        asym = np.abs(k - k.T).max() / scale.max()
        assert (asym < 1e-10) if symmetric else (asym > 1e-8)  # ball friction moments are not conservative


def test_stiffness_of_the_preloaded_bearing_is_physical():
    k = solve_load_distribution(speed_rpm=0.0).stiffness.values[0]
    assert k[0, 0] == pytest.approx(k[1, 1], rel=1e-10) and k[3, 3] == pytest.approx(k[4, 4], rel=1e-10)
    assert np.all(np.linalg.eigvalsh(0.5 * (k + k.T) / np.sqrt(np.outer(np.diag(k), np.diag(k)))) > 0)
    # radial-tilt coupling of a single angular contact bearing: k_u,theta_v = R_o-weighted (Eq. 23)
    assert k[0, 4] == pytest.approx(-k[1, 3], rel=1e-10) and abs(k[0, 4]) > 0


@pytest.mark.slow
def test_batch_independence_alone_or_among_1000():
    rng = np.random.default_rng(7)
    n = 1000
    loads = np.column_stack(
        [
            rng.uniform(-60, 60, n),
            rng.uniform(-60, 60, n),
            rng.uniform(20, 200, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-0.5, 0.5, n),
        ]
    )
    speeds = rng.uniform(0, 6000, n)
    times = rng.uniform(0, 0.05, n)
    params = [
        P.replace(
            model=mk.ModelOptions(
                formulation=rng.choice(["consistent", "paper"]), waviness_phase=rng.choice(["paper", "geometric"])
            )
        )
        for _ in range(n)
    ]
    many = solve_load_distribution(params, load=loads, speed_rpm=speeds, waviness_time=times)
    for c in (0, 517, 999):
        alone = solve_load_distribution(params[c], load=loads[c], speed_rpm=speeds[c], waviness_time=times[c])
        for name in ("displacement", "Q_inner", "Q_outer", "beta_outer", "film_outer", "stiffness", "status"):
            np.testing.assert_array_equal(alone[name].values[0], many[name].values[c], err_msg=name)
    assert int((many.status != 0).sum()) == 0


def test_film_changes_the_pre_deflection_only_in_the_consistent_formulation():
    no_film = P.replace(lubricant=mk.Lubricant(pressure_viscosity=0.0))  # G = 0: h_c = 0
    shift = {}
    for formulation in ("consistent", "paper"):
        ds = solve_load_distribution([P, no_film], speed_rpm=5000.0, formulation=formulation)
        assert (ds.status == 0).all()
        assert float(ds.film_inner[0, 0]) > 1e-8 and float(ds.film_inner[1, 0]) == 0.0
        shift[formulation] = float(ds.displacement[0, 2] - ds.displacement[1, 2])
    ds = solve_load_distribution(speed_rpm=5000.0).isel(config=0, ball=0)
    films = float(ds.film_inner + ds.film_outer)
    beta = 0.5 * float(ds.beta_inner + ds.beta_outer)
    # consistent: the films are interference along the contact line, so the races part axially by
    # about (h_i + h_o) / sin(beta); paper: the film cancels to first order (docs/model.md section 4)
    assert shift["consistent"] == pytest.approx(-films / math.sin(beta), rel=0.1)  # a first-order estimate
    # paper: the film enters only through eps = 1 - cos(beta - beta0) (kernels/_contact.py), so what
    # is left of it is eps times the consistent shift, a few parts in 1e4 here
    eps = 1 - math.cos(max(float(ds.beta_inner), float(ds.beta_outer)) - math.radians(15))
    assert abs(shift["paper"]) < 2 * eps * films / math.sin(beta)
    assert abs(shift["paper"]) < 1e-2 * abs(shift["consistent"])


def test_failure_is_flagged_not_silent():
    # A tolerance below what double precision resolves cannot be met: the iteration limit is reported.
    # (Every load has a solution in the model, an axial pull included: see the next test.)
    ds = solve_load_distribution(load=[[0, 0, 50, 0, 0], [0, 0, 60, 0, 0]], speed_rpm=0.0, tolerance=1e-30)
    assert (ds.status != 0).all()
    assert "preload" in str(ds.status_message.values[1]) or "stiffness" in str(ds.status_message.values[1])
    assert ds.attrs["failed"] == 2


def test_an_axial_pull_is_carried_on_the_other_flank_as_the_mirror_image():
    # The model's grooves are whole circular arcs (docs/model.md section 4: beta follows d_i, d_o wherever they
    # point), so a pull puts the balls on the other flank: the mirror image of the push about the centred
    # plane, w -> -w - 2 A_0 sin beta0 (issue 13: any load is solved; an angular-contact bearing's low
    # shoulder, which would let the balls ride off instead, is not modelled).
    ds = solve_load_distribution(load=[[0, 0, 50, 0, 0], [0, 0, -50, 0, 0]], speed_rpm=0.0)
    assert (ds.status == 0).all()
    push, pull = ds.isel(config=0), ds.isel(config=1)
    np.testing.assert_allclose(pull.Q_outer.values, push.Q_outer.values, rtol=1e-9)
    np.testing.assert_allclose(pull.beta_outer.values, -push.beta_outer.values, rtol=1e-9)
    assert float(pull.displacement_centred[2]) == pytest.approx(-float(push.displacement_centred[2]), rel=1e-9)
    assert float(pull.displacement[2]) == pytest.approx(-float(push.displacement[2]) - P.bearing.axial_play, rel=1e-9)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(load=[0, 0, 50, 0]), "load has shape"),
        (dict(load=[0, 0, np.nan, 0, 0]), r"load\[0, 2\] = nan is not finite"),
        (dict(speed_rpm=-10.0), r"speed_rpm\[0\] = -10 rpm is out of range"),
        (dict(speed_rpm=[0.0, 1.0], load=np.zeros((3, 5))), "batch sizes disagree"),
        (dict(formulation="literal"), "formulation"),
        (dict(tolerance=0.5), "tolerance = 0.5"),
    ],
)
def test_bad_input_is_rejected_before_work(kwargs, message):
    with pytest.raises(ValueError, match=message):
        solve_load_distribution(**kwargs)

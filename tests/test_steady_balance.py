"""The harmonic balance on the torus (mwa_kernels/steady): the torus trick against the time-domain
bearing force, grid refinement, convergence and the status of what does not converge."""

import numpy as np
import pytest

from mwa_kernels import Parameters, Status
from mwa_kernels._params import Harmonic, Waviness
from mwa_kernels.kernels import _layout as L
from mwa_kernels.spectra import wheel_line_catalogue
from mwa_kernels.steady import (
    DEFAULT_BALANCE_TOLERANCE,
    TorusBearings,
    choose_grid,
    choose_harmonics,
    harmonic_balance,
    steady_lines,
    torus_angles,
)


def paper(convention="paper", formulation="consistent"):
    return (
        Parameters.paper()
        .with_values("operation", speed_rpm=5000.0)
        .with_values("model", waviness_phase=convention, formulation=formulation)
    )


@pytest.mark.parametrize("convention", ["paper", "geometric"])
def test_torus_point_is_the_bearing_at_that_time(convention):
    """The bearing force at time t from the normal table equals the torus evaluation at
    (theta_c, theta_o) = (omega_c t, (Omega - omega_c) t), to round-off."""
    from mwa_kernels._runtime import ensure_runtime
    from mwa_kernels.bearing import ball_kinematics, bearing_force, solve_load_distribution

    p = paper(convention)
    rt = ensure_runtime()
    u = solve_load_distribution([p]).displacement.values[0] + np.array([2e-7, -1e-7, 3e-8, 1e-6, -2e-6])
    kin = ball_kinematics(p.bearing, p.material, 5000.0)
    times = np.array([0.0, 0.0123, 0.377, 1.91])
    torus = TorusBearings([p], np.array([5000.0]), 2, rt.dtype, rt.precision)
    for t in times:
        torus.table[:, L.CAGE_SPEED] = kin.cage_speed_rad_s * t
        torus.table[:, L.SPEED] = kin.speed_rad_s * t  # theta_c + theta_o = Omega t
        (f_l, f_u), (k_l, _), status, _ = torus.evaluate(np.broadcast_to(u, (1, 4, 5)), np.broadcast_to(u, (1, 4, 5)))
        ref = bearing_force(u, p, waviness_time=t)
        np.testing.assert_allclose(f_l[0, 0], ref.restoring_force.values[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(f_u[0, 0], ref.restoring_force.values[0], rtol=0, atol=1e-9)
        assert status[0] == 0


def test_torus_grid_layout():
    tc, to = torus_angles(4)
    assert tc.shape == (16,) and tc[4] == pytest.approx(np.pi / 2) and to[1] == pytest.approx(np.pi / 2)


def _lines(state, params):
    lines = wheel_line_catalogue(params)
    out = steady_lines(state, lines)
    return out.peak_amplitude.values


@pytest.mark.slow
@pytest.mark.parametrize("convention", ["paper", "geometric"])
def test_grid_refinement_changes_lines_below_1e4(convention):
    p = paper(convention)
    # a tight tolerance, so that what changes is the grid's aliasing, not the Newton iteration's stop
    base = harmonic_balance(p, tolerance=1e-9)
    fine = harmonic_balance(p, harmonics=base.harmonics, grid=2 * base.grid, tolerance=1e-9)
    assert base.status[0] == 0 and fine.status[0] == 0 and base.iterations[0] <= 8
    a, b = _lines(base, [p]), _lines(fine, [p])
    # every line within 1e-4 of its own amplitude where it is > 1 % of the channel's largest line, and
    # within 1e-4 of the channel's largest line everywhere
    top = np.nanmax(b, axis=1, keepdims=True)
    strong = np.isfinite(a) & (a > 1e-2 * top)
    assert strong.sum() > 20
    assert np.max(np.abs(a[strong] / b[strong] - 1)) < 1e-4
    assert np.nanmax(np.abs(a - b) / top) < 1e-4


def test_default_harmonics_and_grid_follow_the_catalogue_and_the_sources():
    p = paper("paper")
    assert choose_harmonics([p]) == 37  # 3 N_b + 1: above the sources' 12 (+ margin 8)
    lattice = np.array([[33, 1, 0]])
    assert choose_harmonics([p], lattice) == 33 + 8
    assert choose_harmonics([p.replace(waviness=Waviness())]) == 1 + 8  # the imbalance alone
    # high orders: their second-order lines (the sum of two orders in the geometric convention) two ball
    # passes out (SOURCE_BALL_PASSES)
    high = Waviness(inner_radial=[Harmonic(25, 1e-7)], outer_radial=[Harmonic(30, 1e-7), Harmonic(29, 1e-7)])
    assert choose_harmonics([p.replace(waviness=high)]) == 31 + 24  # paper convention: they reach 31
    geometric = p.replace(waviness=high).with_values("model", waviness_phase="geometric")
    assert choose_harmonics([geometric]) == 60 + 24  # outer 30 with itself at q = -60
    assert choose_grid(13) == 54 and choose_grid(10) == 42


def test_smooth_wheel_gives_the_linear_imbalance_response_and_nothing_else():
    from mwa_kernels.bearing import solve_load_distribution
    from mwa_kernels.dynamics import static_equilibrium, steady_start
    from mwa_kernels.system import SystemModel

    p = paper().replace(waviness=Waviness())
    s = harmonic_balance(p)
    assert s.status[0] == 0
    system = SystemModel.from_parameters(p)
    u_o = solve_load_distribution([p]).displacement.values
    q_s, k_l, k_u, ok, _ = static_equilibrium([system], u_o, np.array([5000.0]))
    q0, _ = steady_start([system], q_s, k_l, k_u, np.array([5000.0]))
    # at first order the Omega harmonic is the linear response; the bearing nonlinearity adds < 1e-3
    x = 2 * s.dofs[0, s.index(1, 1)].real + s.dofs[0, s.index(0, 0)].real
    np.testing.assert_allclose(x[:5], q0[0, :5], rtol=2e-3, atol=1e-12)
    vib = np.abs(s.bearing[0]).max(axis=1)
    others = np.ones(s.cage_harmonic.size, bool)
    others[[s.index(0, 0), s.index(1, 1), s.index(-1, -1)]] = False
    assert vib[others].max() < 1e-2 * vib[s.index(1, 1)]


def test_ball_waviness_is_solved_on_the_spin_torus():
    """Ball waviness adds the spin angle (tests/test_steady_ball.py); the batch's other configuration keeps
    the 2-torus."""
    p = paper().replace(waviness=Waviness(ball=(Harmonic(2, 1e-8, 0.0),)))
    s = harmonic_balance([p, paper()], harmonics=3, spin_harmonics=4)
    assert (s.status == 0).all() and s.spin_harmonics == 4
    assert list(s.config_spin_harmonics) == [4, 0]
    assert np.abs(s.bearing[0, s.index(0, 0, 2)]).max() > 0 and (s.bearing[1, s.spin_harmonic != 0] == 0).all()


def test_not_converged_is_flagged():
    s = harmonic_balance(paper(), max_iterations=1)
    assert s.status[0] == Status.HB_NOT_CONVERGED
    assert "max_iterations" in Status.HB_NOT_CONVERGED.message


@pytest.mark.slow
def test_mean_and_krylov_jacobians_agree():
    p = paper("geometric")
    a, b = harmonic_balance(p, jacobian="mean"), harmonic_balance(p, jacobian="krylov")
    assert a.status[0] == 0 and b.status[0] == 0 and b.iterations[0] <= a.iterations[0]
    la, lb = _lines(a, [p]), _lines(b, [p])
    strong = np.isfinite(la) & (la > 1e-3 * np.nanmax(la))
    assert np.max(np.abs(la[strong] / lb[strong] - 1)) < 1e-3


@pytest.mark.parametrize("name,value", [("harmonics", 0), ("grid", 5), ("tolerance", -1.0), ("max_iterations", 0)])
def test_bad_settings_are_named(name, value):
    with pytest.raises(ValueError, match=name):
        harmonic_balance(paper(), **{name: value})


def test_a_warm_start_from_a_neighbour_reaches_the_same_balance_in_fewer_iterations():
    """``start``: from its own solution a balance stops after one Newton step where it was; from a neighbour's
    (one waviness amplitude 1e-3 up) it reaches the cold solve's balance in fewer iterations, to the
    tolerance both stopped at (the last change <= 1e-6 of the largest harmonic: the lines to 1e-6 of the
    strongest), a few hundred times finer than the change the perturbation makes (a derivative by warm starts)."""
    p = paper("geometric")
    up = p.replace(
        waviness=p.waviness.with_surfaces(
            inner_radial=tuple(Harmonic(h.order, h.amplitude * (1 + 1e-3), h.phase) for h in p.waviness.inner_radial)
        )
    )
    settings = {"harmonics": 24}  # a small layout: the test is of the start, not of the truncation
    cold, cold_up = harmonic_balance(p, **settings), harmonic_balance(up, **settings)
    again = harmonic_balance(p, start=cold, **settings)
    warm_up = harmonic_balance(up, start=cold, **settings)
    assert (cold.status == 0).all() and (again.status == 0).all() and (warm_up.status == 0).all()
    assert again.iterations[0] == 1 and warm_up.iterations[0] < cold_up.iterations[0]
    base, lines_up, lines_warm = _lines(cold, [p]), _lines(cold_up, [up]), _lines(warm_up, [up])
    strong = np.isfinite(base) & (base > 1e-3 * np.nanmax(base))
    difference = np.max(np.abs(lines_warm[strong] - lines_up[strong]))
    assert difference < DEFAULT_BALANCE_TOLERANCE * np.nanmax(base)
    assert difference < 3e-3 * np.max(np.abs(lines_up[strong] - base[strong]))


def test_a_start_of_another_batch_or_layout_is_refused_before_any_work():
    p = paper()
    state = harmonic_balance(p, harmonics=20)
    with pytest.raises(ValueError, match="start has 1 configurations: must have the batch's 2"):
        harmonic_balance([p, p], harmonics=20, start=state)
    with pytest.raises(ValueError, match="start's layout"):
        harmonic_balance(p, harmonics=21, start=state)
    with pytest.raises(ValueError, match="start = dict"):
        harmonic_balance(p, start={})

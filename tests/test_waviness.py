"""Waviness in the load distribution: the selection rules of the two phase conventions (docs/model.md section 3)."""

import numpy as np
import pytest

import mwa_kernels as mk

P = mk.Parameters.paper()
AMPLITUDE = 1e-8  # 10 nm: small against the 5 um pre-deflection, so the response is nearly linear


def wavy(surface: str, order: int, phase_convention: str) -> mk.Parameters:
    waviness = mk.Waviness(**{surface: [mk.Harmonic(order=order, amplitude=AMPLITUDE, phase=0.3)]})
    return P.replace(waviness=waviness, model=mk.ModelOptions(waviness_phase=phase_convention))


def radial_and_axial_shift(params, time=0.0123):
    smooth = mk.solve_load_distribution(params[0], speed_rpm=3000.0).displacement.values[0]
    ds = mk.solve_load_distribution(params, speed_rpm=3000.0, waviness_time=time)
    assert (ds.status == 0).all()
    shift = ds.displacement.values - smooth
    return np.hypot(shift[:, 0], shift[:, 1]), np.abs(shift[:, 2]), np.hypot(shift[:, 3], shift[:, 4])


@pytest.mark.parametrize("surface", ["inner_radial", "outer_radial"])
def test_geometric_convention_moves_the_race_radially_only_for_orders_kN_plus_minus_1(surface):
    n_b = P.bearing.n_balls
    orders = [2, 3, 6, n_b - 1, n_b, n_b + 1, 2 * n_b - 1]
    radial, axial, _ = radial_and_axial_shift([wavy(surface, n, "geometric") for n in orders])
    for n, r, a in zip(orders, radial, axial):
        if n % n_b in (1, n_b - 1):  # the waviness acts like an eccentricity: the race follows it
            assert r == pytest.approx(AMPLITUDE, rel=1e-2), (n, r)
        else:
            assert r < 1e-6 * AMPLITUDE, (n, r)
        if n % n_b == 0:  # every ball sees the same waviness: the race moves axially, ~A / tan(beta)
            assert a > 2 * AMPLITUDE, (n, a)
        else:  # only the second-order (A / delta) response remains
            assert a < 1e-2 * AMPLITUDE, (n, a)


def test_paper_convention_moves_the_race_radially_for_every_order():
    orders = [2, 3, 6, 7]
    radial, _, _ = radial_and_axial_shift([wavy("inner_radial", n, "paper") for n in orders])
    assert np.all(radial > 0.05 * AMPLITUDE)


def test_axial_waviness_of_order_kN_plus_minus_1_tilts_the_race():
    n_b = P.bearing.n_balls
    _, _, tilt = radial_and_axial_shift([wavy("inner_axial", n, "geometric") for n in (n_b - 1, 5)])
    r_o = P.bearing.outer_groove_centre_radius
    assert tilt[0] * r_o > 0.05 * AMPLITUDE and tilt[1] * r_o < 1e-6 * AMPLITUDE


def test_ball_waviness_thickens_the_balls_by_its_two_contacts():
    # a ball harmonic at a time where it is positive at both contacts thickens every ball alike
    waviness = mk.Waviness(ball=[mk.Harmonic(order=2, amplitude=AMPLITUDE, phase=0.0)])
    shift = {}
    for convention in ("geometric", "paper"):
        params = P.replace(waviness=waviness, model=mk.ModelOptions(waviness_phase=convention))
        smooth = mk.solve_load_distribution(params, speed_rpm=0.0)
        ds = mk.solve_load_distribution(params, speed_rpm=0.0, waviness_time=0.0)
        shift[convention] = float(ds.displacement[0, 2] - smooth.displacement[0, 2])
        # same preload, contact angle barely changed: nearly the same ball load (F_a = N_b Q sin beta)
        assert float(ds.Q_inner[0, 0]) == pytest.approx(float(smooth.Q_inner[0, 0]), rel=1e-2)
    # geometric: w_i = C, w_o = C cos(2 pi) = C, each ball 2C larger along its contact line, so the
    # races part axially by about 2C / sin(beta); paper: w_o = C cos(pi) = -C, no net change
    assert shift["geometric"] < -5 * AMPLITUDE
    assert abs(shift["paper"]) < 1e-3 * AMPLITUDE

"""Ball-size variation and waviness spectra for Monte Carlo designs (issue 13, part 3; docs/model.md,
Ball-size variation and Waviness spectra)."""

import numpy as np
import pytest
from reference_bearing import reference_load_distribution
from test_kernel_vs_reference import compare, random_case, reference_input

import mwa_kernels as mk
from mwa_kernels import bearing_force, solve_load_distribution
from mwa_kernels.bearing._variation import BALL_GRADES
from mwa_kernels.spectra._sources import reachable_lines
from mwa_kernels.study._design import build_design
from mwa_kernels.study._spec import parse_study

P = mk.Parameters.paper().replace(waviness=mk.Waviness())
N_B = P.bearing.n_balls
PATTERN = np.random.default_rng(11).uniform(-1.0, 1.0, N_B)  # a ball set's shape of size variation


def with_deviations(params: mk.Parameters, deviations) -> mk.Parameters:
    return params.with_overrides({"bearing": {"ball_diameter_deviations": tuple(float(x) for x in deviations)}})


def test_deviations_are_validated_and_round_trip():
    with pytest.raises(ValueError, match="ball_diameter_deviations has 3 entries: must be empty or one per ball"):
        mk.BearingGeometry(ball_diameter_deviations=(1e-7,) * 3)
    with pytest.raises(ValueError, match=r"ball_diameter_deviations\[1\] = -0.0001 m is out of range"):
        mk.BearingGeometry(ball_diameter_deviations=(0.0, -1e-4) + (0.0,) * 10)
    with pytest.raises(ValueError, match="ball_diameter_deviations has 12 entries"):
        with_deviations(P, PATTERN * 1e-7).with_overrides({"bearing": {"n_balls": 10}})
    p = with_deviations(P, PATTERN * 1e-7)
    assert mk.parameters_from_toml(mk.parameters_to_toml(p)) == p
    assert p.bearing.ball_radius_deviations[3] == pytest.approx(PATTERN[3] * 0.5e-7)


@pytest.mark.slow
def test_a_larger_ball_is_an_interference_at_both_contacts():
    # at rest, pure preload: one ball 0.2 um larger carries more, by its interference of 0.1 um per contact
    dev = np.zeros(N_B)
    dev[0] = 0.2e-6
    ds = solve_load_distribution([P, with_deviations(P, dev)], speed_rpm=0.0).isel(ball=0)
    assert (ds.status == 0).all()
    total = ds.delta_inner.values + ds.delta_outer.values
    big, same = ds.isel(config=1), ds.isel(config=0)
    assert float(big.Q_outer) > 1.05 * float(same.Q_outer)
    # the races' approach along the ball's line of centres is the same geometry, the ball 0.2 um larger
    approach = float(big.delta_inner + big.delta_outer) - 0.2e-6
    assert total[1] - 0.2e-6 == pytest.approx(approach)


def _force_over_a_cage_turn(params, u, speed=3000.0, samples=48):
    cage = mk.ball_kinematics(params.bearing, params.material, speed).cage_speed_rad_s
    times = np.arange(samples) * (2 * np.pi / cage) / samples
    ds = bearing_force(np.tile(u, (samples, 1)), params, speed_rpm=speed, waviness_time=times)
    assert (ds.status == 0).all()
    return ds.restoring_force.values  # (time, component)


@pytest.mark.slow
def test_ball_size_variation_makes_lines_at_multiples_of_the_cage_frequency():
    # the classic result: a ball set of unequal balls turns with the cage, so a bearing under a load
    # fixed in space feels a pattern that repeats once per cage turn: lines at k f_c, where a set of
    # equal balls makes only the ball-pass lines k N_b f_c
    load = [150.0, 0.0, 82.8, 0.0, 0.0]
    u = solve_load_distribution(P, load=load, speed_rpm=3000.0).displacement.values[0]
    amplitude = {}
    for scale in (0.0, 10e-9, 20e-9):
        f = _force_over_a_cage_turn(with_deviations(P, scale * PATTERN), u)
        amplitude[scale] = 2 * np.abs(np.fft.rfft(f, axis=0)) / f.shape[0]  # (k, component): line at k f_c
    equal, small, double = amplitude[0.0], amplitude[10e-9], amplitude[20e-9]
    cage_orders = [k for k in range(1, 24) if k % N_B]
    floor = 1e-9 * np.abs(equal).max(axis=0)  # per component (N, N m)
    assert np.all(equal[cage_orders] < floor)  # equal balls: ball-pass lines only
    assert equal[N_B, 0] > 1e3 * floor[0]
    for component in (0, 2, 4):  # f_u, f_w, m_v
        lines = small[cage_orders, component]
        assert np.all(lines[:4] > 1e3 * floor[component]), component  # k = 1..4 all present
        # linear in the deviation at these amplitudes (10 nm against ~5 um of contact deflection)
        ratio = double[cage_orders, component][:6] / lines[:6]
        np.testing.assert_allclose(ratio, 2.0, rtol=0.02)


def test_under_a_pure_preload_the_unequal_set_turns_a_radial_force_with_the_cage():
    # axisymmetric load: every ball's state is fixed in the cage, so the radial force is one vector turning
    # at omega_c (a single line at +f_c in f_u + i f_v) and the axial force is constant
    u = solve_load_distribution(P, speed_rpm=3000.0).displacement.values[0]
    f = _force_over_a_cage_turn(with_deviations(P, 50e-9 * PATTERN), u)
    spectrum = np.abs(np.fft.fft(f[:, 0] + 1j * f[:, 1])) / f.shape[0]
    assert spectrum[1] > 1e-3 and np.all(np.delete(spectrum, 1) < 1e-9 * spectrum[1] + 1e-12)
    assert np.ptp(f[:, 2]) < 1e-9 * abs(f[0, 2])
    # and the line catalogue knows it: a size variation alone makes f_c (lattice point (1, 0, 0))
    quiet = P.replace(wheel=P.wheel.__class__(static_imbalance=0.0, dynamic_imbalance=0.0))
    assert (1, 0, 0) not in reachable_lines(quiet)
    assert (1, 0, 0) in reachable_lines(with_deviations(quiet, 50e-9 * PATTERN))


@pytest.mark.slow
def test_size_variation_and_own_ball_waviness_match_the_reference():
    rng = np.random.default_rng(1313)
    cases = []
    for _ in range(24):
        params, load, speed, time = random_case(rng)
        n = params.bearing.n_balls
        own = [
            [
                mk.Harmonic(int(k), float(rng.uniform(0, 3e-8)), float(rng.uniform(0, 2 * np.pi)))
                for k in rng.choice(np.arange(1, 8), size=int(rng.integers(0, 3)), replace=False)
            ]
            for _ in range(n)
        ]
        params = with_deviations(params, rng.uniform(-0.3e-6, 0.3e-6, n))
        params = params.replace(waviness=params.waviness.with_surfaces(balls=own))
        cases.append((params, load, speed, time))
    ps, loads, speeds, times = zip(*cases)
    ds = solve_load_distribution(
        list(ps), load=np.array(loads), speed_rpm=np.array(speeds), waviness_time=np.array(times)
    )
    assert (ds.status == 0).all(), ds.status_message.values
    for c, (params, load, speed, time) in enumerate(cases):
        kernel = ds.isel(config=c)
        inputs = reference_input(params, load, speed, time)
        ref = reference_load_distribution(inputs)
        if not ref["success"]:
            n = params.bearing.n_balls
            v = np.column_stack([kernel.ball_v_y.values[:n], kernel.ball_v_z.values[:n]])
            ref = reference_load_distribution(inputs, x0={"displacement": kernel.displacement.values, "v": v})
        compare(kernel, ref, float(kernel.load_scale), f"case {c}")


# --------------------------------------------------------------------------- Monte Carlo designs

STUDY = """
[study]
name = "mc"
seed = 5
[design]
kind = "random"
n = {n}
{extra}
"""


def test_ball_grades_are_iso_3290_1():
    assert BALL_GRADES["G3"] == 0.13e-6 and BALL_GRADES["G5"] == 0.25e-6 and BALL_GRADES["G10"] == 0.5e-6


@pytest.mark.parametrize(
    "table, spread",
    [
        ('{grade = "G5"}', 0.25e-6),
        ('{grade = "G10", spread = 1e-7}', 1e-7),
        ('{spread = 3e-7, distribution = "normal"}', 3e-7),
    ],
)
def test_ball_size_draws_stay_within_the_spread(table, spread):
    spec = parse_study(STUDY.format(n=300, extra=f"ball_size = {table}"))
    design = build_design(spec)
    drawn = design.ball_sizes
    assert drawn.shape == (300, N_B) and spec.ball_size.spread == spread
    assert np.all(np.abs(drawn) <= spread / 2) and np.ptp(drawn, axis=1).max() <= spread
    assert np.abs(drawn.mean()) < 0.05 * spread and np.ptp(drawn, axis=1).mean() > 0.4 * spread
    np.testing.assert_array_equal(np.array([p.bearing.ball_diameter_deviations for p in design.params]), drawn)
    again = build_design(spec)  # a function of the seed alone
    np.testing.assert_array_equal(again.ball_sizes, drawn)


def test_waviness_spectrum_honours_its_law_on_average():
    extra = """
[[design.waviness_spectrum]]
surface = "inner_radial"
orders = [2, 40]
reference_amplitude = 5e-8
reference_order = 4
exponent = 1.5
"""
    n = 2000
    design = build_design(parse_study(STUDY.format(n=n, extra=extra)))
    orders, amplitudes, phases = design.harmonics["inner_radial"]
    assert orders.shape == (n, 39) and np.all(orders == np.arange(2, 41))
    law = 5e-8 * (np.arange(2, 41) / 4.0) ** -1.5
    mean = amplitudes.mean(axis=0)
    # the default factor: lognormal, sigma 0.5, mean 1 (its standard deviation 0.53: 0.012 over 2000 draws)
    np.testing.assert_allclose(mean / law, 1.0, atol=0.05)
    slope = np.polyfit(np.log(np.arange(2, 41)), np.log(mean), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.03)
    assert abs(np.exp(1j * phases).mean()) < 0.01  # uniform phases
    p = design.params[7]
    assert [h.order for h in p.waviness.inner_radial] == list(range(2, 41))
    assert p.waviness.inner_radial[5].amplitude == amplitudes[7, 5]


@pytest.mark.parametrize(
    "extra, message",
    [
        ('ball_size = {grade = "G7"}', "design.ball_size.grade = 'G7' is not valid"),
        ("ball_size = {}", "design.ball_size: give grade"),
        ("ball_size = {spread = -1e-7}", "design.ball_size.spread"),
        (
            '[[design.waviness_spectrum]]\nsurface = "ball"\norders = [2, 9]\nexponent = 1.0',
            "design.waviness_spectrum[0].reference_amplitude: is required",
        ),
        (
            '[[design.waviness]]\nsurface = "ball"\ncount = 1\norders = [1, 3]\namplitude = {kind = "uniform", low = 0, high = 1e-8}\n'
            '[[design.waviness_spectrum]]\nsurface = "ball"\norders = [2, 9]\nreference_amplitude = 1e-8\nexponent = 1.0',
            "design.waviness_spectrum[0].surface = 'ball' already gets random harmonics",
        ),
    ],
)
def test_bad_variation_tables_are_rejected(extra, message):
    with pytest.raises(ValueError) as info:
        parse_study(STUDY.format(n=4, extra=extra))
    assert message in str(info.value)


def test_variation_needs_a_random_design():
    with pytest.raises(ValueError, match="a random ball-size variation needs a random design"):
        parse_study('[study]\nname = "g"\n[design]\nkind = "single"\nball_size = {grade = "G5"}\n')

"""The harmonic balance with ball waviness on the 3-torus (theta_c, theta_o, theta_s) (mwa_kernels/steady):
the torus point against the time-domain bearing force, the 2-torus path unchanged, the lines against the
time integrator (tests/steady_ball_reference.json, from benchmarks/steady_ball_reference.py), spin
harmonic and grid refinement, per-ball waviness and phase offsets, the first-order ball gains, the spin
lines, and the size check before any work."""

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels._params import Harmonic, Waviness
from mwa_kernels.kernels import _layout as L
from mwa_kernels.spectra import wheel_line_catalogue
from mwa_kernels.steady import (
    TorusBearings,
    choose_harmonics,
    choose_spin_grid,
    choose_spin_harmonics,
    first_order_gains,
    first_order_lines,
    harmonic_balance,
    line_harmonics,
    steady_lines,
)
from mwa_kernels.system import CHANNELS

REFERENCE = json.loads((Path(__file__).parent / "steady_ball_reference.json").read_text())
#: Orders 2-6, 0.05-0.1 um: the benchmark's shared surface.
BALL = tuple(
    Harmonic(n, a, ph) for n, a, ph in zip(range(2, 7), (1e-7, 8e-8, 6e-8, 5e-8, 5e-8), (0.3, 2.1, 4.0, 1.2, 5.5))
)


def wheel(convention="geometric", speed=4000.0, **waviness):
    p = Parameters.paper().with_values("operation", speed_rpm=speed).with_values("model", waviness_phase=convention)
    return p.replace(waviness=Waviness(**waviness))


def _benchmark():
    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    import steady_ball_reference

    return steady_ball_reference


def _channels(state, c=0):
    return np.concatenate([state.bearing[c], state.interface[c]], axis=1)  # (K, 10)


def _deviation(coarse, fine, spin=12):
    """Largest relative change of the harmonics > 1 % of their channel's largest (the coarse layout's
    harmonics with |s| <= ``spin``, the catalogue's spin orders, the static one left out), and the largest
    change relative to the channel's largest."""
    x, y = _channels(coarse), _channels(fine)
    where = [fine.index(a, b, s) for a, b, s in zip(coarse.cage_harmonic, coarse.race_harmonic, coarse.spin_harmonic)]
    y = y[where]
    vib = np.abs(coarse.spin_harmonic) <= spin
    vib[coarse.index(0, 0, 0)] = False
    top = np.abs(y[vib]).max(axis=0)
    strong = vib[:, None] & (np.abs(y) > 1e-2 * top)
    return np.abs(np.abs(x[strong]) / np.abs(y[strong]) - 1).max(), (np.abs(x - y)[vib] / top).max()


@pytest.mark.parametrize("convention", ["paper", "geometric"])
def test_torus_point_with_spin_is_the_bearing_at_that_time(convention):
    """The bearing force at time t equals the torus evaluation at (omega_c t, (Omega - omega_c) t, omega_s t)
    for every kind of ball waviness at once (shared with phase offsets, each ball's own)."""
    from mwa_kernels._runtime import ensure_runtime
    from mwa_kernels.bearing import ball_kinematics, bearing_force, solve_load_distribution

    n_balls = Parameters.paper().bearing.n_balls
    rng = np.random.default_rng(3)
    p = wheel(
        convention,
        5000.0,
        ball=BALL,
        ball_phase_offsets=tuple(rng.uniform(0, 2 * np.pi, n_balls)),
        balls=tuple((Harmonic(3, 2e-8, float(x)),) for x in rng.uniform(0, 2 * np.pi, n_balls)),
    )
    rt = ensure_runtime()
    u = solve_load_distribution([p]).displacement.values[0] + np.array([2e-7, -1e-7, 3e-8, 1e-6, -2e-6])
    kin = ball_kinematics(p.bearing, p.material, 5000.0)
    torus = TorusBearings([p], np.array([5000.0]), 2, rt.dtype, rt.precision, spin_grid=2)
    for t in (0.0, 0.0123, 0.377, 1.91):
        torus.table[:, L.CAGE_SPEED] = kin.cage_speed_rad_s * t
        torus.table[:, L.SPEED] = kin.speed_rad_s * t  # theta_c + theta_o = Omega t
        torus.table[:, L.SPIN_SPEED] = kin.spin_speed_rad_s * t
        (f_l, _), _, status, _ = torus.evaluate(np.broadcast_to(u, (1, 8, 5)), np.broadcast_to(u, (1, 8, 5)))
        ref = bearing_force(u, p, waviness_time=t)
        np.testing.assert_allclose(f_l[0, 0], ref.restoring_force.values[0], rtol=0, atol=1e-9)
        assert status[0] == 0


def test_two_torus_results_unchanged():
    """Without ball waviness the harmonic balance is the 2-torus one: the values below were computed before
    the spin angle was added (same H, N), and a configuration without ball waviness in a batch with one
    that has it is solved exactly as on its own (its s = 0 harmonics, bitwise; nothing else)."""
    race = Parameters.paper().with_values("operation", speed_rpm=5000.0)
    state = harmonic_balance([race, race.with_values("model", waviness_phase="geometric")], harmonics=6)
    assert (state.status == 0).all() and state.grid == 26 and state.spin_harmonics == 0 and state.spin_grid == 1
    assert (state.spin_harmonic == 0).all() and state.cage_harmonic.size == 13 * 13
    stored = {
        (0, (1, 1)): [-0.7657295052194409 + 0.23177508415142464j, 0.23167759336604168 + 0.7661921569460087j],
        (0, (4, 0)): [1.473614336695666 + 1.8480336079009287j, 1.7730465587974518 - 3.0251415466061444j],
        (0, (-5, 3)): [
            0.00018392227740145315 - 5.533631382121672e-05j,
            -1.5718445038950534e-05 - 0.00016091354470401312j,
        ],
        (1, (1, 1)): [-0.7085142608574752 + 0.23342346168663977j, 0.23203158844768262 + 0.7553824578306942j],
        (1, (4, 0)): [
            -0.00016315936893186955 - 6.348591062411328e-05j,
            -6.518920288562618e-05 + 0.00015566090000120316j,
        ],
    }
    for (c, ab), value in stored.items():
        # round-off is relative to the configuration's largest harmonic: another numpy's LAPACK (the
        # static start) moves a harmonic 1e-4 of it by 1e-14 of it, 2e-10 of its own size
        largest = np.abs(state.bearing[c, :, :2]).max()
        np.testing.assert_allclose(state.bearing[c, state.index(*ab), :2], value, rtol=1e-12, atol=1e-13 * largest)
    ball = wheel("geometric", 4000.0, ball=BALL[:2])
    mixed = harmonic_balance([race, ball], harmonics=3, spin_harmonics=4)
    alone = harmonic_balance(race, harmonics=3)
    assert (mixed.status == 0).all() and mixed.spin_harmonics == 4
    assert list(mixed.config_spin_harmonics) == [0, 4] and list(mixed.config_spin_grid) == [1, 18]
    at = [mixed.index(a, b, 0) for a, b in zip(alone.cage_harmonic, alone.race_harmonic)]
    for name in ("dofs", "bearing", "interface"):
        np.testing.assert_array_equal(getattr(mixed, name)[0, at], getattr(alone, name)[0])
        others = np.setdiff1d(np.arange(mixed.cage_harmonic.size), at)
        assert (getattr(mixed, name)[0, others] == 0).all()
    np.testing.assert_array_equal(mixed.floor[0], alone.floor[0])


@pytest.fixture(scope="module")
def against_integrator():
    bench = _benchmark()
    labels, params = zip(*bench.cases(REFERENCE["seed"]))
    states, walls = bench.hb_states(list(params))
    return bench, labels, params, states, walls


@pytest.mark.slow
def test_reference_is_reproducible_by_the_benchmark(against_integrator):
    bench, labels, params, _, _ = against_integrator
    assert REFERENCE["hb_settings"] == bench.HB_SETTINGS
    for case, label, p in zip(REFERENCE["cases"], labels, params):
        assert case["label"] == label and case["speed_rpm"] == p.operation.speed_rpm
        assert case["waviness_phase"] == p.model.waviness_phase and case["formulation"] == p.model.formulation
        assert case["waviness"] == json.loads(json.dumps(bench.waviness_record(p)))


@pytest.mark.slow
def test_lines_against_the_integrator(against_integrator):
    """Every line at least 60 dB above the integrator's floor (and at least 1e-8 N or N m: 100 times the
    ball equilibria's residual tolerance, 1e-12 of the load scale, below which the integrator's own inner
    solves blur the line) within 0.5 %, on each case (every ball alike in both conventions, per-ball phase
    offsets, each ball its own waviness)."""
    _, labels, _, states, _ = against_integrator
    for case, state in zip(REFERENCE["cases"], states):
        assert state.status[0] == 0, case["label"]
        assert [state.harmonics, state.grid, state.spin_harmonics, state.spin_grid] == case["hb_harmonics"]
        channels = _channels(state)
        dev, above, size = [], [], []
        for x in case["lines"]:
            hb = 2 * np.abs(channels[state.index(*x["lattice"]), CHANNELS.index(x["channel"])])
            # the benchmark's own harmonic balance (the threaded kernels and GMRES round differently run to run)
            np.testing.assert_allclose(hb, x["hb"], rtol=1e-4, err_msg=f"{case['label']} {x['peak']}")
            dev.append(hb / x["integrator"] - 1)
            above.append(x["above_floor"])
            size.append(x["integrator"])
        dev, above, size = np.abs(dev), np.array(above), np.array(size)
        strong = (above >= 1000) & (size >= 1e-8)
        assert strong.sum() >= 50, case["label"]
        assert dev[strong].max() < 5e-3, case["label"]
        # 20 dB above the floor the integrator's leakage and floor blur the weak lines
        assert np.median(dev) < 1e-3, case["label"]


@pytest.mark.slow
def test_spin_harmonics_and_grid_refinement():
    """S = 3 n_max (18 for orders up to 6) and N_s = 4 S + 2 (74), on the case with the strongest
    nonlinearity (every ball alike, geometric convention: the even orders load both contacts); S = 14
    (2 n_max + 2) is not enough."""
    p = wheel("geometric", 4000.0, ball=BALL)
    assert choose_spin_harmonics([p]) == 18 and choose_spin_grid(18) == 74 and choose_spin_grid(0) == 1
    base = harmonic_balance(p, harmonics=2, tolerance=1e-9)
    more = harmonic_balance(p, harmonics=2, spin_harmonics=24, tolerance=1e-9)
    finer = harmonic_balance(p, harmonics=2, spin_grid=2 * base.spin_grid, tolerance=1e-9)
    fewer = harmonic_balance(p, harmonics=2, spin_harmonics=14, tolerance=1e-9)
    assert base.spin_harmonics == 18 and base.spin_grid == 74
    assert (np.concatenate([base.status, more.status, finer.status, fewer.status]) == 0).all()
    # on the lines up to |s| = 12 (measured 7.1e-5 and 1.8e-6; S = 14: 6.9e-3; up to |s| = 6 5.5e-7, 1.0e-4)
    strong, overall = _deviation(base, more)
    assert strong < 2e-4 and overall < 1e-5
    assert _deviation(fewer, more)[0] > 3e-3 and _deviation(base, more, spin=6)[0] < 1e-5
    strong, overall = _deviation(base, finer)
    assert strong < 1e-9 and overall < 1e-9  # measured 3e-11
    # the (a, b) harmonics of a wheel whose balls are alike carry the imbalance alone
    assert _deviation(base, harmonic_balance(p, harmonics=5, tolerance=1e-9))[0] < 1e-7


def test_default_harmonics_with_ball_waviness():
    ball = wheel(ball=BALL)
    race = Parameters.paper()
    assert choose_harmonics([ball]) == 1 + 3  # the imbalance and BALL_HARMONIC_MARGIN: no ball-pass multiples
    assert choose_harmonics([race]) == 37 and choose_harmonics([ball, race]) == 37
    both = race.replace(waviness=dataclasses.replace(race.waviness, ball=BALL))
    with pytest.raises(ValueError, match=r"spin_harmonics.*analysis = \"response\""):
        harmonic_balance(both)  # race waviness makes H = 37: a 150 x 150 x 58 grid, refused before any work
    with pytest.raises(ValueError, match="spin_grid"):
        harmonic_balance(ball, spin_harmonics=4, spin_grid=8)
    with pytest.raises(ValueError, match="spin_harmonics"):
        harmonic_balance(ball, spin_harmonics=0)


@pytest.mark.slow
def test_per_ball_waviness_and_phase_offsets_match_the_shared_surface():
    """Every ball its own copy of a harmonic is the shared surface; phase offsets all theta are the shared
    surface with its phases turned by theta."""
    n_balls = Parameters.paper().bearing.n_balls
    settings = dict(harmonics=2, spin_harmonics=6, tolerance=1e-10)
    shared = harmonic_balance(wheel(ball=BALL[:2]), **settings)
    own = harmonic_balance(wheel(balls=(BALL[:2],) * n_balls), **settings)
    turned = harmonic_balance(
        wheel(ball=tuple(Harmonic(h.order, h.amplitude, h.phase + 0.4) for h in BALL[:2])), **settings
    )
    offsets = harmonic_balance(wheel(ball=BALL[:2], ball_phase_offsets=(0.4,) * n_balls), **settings)
    for x, y in ((own, shared), (offsets, turned)):
        assert x.status[0] == 0 and y.status[0] == 0
        top = np.abs(_channels(y)).max(axis=0)
        assert (np.abs(_channels(x) - _channels(y)) / top).max() < 1e-9


def test_spin_lines_are_reported_for_the_configurations_with_ball_waviness():
    race, ball = Parameters.paper().with_values("operation", speed_rpm=4000.0), wheel(ball=BALL[:2])
    state = harmonic_balance([race, ball], harmonics=3, spin_harmonics=4)
    lines = wheel_line_catalogue([race, ball], spin_orders=4)
    amp, kept = line_harmonics(state, lines)
    names = list(lines.peak.values)
    bs2, omega = names.index("BS_2"), names.index("Omega")
    assert kept[1, bs2] and not kept[0, bs2] and kept[:, omega].all()
    x = _channels(state, 1)[state.index(0, 0, 2), CHANNELS.index("bearing_Fz")]
    assert amp[1, bs2, CHANNELS.index("bearing_Fz")] == pytest.approx(2 * x)
    out = steady_lines(state, lines)
    assert out.attrs["hb_spin_harmonics"] == 4 and out.attrs["hb_spin_grid"] == 18
    assert np.isnan(out.peak_amplitude.sel(peak="BS_2").values[0]).all()
    with pytest.raises(ValueError, match="spin_harmonics = 4"):
        state.index(0, 0, 5)


def _no_imbalance(p):
    return p.replace(wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))


@pytest.mark.parametrize("convention,order", [("geometric", 2), ("paper", 3)])
def test_first_order_ball_gain_is_the_nonlinear_model_at_small_amplitude(convention, order):
    """A 1 nm ball harmonic through the harmonic balance against G A e^{i s psi} of the ball surface."""
    from mwa_kernels.steady._gains import first_order_study_lines

    p = _no_imbalance(wheel(convention, 5000.0))
    gains = first_order_gains(p, [5000.0], surfaces=("ball", "inner_radial"), orders=[2, 3])
    assert f"BS_{order}" in gains.peak.values and gains.surface.values.tolist() == ["ball", "inner_radial"]
    amplitude, phase = 1e-9, 0.7
    q = p.replace(waviness=Waviness(ball=(Harmonic(order, amplitude, phase),)))
    state = harmonic_balance(q, harmonics=2)
    assert state.status[0] == 0
    hb = steady_lines(state, wheel_line_catalogue([q], spin_orders=3))
    x = (hb.peak_amplitude * np.exp(1j * hb.peak_phase)).isel(config=0).sel(peak=f"BS_{order}").values
    a = np.zeros((1, 2, 2))
    a[0, 0, order - 2] = amplitude
    fo = first_order_lines(gains, a, np.where(a > 0, phase, 0.0)).isel(wheel=0, speed_rpm=0)
    big = np.abs(x) > 1e-3 * np.abs(x).max()
    np.testing.assert_allclose(fo.sel(peak=f"BS_{order}").values[big], x[big], rtol=1e-4)
    # per-ball phase offsets and each ball's own harmonic: the mean of the balls' complex amplitudes
    rng = np.random.default_rng(4)
    n_balls = p.bearing.n_balls
    q = p.replace(
        waviness=Waviness(
            ball=(Harmonic(order, amplitude, phase),),
            ball_phase_offsets=tuple(rng.uniform(0, 2 * np.pi, n_balls)),
            balls=tuple((Harmonic(order, 0.5 * amplitude, float(x)),) for x in rng.uniform(0, 2 * np.pi, n_balls)),
        )
    )
    lines = wheel_line_catalogue([q], spin_orders=3)
    hb = steady_lines(harmonic_balance(q, harmonics=2), lines)
    fo, status, _ = first_order_study_lines([q], lines)
    assert status[0] == 0
    x = (hb.peak_amplitude * np.exp(1j * hb.peak_phase)).isel(config=0).sel(peak=f"BS_{order}").values
    y = (fo.peak_amplitude * np.exp(1j * fo.peak_phase)).isel(config=0).sel(peak=f"BS_{order}").values
    big = np.abs(x) > 1e-3 * np.abs(x).max()
    np.testing.assert_allclose(y[big], x[big], rtol=1e-3)

"""First-order gains (mwa_kernels/steady/_gains.py): against the nonlinear model at a small amplitude
(the harmonic balance), linearity, the phase sign, the sum over many wheels, errors."""

import dataclasses

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels._params import Harmonic, Waviness
from mwa_kernels.spectra import wheel_line_catalogue
from mwa_kernels.steady import first_order_gains, first_order_lines, harmonic_balance, steady_lines


def wheel(convention):
    p = Parameters.paper().with_values("operation", speed_rpm=5000.0).with_values("model", waviness_phase=convention)
    return p.replace(wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))


@pytest.fixture(scope="module", params=["paper", "geometric"])
def gains(request):
    p = wheel(request.param)
    return p, first_order_gains(
        p, [5000.0], surfaces=("inner_radial", "outer_radial", "inner_axial"), orders=[3, 11, 12, 13]
    )


def test_layout_and_units(gains):
    _, g = gains
    assert g.gain_real.dims == ("speed_rpm", "surface", "order", "peak", "channel")
    assert g.phase_sign.dims == ("speed_rpm", "surface", "order", "peak")
    assert set(np.unique(g.phase_sign.values)) <= {-1.0, 0.0, 1.0}
    assert g.gain_real.attrs["units_by_channel"] == "gain_unit" and g.sizes["channel"] == 10
    assert "N/m" in g.gain_unit.values and "N m/m" in g.gain_unit.values
    assert (g.line_frequency.values >= 0).all()


@pytest.mark.slow
@pytest.mark.parametrize(
    "surface,order", [("inner_radial", 11), ("outer_radial", 3), ("inner_radial", 13), ("inner_axial", 12)]
)
def test_gain_is_the_nonlinear_model_at_small_amplitude(gains, surface, order):
    """A 1 nm harmonic with phase 0.7 rad through the harmonic balance (the nonlinear model) against
    G A e^{i s psi}: the phase sign and the gain together."""
    p, g = gains
    amplitude, phase = 1e-9, 0.7
    q = p.replace(waviness=Waviness(**{surface: (Harmonic(order, amplitude, phase),)}))
    state = harmonic_balance(q)
    assert state.status[0] == 0
    hb = steady_lines(state, wheel_line_catalogue([q]))
    x = (hb.peak_amplitude * np.exp(1j * hb.peak_phase)).isel(config=0)
    a = np.zeros((1, g.sizes["surface"], g.sizes["order"]))
    a[0, list(g.surface.values).index(surface), list(g.order.values).index(order)] = amplitude
    fo = first_order_lines(g, a, np.where(a > 0, phase, 0.0)).isel(wheel=0, speed_rpm=0)
    if not np.isfinite(x.values).any():  # no line of this harmonic (a geometric order off the ball pass)
        k = (list(g.surface.values).index(surface), list(g.order.values).index(order))
        assert (g.gain_real.values[0][k] == 0).all() and (g.phase_sign.values[0][k] == 0).all()
        return
    found = 0
    top = np.nanmax(np.abs(x.values))
    for name in x.peak.values:
        ref = x.sel(peak=name).values
        if not np.isfinite(ref).all() or np.abs(ref).max() < 1e-3 * top or name not in fo.peak.values:
            continue
        big = np.abs(ref) > 1e-3 * np.abs(ref).max()
        np.testing.assert_allclose(fo.sel(peak=name).values[big], ref[big], rtol=1e-4)
        found += 1
    assert found >= 1


def test_linearity_and_superposition(gains):
    _, g = gains
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 1e-7, (3, g.sizes["surface"], g.sizes["order"]))
    ph = rng.uniform(0, 2 * np.pi, a.shape)
    one, two = first_order_lines(g, a, ph), first_order_lines(g, 2 * a, ph)
    np.testing.assert_allclose(two.values, 2 * one.values, rtol=1e-12, atol=1e-300)
    parts = sum(
        first_order_lines(g, np.where(np.arange(a.shape[2]) == k, a, 0.0), ph).values for k in range(a.shape[2])
    )
    np.testing.assert_allclose(parts, one.values, rtol=1e-10, atol=1e-20)
    # a phase shift delta turns a line by s delta
    shifted = first_order_lines(g, a, ph + 0.3).values
    only = np.where(np.arange(a.shape[1])[None, :, None] == 0, a, 0.0)
    base, turned = first_order_lines(g, only, ph).values, first_order_lines(g, only, ph + 0.3).values
    s = g.phase_sign.values[0, 0]  # (order, peak): one surface
    sign = np.where((s != 0).any(axis=0), s[np.argmax(np.abs(s), axis=0), np.arange(s.shape[1])], 0)
    ok = np.abs(base[:, 0]) > 1e-12 * np.abs(base).max()
    np.testing.assert_allclose(turned[:, 0][ok], (base[:, 0] * np.exp(1j * 0.3 * sign[:, None]))[ok], rtol=1e-9)
    assert shifted.shape == one.shape


def test_a_batch_of_wheels_is_each_wheel_alone(gains):
    """Batch independence of the sum over gains (the speed is benchmarks/lines_vs_response.py's)."""
    _, g = gains
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 1e-7, (2_000, g.sizes["surface"], g.sizes["order"]))
    ph = rng.uniform(0, 2 * np.pi, a.shape)
    batch = first_order_lines(g, a, ph)
    for w in (0, 917, 1999):
        alone = first_order_lines(g, a[w : w + 1], ph[w : w + 1])
        np.testing.assert_allclose(batch.values[w], alone.values[0], rtol=1e-12, atol=1e-30)
    assert np.abs(batch.values).max() > 0


def test_errors_name_the_argument():
    p = wheel("paper")
    with pytest.raises(ValueError, match="surface = 'cage'"):
        first_order_gains(p, [5000.0], surfaces=("cage",))
    with pytest.raises(ValueError, match="speeds_rpm"):
        first_order_gains(p, [-1.0])
    with pytest.raises(ValueError, match="orders"):
        first_order_gains(p, [5000.0], orders=[0])
    with pytest.raises(ValueError, match="sampling = 'lines'"):
        first_order_gains(p, [5000.0], sampling="lines")


@pytest.mark.slow
@pytest.mark.parametrize("convention", ["paper", "geometric"])
def test_each_order_on_its_own_grid_is_the_full_grid_answer(convention):
    """A race order n reaches only the lattice points |p|, |q| <= n + 1 (every ball alike): sampling each
    order on its own grid (gain_grid([n])) gives what the full grid does, to round-off."""
    from mwa_kernels.spectra import line_catalogue
    from mwa_kernels.steady._first_order import gain_grid, harmonic_responses

    p = wheel(convention)
    catalogue = line_catalogue(50.0, 23.0, 200.0)
    lattice = np.stack([catalogue[k].values for k in ("peak_cage_order", "peak_outer_order")], axis=1).astype(int)
    harmonics = [(s, n, ph) for s in ("inner_radial", "outer_radial") for n in (2, 11, 13, 14) for ph in (0.0, 1.0)]
    grid = gain_grid(np.r_[14, np.abs(lattice).max()])
    own, _, _ = harmonic_responses(p, 3000.0, harmonics, lattice, grid, sampling="grid")
    full, _, _ = harmonic_responses(p, 3000.0, harmonics, lattice, grid, per_order_grids=False, sampling="grid")
    big = np.abs(full).max()
    assert big > 1e6  # N/m: the lines are there
    np.testing.assert_allclose(own, full, rtol=0, atol=1e-9 * big)
    strong = np.abs(full) > 1e-3 * big
    assert strong.sum() > 20
    np.testing.assert_allclose(own[strong], full[strong], rtol=1e-8)


@pytest.mark.slow
def test_speeds_batched_are_each_speed_alone():
    """All speeds of a table are evaluated together (one batched evaluation, speed_responses): each
    speed's gains, signs and line frequencies are those of a table at that speed alone, to round-off,
    with speeds of other kinematics (other line signs) mixed in one batch and given out of order."""
    p = wheel("paper")
    kw = dict(surfaces=("inner_radial", "outer_axial", "ball"), orders=[2, 11, 13])
    speeds = [5000.0, 1200.0, 3300.0]
    batch = first_order_gains(p, speeds, **kw)
    assert batch.speed_rpm.values.tolist() == speeds
    for speed in speeds:
        alone = first_order_gains(p, [speed], **kw).isel(speed_rpm=0)
        mine = batch.sel(speed_rpm=speed)
        for name in ("gain_real", "gain_imag", "line_frequency"):
            big = np.abs(alone[name].values).max()
            assert big > 0
            np.testing.assert_allclose(mine[name].values, alone[name].values, rtol=1e-12, atol=1e-12 * big)
        np.testing.assert_array_equal(mine.phase_sign.values, alone.phase_sign.values)
    # the speeds differ: a batch is not one table repeated
    assert not np.allclose(batch.gain_real.values[0], batch.gain_real.values[1])


def _ball_size_wheel():
    p = wheel("paper")
    return p.with_values("bearing", ball_diameter_deviations=tuple(np.linspace(-0.5e-6, 0.5e-6, p.bearing.n_balls)))


def _ball_waviness_wheel():
    """The geometric wheel with per-ball phase offsets and each ball's own harmonic (the gains ignore the
    waviness: they are the smooth wheel's, with the shared ball surface among their surfaces)."""
    p = wheel("geometric")
    n = p.bearing.n_balls
    waviness = Waviness(
        ball=(Harmonic(2, 5e-8, 0.3),),
        ball_phase_offsets=tuple(np.linspace(0.0, 2.0, n)),
        balls=tuple((Harmonic(4, 2e-8, 0.1 * j),) for j in range(n)),
    )
    return p.replace(waviness=waviness)


@pytest.mark.parametrize(
    "case,surfaces,orders,on_grid",
    [
        ("paper", ("inner_radial", "outer_radial", "inner_axial", "outer_axial"), [1, 2, 13, 17, 29, 30], "none"),
        ("ball sizes", ("inner_radial", "outer_axial"), [2, 12, 13], "all"),
        ("ball waviness", ("inner_radial", "outer_axial", "ball"), [2, 3, 11, 12], "none"),
    ],
)
def test_selection_sampling_is_the_full_grid_answer(case, surfaces, orders, on_grid):
    """Each harmonic sampled on the few torus points its selection-rule frequencies need (a line through the
    torus, steady/_first_order.py) gives the full grid's gains, at two speeds: on the paper's wheel and with
    ball waviness every harmonic passes the check; balls of different sizes add cage orders the rules do not
    predict, the check sees them, and every harmonic is computed on the full grid instead (the same answer)."""
    from mwa_kernels.steady._first_order import gain_grid, speed_responses
    from mwa_kernels.steady._gains import first_order_lattice

    p = {"paper": lambda: wheel("paper"), "ball sizes": _ball_size_wheel, "ball waviness": _ball_waviness_wheel}[case]()
    lattice, _ = first_order_lattice(p, surfaces, orders)
    harmonics = [(s, n, ph) for s in surfaces for n in orders for ph in (0.0, np.pi / 2)]
    grid = gain_grid(np.r_[orders, np.abs(lattice[:, :2]).max()])
    speeds = [1200.0, 4500.0]
    sampled, frequency, fell_back = speed_responses(p, speeds, harmonics, lattice, grid)
    full, frequency_full, none = speed_responses(p, speeds, harmonics, lattice, grid, sampling="grid")
    assert not none.any()
    assert fell_back.shape == (2, len(harmonics))
    assert fell_back.all() if on_grid == "all" else not fell_back.any()
    np.testing.assert_array_equal(frequency, frequency_full)
    for v in range(2):
        big = np.abs(full[v]).max()
        assert big > 1e5  # N/m: the lines are there
        strong = np.abs(full[v]) > 1e-3 * big
        assert strong.sum() > 20
        # the ball solves' tolerance: ~2e-9 on the weakest of these lines (as a warm start against a cold one)
        np.testing.assert_allclose(sampled[v][strong], full[v][strong], rtol=1e-8)
        np.testing.assert_allclose(sampled[v], full[v], rtol=0, atol=1e-10 * big)
    if case == "ball waviness":  # the ball surface's spin lines are among them
        ball = np.array([s == "ball" for s, _, _ in harmonics])
        assert (np.abs(full[:, ball]) > 1e-3 * np.abs(full).max()).any()


def test_line_sampling_resolves_the_predicted_frequencies():
    """The sampled line gives each predicted torus frequency its own DFT bin, keeps their cage-order
    neighbours (and a ball pass away) out of those bins, and leaves spare bins for the check."""
    from mwa_kernels.steady._first_order import (
        SAMPLING_GUARD,
        SPARE_BINS,
        harmonic_points,
        line_sampling,
        torus_frequencies,
    )

    p = wheel("geometric").smooth_wheel()
    n_balls = p.bearing.n_balls
    for surface, order, size in [("inner_radial", 13, 3), ("outer_axial", 12, 5), ("ball", 4, 5)]:
        given = torus_frequencies(p, surface, order)
        # the first-order lines' frequencies, both signs, and the mean; a ball harmonic's cube at 3 n too
        lines = np.unique(harmonic_points(p, surface, order)[:, [0, 2] if surface == "ball" else [0, 1]], axis=0)
        assert lines.shape[0] == 1 and given.shape[0] == size
        assert (given == 0).all(axis=1).any() and all((given == k).all(axis=1).any() for k in (*lines, *-lines))
        m, slope = line_sampling(given, n_balls)
        bins = (given[:, 0] + slope * given[:, 1]) % m
        assert np.unique(bins).size == given.shape[0] and m - given.shape[0] >= SPARE_BINS
        for shift in (*range(1, SAMPLING_GUARD + 1), n_balls):
            for sign in (1, -1):
                near = given + [sign * shift, 0]
                near = near[~(near[:, None] == given[None]).all(axis=2).any(axis=1)]
                assert not np.isin((near[:, 0] + slope * near[:, 1]) % m, bins).any()
    # a set of frequencies no line up to MAX_SAMPLES resolves: the caller's full grid
    dense = np.array([(a, 0) for a in range(-300, 301)])
    assert line_sampling(dense, n_balls) is None


def test_full_grid_count_in_the_gains():
    """first_order_gains says how many (speed, harmonic) pairs the check sent to the full grid."""
    gains = first_order_gains(wheel("paper"), [3000.0], surfaces=("inner_radial",), orders=[11, 13])
    assert gains.attrs["harmonics_on_full_grid"] == 0
    sized = first_order_gains(_ball_size_wheel(), [3000.0], surfaces=("inner_radial",), orders=[13])
    assert sized.attrs["harmonics_on_full_grid"] == 2  # phases 0 and pi / 2

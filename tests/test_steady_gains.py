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
    own, _ = harmonic_responses(p, 3000.0, harmonics, lattice, grid)
    full, _ = harmonic_responses(p, 3000.0, harmonics, lattice, grid, per_order_grids=False)
    big = np.abs(full).max()
    assert big > 1e6  # N/m: the lines are there
    np.testing.assert_allclose(own, full, rtol=0, atol=1e-9 * big)
    strong = np.abs(full) > 1e-3 * big
    assert strong.sum() > 20
    np.testing.assert_allclose(own[strong], full[strong], rtol=1e-8)

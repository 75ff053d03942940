"""Which lines a first-order answer covers (issue: right for every wheel): the gains hold every line the
harmonics reach, at any frequency and any order; a requirement names lines by pattern or by the source
that drives them; the base wheel's own lines enter every margin; the first order never reports 0 for a
line it did not compute."""

import dataclasses

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels._params import Harmonic, Waviness
from mwa_kernels.spectra import wheel_line_catalogue
from mwa_kernels.steady import (
    first_order_gains,
    first_order_lattice,
    first_order_study_lines,
    harmonic_balance,
    steady_lines,
)
from mwa_kernels.tolerance import design_tolerance, parse_tolerance_study, semi_major, spec_gains

SPEED = 5000.0


def geometric_wheel(speed=SPEED, imbalance=False):
    p = Parameters().with_values("operation", speed_rpm=speed).with_values("model", waviness_phase="geometric")
    if not imbalance:
        p = p.replace(wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))
    return p


@pytest.mark.slow
def test_the_lattice_is_the_selection_rules_and_reaches_twice_the_ball_pass():
    """Geometric convention, 12 balls: inner orders 11, 13 make IF_12, orders 23, 25 make IF_24 (at
    1187 Hz at 5000 rpm, above any 1 kHz cut); outer orders make OF_12, OF_24 and Omega +- OF_12, 24; the
    other orders make nothing at first order. Every non-zero gain is on a reachable line, and every
    reachable line has a gain (the selection rules are the gains')."""
    p = geometric_wheel()
    orders = list(range(1, 31))
    lattice, reach = first_order_lattice(p, ("inner_radial", "outer_radial"), orders)
    g = first_order_gains(p, [SPEED], surfaces=("inner_radial", "outer_radial"), orders=orders)
    names = list(g.peak.values)
    assert {"IF_12", "IF_24", "OF_12", "OF_24", "Omega-OF_12", "Omega+OF_24"} <= set(names)
    inner = dict(zip(orders, reach[0]))
    assert [n for n in orders if inner[n].any()] == [11, 12, 13, 23, 24, 25]
    assert names[np.flatnonzero(inner[23])[0]] == "IF_24"
    assert float(g.line_frequency.sel(speed_rpm=SPEED, peak="IF_24")) > 1100.0
    amp = np.hypot(g.gain_real, g.gain_imag).max(("speed_rpm", "channel")).transpose("surface", "order", "peak")
    assert np.array_equal(amp.values > 0, g.line_reachable.values.astype(bool))
    assert lattice.shape[0] == len(names)


@pytest.mark.slow
def test_if24_of_order_23_is_the_harmonic_balance_and_a_tolerance_covers_it():
    """One harmonic of inner order 23 at 1.167 nm (the old README answer): the harmonic balance gives
    IF_24 on the interface radial force 3.3 x the 0.05 N limit, and so do the first-order gains."""
    p = geometric_wheel()
    q = p.replace(waviness=Waviness(inner_radial=(Harmonic(23, 1.167e-9, 0.4),)))
    state = harmonic_balance(q)
    assert state.status[0] == 0
    hb = steady_lines(state, wheel_line_catalogue([q], inner_orders=30, outer_orders=30)).isel(config=0)
    z = (hb.peak_amplitude * np.exp(1j * hb.peak_phase)).sel(peak="IF_24")
    radial = float(semi_major(z.sel(channel="interface_Fx"), z.sel(channel="interface_Fy")))
    assert radial == pytest.approx(0.165, rel=0.02)
    g = first_order_gains(p, [SPEED], surfaces=("inner_radial",), orders=[23])
    x = (g.gain_real + 1j * g.gain_imag).sel(speed_rpm=SPEED, surface="inner_radial", order=23, peak="IF_24")
    s = float(g.phase_sign.sel(speed_rpm=SPEED, surface="inner_radial", order=23, peak="IF_24"))
    first = x * 1.167e-9 * np.exp(1j * s * 0.4)
    assert float(semi_major(first.sel(channel="interface_Fx"), first.sel(channel="interface_Fy"))) == pytest.approx(
        radial, rel=1e-3
    )


STUDY = """
[study]
name = "lines"
seed = 3

[base.model]
waviness_phase = "geometric"

[tolerance]
speeds_rpm = [5000.0]
wheels = 1000
verify_wheels = 0
ratio_points = 3
requirement = [REQUIREMENT]

[[tolerance.surface]]
surface = "inner_radial"
orders = [10, 14]
tolerance_bounds = [1e-10, 1e-6]

[[tolerance.surface]]
surface = "outer_radial"
orders = [10, 14]
tolerance_bounds = [1e-10, 1e-6]
"""


def _spec(requirement, base=""):
    return parse_tolerance_study(STUDY.replace("REQUIREMENT", requirement).replace("[tolerance]", base + "[tolerance]"))


@pytest.fixture(scope="module")
def race_gains():
    """The gains of the study's base wheel (paper geometry, imbalance, no waviness, geometric convention)."""
    return spec_gains(_spec('{lines = ["IF_*"], channel = "interface_radial", limit = 0.05}'))


def test_outer_race_lines_are_covered_by_family_and_omega_is_the_imbalances(race_gains):
    spec = _spec('{driven_by = ["outer_race"], channel = "interface_radial", limit = 0.05}')
    result = design_tolerance(spec, race_gains)
    text = result.summary()
    assert "every line of the outer race" in text
    covered = text.split("covers ")[1].splitlines()[0]
    for line in ("OF_12", "Omega-OF_12", "Omega+OF_12"):
        assert line in covered.split(": ")[1].split(", ")
    assert "IF_12" not in covered  # an inner-race line
    # the OF_* pattern alone misses the Omega +- OF_m lines the turning outer race makes
    narrow = design_tolerance(_spec('{lines = ["OF_*"], channel = "interface_radial", limit = 0.05}'), race_gains)
    t_family = result.answer()["outer_radial_10_14"]
    t_pattern = narrow.answer()["outer_radial_10_14"]
    assert t_family < t_pattern  # the family holds more lines: a tighter outer tolerance


def test_a_requirement_the_base_wheel_already_breaks_is_infeasible(race_gains, capsys, tmp_path):
    """The base's imbalance alone puts about 1.6 N on Omega at 5000 rpm: "Omega <= 0.5 N" is infeasible,
    whatever the tolerances, and said so (before, the margins ignored the base and called it met)."""
    base_omega = np.hypot(race_gains.base_real, race_gains.base_imag).sel(speed_rpm=SPEED, peak="Omega")
    assert 1.2 < float(base_omega.sel(channel="interface_Fx")) < 2.0
    spec = _spec('{lines = ["Omega"], channel = "interface_radial", limit = 0.5}')
    result = design_tolerance(spec, race_gains)
    assert set(result.dataset.status.values) == {"infeasible"}
    assert "the base wheel alone breaks the requirement" in result.summary()
    assert "Omega on interface_radial at 5000 rpm" in result.summary()
    # a limit above the imbalance's line: met, and the base line counts in every margin
    ok = design_tolerance(_spec('{lines = ["Omega"], channel = "interface_radial", limit = 5.0}'), race_gains)
    assert 0.2 < float(ok.dataset.attrs["base_margin"]) < 0.5
    from mwa_kernels.cli import main
    from mwa_kernels.io import write_dataset

    study, gains = tmp_path / "s.toml", tmp_path / "g.nc"
    study.write_text(STUDY.replace("REQUIREMENT", '{lines = ["Omega"], channel = "interface_radial", limit = 0.5}'))
    write_dataset(race_gains, gains)
    assert main(["tolerance", str(study), "--gains-from", str(gains), "--no-verify"]) == 1
    assert "infeasible: the base wheel alone" in capsys.readouterr().out


def test_a_named_line_the_sources_do_not_make_is_an_error(race_gains):
    with pytest.raises(ValueError, match=r"lines\[0\] = 'IF_5' names no line"):
        design_tolerance(_spec('{lines = ["IF_5"], channel = "interface_radial", limit = 0.05}'), race_gains)
    with pytest.raises(ValueError, match="tolerance.requirement\\[0\\]: needs lines"):
        _spec('{channel = "interface_radial", limit = 0.05}')
    with pytest.raises(ValueError, match=r"driven_by\[0\] = 'cage' is not valid"):
        _spec('{driven_by = ["cage"], channel = "interface_radial", limit = 0.05}')


def test_a_frequency_band_keeps_only_its_lines(race_gains):
    import json

    requirement = '{driven_by = ["outer_race"], channel = "interface_radial", limit = 0.05BAND}'
    every = design_tolerance(_spec(requirement.replace("BAND", "")), race_gains)
    ((all_lines,),) = [[c["lines"]] for c in json.loads(every.dataset.attrs["coverage"])]
    f = race_gains.line_frequency.sel(speed_rpm=SPEED, peak=all_lines).values
    cut = float(np.sort(f)[len(f) // 2])  # half the lines above it
    low = design_tolerance(_spec(requirement.replace("BAND", f", frequency_hz = [0.0, {cut}]")), race_gains)
    assert f"within 0-{cut:g} Hz" in low.summary()
    (c,) = json.loads(low.dataset.attrs["coverage"])
    assert c["frequency_range_hz"][1] <= cut < float(f.max())
    # fewer lines: a looser (or equal) outer tolerance
    assert low.answer()["outer_radial_10_14"] >= every.answer()["outer_radial_10_14"]


def test_first_order_study_lines_never_report_zero_for_a_line_they_do_not_compute():
    """Inner orders 5 and 7 (geometric) make IF_12 only as their product, a second-order line: the first
    order does not compute it, so it is NaN (not found), not 0; the first-order lines it does compute are
    non-zero."""
    p = geometric_wheel(imbalance=True).replace(
        waviness=Waviness(inner_radial=(Harmonic(5, 2e-8, 0.1), Harmonic(7, 2e-8, 0.2), Harmonic(11, 2e-8, 0.3)))
    )
    q = p.replace(waviness=Waviness(inner_radial=(Harmonic(5, 2e-8, 0.1), Harmonic(7, 2e-8, 0.2))))
    lines = wheel_line_catalogue([p, q], inner_orders=30, outer_orders=30)
    out, status, _ = first_order_study_lines([p, q], lines)
    assert (status == 0).all()
    amp = out.peak_amplitude.sel(channel="interface_Fx")
    assert bool(lines.line_possible.sel(peak="IF_12").values[1])  # possible: 5 + 7 = 12
    assert np.isnan(float(amp.isel(config=1).sel(peak="IF_12"))) and not bool(
        out.peak_found.isel(config=1).sel(peak="IF_12")
    )
    assert float(amp.isel(config=0).sel(peak="IF_12")) > 0  # order 11's first-order line
    assert float(amp.isel(config=1).sel(peak="Omega")) > 0  # the imbalance's line
    found = out.peak_found.values[..., None] & np.ones(out.sizes["channel"], bool)
    strong = np.abs(np.nan_to_num(out.peak_amplitude.values)) > 0
    assert not np.any(found & ~strong & np.isin(out.channel.values, ["interface_Fx", "interface_Fy"])[None, None])


def test_a_search_too_large_for_memory_is_refused_before_work(race_gains):
    spec = _spec('{driven_by = ["outer_race"], channel = "interface_radial", limit = 0.05}').with_settings(
        wheels=10_000_000
    )
    with pytest.raises(ValueError, match=r"^tolerance.wheels = 10000000 needs about .* GiB"):
        design_tolerance(spec, race_gains)


def test_a_first_order_study_of_orders_that_make_no_line_runs():
    """Geometric inner order 3 makes no line at first order (12 balls): the gains table has no line, the
    study still reports the imbalance's Omega and leaves the rest not found."""
    p = geometric_wheel(imbalance=True).replace(waviness=Waviness(inner_radial=(Harmonic(3, 1e-8, 0.0),)))
    out, status, _ = first_order_study_lines([p], wheel_line_catalogue([p]))
    assert (status == 0).all()
    amp = out.peak_amplitude.sel(channel="interface_Fx").isel(config=0)
    assert float(amp.sel(peak="Omega")) > 0
    assert int(out.peak_found.isel(config=0).sum()) == 1


def test_an_imbalance_tolerance_alone_gets_its_gains_and_a_design():
    """No waviness surface toleranced or carried: the gains are the static imbalance's own, on Omega (its
    dynamic imbalance, the base's, stays in every margin)."""
    text = (
        STUDY.replace("REQUIREMENT", '{lines = ["Omega"], channel = "interface_radial", limit = 2.0}').split(
            "[[tolerance.surface]]"
        )[0]
        + '[[tolerance.surface]]\nsurface = "static_imbalance"\ntolerance_bounds = [1e-7, 1e-4]\n'
    )
    spec = parse_tolerance_study(text)
    gains = spec_gains(spec)
    assert list(gains.surface.values) == ["static_imbalance"] and "Omega" in gains.peak.values
    result = design_tolerance(spec, gains)
    assert float(result.dataset.attrs["base_margin"]) > 0  # the dynamic imbalance's Omega line
    # the Omega line grows with U_s: the answer lies inside the bounds and meets the 2 N limit
    assert 1e-7 < result.answer()["static_imbalance"] < 1e-4

"""Tolerance design (mwa_kernels.tolerance) on synthetic first-order gains with known answers."""

import math

import numpy as np
import pytest
import xarray as xr

from mwa_kernels.cli import main
from mwa_kernels.io import read_dataset, read_table, write_dataset
from mwa_kernels.study import parse_study
from mwa_kernels.tolerance import (
    ToleranceResult,
    design_tolerance,
    gains_table,
    gains_text,
    parse_tolerance,
    parse_tolerance_study,
    semi_major,
)

G = 1e5  # N/m: 0.1 N per micrometre
LIMIT = 0.05  # N
PEAKS = ["Omega", "IF_1", "IF_2", "IF_3", "OF_3", "OF_5", "Omega+IF_2"]
CHANNELS = ["interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My"]


def synthetic_gains(entries, speeds=(3000.0, 5000.0), orders=range(1, 11)):
    """A gains dataset of spec_gains' layout: zero but for ``entries``
    {(speed, surface, order, peak, channel): complex gain [N/m]}; phase_sign +1; a line is reachable
    where it has a gain; a base wheel without lines of its own."""
    surfaces = ["inner_radial", "outer_radial"]
    shape = (len(speeds), len(surfaces), len(orders), len(PEAKS), len(CHANNELS))
    g = np.zeros(shape, complex)
    for (s, surface, o, p, c), value in entries.items():
        g[list(speeds).index(s), surfaces.index(surface), list(orders).index(o), PEAKS.index(p), CHANNELS.index(c)] = (
            value
        )
    dims = ("speed_rpm", "surface", "order", "peak", "channel")
    return xr.Dataset(
        {
            "gain_real": (dims, g.real, {"units": "N/m"}),
            "gain_imag": (dims, g.imag, {"units": "N/m"}),
            "phase_sign": (dims, np.ones(shape), {"units": "1"}),
            "line_reachable": (dims[1:4], (np.abs(g) > 0).any(axis=(0, 4)).astype(np.int8)),
            "base_real": (("speed_rpm", "peak", "channel"), np.full((shape[0], *shape[3:]), np.nan)),
            "base_imag": (("speed_rpm", "peak", "channel"), np.full((shape[0], *shape[3:]), np.nan)),
        },
        coords={
            "speed_rpm": list(speeds),
            "surface": surfaces,
            "order": list(orders),
            "peak": PEAKS,
            "channel": CHANNELS,
            "channel_unit": ("channel", ["N", "N", "N", "N m", "N m"]),
            "peak_kind": ("peak", ["rotation", "inner", "inner", "inner", "outer", "outer", "combination"]),
        },
    )


ONE_LINE = {(3000.0, "inner_radial", 3, "IF_3", "interface_Fz"): G}


def one_line_spec(wheels=20000, seed=7, channel="interface_Fz", **extra):
    table = {
        "requirement": [{"lines": ["IF_*", "OF_*"], "channel": channel, "limit": LIMIT}],
        "speeds_rpm": [3000.0],
        "probability": 0.99,
        "confidence": 0.95,
        "wheels": wheels,
        "seed": seed,
        "surface": [{"surface": "inner_radial", "orders": [3, 3], "tolerance_bounds": [1e-8, 1e-5]}],
        **extra,
    }
    return parse_tolerance(table)


def test_one_line_answer_is_within_its_interval_and_the_interval_is_narrow():
    # |line| = G A with A ~ U(0, T): P(G A > L) = 1 - L / (G T), so T* = L / (G p)
    exact = LIMIT / (G * 0.99)
    ds = design_tolerance(one_line_spec(), synthetic_gains(ONE_LINE)).dataset
    low, high = float(ds.tolerance_low[0, 0]), float(ds.tolerance_high[0, 0])
    assert low <= exact <= high
    assert (high - low) / exact < 0.01
    assert float(ds.tolerance_estimate[0, 0]) == pytest.approx(exact, rel=3e-3)
    # the answer meets the requirement at confidence: just below T*, bracketed by the bisection
    answer, fail = float(ds.tolerance[0, 0]), float(ds.tolerance_fail[0, 0])
    assert 0.99 * exact < answer < exact * 1.002 and answer < fail <= answer * (1 + 1.1e-3)
    assert str(ds.status.values[0]) == "ok" and float(ds.exceed_high[0]) <= 0.01
    assert str(ds.binding_line.values[0]) == "IF_3" and float(ds.binding_speed_rpm[0]) == 3000.0


def test_radial_channel_is_the_ellipse_semi_major_axis():
    assert semi_major(1.0, 1j) == pytest.approx(1.0)  # circular whirl: radius 1
    assert semi_major(1.0, 1.0) == pytest.approx(math.sqrt(2))  # in phase: a line along the diagonal
    assert semi_major(1.0, 0.0) == pytest.approx(1.0)
    circular = {
        (3000.0, "inner_radial", 3, "IF_3", "interface_Fx"): G,
        (3000.0, "inner_radial", 3, "IF_3", "interface_Fy"): 1j * G,
    }
    ds = design_tolerance(one_line_spec(channel="interface_radial"), synthetic_gains(circular)).dataset
    assert float(ds.tolerance_low[0, 0]) <= LIMIT / (G * 0.99) <= float(ds.tolerance_high[0, 0])
    assert str(ds.binding_channel.values[0]) == "interface_radial"


def test_search_is_monotone_and_reproducible_with_the_seed():
    gains = synthetic_gains(ONE_LINE)
    first = design_tolerance(one_line_spec(wheels=3000), gains).dataset
    again = design_tolerance(one_line_spec(wheels=3000), gains).dataset
    xr.testing.assert_identical(first, again)
    other = design_tolerance(one_line_spec(wheels=3000, seed=8), gains).dataset
    assert float(other.tolerance[0, 0]) != float(first.tolerance[0, 0])
    steps = np.isfinite(first.search_scale.values[0])
    t, count, meets = (first[k].values[0][steps] for k in ("search_scale", "search_count", "search_meets"))
    order = np.argsort(t)
    assert np.all(np.diff(count[order]) >= 0)  # more wheels exceed at a larger tolerance
    assert np.all(np.diff(meets[order]) <= 0)  # passing scales all lie below the failing ones
    curve = first.curve_probability.values[0]
    assert np.all(np.diff(curve) >= 0) and curve[0] == 0.0 and curve[-1] > 0.9


def test_two_surfaces_give_a_pareto_set():
    # both surfaces feed one line, amplitudes fixed at T, random phases: |a e^{i psi1} + b e^{i psi2}| > L
    # with a = g1 T1, b = g2 T2 when cos(psi1 - psi2) > c = (L^2 - a^2 - b^2) / (2 a b): P = arccos(c) / pi
    g1, g2 = G, 2 * G
    gains = synthetic_gains(
        {
            (3000.0, "inner_radial", 3, "IF_3", "interface_Fz"): g1,
            (3000.0, "outer_radial", 3, "IF_3", "interface_Fz"): g2,
        }
    )
    spec = parse_tolerance(
        {
            "requirement": [{"lines": ["IF_*", "OF_*"], "channel": "interface_Fz", "limit": LIMIT}],
            "speeds_rpm": [3000.0],
            "wheels": 5000,
            "seed": 3,
            "ratio_points": 7,
            "surface": [
                {"surface": "inner_radial", "orders": [3, 3], "draw": "fixed", "tolerance_bounds": [1e-8, 1e-5]},
                {"surface": "outer_radial", "orders": [3, 3], "draw": "fixed", "tolerance_bounds": [1e-8, 1e-5]},
            ],
        }
    )
    result = design_tolerance(spec, gains)
    ds = result.dataset
    front = ds.tolerance.values[ds.pareto.values.astype(bool)]
    assert len(front) >= 4
    fail = ds.tolerance_fail.values[ds.pareto.values.astype(bool)]

    def meets(t):
        a, b = g1 * t[:, 0], g2 * t[:, 1]
        return 1 - np.arccos(np.clip((LIMIT**2 - a**2 - b**2) / (2 * a * b), -1, 1)) / np.pi

    # P(exceed) rises steeply once a + b > L (as the square root): the frontier is about a + b = L
    assert np.all(meets(front) >= 0.99) and np.all(meets(fail) < meets(front))
    assert (g1 * front[:, 0] + g2 * front[:, 1]) / LIMIT == pytest.approx(1.0, abs=0.01)
    for i, row in enumerate(front):  # no point of the set dominates another
        assert not np.any(np.all(np.delete(front, i, 0) >= row, axis=1))
    assert "Pareto set" in result.summary()
    ax = result.plot(kind="pareto")
    assert ax.get_xscale() == "log"


@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"requirement": [{"lines": ["IF_*"], "channel": "interface_Fz", "limt": 0.05}]},
            "tolerance.requirement[0].limt: unknown key",
        ),
        (
            {"requirement": [{"lines": ["IF_*"], "channel": "interface_Fq", "limit": 0.05}]},
            "tolerance.requirement[0].channel",
        ),
        (
            {"requirement": [{"lines": ["IF_*"], "channel": "interface_Fz", "limit": -1.0}]},
            "tolerance.requirement[0].limit",
        ),
        ({"probabilty": 0.9}, "tolerance.probabilty: unknown key"),
        ({"probability": 1.0}, "tolerance.probability"),
        ({"wheels": 50}, "tolerance.wheels"),
        (
            {"surface": [{"surface": "inner_radial", "orders": [3, 3], "tolerance_bounds": [1e-6, 1e-8]}]},
            "tolerance.surface[0].tolerance_bounds",
        ),
        (
            {"surface": [{"surface": "inner_radial", "orders": [3, 3], "tolerance_bound": [1e-8, 1e-6]}]},
            "tolerance.surface[0].tolerance_bound: unknown key",
        ),
        (
            {
                "surface": [
                    {"surface": "inner_radial", "orders": [1, 5], "tolerance_bounds": [1e-8, 1e-6]},
                    {"surface": "inner_radial", "orders": [5, 9], "name": "b", "tolerance_bounds": [1e-8, 1e-6]},
                ]
            },
            "tolerance.surface[1].orders",
        ),
    ],
)
def test_bad_tolerance_keys_are_refused_with_their_key_path(change, message):
    table = {
        "requirement": [{"lines": ["IF_*"], "channel": "interface_Fz", "limit": 0.05}],
        "speeds_rpm": [3000.0],
        "surface": [{"surface": "inner_radial", "orders": [3, 3], "tolerance_bounds": [1e-8, 1e-5]}],
        **change,
    }
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_tolerance(table)


STUDY = """
[study]
name = "tol"
seed = 5

[tolerance]
speeds_rpm = [3000.0]
wheels = 4000
verify_wheels = 4
requirement = [{lines = ["IF_*", "OF_*"], channel = "interface_Fz", limit = 0.05}]

[[tolerance.surface]]
surface = "inner_radial"
orders = [3, 3]
tolerance_bounds = [1e-8, 1e-5]
"""


def test_study_file_takes_a_tolerance_table_and_a_bad_key_names_its_path():
    assert parse_study(STUDY).name == "tol"  # a recognised top-level table of a study file
    spec = parse_tolerance_study(STUDY, "tol.toml")
    assert spec.seed == 5 and spec.study.name == "tol" and spec.variables[0].name == "inner_radial_3_3"
    with pytest.raises(ValueError, match=r"tol.toml: tolerance.surface\[0\].draw"):
        parse_tolerance_study(STUDY.replace("orders = [3, 3]", 'orders = [3, 3]\ndraw = "gauss"'), "tol.toml")
    with pytest.raises(ValueError, match="tolerance: is required"):
        parse_tolerance_study(STUDY.split("[tolerance]")[0], "tol.toml")
    with pytest.raises(ValueError, match=r"tolerance.requirement\[0\].lines\[0\] = 'BS_\*' matches no line"):
        design_tolerance(parse_tolerance_study(STUDY.replace('"IF_*", "OF_*"', '"BS_*"')), synthetic_gains(ONE_LINE))


def test_verification_hook_corrects_the_answer():
    spec = parse_tolerance_study(STUDY)
    asked = []

    def fake_balance(params):  # the first order's line, 10 % larger
        asked.extend(params)
        amp = np.zeros((len(params), len(PEAKS), len(CHANNELS)))
        for k, p in enumerate(params):
            amp[k, PEAKS.index("IF_3"), CHANNELS.index("interface_Fz")] = (
                1.1 * G * sum(h.amplitude for h in p.waviness.inner_radial if h.order == 3)
            )
        return xr.Dataset(
            {"peak_amplitude": (("config", "peak", "channel"), amp)}, coords={"peak": PEAKS, "channel": CHANNELS}
        )

    ds = design_tolerance(spec, synthetic_gains(ONE_LINE), verify=fake_balance).dataset
    assert len(asked) == 4 and all(p.operation.speed_rpm == 3000.0 for p in asked)
    assert float(ds.verify_ratio_median[0]) == pytest.approx(1.1)
    assert float(ds.verify_deviation[0]) == pytest.approx(0.1)
    assert float(ds.tolerance_corrected[0, 0]) == pytest.approx(float(ds.tolerance[0, 0]) / 1.1)


def _line_dataset(params, factor, **extra):
    """peak_amplitude (config, peak, channel): IF_3 on interface_Fz = factor G A_3, OF_3 on interface_Fx
    = factor G A_3 / 100 (a weak line); ``extra`` variables as given."""
    amp = np.zeros((len(params), len(PEAKS), len(CHANNELS)))
    for k, p in enumerate(params):
        a = sum(h.amplitude for h in p.waviness.inner_radial if h.order == 3)
        amp[k, PEAKS.index("IF_3"), CHANNELS.index("interface_Fz")] = factor * G * a
        amp[k, PEAKS.index("OF_3"), CHANNELS.index("interface_Fx")] = factor * G * a / 100
    return xr.Dataset(
        {"peak_amplitude": (("config", "peak", "channel"), amp), **extra},
        coords={"peak": PEAKS, "channel": CHANNELS},
    )


def test_integrator_check_compares_the_lines_the_integrator_measures():
    spec = parse_tolerance_study(STUDY.replace("verify_wheels = 4", "verify_wheels = 4\nverify_integrator = 2"))
    assert spec.verify_integrator == 2
    integrated = []

    def fake_integrator(params):  # HB / integrator = 1.1 on IF_3; OF_3 below its 20 dB, IF_2 not separable
        integrated.extend(params)
        floor = np.full((len(params), len(PEAKS), len(CHANNELS)), 1e4)
        floor[:, PEAKS.index("OF_3")] = 5.0
        separable = np.ones((len(params), len(PEAKS)), bool)
        separable[:, PEAKS.index("IF_2")] = False
        return _line_dataset(
            params,
            1.0,
            peak_above_floor=(("config", "peak", "channel"), floor),
            peak_separable=(("config", "peak"), separable),
        )

    ds = design_tolerance(
        spec,
        synthetic_gains(ONE_LINE),
        verify=lambda params: _line_dataset(params, 1.1),
        integrate=fake_integrator,
    ).dataset
    assert len(integrated) == 2  # two wheels at the one speed: the first two the harmonic balance checked
    a = ds.attrs
    assert a["integrator_wheels"] == 2 and a["integrator_direction"] == 0
    # IF_3 compared on its one channel (nonzero amplitude), OF_3 left out (under 20 dB), IF_2 not separable
    assert a["integrator_lines"] == 2
    assert a["integrator_deviation"] == pytest.approx(0.1)
    assert a["integrator_deviation_60dB"] == pytest.approx(0.1)
    assert a["integrator_binding_deviation"] == pytest.approx(0.1)
    assert "time integrator on 2 of them" in ToleranceResult(ds).summary()
    none = design_tolerance(spec, synthetic_gains(ONE_LINE), verify=lambda params: _line_dataset(params, 1.1))
    assert "integrator_wheels" not in none.dataset.attrs


@pytest.mark.slow
def test_harmonic_balance_and_integrator_verify_a_real_answer():
    from mwa_kernels.tolerance import integrator_verifier, spec_gains, steady_verifier

    text = (
        STUDY.replace("orders = [3, 3]", "orders = [1, 4]")
        .replace("wheels = 4000", "wheels = 500")
        .replace("verify_wheels = 4", "verify_wheels = 1\nverify_integrator = 1")
        .replace('channel = "interface_Fz", limit = 0.05', 'channel = "interface_radial", limit = 0.5')
        .replace("[tolerance]", "[simulation]\nt_end = 3.0\nsettle = 2.0\n\n[tolerance]")
        # the paper's case (its phase convention, in which low inner orders make IF lines, and its outer
        # waviness, which the toleranced inner waviness leaves as it is: the integrator sees its lines)
        .replace("seed = 5", 'seed = 5\nwheel = "paper"')
    )
    spec = parse_tolerance_study(text)
    result = design_tolerance(
        spec,
        spec_gains(spec),
        verify=steady_verifier(inner_orders=8, outer_orders=8),
        integrate=integrator_verifier(spec.study, orders=8),
    )
    a = result.dataset.attrs
    assert str(result.dataset.status.values[0]) == "ok"
    assert a["integrator_wheels"] == 1 and a["integrator_lines"] > 0
    # the harmonic balance against the integrator on the lines 60 dB above its floor (docs/validation.md;
    # settle 2 s: after 0.5 s the start transient of the ~60 Hz rocking mode still leaks 5e-3 into the
    # Omega - OF_5 line at 51.6 Hz)
    assert a["integrator_deviation_60dB"] < 5e-3


def test_gain_table_is_per_micrometre():
    gains = synthetic_gains(
        {
            **ONE_LINE,
            (3000.0, "inner_radial", 2, "IF_2", "interface_Fx"): 3 * G,
            (3000.0, "inner_radial", 2, "IF_2", "interface_Fy"): 3j * G,
        }
    )
    table = gains_table(gains)
    row = table[(table.line == "IF_3") & (table.channel == "interface_Fz")]
    assert row.gain_per_um.tolist() == pytest.approx([0.1]) and row.unit.tolist() == ["N/um"]
    radial = table[(table.line == "IF_2") & (table.channel == "interface_radial")]
    assert radial.gain_per_um.tolist() == pytest.approx([0.3])
    assert "IF_2 0.3" in gains_text(gains)


def test_cli_end_to_end_on_injected_gains(capsys, tmp_path, write_study):
    gains_nc = tmp_path / "gains.nc"
    write_dataset(synthetic_gains(ONE_LINE), gains_nc)
    study = write_study(STUDY, "tol.toml")
    out, fig = tmp_path / "out.nc", tmp_path / "fig.png"
    code = main(
        ["tolerance", str(study), "--gains-from", str(gains_nc), "-o", str(out), "--plot", str(fig), "--no-verify"]
    )
    text = capsys.readouterr().out
    assert code == 0 and "binding: IF_3 on interface_Fz at 3000 rpm" in text and "tolerance" in text
    ds = read_dataset(out)
    assert float(ds.tolerance_low[0, 0]) <= LIMIT / (G * 0.99) <= float(ds.tolerance_high[0, 0])
    assert fig.stat().st_size > 1000
    assert "binding: IF_3" in ToleranceResult(ds).summary()  # the written result reads back
    assert main(["tolerance", str(study), "--gains-from", str(gains_nc), "--no-verify", "--wheels", "20"]) == 2
    assert "--wheels = 20 is too few" in capsys.readouterr().err
    csv = tmp_path / "gains.csv"
    assert main(["tolerance", "--gains", "--gains-from", str(gains_nc), "-o", str(csv)]) == 0
    assert "IF_3 0.1" in capsys.readouterr().out
    assert read_table(csv).gain_per_um.max() == pytest.approx(0.1)
    study.write_text(STUDY.replace("wheels = 4000", "wheel = 4000"))
    assert main(["tolerance", str(study), "--gains-from", str(gains_nc), "--no-verify"]) == 2
    assert "tolerance.wheel: unknown key" in capsys.readouterr().err


def test_paper_wheel_study_is_valid():
    from pathlib import Path

    from mwa_kernels.tolerance import load_tolerance_study

    spec = load_tolerance_study(str(Path(__file__).parents[1] / "studies" / "tolerance_paper_wheel.toml"))
    assert [v.surface for v in spec.variables] == ["inner_radial", "outer_radial"]
    assert spec.all_speeds == (3000.0, 5000.0)


@pytest.mark.slow
def test_end_to_end_with_the_steady_gains():
    # the paper's case: its phase convention puts inner orders 1-4 on IF lines
    spec = parse_tolerance_study(
        STUDY.replace("orders = [3, 3]", "orders = [1, 4]")
        .replace("wheels = 4000", "wheels = 500")
        .replace("seed = 5", 'seed = 5\nwheel = "paper"')
    )
    from mwa_kernels.tolerance import spec_gains

    result = design_tolerance(spec, spec_gains(spec))
    assert str(result.dataset.status.values[0]) in ("ok", "upper_bound", "infeasible")


def test_a_wheel_the_harmonic_balance_does_not_solve_is_left_out():
    spec = parse_tolerance_study(STUDY)

    def half_failing(params):
        amp = np.zeros((len(params), len(PEAKS), len(CHANNELS)))
        for k, p in enumerate(params):
            amp[k, PEAKS.index("IF_3"), CHANNELS.index("interface_Fz")] = G * p.waviness.inner_radial[0].amplitude
        return xr.Dataset(
            {"peak_amplitude": (("config", "peak", "channel"), amp), "status": ("config", np.arange(len(params)) % 2)},
            coords={"peak": PEAKS, "channel": CHANNELS},
        )

    result = design_tolerance(spec, synthetic_gains(ONE_LINE), verify=half_failing)
    ds = result.dataset
    assert int(ds.verify_failed[0]) == 2 and float(ds.verify_ratio_median[0]) == pytest.approx(1.0)
    assert "2 did not converge" in result.summary()


def test_random_order_count_imbalance_and_clopper_pearson():
    from scipy import stats

    from mwa_kernels.tolerance import binomial_interval, draw_units

    spec = parse_tolerance(
        {
            "requirement": [{"lines": ["Omega"], "channel": "interface_Fz", "limit": LIMIT}],
            "speeds_rpm": [3000.0],
            "wheels": 1000,
            "interval": "clopper-pearson",
            "surface": [
                {"surface": "inner_radial", "orders": [1, 10], "count": 3, "tolerance_bounds": [1e-9, 1e-6]},
                {"surface": "static_imbalance", "tolerance_bounds": [1e-7, 1e-3]},
            ],
        }
    )
    draws = draw_units(spec)
    orders = draws.orders[0]
    assert orders.shape == (1000, 3) and orders.min() >= 1 and orders.max() <= 10
    assert np.all(np.diff(orders, axis=1) > 0)  # distinct, sorted
    assert spec.variables[1].unit == "kg m" and spec.variables[1].name == "static_imbalance"
    ci = stats.binomtest(3, 1000).proportion_ci(confidence_level=0.95, method="exact")
    assert binomial_interval(3, 1000, 0.95, "clopper-pearson") == pytest.approx((ci.low, ci.high))
    low, high = binomial_interval(3, 1000, 0.95, "wilson")
    assert low < 0.003 < high
    with pytest.raises(ValueError, match="static_imbalance"):  # the synthetic gains have no imbalance surface
        design_tolerance(spec, synthetic_gains(ONE_LINE))


def test_exceedance_plot_draws_into_the_given_axes():
    from matplotlib.figure import Figure

    result = design_tolerance(one_line_spec(wheels=1000), synthetic_gains(ONE_LINE))
    ax = Figure().subplots()
    assert result.plot(ax=ax) is ax and ax.get_yscale() == "log" and ax.get_legend() is not None
    with pytest.raises(ValueError, match="kind = 'map'"):
        result.plot(kind="map")
    with pytest.raises(ValueError, match="two tolerances"):
        result.plot(kind="pareto")


@pytest.mark.slow
def test_the_steady_harmonic_balance_verifies_through_the_hook():
    from mwa_kernels.tolerance import steady_verifier

    spec = parse_tolerance_study(STUDY.replace("verify_wheels = 4", "verify_wheels = 2"))
    ds = design_tolerance(
        spec, synthetic_gains(ONE_LINE), verify=steady_verifier(inner_orders=4, outer_orders=4)
    ).dataset
    # the synthetic gains are not the wheel's: only that the hook ran the harmonic balance and compared
    assert int(ds.verify_wheels[0]) == 2 and int(ds.verify_failed[0]) in (0, 1, 2)


def test_cli_gains_without_a_study_or_speeds_is_one_line(capsys):
    assert main(["tolerance", "--gains"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--speeds" in err


def test_cli_gains_start_from_the_default_wheel_or_with_paper_from_the_papers_case(capsys, write_study):
    argv = ["tolerance", "--gains", "--speeds", "3000", "--orders", "2:2", "--surfaces", "inner_radial"]
    assert main(argv) == 0
    default = capsys.readouterr().out
    assert main([*argv, "--paper"]) == 0
    paper = capsys.readouterr().out

    def row(text):
        return next(line for line in text.splitlines() if "inner_radial" in line)

    # the geometric convention: inner order 2 moves no line of 12 balls; the paper's printed phases put it on IF_1
    assert "IF_1" not in row(default) and row(paper).count("IF_1") == 3
    # a study names its own wheel
    assert main(["tolerance", str(write_study(STUDY, "tol.toml")), "--paper"]) == 2
    assert "--paper applies to --gains without a study" in capsys.readouterr().err


def test_bands_of_one_surface_are_separate_tolerances_and_one_wheel_in_the_check():
    gains = synthetic_gains({**ONE_LINE, (3000.0, "inner_radial", 1, "IF_1", "interface_Fz"): G})
    spec = parse_tolerance(
        {
            "requirement": [{"lines": ["IF_*"], "channel": "interface_Fz", "limit": LIMIT}],
            "speeds_rpm": [3000.0],
            "wheels": 2000,
            "ratio_points": 3,
            "verify_wheels": 2,
            "surface": [
                {"surface": "inner_radial", "name": "low", "orders": [1, 2], "tolerance_bounds": [1e-8, 1e-5]},
                {"surface": "inner_radial", "name": "high", "orders": [3, 3], "tolerance_bounds": [1e-8, 1e-5]},
            ],
        }
    )
    seen = []

    def check(params):
        seen.extend(sorted(h.order for h in p.waviness.inner_radial) for p in params)
        return xr.Dataset(
            {"peak_amplitude": (("config", "peak", "channel"), np.zeros((len(params), len(PEAKS), 5)))},
            coords={"peak": PEAKS, "channel": CHANNELS},
        )

    from mwa_kernels import Parameters

    ds = design_tolerance(spec, gains, verify=check, base=Parameters.paper()).dataset
    assert list(ds.variable.values) == ["low", "high"] and ds.sizes["direction"] == 5
    assert seen and all(orders == [1, 2, 3] for orders in seen)
    on_front = ds.pareto.values.astype(bool)
    assert on_front.any() and np.all(ds.verify_ratio_median.values[on_front] == 0.0)  # the fake sees no line
    assert np.all(np.isnan(ds.verify_ratio_median.values[~on_front]))  # a dominated ratio is never an answer


def test_the_stages_of_a_design_import_each_other_one_way():
    # spec -> coverage -> draw -> line model -> search -> verify -> assemble: no module of tolerance/
    # reaches back to one that reaches it, directly or through any third module (in the package or not)
    import itertools

    import grimp  # import-linter's graph builder, a test dependency

    graph = grimp.build_graph("mwa_kernels")
    modules = sorted(m for m in graph.modules if m.startswith("mwa_kernels.tolerance."))
    both = [
        (a, b) for a, b in itertools.combinations(modules, 2) if graph.chain_exists(a, b) and graph.chain_exists(b, a)
    ]
    assert "mwa_kernels.tolerance._search" in modules and "mwa_kernels.tolerance._spec" in modules
    assert both == []
    assert graph.chain_exists("mwa_kernels.tolerance._search", "mwa_kernels.tolerance._line_model")

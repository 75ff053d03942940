"""The line analysis of a response (docs/lines.md): the catalogue holds only the lines a configuration's
sources can make, amplitudes are fitted at the kinematic frequencies without leakage, and a study can
ask for the window that separates its lines."""

import dataclasses

import numpy as np
import pytest

import mwa_kernels as mk
from mwa_kernels.dynamics import simulate
from mwa_kernels.spectra import amplitude_spectrum, analyse_lines, identify_peaks, line_catalogue, wheel_line_catalogue
from mwa_kernels.study import parse_study, prepare_design, resolve_window

P = mk.Parameters.paper()
SMOOTH = P.replace(waviness=mk.Waviness.smooth())


def _possible(params):
    lines = wheel_line_catalogue([params])
    return {str(n) for n, ok in zip(lines.peak.values, lines.line_possible.values[0]) if ok}


def test_smooth_bearings_make_only_the_imbalance_lines():
    assert _possible(SMOOTH) == {"Omega", "2Omega"}
    quiet = SMOOTH.replace(wheel=dataclasses.replace(P.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))
    assert _possible(quiet) == set()


def test_geometric_selection_rules_of_race_waviness():
    geometric = P.with_values("model", waviness_phase="geometric")

    def one(surface, order):
        return geometric.replace(waviness=mk.Waviness(**{surface: [mk.Harmonic(order, 1e-7)]}))

    # inner race (fixed), 12 balls: order 11 or 13 -> radial line at 12 f_c; order 12 -> axial 12 f_c;
    # an order far from a multiple of N_b makes no waviness line at all
    for order in (11, 12, 13):
        assert "IF_12" in _possible(one("inner_radial", order)), order
    assert _possible(one("inner_radial", 5)) == {"Omega", "2Omega"}
    # outer race (turning): order 12 -> axial line at 12 f_o; order 11 -> radial at |f_c - 11 f_o|
    assert "OF_12" in _possible(one("outer_radial", 12))
    assert "Omega-OF_12" in _possible(one("outer_radial", 11))
    # ... and OF_12 only through the product with the imbalance whirl (second order, (11 + 1) f_o)
    assert "OF_12" in _possible(one("outer_radial", 11))
    quiet = one("outer_radial", 11)
    quiet = quiet.replace(wheel=dataclasses.replace(quiet.wheel, static_imbalance=0.0, dynamic_imbalance=0.0))
    assert _possible(quiet) == {"Omega-OF_12"}


def test_paper_phase_puts_inner_order_n_at_the_previous_cage_harmonic():
    paper = P.replace(waviness=mk.Waviness(inner_radial=[mk.Harmonic(5, 1e-7)]))
    possible = _possible(paper)
    assert "IF_4" in possible and "IF_5" not in possible  # (n - 1) f_c: the printed phase lacks the order
    assert not any(name.startswith("OF_") for name in possible)


def test_ball_waviness_makes_spin_lines_and_ball_to_ball_differences_break_the_symmetry():
    ball = P.replace(waviness=mk.Waviness(ball=[mk.Harmonic(2, 1e-7)]))
    assert "BS_2" in _possible(ball) and "IF_1" not in _possible(ball)
    varied = P.replace(
        waviness=mk.Waviness(ball=[mk.Harmonic(2, 1e-7)], ball_phase_offsets=list(np.linspace(0, 3, 12)))
    )
    assert "IF_1" in _possible(varied)  # a once-per-cage pattern survives the sum over unequal balls


def test_the_catalogue_keeps_exactly_the_lines_reachable_lines_lists_on_random_wheels():
    """possible_lines compares integer keys of the lattice points; reachable_lines keeps them as tuples."""
    from mwa_kernels.spectra import reachable_lines

    rng = np.random.default_rng(5)
    wheels = []
    for k in range(12):
        surfaces = {
            s: [mk.Harmonic(int(o), 1e-7, 0.3) for o in rng.choice(np.arange(1, 40), 4, replace=False)]
            for s in ("inner_radial", "outer_radial", "inner_axial", "ball")
        }
        if k % 3 == 2:  # ball-to-ball differences: every per-ball order counts
            surfaces["ball_phase_offsets"] = list(rng.uniform(0, 6, P.bearing.n_balls))
        wheels.append(
            P.replace(waviness=mk.Waviness(**surfaces)).with_values(
                "model", waviness_phase=("paper", "geometric")[k % 2]
            )
        )
    lines = wheel_line_catalogue(wheels, inner_orders=60, outer_orders=60, spin_orders=8)
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], 1)
    kinematic = np.isin(lines.peak_kind.values, ("natural", "extra"), invert=True)
    for c, p in enumerate(wheels):
        reach = reachable_lines(p)
        canonical = [tuple(x if x[np.flatnonzero(x)[0]] > 0 else -x) for x in lattice[kinematic]]
        expected = np.array([x in reach for x in canonical])
        assert 5 < expected.sum() < expected.size - 5  # both kinds of line are tested
        np.testing.assert_array_equal(lines.line_possible.values[c][kinematic], expected)


@pytest.fixture(scope="module")
def smooth_600():
    """Smooth bearings at 600 rpm, a 1.5 s window after 0.5 s settling (the run-up case where the
    flat-top reading of IF_2, 1.9 Hz from Omega, read Omega's main lobe)."""
    ds = simulate(SMOOTH, speed_rpm=[600.0], t_end=2.0, waviness=False)
    assert int(ds.status[0]) == 0
    return ds.channels.sel(time=slice(0.5 - 1e-12, None))


@pytest.mark.slow
def test_a_smooth_bearing_run_shows_no_waviness_line_above_the_floor_even_if_asked_for(smooth_600):
    kin = mk.ball_kinematics(P.bearing, P.material, 600.0)
    hz = 1 / (2 * np.pi)
    # every race and spin line, the sources ignored (the combinations left out: Omega - OF_5 lies 3 % from
    # Omega, which no window of this length separates)
    full = line_catalogue(
        kin.speed_rad_s * hz, kin.cage_speed_rad_s * hz, kin.spin_speed_rad_s * hz, combinations=False
    )
    analysis = analyse_lines(smooth_600, full, max_frequency_hz=1000.0).sel(channel="interface_Fy").isel(config=0)
    assert float(analysis.peak_amplitude.sel(peak="Omega")) == pytest.approx(
        SMOOTH.wheel.static_imbalance * (2 * np.pi * 10) ** 2, rel=0.01
    )
    omega = SMOOTH.wheel.static_imbalance * (2 * np.pi * 10) ** 2  # N: quasi-static, 10 Hz against 90 Hz
    waviness = [str(n) for n, k in zip(full.peak.values, full.peak_kind.values) if k in ("inner", "outer", "spin")]
    fitted = analysis.sel(peak=waviness)
    assert int(fitted.peak_found.sum()) >= 20
    # IF_2 and OF_3, 0.33 Hz apart, are one fitted group 1.9 Hz from Omega: at the floor, like every other
    assert str(fitted.peak_unresolved_with.sel(peak="IF_2").values) == "OF_3"
    found = fitted.peak_found.values
    # the smooth run is a pure Omega tone to round-off (its floor is ~1e-16 N): what the fit reads at the
    # waviness lines is that round-off and the bearing's weak nonlinearity, not Omega's leakage
    assert np.all(fitted.peak_amplitude.values[found] < 1e-9 * omega)
    # the flat-top spectrum reads IF_2 off Omega's main lobe: the defect the fit removes
    spectrum = amplitude_spectrum(smooth_600, window="flattop")
    read = identify_peaks(spectrum, full).sel(channel="interface_Fy").isel(config=0)
    assert float(read.peak_amplitude.sel(peak="IF_2")) > 0.1 * omega


@pytest.mark.slow
def test_with_the_sources_catalogue_omega_is_never_unresolved_with_a_line_that_cannot_exist(smooth_600):
    lines = wheel_line_catalogue([SMOOTH.with_values("operation", speed_rpm=600.0)], waviness=False)
    analysis = analyse_lines(smooth_600, lines, max_frequency_hz=1000.0).isel(config=0)
    assert (
        bool(analysis.peak_separable.sel(peak="Omega"))
        and str(analysis.peak_unresolved_with.sel(peak="Omega").values) == ""
    )
    assert int(analysis.peak_found.sum()) == 2  # Omega and 2 Omega
    assert float(analysis.peak_amplitude.sel(peak="Omega", channel="interface_Fy")) == pytest.approx(
        SMOOTH.wheel.static_imbalance * (2 * np.pi * 10) ** 2, rel=0.01
    )
    # the full catalogue would tie Omega to Omega-OF_5, 3 % away, a line smooth bearings cannot make
    kin = mk.ball_kinematics(P.bearing, P.material, 600.0)
    hz = 1 / (2 * np.pi)
    full = line_catalogue(kin.speed_rad_s * hz, kin.cage_speed_rad_s * hz, kin.spin_speed_rad_s * hz)
    tied = analyse_lines(smooth_600, full, max_frequency_hz=1000.0).isel(config=0)
    assert not bool(tied.peak_separable.sel(peak="Omega"))


@pytest.mark.slow
def test_paper_case_line_amplitudes_do_not_depend_on_the_window_once_it_separates_them():
    ds = simulate(P, speed_rpm=[5000.0], t_end=4.5)
    lines = wheel_line_catalogue([P])
    strong = ["Omega", "IF_2", "IF_3", "IF_4", "IF_5", "Omega-OF_9", "Omega-OF_10"]
    results = []
    for start, stop in ((1.5, 2.5), (2.5, 4.5)):
        window = ds.channels.sel(time=slice(start - 1e-12, stop - 1e-9))
        a = analyse_lines(window, lines, max_frequency_hz=1000.0).isel(config=0).sel(peak=strong)
        assert a.peak_separable.all()
        results.append(a.peak_amplitude.sel(channel=["bearing_Fy", "interface_Fy", "interface_Mx"]).values)
    np.testing.assert_allclose(results[0], results[1], rtol=2e-3)


STUDY = """
[study]
name = "window"
wheel = "paper"
[base.operation]
speed_rpm = 3000.0
[simulation]
settle = 0.2
{window}
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = [1000.0, 3000.0]
"""


def test_a_study_can_ask_for_the_window_that_separates_its_lines_and_is_warned_when_too_short():
    spec = parse_study(STUDY.format(window='window = "separate"'))
    resolved, warnings = resolve_window(spec, prepare_design(spec))
    # the closest distinct lines of the paper case are |2 f_c - 3 f_o| = 0.0326 f apart: at 1000 rpm
    # 0.544 Hz, so 1 / 0.544 Hz = 1.84 s
    kin = mk.ball_kinematics(P.bearing, P.material, 1000.0)
    gap = abs(2 * kin.cage_speed_rad_s - 3 * (kin.speed_rad_s - kin.cage_speed_rad_s)) / (2 * np.pi)
    assert resolved.simulation["window"] == pytest.approx(1 / gap, abs=2 / 5000.0) and not warnings
    assert resolved.simulation["t_end"] == pytest.approx(0.2 + resolved.simulation["window"])
    short = parse_study(STUDY.format(window="t_end = 1.0"))
    _, warnings = resolve_window(short, prepare_design(short))
    assert len(warnings) == 1 and "needs 1.84 s" in warnings[0]
    with pytest.raises(ValueError, match="simulation.window"):
        parse_study(STUDY.format(window='window = "separate"\nt_end = 2.0'))


@pytest.mark.slow
def test_simulate_command_writes_the_psd_and_its_integral_is_the_variance(tmp_path, capsys):
    import json

    from mwa_kernels.cli import main
    from mwa_kernels.io import read_dataset  # the file splits the channels by unit (io/_cf.py)

    out = tmp_path / "run.nc"
    argv = ["simulate", "--paper", "--speed", "4000", "--t-end", "1.2", "--settle", "0.2", "--psd", "-o", str(out)]
    assert main([*argv, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["configs"][0]
    for name, channel in summary["channels"].items():
        # Parseval on the settled window of a real run: the Welch PSD integrates to the variance
        assert channel["rms_from_psd"] == pytest.approx(channel["rms"], rel=0.01), name
        assert channel["omega_amplitude"] > 0 and "Omega" in channel["lines"]
    ds = read_dataset(out)
    assert ds.psd.dims == ("config", "psd_frequency", "channel")
    assert ds.psd.attrs["method"].lower().startswith("welch") and "nperseg" in ds.psd.attrs
    assert ds.cumulative_rms.dims == ds.psd.dims
    import matplotlib

    matplotlib.use("Agg")  # the test's choice; the library never picks a backend
    from mwa_kernels.plotting import plot_psd

    figure = plot_psd(ds, 0, "interface_Fy", path=tmp_path / "psd.png")
    assert len(figure.axes) == 2 and (tmp_path / "psd.png").stat().st_size > 10_000

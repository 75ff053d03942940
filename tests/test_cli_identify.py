"""``mwa identify`` (mwa_kernels/_cli_identify.py) and its figure (plotting/_identify.py): the figure and
the summary from a REPORT dataset built here in the layout of identify_wheel's report, the arguments
and outputs refused before any work (one line, exit 2), and the command on a synthetic campaign."""

import matplotlib
import numpy as np
import pytest
import xarray as xr

from mwa_kernels._cli_identify import summary_text
from mwa_kernels.plotting import plot_identification

SPEEDS = np.array([1500.0, 2400.0, 3300.0, 4200.0])
PEAKS = ["Omega", "IF_3", "OF_4", "Omega-OF_4", "IF_5", "OF_6"]
CHANNELS = ["interface_Fx", "interface_Fy", "interface_Mx"]
# (estimate, standard uncertainty, unit, observable)
PARAMETERS = {
    "inner_radial_3": (1.2e-7, 3e-9, "m", True),
    "inner_radial_5": (4.0e-8, 2e-9, "m", True),
    "inner_radial_7": (1.0e-10, 1.5e-9, "m", True),  # observable, consistent with zero
    "outer_radial_4": (8.0e-8, 4e-9, "m", True),
    "outer_radial_6": (np.nan, np.nan, "m", False),
    "static_imbalance": (2.0e-6, 5e-8, "kg m", True),
    "dynamic_imbalance": (1.0e-7, 8e-9, "kg m^2", True),
}
# the amplitude [N] of each line in interface_Fy at the first speed, growing with the speed squared; OF_6
# stays under its floor
SCALE = {"Omega": 0.5, "IF_3": 0.08, "OF_4": 0.2, "Omega-OF_4": 0.01, "IF_5": 0.03, "OF_6": 1e-5}
FLOOR = 1e-4


def _report() -> xr.Dataset:
    """A REPORT dataset in the layout of identify_wheel's (docs: notes of the interface): four records,
    six lines, three channels, seven parameters."""
    rng = np.random.default_rng(3)
    growth = (SPEEDS / SPEEDS[0])[:, None, None] ** 2
    base = np.array([SCALE[p] for p in PEAKS])[None, :, None] * np.array([1.0, 1.0, 0.05])[None, None, :]
    predicted = base * growth
    noise = 1 + 0.02 * rng.standard_normal(predicted.shape)
    measured = predicted * noise
    floor = np.full(predicted.shape, FLOOR)
    residual = (measured - predicted) / (0.02 * predicted)
    residual[:, PEAKS.index("OF_6")] = np.nan
    names = list(PARAMETERS)
    estimate = np.array([v[0] for v in PARAMETERS.values()])
    sigma = np.array([v[1] for v in PARAMETERS.values()])
    observable = np.array([v[3] for v in PARAMETERS.values()])
    adequacy = np.sqrt(np.mean(np.nan_to_num(residual) ** 2, axis=(0, 2)))
    adequacy[PEAKS.index("OF_6")] = np.nan  # never above its floor
    adequacy[PEAKS.index("Omega-OF_4")] = 4.5  # a line the model does not explain
    rcd, pk, ch = ("record",), ("record", "peak"), ("record", "peak", "channel")
    per_channel = {"units_by_channel": "channel_unit"}
    return xr.Dataset(
        {
            "speed_rpm_stated": (rcd, SPEEDS * 1.003, {"units": "rpm"}),
            "speed_standard_uncertainty": (rcd, np.full(SPEEDS.size, 0.05), {"units": "rpm"}),
            "record_name": (rcd, [f"run_{s:.0f}rpm.csv" for s in SPEEDS]),
            "record_sha256": (rcd, ["0" * 64] * SPEEDS.size),
            "line_frequency": (pk, SPEEDS[:, None] / 60 * np.arange(1, len(PEAKS) + 1), {"units": "Hz"}),
            "measured_amplitude": (ch, measured, per_channel),
            "measured_floor": (ch, floor, per_channel),
            "predicted_amplitude": (ch, predicted, per_channel),
            "normalised_residual": (ch, residual, {"units": "1"}),
            "line_adequacy": (("peak",), adequacy, {"units": "1"}),
            "estimate": (("parameter",), estimate, {"units_by_parameter": "parameter_unit"}),
            "standard_uncertainty": (("parameter",), sigma, {"units_by_parameter": "parameter_unit"}),
            "observable": (("parameter",), observable),
            "correlation": (("parameter", "parameter_other"), np.eye(len(names)), {"units": "1"}),
        },
        coords={
            "speed_rpm": (rcd, SPEEDS, {"units": "rpm"}),
            "peak": PEAKS,
            "channel": CHANNELS,
            "channel_unit": (("channel",), ["N", "N", "N m"]),
            "parameter": names,
            "parameter_other": names,
            "parameter_unit": (("parameter",), [v[2] for v in PARAMETERS.values()]),
        },
        attrs={
            "campaign_name": "wheel A acceptance",
            "unobservable": "outer_radial_6: no line above its floor at any tested speed",
        },
    )


@pytest.fixture(scope="module")
def report():
    return _report()


# ----------------------------------------------------------------------------- the figure


def test_the_figure_draws_the_strongest_lines_measured_and_predicted(report):
    fig = plot_identification(report, top=3)
    ax_lines, ax_spectrum = fig.axes[:2]
    predicted = [line for line in ax_lines.get_lines() if line.get_gid() == "predicted"]
    # the strongest three in interface_Fy (the default channel): Omega, OF_4, IF_3
    assert [line.get_label().split()[0] for line in predicted] == ["Ω", "OF₄", "IF₃"]
    omega = report.sel(peak="Omega", channel="interface_Fy")
    np.testing.assert_allclose(predicted[0].get_ydata(), omega.predicted_amplitude.values)
    np.testing.assert_allclose(predicted[0].get_xdata(), SPEEDS)
    measured = [line for line in ax_lines.get_lines() if line.get_gid() == "measured"]
    np.testing.assert_allclose(measured[0].get_ydata(), omega.measured_amplitude.values)
    assert ax_lines.get_yscale() == "log" and "[N]" in ax_lines.get_ylabel()
    assert "adequacy" in predicted[0].get_label()


def test_a_line_at_its_floor_is_drawn_at_the_floor_and_never_ranked_strongest(report):
    fig = plot_identification(report, top=6, channel="interface_Fx")
    ax_lines = fig.axes[0]
    labels = [line.get_label() for line in ax_lines.get_lines() if line.get_gid() == "predicted"]
    assert len(labels) == 5 and not any(label.startswith("OF₆") for label in labels)
    weak = report.isel(peak=slice(0, 5)).assign(
        measured_amplitude=report.measured_amplitude.where(report.record != 0, FLOOR / 2)
    )
    floors = [line for line in plot_identification(weak, top=1).axes[0].get_lines() if line.get_gid() == "floor"]
    assert len(floors) == 1
    np.testing.assert_allclose(floors[0].get_xdata(), SPEEDS[:1])
    np.testing.assert_allclose(floors[0].get_ydata(), [FLOOR])


def test_the_spectrum_has_each_estimate_with_its_uncertainty_bar(report):
    fig = plot_identification(report)
    ax = fig.axes[1]
    bars = {c.lines[0].get_gid(): c for c in ax.containers}
    assert set(bars) == {"estimate-inner_radial", "estimate-outer_radial"}
    inner = bars["estimate-inner_radial"]
    x, y = inner.lines[0].get_data()
    np.testing.assert_allclose(np.round(x), [3, 5, 7])
    np.testing.assert_allclose(y, [0.12, 0.04, 0.0001])  # um: the package's readable unit
    (segments,) = [c.get_segments() for c in inner.lines[2]]
    np.testing.assert_allclose([s[1][1] - s[0][1] for s in segments], [0.006, 0.004, 0.003])  # 2 x sigma [um]
    assert "[um]" in ax.get_ylabel()
    (hidden,) = [line for line in ax.get_lines() if line.get_gid() == "unobservable-outer_radial"]
    np.testing.assert_allclose(np.round(hidden.get_xdata()), [6])
    (box,) = [t for t in ax.texts if t.get_gid() == "wheel-estimates"]
    assert "U_s = 2 ± 0.05 g mm" in box.get_text() and "U_d = 1 ± 0.08 g cm^2" in box.get_text()


def test_the_figure_draws_on_given_axes_or_in_a_given_figure_and_saves(report, tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(1, 2)
    assert plot_identification(report, ax=axes) is fig
    assert len(fig.axes) == 2 and axes[0].get_lines()
    other = Figure()
    sub = other.subfigures(1, 2)[1]
    plot_identification(report, fig=sub)
    assert len(other.axes) == 2
    path = tmp_path / "identified.png"
    plot_identification(report, path=path)
    assert path.read_bytes()[:4] == b"\x89PNG"
    assert matplotlib.get_backend()  # untouched: the library chooses none


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"top": 0}, "top = 0 is out of range"),
        ({"top": 2.5}, "top = 2.5 is out of range"),
        ({"channel": "bearing_Fy"}, "channel = 'bearing_Fy' is not in the report"),
        ({"ax": "axes"}, "ax = 'axes' is not valid: must be two matplotlib Axes"),
    ],
)
def test_bad_figure_arguments_are_refused(report, kwargs, message):
    with pytest.raises(ValueError, match=message):
        plot_identification(report, **kwargs)


def test_only_a_report_is_drawn(report):
    from matplotlib.figure import Figure

    with pytest.raises(ValueError, match="report is a dict: must be the REPORT dataset"):
        plot_identification({})
    with pytest.raises(ValueError, match=r"report lacks \['estimate'"):
        plot_identification(report.drop_vars("estimate"))
    fig = Figure()
    with pytest.raises(ValueError, match="ax and fig are both given"):
        plot_identification(report, ax=fig.subplots(1, 2), fig=fig)


# ----------------------------------------------------------------------------- the summary


def test_the_summary_gives_each_estimate_with_uncertainty_and_unit(report):
    text = summary_text(report, timings={"read": 0.5, "lines": 1.25, "identification": 10.0})
    assert "'wheel A acceptance': 4 records, 1500-4200 rpm" in text
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines() if line.startswith("  ") and line.split()}
    assert rows["inner_radial_3"] == ["0.12", "0.003", "um", "2.5", "%"]
    assert rows["static_imbalance"] == ["2", "0.05", "g", "mm", "2.5", "%"]
    assert rows["dynamic_imbalance"][:4] == ["1", "0.08", "g", "cm^2"]
    assert "within 2 standard uncertainties of zero (not in the wheel): inner_radial_7" in text
    assert "inner_radial_7 " not in text.split("observable but")[0]  # listed, not as an estimate
    assert "not observable:\n  outer_radial_6: no line above its floor" in text
    assert "worst-fitting lines" in text and "Omega-OF_4 4.5" in text.splitlines()[-3]
    assert text.endswith("time: 11.8 s (read 0.5 s, lines 1.2 s, identification 10.0 s)")


# ----------------------------------------------------------------------------- the command's arguments


@pytest.fixture
def campaign_file(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text('[campaign]\nname = "x"\n')
    return path


@pytest.mark.parametrize(
    "argv, message",
    [
        (["-o", "wheel.txt"], "-o wheel.txt: the identified wheel is a parameter file (TOML): name it IDENTIFIED.toml"),
        (["-o", "w.toml", "--report", "r.csv"], "--report r.csv: the report is a NetCDF dataset: name it REPORT.nc"),
        (["-o", "w.toml", "--plot", "f.txt"], "--plot f.txt: not a figure file: name it FIG.png"),
        (["-o", "w.toml", "--orders", "5:2"], "--orders '5:2' is out of range"),
        (["-o", "w.toml", "--surfaces", ","], "--surfaces ',' is empty"),
        (["-o", "w.toml", "--max-drift", "0"], "--max-drift = 0 is out of range"),
        (["-o", "w.toml", "--top", "3"], "--channel and --top set the figure: they need --plot FIG.png"),
        (["-o", "w.toml", "--plot", "f.png", "--top", "0"], "--top = 0 is out of range"),
        (["-o", "campaign.toml"], "-o campaign.toml: is campaign.toml, an input of this command"),
        (["-o", "out"], "-o out: the identified wheel is a parameter file"),
    ],
)
def test_bad_arguments_are_one_line_before_any_work(mwa, campaign_file, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = mwa("identify", campaign_file.name, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("mwa: error: ") and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["campaign.toml"]


def test_an_output_that_is_a_folder_and_a_missing_campaign_are_one_line(mwa, campaign_file, tmp_path):
    (tmp_path / "out.toml").mkdir()
    code, _, err = mwa("identify", campaign_file, "-o", tmp_path / "out.toml")
    assert code == 2 and err.count("\n") == 1 and "out.toml" in err
    code, _, err = mwa("identify", tmp_path / "none.toml", "-o", tmp_path / "w.toml")
    assert code == 2 and err.count("\n") == 1 and "none.toml" in err
    code, _, err = mwa("identify", campaign_file)
    assert code == 2 and "-o/--output" in err


def test_the_help_says_what_each_output_holds(capsys):
    from mwa_kernels.cli import main

    with pytest.raises(SystemExit) as done:
        main(["identify", "--help"])
    assert done.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for phrase in (
        "-o IDENTIFIED.toml, a complete parameter file",
        "--report REPORT.nc (CF NetCDF): per record the estimated speed",
        "their correlation matrix; the provenance (the campaign file and its sha256, each record's sha256",
        "--plot FIG.png: measured against predicted line amplitudes",
        "the worst-fitting lines and the time taken",
    ):
        assert phrase in out, phrase


# ----------------------------------------------------------------------------- a campaign's own files


@pytest.fixture
def small_campaign(tmp_path):
    """A campaign of one NetCDF record at 1500 rpm (1.2 s of interface_Fx and interface_Fy, noisy) and its
    wheel file beside it."""
    from mwa_kernels import Parameters, parameters_to_toml
    from mwa_kernels.io._records import write_record_columns

    rng = np.random.default_rng(1)
    t = np.arange(0.0, 1.2, 1 / 2000)
    loads = {name: 0.3 * np.sin(2 * np.pi * 25.0 * t + k) for k, name in enumerate(("Fx", "Fy"))}
    write_record_columns(
        tmp_path / "run_1500rpm.nc",
        {"t": t, **{k: v + 0.01 * rng.standard_normal(t.size) for k, v in loads.items()}},
    )
    (tmp_path / "wheel.toml").write_text(parameters_to_toml(Parameters()))
    path = tmp_path / "campaign.toml"
    path.write_text(
        '[campaign]\nname = "small"\nwheel = "wheel.toml"\n'
        "[campaign.channels]\n"
        'time = { column = "t", unit = "s" }\n'
        'interface_Fx = { column = "Fx", unit = "N" }\n'
        'interface_Fy = { column = "Fy", unit = "N" }\n'
        '[[record]]\npath = "run_1500rpm.nc"\nspeed_rpm = 1500\n'
    )
    return path


@pytest.mark.parametrize(
    "argv, named",
    [(["-o", "wheel.toml"], "-o wheel.toml: is "), (["-o", "w.toml", "--report", "run_1500rpm.nc"], "--report run_")],
)
def test_the_campaigns_wheel_file_and_records_are_never_overwritten(mwa, small_campaign, monkeypatch, argv, named):
    monkeypatch.chdir(small_campaign.parent)
    before = {p.name: p.read_bytes() for p in small_campaign.parent.iterdir()}
    code, out, err = mwa("identify", "campaign.toml", *argv)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert named in err and "an input of this command" in err, err
    assert {p.name: p.read_bytes() for p in small_campaign.parent.iterdir()} == before


def test_disturbance_on_a_campaign_refuses_what_it_cannot_fit(mwa, small_campaign, tmp_path):
    code, out, err = mwa("disturbance", small_campaign, "--family", "radial_moment")
    assert code == 2 and err.count("\n") == 1, err
    assert "--family radial_moment needs the channels ['interface_Mx', 'interface_My']" in err
    assert "lacks ['interface_Mx', 'interface_My'] (it has ['interface_Fx', 'interface_Fy'])" in err
    code, out, err = mwa("disturbance", tmp_path / "runup.nc", "--config", tmp_path / "wheel.toml")
    assert code == 2 and "--config" in err and "a run-up result is the model's own lines" in err, err
    wheel = small_campaign.parent / "wheel.toml"
    before = wheel.read_bytes()
    code, out, err = mwa("disturbance", small_campaign, "-o", wheel)
    assert code == 2 and err.count("\n") == 1 and f"-o {wheel}: is {wheel}, an input of this command" in err, err
    assert wheel.read_bytes() == before


# ----------------------------------------------------------------------------- the command on a campaign


@pytest.fixture(scope="module")
def synthetic_campaign(tmp_path_factory):
    """A synthetic campaign of the example wheels (identify.example_wheels: 3 harmonics on each race, the
    imbalances and preload off the drawing's) at three speeds, 1.2 s records at 5 kHz, 1 % noise."""
    from mwa_kernels.identify._synthetic import example_wheels, make_campaign

    built, drawing = example_wheels()
    folder = tmp_path_factory.mktemp("campaign")
    return make_campaign(folder, built, drawing, [1500.0, 3000.0, 4500.0], duration_s=1.2, seed=4)


def test_identify_writes_the_wheel_the_report_and_the_figure(mwa, synthetic_campaign, tmp_path):
    import hashlib

    import mwa_kernels as mk

    out, report_path, fig = tmp_path / "identified.toml", tmp_path / "report.nc", tmp_path / "fig.png"
    # first order, the drawing's preload: the fast path (the refinement is identify_wheel's tests')
    argv = ["identify", synthetic_campaign, "-o", out, "--report", report_path, "--plot", fig]
    code, text, err = mwa(*argv, "--no-refine", "--no-preload")
    assert code == 0, err
    assert f"wrote {out}" in err and f"wrote {report_path}" in err and f"wrote {fig}" in err
    assert "'synthetic campaign': 3 records" in text and "time: " in text and "not observable:" in text
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines() if line.startswith("  ") and line.split()}
    truth = mk.load_parameters(synthetic_campaign.parent / "truth.toml")
    for surface in ("inner_radial", "outer_radial"):
        for h in getattr(truth.waviness, surface):
            assert rows[f"{surface}_{h.order}"][2] == "um"
    # the identified wheel is a parameter file that every command loads; the report is the result's
    identified = mk.load_parameters(out)
    report = mk.io.read_dataset(report_path)
    for surface in ("inner_radial", "outer_radial"):
        written = {h.order: h.amplitude for h in getattr(identified.waviness, surface)}
        assert set(written) >= {h.order for h in getattr(truth.waviness, surface)}
        for order, amplitude in written.items():
            assert amplitude == pytest.approx(float(report.estimate.sel(parameter=f"{surface}_{order}")), rel=1e-4)
    assert (
        identified.operation.preload == mk.load_parameters(synthetic_campaign.parent / "wheel.toml").operation.preload
    )
    code, _, err = mwa("campbell", "--config", out, "--speeds", "1000,2000", "--modes", "2")
    assert code == 0, err
    # provenance: the campaign file and its checksum, each record's, the package version
    assert report.attrs["campaign_sha256"] == hashlib.sha256(synthetic_campaign.read_bytes()).hexdigest()
    assert report.attrs["campaign_path"] == str(synthetic_campaign)
    records = dict(line.split(" ") for line in report.attrs["records_sha256"].splitlines())
    assert records == dict(zip(report.record_name.values, report.record_sha256.values))
    for name, digest in records.items():
        assert hashlib.sha256((synthetic_campaign.parent / name).read_bytes()).hexdigest() == digest
    assert report.attrs["package_version"] == mk.__version__
    import netCDF4

    with netCDF4.Dataset(report_path) as nc:  # CF: what read_dataset gives back without
        assert nc.Conventions.startswith("CF-") and "mwa identify" in nc.history and mk.__version__ in nc.source
    assert fig.read_bytes()[:4] == b"\x89PNG"
    # quiet: the summary alone
    code, text_quiet, err = mwa(*argv, "--no-refine", "--no-preload", "-q")
    assert code == 0 and "wrote" not in err and "time: " in text_quiet


def test_disturbance_on_a_campaign_puts_the_models_lines_beside_the_measured(mwa, synthetic_campaign, tmp_path):
    truth = synthetic_campaign.parent / "truth.toml"
    table = tmp_path / "table.csv"
    code, text, err = mwa("disturbance", synthetic_campaign, "--config", truth, "-o", table)
    assert code == 0, err
    assert "Empirical disturbance model" in text and "The model's lines beside the measured ones" in text
    import pandas as pd

    rows = pd.read_csv(table)
    assert {"C_model", "model_ratio"} <= set(rows.columns)
    # the truth's first-order lines are the measured ones, where a line stands clear of resonances
    omega = rows[(rows.line == "Omega") & (rows.family == "radial_force")]
    assert float(omega.model_ratio.iloc[0]) == pytest.approx(1.0, abs=0.02)
    code, text, err = mwa("disturbance", synthetic_campaign)
    assert code == 0 and "The model's lines" not in text

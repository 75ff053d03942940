"""Figure fixes of issue 15: the effect plot of a sweep with a derived coordinate, --peak refused or
honoured, no backend chosen by the library, labels that do not collide (measured with the renderer),
the ax= / axes= argument of every plotting function, the Campbell plot's range and names, and the
Monte Carlo percentile intervals and empirical CDF. Synthetic datasets (test_plotting_study.study)."""

import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.text import Text
from test_plotting_study import amplitude_grid, monte_carlo, study

from mwa_kernels._cli_plot import _one_per_value, study_figure
from mwa_kernels.cli import main
from mwa_kernels.io import write_dataset
from mwa_kernels.plotting import plot_distribution, plot_effect, plot_map, plot_spectrum, plot_waterfall
from mwa_kernels.plotting._study_common import peak_label

M_FW = 4.5  # kg: the flywheel mass of the derived coordinate static_imbalance = m_fw e


def eccentricity_sweep(eccentricity=(0.0, 1e-6, 2e-6, 3e-6)):
    """A 5000 rpm sweep of wheel.static_eccentricity carrying the derived static_imbalance = m_fw e,
    as `mwa run studies/eccentricity_sweep.toml` writes it."""
    e = np.asarray(eccentricity, float)
    ds = study(np.full(e.size, 5000.0), static_imbalance=M_FW * e + 1e-7, failed=())
    return ds.assign_coords(static_eccentricity=("config", e, {"units": "m", "long_name": "wheel.static_eccentricity"}))


def text_boxes(fig, gid):
    """The drawn boxes of the texts (without their leader lines) of ``gid``, measured by the renderer."""
    renderer = fig.canvas.get_renderer()
    fig.draw_without_rendering()
    texts = [t for ax in fig.axes for t in ax.texts if t.get_gid() == gid]
    return texts, [Text.get_window_extent(t, renderer) for t in texts]


def assert_apart(boxes):
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            meet = a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1
            assert not meet, f"labels {i} and {j} overlap: {a} and {b}"


# ----------------------------------------------------------------------------- effect plot


@pytest.mark.parametrize("n", [2, 4])
def test_effect_of_a_sweep_with_a_derived_coordinate_draws_one_bar_set_per_value(n):
    ds = eccentricity_sweep(np.linspace(0.0, 3e-6, n))
    # static_imbalance varies too, but follows static_eccentricity: it is not a second input
    assert _one_per_value(ds, "static_eccentricity").sizes["config"] == n
    fig = study_figure(ds, "effect", None, by="static_eccentricity")
    bars = fig.axes[0]
    n_peaks = len(bars.get_xticklabels())
    assert len(bars.patches) == n * n_peaks
    assert len(bars.get_legend().get_texts()) == n


def test_effect_keeps_the_base_of_an_independent_second_input(tmp_path, capsys):
    # one-at-a-time: eccentricity swept at the base preload, then preload changed at the base eccentricity
    ds = eccentricity_sweep((0.0, 1e-6, 2e-6, 0.0))
    ds = ds.assign_coords(preload=("config", [80.0, 80.0, 80.0, 120.0], {"units": "N"}))
    assert list(_one_per_value(ds, "static_eccentricity").config.values) == [0, 1, 2]
    assert list(_one_per_value(ds, "preload").config.values) == [0, 3]
    # the command studies/README.md gives, on the dataset's file
    path = write_dataset(ds, tmp_path / "eccentricity_sweep.nc")
    code = main(["plot", str(path), "--kind", "effect", "--by", "static_eccentricity", "-o", str(tmp_path / "e.png")])
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "e.png").stat().st_size > 10_000


# ----------------------------------------------------------------------------- --peak


def campbell_dataset():
    from mwa_kernels import Parameters
    from mwa_kernels.linear import linearize, modal_analysis

    return modal_analysis(linearize(Parameters.paper(), np.linspace(0.0, 5000.0, 11)))


@pytest.mark.parametrize("kind", ["spectrum", "waterfall", "psd"])
def test_kinds_that_draw_no_peak_refuse_it(kind):
    with pytest.raises(ValueError, match=f"--kind {kind} does not use --peak"):
        study_figure(study([1000.0, 2000.0], failed=()), kind, None, peak="IF_2")


def test_campbell_refuses_peak_and_the_command_says_so_in_one_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="--kind campbell does not use --peak"):
        study_figure(campbell_dataset().dataset, "campbell", None, peak="IF_2")
    path = write_dataset(study([1000.0, 2000.0], failed=()), tmp_path / "s.nc")
    code = main(["plot", str(path), "--kind", "spectrum", "--peak", "IF_2", "-o", str(tmp_path / "s.png")])
    err = capsys.readouterr().err.strip().splitlines()  # the runtime may print its banner first
    assert code == 2 and err[-1].startswith("mwa: error: --kind spectrum does not use --peak")
    assert not (tmp_path / "s.png").exists()
    code = main(["plot", str(path), "--kind", "spectrum", "--cdf", "-o", str(tmp_path / "s.png")])
    assert code == 2 and "does not use --cdf" in capsys.readouterr().err


def test_effect_honours_peak():
    ds = eccentricity_sweep()
    fig = study_figure(ds, "effect", None, by="static_eccentricity", peak="IF_2")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == [peak_label("IF_2")]
    assert len(fig.axes[0].patches) == 4
    fig = study_figure(ds, "effect", None, by="static_eccentricity", peak="Omega,OF_3")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["Ω", "OF₃"]
    with pytest.raises(ValueError, match="unknown peak.*IF_99"):
        study_figure(ds, "effect", None, by="static_eccentricity", peak="IF_99")


# ----------------------------------------------------------------------------- backend


def test_the_library_never_chooses_a_backend_nor_uses_pyplot():
    root = pathlib.Path(__file__).resolve().parents[1] / "mwa_kernels"
    forbidden = re.compile(r"matplotlib\.use\(|import\s+matplotlib\.pyplot|from\s+matplotlib\s+import\s+pyplot")
    for source in root.rglob("*.py"):
        assert not forbidden.search(source.read_text()), f"{source} chooses a backend or uses pyplot"


@pytest.mark.slow
def test_drawing_and_saving_keeps_the_callers_backend(tmp_path):
    source = write_dataset(study([1000.0, 2000.0, 3000.0], failed=()), tmp_path / "s.nc")
    code = f"""
import sys, matplotlib
matplotlib.use("svg")
from mwa_kernels.io import read_dataset
from mwa_kernels.plotting import plot_spectrum, plot_waterfall
ds = read_dataset({str(source)!r})
plot_spectrum(ds, 1, path={str(tmp_path / "a.png")!r})
plot_waterfall(ds, path={str(tmp_path / "b.png")!r})
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
assert "matplotlib.pyplot" not in sys.modules
"""
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG" and (tmp_path / "b.png").stat().st_size > 1000


# ----------------------------------------------------------------------------- labels


def crowded(n_lines=40):
    """One configuration whose catalogue packs ``n_lines`` strong lines into 100-300 Hz."""
    ds = study([5000.0], failed=())
    names = [f"IF_{k}" for k in range(1, n_lines + 1)]
    f = np.linspace(100.0, 300.0, n_lines)
    amp = np.geomspace(1.0, 1e-3, n_lines)[np.random.default_rng(3).permutation(n_lines)]
    spec = np.full((1, ds.sizes["frequency"], 3), 1e-6)
    freq = ds.frequency.values
    for fk, ak in zip(f, amp):
        spec[0] += ak * np.exp(-0.5 * ((freq - fk) / 0.8) ** 2)[:, None]
    shape = (1, n_lines, 3)
    return xr.Dataset(
        {
            "spectrum": (("config", "frequency", "channel"), spec),
            "line_frequency": (("config", "peak"), f[None]),
            "peak_amplitude": (("config", "peak", "channel"), np.broadcast_to(amp[None, :, None], shape).copy()),
            "peak_frequency": (("config", "peak", "channel"), np.broadcast_to(f[None, :, None], shape).copy()),
            "peak_above_floor": (
                ("config", "peak", "channel"),
                np.broadcast_to(amp[None, :, None] / 1e-6, shape).copy(),
            ),
            "status": (("config",), np.zeros(1, np.int32)),
        },
        coords={
            "config": [0],
            "frequency": ds.frequency,
            "channel": ds.channel,
            "channel_unit": ds.channel_unit,
            "peak": names,
            "speed_rpm": ("config", [5000.0], {"units": "rpm"}),
        },
    )


def test_spectrum_labels_do_not_overlap_and_every_strong_line_is_labelled_or_listed():
    ds = crowded()
    fig = plot_spectrum(ds, 0)
    texts, boxes = text_boxes(fig, "peak-label")
    assert 5 < len(texts) < 40  # crowded: some labelled, the others listed
    assert_apart(boxes)
    note = [t.get_text() for t in fig.axes[0].texts if t.get_gid() == "unlabelled-lines"]
    assert len(note) == 1
    listed = note[0].replace("\n", " ")
    labelled = {t.get_text() for t in texts}
    for name in ds.peak.values:
        assert peak_label(name) in labelled or f"{peak_label(name)} (" in listed, name
    # the strongest line is labelled: of two colliding labels, the weaker goes
    strongest = str(ds.peak.values[int(np.argmax(ds.peak_amplitude.values[0, :, 0]))])
    assert peak_label(strongest) in labelled


def test_waterfall_and_campbell_labels_do_not_overlap():
    speeds = np.linspace(250.0, 5000.0, 20)
    fig = plot_waterfall(study(speeds, failed=()), lines=["Omega", "2Omega", "IF_1", "IF_2", "OF_3", "Omega+IF_2"])
    for gid in ("line-label", "mode-label"):
        assert text_boxes(fig, gid)[0]
    assert_apart(text_boxes(fig, "line-label")[1] + text_boxes(fig, "mode-label")[1])
    fig = campbell_dataset().plot(max_frequency_hz=400.0)
    texts, boxes = text_boxes(fig, "line-label")
    assert len(texts) >= 5
    assert_apart(boxes)


# ----------------------------------------------------------------------------- ax= / axes=


def test_every_plotting_function_draws_on_the_given_axes(tmp_path):
    ds = study(np.linspace(1000.0, 5000.0, 5), failed=())
    fig = Figure()
    ax = fig.subplots()
    assert plot_spectrum(ds, 1, ax=ax) is fig and ax.lines
    fig = Figure()
    ax = fig.subplots()
    assert plot_waterfall(ds, ax=ax) is fig and ax.collections  # the mesh (and its colour bar beside)
    fig = Figure()
    axes = fig.subplots(2, 1)
    two = study([3000.0, 3000.0], static_imbalance=[5e-6, 1e-5], failed=())
    assert plot_effect(two, "static_imbalance", axes=axes) is fig
    assert len(axes[0].patches) > 0 and len(axes[1].lines) > 0
    fig = Figure()
    ax = fig.subplots()
    assert plot_map(amplitude_grid(3, 4), ax=ax) is fig and ax.collections
    fig = Figure()
    ax = fig.subplots()
    assert plot_distribution(monte_carlo(), ax=ax) is fig and ax.patches
    fig = Figure()
    ax = fig.subplots()
    assert campbell_dataset().plot(ax=ax) is fig and ax.lines
    fig = Figure()
    ax = fig.subplots()
    assert study_figure(ds, "spectrum", tmp_path / "s.png", config=2, ax=ax) is fig and ax.lines
    assert (tmp_path / "s.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="axes = .* is not valid: must be 2 matplotlib Axes"):
        plot_effect(two, "static_imbalance", axes=fig.axes[:1])


def test_load_distribution_and_psd_take_axes():
    from mwa_kernels.plotting import plot_load_distribution, plot_psd

    n = 8
    q = np.full((1, 12), np.nan)
    q[0, :n] = 10.0
    beta = np.where(np.isfinite(q), 0.3, np.nan)
    lost = np.zeros((1, 12), bool)
    bearing = xr.Dataset(
        {
            "n_balls": (("config",), [n]),
            "Q_outer": (("config", "ball"), q),
            "Q_inner": (("config", "ball"), q),
            "beta_outer": (("config", "ball"), beta),
            "beta_inner": (("config", "ball"), beta),
            "contact_lost_inner": (("config", "ball"), lost),
            "contact_lost_outer": (("config", "ball"), lost),
        }
    )
    fig = Figure()
    axes = fig.subplots(2, 1)
    assert plot_load_distribution(bearing, axes=axes) is fig and axes[0].lines and axes[1].lines
    freq = np.linspace(0.0, 100.0, 51)
    psd = xr.Dataset(
        {
            "psd": (("config", "psd_frequency", "channel"), np.ones((1, 51, 1))),
            "cumulative_rms": (("config", "psd_frequency", "channel"), np.linspace(0, 1, 51)[None, :, None]),
        },
        coords={
            "psd_frequency": freq,
            "channel": ["interface_Fy"],
            "channel_unit": ("channel", ["N"]),
            "speed_rpm": ("config", [3000.0]),
        },
    )
    fig = Figure()
    ax = fig.subplots()
    assert plot_psd(psd, ax=ax) is fig and ax.lines


# ----------------------------------------------------------------------------- Campbell


def test_campbell_range_legend_and_line_names(tmp_path, capsys):
    campbell = campbell_dataset()
    fig = campbell.plot(max_frequency_hz=300.0)
    ax = fig.axes[0]
    assert ax.get_ylim() == (0.0, 300.0)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    f0 = campbell.dataset.frequency_hz.values
    shown = [peak_label(f"mode_{m + 1}") for m in range(f0.shape[1]) if (f0[:, m] <= 300.0).any()]
    assert [t for t in legend if t.startswith("mode")] == shown and len(shown) < f0.shape[1]
    names = {t.get_text() for t in ax.texts if t.get_gid() == "line-label"}
    assert {"Ω", "2Ω", "IF₁"} <= names and not any("X" in n or "_" in n for n in names)
    fig = study_figure(campbell.dataset, "campbell", None, max_frequency_hz=250.0)
    assert fig.axes[0].get_ylim()[1] == 250.0
    png = tmp_path / "c.png"
    assert main(["campbell", "--speeds", "0:5000:6", "--modes", "5", "--max-frequency", "400", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    capsys.readouterr()
    assert main(["campbell", "--speeds", "0:5000:6", "--max-frequency", "400"]) == 2
    assert "needs --plot" in capsys.readouterr().err


# ----------------------------------------------------------------------------- Monte Carlo


def test_distribution_styles_confidence_open_intervals_and_cdf():
    values = monte_carlo()
    percentiles = {50.0: 0.01, 95.0: 0.018, 99.0: 0.02}
    intervals = {50.0: (0.009, 0.011), 95.0: (0.016, 0.021), 99.0: (0.019, np.nan)}
    for cdf in (False, True):
        fig = plot_distribution(values, percentiles=percentiles, intervals=intervals, confidence=0.95, cdf=cdf)
        ax = fig.axes[0]
        marks = [ln for ln in ax.lines if ln.get_gid() == "percentile"]
        assert len(marks) == 3
        styles = {(ln.get_color(), str(ln.get_linestyle())) for ln in marks}
        assert len(styles) == 3 and len({ln.get_color() for ln in marks}) == 3
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        p99 = next(t for t in legend if t.startswith("P99"))
        assert "95% CI [0.019, open]" in p99 and "upper bound open: needs n ≥ 368" in p99
        assert "open" not in next(t for t in legend if t.startswith("P50"))
        assert "95%" in ax.get_title()
        assert len([a for a in ax.texts if a.get_gid() == "open-bound"]) == 1
    assert "CDF" in ax.get_ylabel()
    step = ax.lines[0]
    assert step.get_ydata()[-1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="confidence"):
        plot_distribution(values, percentiles=percentiles, intervals=intervals)


def test_mc_kind_passes_the_intervals_and_the_cdf_option():
    rng = np.random.default_rng(0)
    n = 30
    ds = study(np.full(n, 5000.0), static_imbalance=rng.uniform(2e-6, 8e-6, n), failed=())
    ds.attrs["design"] = "random"
    fig = study_figure(ds, "mc", None, peak="Omega", cdf=True, limit=0.02)
    ax = fig.axes[0]
    assert "CDF" in ax.get_ylabel() and "95%" in ax.get_title()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("open" in t for t in legend if t.startswith("P99"))  # 30 wheels cannot bound P99 from above

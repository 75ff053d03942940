"""Figures of a study result (mwa_kernels.plotting._study, _study_maps) on a synthetic dataset built by hand."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from mwa_kernels.plotting import plot_distribution, plot_effect, plot_map, plot_spectrum, plot_waterfall  # noqa: E402
from mwa_kernels.plotting._study_common import peak_label  # noqa: E402
from mwa_kernels.spectra import PAPER_LINES  # noqa: E402

CHANNELS = ("bearing_Fy", "bearing_Mx", "interface_Fy")  # the last the figures' default channel
UNITS = ("N", "N m", "N")
# name, kind, order, multiple of the rotation frequency (None: a fixed natural frequency [Hz])
PEAKS = (
    ("Omega", "rotation", 1, 1.0),
    ("2Omega", "rotation", 2, 2.0),
    ("IF_1", "inner", 1, 5.1),
    ("IF_2", "inner", 2, 10.2),
    ("OF_3", "outer", 3, 11.7),
    ("Omega+IF_2", "combination", 2, 11.2),
    ("BS_1", "spin", 1, 2.3),
    ("mode_1", "natural", 1, None),
)
FLOOR = 1e-6
FAILED = 7


def study(speeds, static_imbalance=None, failed=(FAILED,), f_max=1500.0):
    """A study result following the schema: Gaussian bumps at every catalogue line over a flat floor."""
    speeds = np.asarray(speeds, float)
    n = speeds.size
    us = np.full(n, 5e-6) if static_imbalance is None else np.asarray(static_imbalance, float)
    freq = np.arange(0.0, f_max + 0.5, 1.0)
    names = [p[0] for p in PEAKS]
    line = np.array([[p[3] * s / 60.0 if p[3] is not None else 100.0 for p in PEAKS] for s in speeds])
    amp = np.empty((n, len(PEAKS), len(CHANNELS)))
    for k, p in enumerate(PEAKS):
        base = 1e-2 / (1 + k) * np.array([1.0, 0.3, 2.0])
        scale = (us / 5e-6) ** 2 if p[0] in ("Omega", "2Omega") else np.ones(n)
        amp[:, k, :] = base[None, :] * scale[:, None] * (0.5 + speeds[:, None] / 5000.0)
    spec = np.full((n, freq.size, len(CHANNELS)), FLOOR)
    for c in range(n):
        for k in range(len(PEAKS)):
            spec[c] += amp[c, k][None, :] * np.exp(-0.5 * ((freq - line[c, k]) / 2.0) ** 2)[:, None]
    spec[:, 0, :] = 0.0  # an exact zero: the plots must guard the logarithm
    resolved = np.ones((n, len(PEAKS)), bool)
    resolved[:, names.index("BS_1")] = False
    status = np.zeros(n, np.int32)
    pf = np.broadcast_to(line[:, :, None], amp.shape).copy()
    above = amp / FLOOR
    for c in failed:
        status[c] = 4
        for a in (spec, amp, pf, above):
            a[c] = np.nan
        line[c] = np.nan
    attrs = lambda u, n: {"units": u, "long_name": n}  # noqa: E731
    return xr.Dataset(
        {
            "spectrum": (("config", "frequency", "channel"), spec, {"units": "N, N m (see channel_unit)"}),
            "line_frequency": (("config", "peak"), line, {"units": "Hz"}),
            "peak_amplitude": (("config", "peak", "channel"), amp),
            "peak_frequency": (("config", "peak", "channel"), pf, {"units": "Hz"}),
            "peak_resolved": (("config", "peak"), resolved),
            "peak_above_floor": (("config", "peak", "channel"), above),
            "status": (("config",), status),
        },
        coords={
            "config": np.arange(n),
            "frequency": ("frequency", freq, {"units": "Hz"}),
            "channel": list(CHANNELS),
            "channel_unit": ("channel", list(UNITS)),
            "peak": names,
            "peak_kind": ("peak", [p[1] for p in PEAKS]),
            "peak_order": ("peak", [p[2] for p in PEAKS]),
            "speed_rpm": ("config", speeds, attrs("rpm", "wheel speed")),
            "static_imbalance": ("config", us, attrs("kg m", "static imbalance")),
            "inner_amplitude": ("config", np.full(n, 1e-7), attrs("m", "inner waviness amplitude")),
            "inner_order": ("config", np.full(n, 2), attrs("1", "inner waviness order")),
        },
        attrs={"window": "hann", "resolution_hz": 1.0},
    )


@pytest.fixture
def runup():
    return study(np.linspace(250.0, 5000.0, 20))


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def labels(fig, gid):
    return [t.get_text() for ax in fig.axes for t in ax.texts if t.get_gid() == gid]


def saved(fig, path):
    assert isinstance(fig, Figure)
    assert path.exists() and path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_peak_label_uses_the_papers_symbols():
    assert peak_label("Omega") == "Ω"
    assert peak_label("2Omega") == "2Ω"
    assert peak_label("IF_12") == "IF₁₂"
    assert peak_label("Omega+IF_2") == "Ω+IF₂"


def test_waterfall_draws_and_labels_the_papers_lines(runup, tmp_path):
    path = tmp_path / "waterfall.png"
    fig = plot_waterfall(runup, path=path)
    saved(fig, path)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "frequency [Hz]"
    assert ax.get_ylabel() == "wheel speed [rpm]"
    assert "[N]" in fig.axes[1].get_ylabel()  # the colour bar
    present = [n for n in PAPER_LINES if n in runup.peak.values]
    assert present == ["Omega", "2Omega", "IF_1", "IF_2", "OF_3", "Omega+IF_2"]
    assert sorted(labels(fig, "line-label")) == sorted(peak_label(n) for n in present)
    # the natural frequency (mode_1, a catalogue line of kind natural) is drawn dashed over it, labelled
    assert labels(fig, "mode-label") == [peak_label("mode_1")]
    assert len(ax.lines) == len(present) + 1
    assert [ln.get_linestyle() for ln in ax.lines if ln.get_gid() == "mode-curve"] == ["--"]
    assert "1 failed config skipped" in ax.get_title()
    assert "single-sided peak amplitude" in fig.axes[1].get_ylabel()
    # the default channel is the interface's lateral force, the load on the user's structure
    assert ax.get_title().startswith("lateral force Y on the base (interface_Fy)")
    assert ax.get_ylim()[1] > 5000.0 and ax.get_ylim()[0] < 250.0


def test_waterfall_crops_the_band_and_labels_lines_leaving_it(runup, tmp_path):
    fig = plot_waterfall(runup, "bearing_Mx", lines=["Omega", "IF_2", "mode_1"], max_frequency_hz=400.0)
    assert fig.axes[0].get_xlim()[1] <= 401.0
    # all three lines reach into the band; IF_2 leaves it at the side, the others at the top
    assert sorted(labels(fig, "line-label")) == sorted(peak_label(n) for n in ("Omega", "IF_2", "mode_1"))
    assert "[N m]" in fig.axes[1].get_ylabel()


def test_waterfall_rejects_bad_names(runup):
    with pytest.raises(ValueError, match="unknown channel 'bearing_Fq'.*bearing_Fy"):
        plot_waterfall(runup, "bearing_Fq")
    with pytest.raises(ValueError, match="unknown peak.*IF_99.*Omega"):
        plot_waterfall(runup, lines=["Omega", "IF_99"])
    with pytest.raises(ValueError, match="unknown input 'rpm'.*speed_rpm"):
        plot_waterfall(runup, by="rpm")
    with pytest.raises(ValueError, match="share a value of 'static_imbalance'"):
        plot_waterfall(runup, by="static_imbalance")


def test_spectrum_marks_the_identified_peaks(runup, tmp_path):
    path = tmp_path / "spectrum.png"
    fig = plot_spectrum(runup, config=19, label="5000 rpm", path=path)
    saved(fig, path)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert ax.get_xlabel() == "frequency [Hz]"
    assert ax.get_ylabel() == "lateral force Y: single-sided peak amplitude [N]"
    # every catalogue line is far above the floor here: all are labelled (there is room for all)
    assert sorted(labels(fig, "peak-label")) == sorted(peak_label(p[0]) for p in PEAKS)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "5000 rpm" in legend and "identified peak" in legend
    assert any(t.startswith("unresolved") for t in legend)
    assert "5000 rpm" in ax.get_title()
    assert ax.get_title() == "lateral force Y on the base (interface_Fy): 5000 rpm"  # words, not "config 19"


def test_spectrum_of_a_result_without_the_fitted_peak_frequencies_marks_the_catalogue_ones(runup):
    full = plot_spectrum(runup, config=19)
    trimmed = plot_spectrum(runup.drop_vars("peak_frequency"), config=19)
    assert sorted(labels(trimmed, "peak-label")) == sorted(labels(full, "peak-label"))


def test_spectrum_threshold_and_band_select_the_peaks(runup):
    # with an unreachable threshold only the paper's lines are labelled; the band drops those above it
    fig = plot_spectrum(runup, config=19, min_above_floor=1e12, max_frequency_hz=500.0)
    shown = sorted(labels(fig, "peak-label"))
    assert shown == sorted(peak_label(n) for n in ("Omega", "2Omega", "IF_1"))
    assert fig.axes[0].get_xlim()[1] <= 500.0
    assert not any(t.startswith("unresolved") for t in (x.get_text() for x in fig.axes[0].get_legend().get_texts()))


def test_spectrum_title_names_the_varied_inputs():
    ds = study([3000.0, 3000.0], static_imbalance=[5e-6, 1e-5], failed=())
    fig = plot_spectrum(ds, config=1)
    title = fig.axes[0].get_title()
    # the input in words, its value readable in a readable unit (not "static_imbalance = 1e-05 kg m")
    assert "3000 rpm" in title and "static imbalance 10 g mm" in title
    assert "inner" not in title and "config" not in title  # not varied; no index


def test_spectrum_rejects_bad_input(runup):
    with pytest.raises(ValueError, match="unknown channel 'Fy'"):
        plot_spectrum(runup, channel="Fy")
    with pytest.raises(ValueError, match="out of range.*20 configurations"):
        plot_spectrum(runup, config=20)
    with pytest.raises(ValueError, match=f"config {FAILED} failed"):
        plot_spectrum(runup, config=FAILED)


def test_effect_compares_one_config_per_value(tmp_path):
    ds = study([3000.0, 3000.0, 3000.0], static_imbalance=[1e-5, 5e-6, 2e-5], failed=(2,))
    path = tmp_path / "effect.png"
    fig = plot_effect(ds, "static_imbalance", path=path)
    saved(fig, path)
    bars, spectra = fig.axes[:2]
    assert bars.get_yscale() == "log" and spectra.get_yscale() == "log"
    ticks = [t.get_text() for t in bars.get_xticklabels()]
    # the result's strongest kinematic lines (every one here), not the natural-frequency line mode_1
    assert ticks == [peak_label(n) for n in ("Omega", "2Omega", "IF_1", "IF_2", "OF_3", "Omega+IF_2", "BS_1")]
    assert len(bars.patches) == 2 * len(ticks)  # two values survive, the failed third is skipped
    legend = [t.get_text() for t in bars.get_legend().get_texts()]
    assert legend == ["static imbalance 5 g mm", "static imbalance 10 g mm"]
    assert len(spectra.get_legend().get_texts()) == 2
    assert bars.get_ylabel() == "lateral force Y: single-sided peak amplitude [N]"
    assert spectra.get_xlabel() == "frequency [Hz]"
    title = fig.get_suptitle()
    assert "3000 rpm" in title and "1 failed config skipped" in title
    # the Omega bar grows 4x with the doubled imbalance (bars stand on the axis floor)
    low = bars.get_ylim()[0]
    omega = [p.get_y() + p.get_height() for p in bars.patches[:1] + bars.patches[len(ticks) : len(ticks) + 1]]
    assert omega[1] / omega[0] == pytest.approx(4.0, rel=1e-6)
    assert all(p.get_y() == pytest.approx(low) for p in bars.patches)


def test_effect_rejects_bad_input(runup):
    ds = study([3000.0, 3000.0], static_imbalance=[5e-6, 1e-5], failed=())
    with pytest.raises(ValueError, match="unknown input 'imbalance'.*static_imbalance"):
        plot_effect(ds, "imbalance")
    with pytest.raises(ValueError, match="unknown peak.*OF_99"):
        plot_effect(ds, "static_imbalance", peaks=["Omega", "OF_99"])
    with pytest.raises(ValueError, match="unknown channel"):
        plot_effect(ds, "static_imbalance", channel="bearing_Fw")
    with pytest.raises(ValueError, match="19 configurations have static_imbalance"):
        plot_effect(runup, "static_imbalance")


def amplitude_grid(ny, nx):
    amp = np.linspace(0.05e-6, 0.3e-6, ny)
    order = np.arange(1, nx + 1)
    z = 1e-3 * (amp[:, None] / 1e-7) ** 2 * order[None, :]
    da = xr.DataArray(
        z,
        dims=("inner_amplitude", "inner_order"),
        name="IF_2",
        coords={
            "inner_amplitude": ("inner_amplitude", amp, {"units": "m", "long_name": "inner waviness amplitude"}),
            "inner_order": ("inner_order", order, {"units": "1", "long_name": "inner waviness order"}),
        },
        attrs={"units": "N", "long_name": "IF_2 peak of bearing_Fy"},
    )
    return da


def test_map_labels_axes_and_annotates_small_grids(tmp_path):
    da = amplitude_grid(3, 4)
    da[0, 0] = 0.0  # below any log scale: clipped, not a warning
    da[2, 3] = np.nan
    path = tmp_path / "map.png"
    fig = plot_map(da, path=path)
    saved(fig, path)
    ax, cbar = fig.axes
    assert ax.get_xlabel() == "inner waviness order"  # units "1" are dimensionless: not shown
    assert ax.get_ylabel() == "inner waviness amplitude [um]"  # 0.05-0.3 um, not 5e-08-3e-07 m
    assert [t.get_text() for t in ax.get_yticklabels()] == ["0.05", "0.175", "0.3"]
    assert cbar.get_ylabel() == "IF_2 peak of bearing_Fy [N]"
    assert ax.get_title() == "IF_2 peak of bearing_Fy"
    cells = labels(fig, "cell-value")
    assert len(cells) == 12 and "n/a" in cells and "0" in cells
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2", "3", "4"]


def test_map_leaves_large_grids_unannotated():
    fig = plot_map(amplitude_grid(20, 15), title="a big map")
    assert labels(fig, "cell-value") == []
    assert fig.axes[0].get_title() == "a big map"
    assert len(fig.axes[0].get_xticks()) <= 12


def test_map_rejects_wrong_dims():
    with pytest.raises(ValueError, match="2-D DataArray.*inner_amplitude"):
        plot_map(amplitude_grid(3, 4).isel(inner_order=0))
    with pytest.raises(ValueError, match="DataArray"):
        plot_map(np.ones((3, 3)))
    with pytest.raises(ValueError, match="no positive finite value"):
        plot_map(amplitude_grid(3, 4) * 0.0)


def monte_carlo():
    rng = np.random.default_rng(1)
    v = rng.lognormal(np.log(1e-2), 0.4, 200)
    v[[3, 50, 77]] = np.nan
    return xr.DataArray(
        v, dims="config", name="omega_peak", attrs={"units": "N", "long_name": "Omega peak of bearing_Fy"}
    )


def test_distribution_marks_percentiles_limit_and_exceedance(tmp_path):
    values = monte_carlo()
    p95 = float(np.nanpercentile(values, 95))
    path = tmp_path / "distribution.png"
    fig = plot_distribution(
        values,
        percentiles={50.0: float(np.nanmedian(values)), 95.0: p95},
        limit=0.02,
        exceed_probability=(0.05, 0.03, 0.08),
        path=path,
    )
    saved(fig, path)
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend[0] == "197 samples (3 NaN left out)"
    assert f"P95 = {p95:.3g} N" in legend and any(t.startswith("P50 = ") for t in legend)
    assert "limit = 0.02 N" in legend
    assert "P(> 0.02 N) = 0.05 [0.03, 0.08]" in legend
    assert ax.get_xlabel() == "Omega peak of bearing_Fy [N]" and ax.get_ylabel() == "count of wheels"
    assert "3 skipped" in ax.get_title()
    assert sum(p.get_height() for p in ax.patches) == 197


def test_distribution_rejects_bad_input():
    with pytest.raises(ValueError, match="1-D DataArray.*dims"):
        plot_distribution(xr.DataArray(np.ones((2, 3)), dims=("config", "x")))
    with pytest.raises(ValueError, match="every value is NaN"):
        plot_distribution(xr.DataArray(np.full(4, np.nan), dims="config"))
    with pytest.raises(ValueError, match="percentile 120"):
        plot_distribution(monte_carlo(), percentiles={120: 1.0})


def test_the_unit_coordinate_may_be_spelled_channel_units(runup):
    fig = plot_waterfall(runup.rename({"channel_unit": "channel_units"}), "bearing_Mx")
    assert "[N m]" in fig.axes[1].get_ylabel()

"""Figures for a user's own wheel (issue 20, section 4): the effect figure's lines from the result, the
interface load as the default channel, titles and labels in words with readable values. Synthetic
datasets (test_plotting_study.study)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
from test_plotting_study import study  # noqa: E402

from mwa_kernels._cli_plot import study_figure  # noqa: E402
from mwa_kernels.cli import main  # noqa: E402
from mwa_kernels.io import write_dataset  # noqa: E402
from mwa_kernels.plotting import (  # noqa: E402
    DEFAULT_CHANNEL,
    plot_effect,
    plot_load_distribution,
    plot_spectrum,
    plot_waterfall,
)
from mwa_kernels.plotting._study import _strongest_lines  # noqa: E402
from mwa_kernels.plotting._study_common import _quantity_text, peak_label  # noqa: E402


def ticks(fig):
    return [t.get_text() for t in fig.axes[0].get_xticklabels()]


def test_the_effect_figure_shows_the_results_strongest_lines():
    ds = study([3000.0, 3000.0], static_imbalance=[5e-6, 1e-5], failed=())
    names = list(ds.peak.values)
    amp = ds.peak_amplitude.values
    # a line the paper's fixed list never had is the strongest here; IF_2 stands too low above its floor
    amp[:, names.index("BS_1"), :] = 1.0
    ds.peak_above_floor.values[:, names.index("IF_2"), :] = 5.0
    fig = plot_effect(ds, "static_imbalance", channel="bearing_Fy")
    shown = ticks(fig)
    assert peak_label("BS_1") in shown and peak_label("IF_2") not in shown
    assert peak_label("mode_1") not in shown  # a natural frequency, not a line of the wheel
    # ranked by strength, shown in catalogue order; a line at another's frequency once (IF_1 = Omega-OF_1)
    assert _strongest_lines(ds, "bearing_Fy", [0, 1], count=2) == ["Omega", "BS_1"]
    ds.line_frequency.values[:, names.index("OF_3")] = ds.line_frequency.values[:, names.index("IF_1")]
    lines = _strongest_lines(ds, "bearing_Fy", [0, 1])
    assert "IF_1" in lines and "OF_3" not in lines  # IF_1 is the stronger of the two
    # --peak still chooses
    assert ticks(study_figure(ds, "effect", None, by="static_imbalance", peak="OF_3")) == [peak_label("OF_3")]
    # nothing above the floor: said, with what to do
    ds.peak_above_floor.values[:] = 1.0
    with pytest.raises(ValueError, match="stands 10 x above its floor.*peaks="):
        plot_effect(ds, "static_imbalance")


def test_figures_default_to_the_interface_force(tmp_path, capsys):
    assert DEFAULT_CHANNEL == "interface_Fy"
    ds = study(np.linspace(1000.0, 5000.0, 5), failed=())
    title = "lateral force Y on the base (interface_Fy)"
    assert plot_spectrum(ds, 2).axes[0].get_title().startswith(title)
    assert plot_waterfall(ds).axes[0].get_title().startswith(title)
    path = write_dataset(ds, tmp_path / "s.nc")
    png = tmp_path / "w.png"
    assert main(["plot", str(path), "--kind", "spectrum", "--config", "2", "-o", str(png)]) == 0
    assert png.stat().st_size > 1000
    capsys.readouterr()
    without = ds.sel(channel=["bearing_Fy", "bearing_Mx"])  # a result without the default channel: said
    with pytest.raises(ValueError, match="unknown channel 'interface_Fy'.*bearing_Fy"):
        plot_spectrum(without, 0)


def test_titles_and_labels_are_words_with_readable_values():
    assert _quantity_text(1e-7, "m") == "0.1 um"
    assert _quantity_text(5e-9, "m") == "5 nm"
    assert _quantity_text(5e-6, "kg m") == "5 g mm"
    assert _quantity_text(5000.0, "rpm") == "5000 rpm"
    ds = study([5000.0, 5000.0], failed=())
    ds = ds.assign_coords(
        inner_amplitude=("config", [1e-7, 2e-7], {"units": "m", "long_name": "inner waviness amplitude"})
    )
    title = plot_spectrum(ds, 1).axes[0].get_title()
    assert title == "lateral force Y on the base (interface_Fy): 5000 rpm, inner waviness amplitude 0.2 um"
    fig = plot_effect(ds, "inner_amplitude")
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["inner waviness amplitude 0.1 um", "inner waviness amplitude 0.2 um"]
    assert (
        fig.get_suptitle()
        == "effect of the inner waviness amplitude on the lateral force Y on the base (interface_Fy) at 5000 rpm"
    )
    # many values: the unit once in the legend's title, readable numbers in its entries
    many = study(np.full(5, 5000.0), failed=()).assign_coords(
        inner_amplitude=("config", np.linspace(1e-7, 5e-7, 5), {"units": "m", "long_name": "inner waviness amplitude"})
    )
    legend = plot_effect(many, "inner_amplitude").axes[0].get_legend()
    assert legend.get_title().get_text() == "inner waviness amplitude [um]"
    assert [t.get_text() for t in legend.get_texts()] == ["0.1", "0.2", "0.3", "0.4", "0.5"]
    # a load distribution's curves by their load case, not "config 0"
    n = 6
    q = np.full((2, n), 10.0)
    bearing = xr.Dataset(
        {
            "n_balls": (("config",), [n, n]),
            "Q_outer": (("config", "ball"), q),
            "Q_inner": (("config", "ball"), q),
            "beta_outer": (("config", "ball"), q * 0.03),
            "beta_inner": (("config", "ball"), q * 0.03),
            "contact_lost_inner": (("config", "ball"), q < 0),
            "contact_lost_outer": (("config", "ball"), q < 0),
            "external_load": (("config", "force_component"), [[0.0, 0.0, 82.8, 0.0, 0.0], [60.0, 0.0, 82.8, 0.0, 0.0]]),
        },
        coords={"speed_rpm": ("config", [5000.0, 5000.0])},
    )
    legend = [t.get_text() for t in plot_load_distribution(bearing).axes[0].get_legend().get_texts()]
    assert legend[0] == "5000 rpm, F_w 82.8 N: outer" and legend[2] == "5000 rpm, F_u 60 N, F_w 82.8 N: outer"
    assert not any("config" in t for t in legend)

"""Figures. matplotlib is imported only when a plot is drawn."""

from ._bearing import plot_load_distribution
from ._disturbance import plot_disturbance_model
from ._figure import study_figure
from ._psd import plot_psd
from ._study import plot_effect, plot_spectrum, plot_waterfall
from ._study_maps import plot_distribution, plot_map

__all__ = ["plot_distribution", "plot_disturbance_model", "plot_effect", "plot_load_distribution", "plot_map",
           "plot_psd", "plot_spectrum", "plot_waterfall", "study_figure"]

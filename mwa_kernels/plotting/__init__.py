"""Figures. matplotlib is imported only when a plot is drawn."""

from ._bearing import plot_load_distribution
from ._figure import study_figure
from ._study import plot_distribution, plot_effect, plot_map, plot_spectrum, plot_waterfall

__all__ = ["plot_distribution", "plot_effect", "plot_load_distribution", "plot_map", "plot_spectrum",
           "plot_waterfall", "study_figure"]

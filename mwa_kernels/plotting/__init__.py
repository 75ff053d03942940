"""Figures. matplotlib is imported only when a plot is drawn."""

from ._bearing import plot_load_distribution
from ._figure import study_figure
from ._study import plot_effect, plot_spectrum, plot_waterfall
from ._study_maps import plot_distribution, plot_map

__all__ = ["plot_distribution", "plot_effect", "plot_load_distribution", "plot_map", "plot_spectrum",
           "plot_waterfall", "study_figure"]

from ._disturbance import plot_disturbance_model  # noqa: E402

__all__ += ["plot_disturbance_model"]

"""Figures. matplotlib is imported only when a plot is drawn, and no backend is ever chosen: a function
draws on the axes it is given (``ax=`` / ``axes=``) or on a new ``matplotlib.figure.Figure``."""

from ._bearing import plot_load_distribution
from ._campbell import plot_campbell
from ._disturbance import plot_disturbance_model
from ._identify import plot_identification
from ._profile import plot_profile
from ._psd import plot_psd
from ._study import plot_effect, plot_spectrum, plot_waterfall
from ._study_common import DEFAULT_CHANNEL
from ._study_maps import plot_distribution, plot_map
from ._tolerance import plot_tolerance

__all__ = [
    "DEFAULT_CHANNEL",
    "plot_campbell",
    "plot_distribution",
    "plot_disturbance_model",
    "plot_effect",
    "plot_identification",
    "plot_load_distribution",
    "plot_map",
    "plot_profile",
    "plot_psd",
    "plot_spectrum",
    "plot_tolerance",
    "plot_waterfall",
]

"""Figures. matplotlib is imported only when a plot is drawn."""

from ._bearing import plot_load_distribution

__all__ = ["plot_load_distribution"]

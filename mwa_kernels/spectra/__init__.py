"""Spectra of simulated wheel forces and moments, the catalogue of expected lines (docs/model.md sections 1
and 8; paper Eqs. 47-48) and their identification in the spectra. Pure numpy/xarray: no Taichi."""

from ._analysis import analyse_lines
from ._fit import fit_lines, separating_window
from ._lines import PAPER_LINES, PEAK_KINDS, line_catalogue, paper_lines
from ._peaks import identify_peaks
from ._sources import (
    catalogue_orders,
    pattern_lines,
    possible_lines,
    reachable_lines,
    restrict_to_sources,
    source_patterns,
    wheel_line_catalogue,
)
from ._spectrum import WINDOWS, WindowInfo, amplitude_spectrum, interpolation_table, waterfall, window_info

__all__ = [
    "PAPER_LINES",
    "PEAK_KINDS",
    "WINDOWS",
    "WindowInfo",
    "amplitude_spectrum",
    "analyse_lines",
    "fit_lines",
    "pattern_lines",
    "possible_lines",
    "reachable_lines",
    "restrict_to_sources",
    "source_patterns",
    "catalogue_orders",
    "wheel_line_catalogue",
    "identify_peaks",
    "interpolation_table",
    "line_catalogue",
    "paper_lines",
    "separating_window",
    "waterfall",
    "window_info",
]

from ._psd import PSD_DIM, PSD_WINDOWS, cumulative_rms, power_spectral_density  # noqa: E402

__all__ += ["PSD_DIM", "PSD_WINDOWS", "cumulative_rms", "power_spectral_density"]

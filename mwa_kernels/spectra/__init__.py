"""Spectra of simulated wheel forces and moments, the catalogue of expected lines (MODEL.md sections 1
and 8; paper Eqs. 47-48) and their identification in the spectra. Pure numpy/xarray: no Taichi."""

from ._lines import PAPER_LINES, PEAK_KINDS, line_catalogue, paper_lines
from ._peaks import identify_peaks
from ._spectrum import WINDOWS, WindowInfo, amplitude_spectrum, interpolation_table, waterfall, window_info

__all__ = ["PAPER_LINES", "PEAK_KINDS", "WINDOWS", "WindowInfo", "amplitude_spectrum", "identify_peaks",
           "interpolation_table", "line_catalogue", "paper_lines", "waterfall", "window_info"]

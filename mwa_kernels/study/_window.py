"""The record a study needs to separate its lines (docs/lines.md, Separating lines): ``simulation.window =
"separate"`` sets t_end = settle + the longest window any configuration needs; a fixed window too short
for some configuration is reported before the run."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._errors import InputError
from ._design import Design
from ._keys import MAX_SEPARATING_WINDOW
from ._spec import StudySpec


def needed_window(spec: StudySpec, design: Design) -> tuple[float, int | None]:
    """(window [s], configuration) : the longest record that any valid configuration of ``design`` needs
    so that ``fit_lines`` separates every pair of its possible lines below spectrum.max_frequency
    (separation / smallest distance between two distinct lines); (nan, None) if no configuration has two.

    Parameters
    ----------
    spec : StudySpec
        the study.
    design : Design
        its configurations.

    Returns
    -------
    tuple
        (window [s], configuration index), or (nan, None).
    """
    from ..spectra import separating_window
    from ._run import study_catalogue

    sp = spec.spectrum
    valid = [c for c in range(len(design.params)) if c not in design.invalid]
    if not valid or spec.analysis != "response":
        return math.nan, None
    worst, where = -math.inf, None
    for first in range(0, len(valid), 1024):  # bounded memory for large designs
        block = valid[first : first + 1024]
        lines = study_catalogue(spec, [design.params[c] for c in block], natural=False)
        frequency = lines.line_frequency.where(lines.line_frequency <= sp["max_frequency"])
        window = separating_window(frequency, separation=sp["separation"]).values
        if np.isfinite(window).any() and np.nanmax(window) > worst:
            k = int(np.nanargmax(window))
            worst, where = float(window[k]), block[k]
    return (worst, where) if where is not None else (math.nan, None)


def resolve_window(spec: StudySpec, design: Design) -> tuple[StudySpec, list[str]]:
    """``spec`` with simulation.window = "separate" replaced by the window the design needs (t_end =
    settle + window), and warnings for a window that cannot separate every configuration's lines.
    ValueError when the separating window would exceed MAX_SEPARATING_WINDOW.

    Parameters
    ----------
    spec : StudySpec
        the study.
    design : Design
        its configurations.

    Returns
    -------
    tuple
        (the study with its window resolved, warnings).

    Raises
    ------
    ValueError
        a separating window longer than MAX_SEPARATING_WINDOW.
    """
    sim = spec.simulation
    if spec.analysis != "response":
        return spec, []
    window, config = needed_window(spec, design)
    settle = sim["settle"]
    if sim["window"] == "separate":
        if not math.isfinite(window):
            window = sim["t_end"] - settle if sim["t_end"] > settle else 1.0
        if window > MAX_SEPARATING_WINDOW:
            raise InputError(
                f"simulation.window = 'separate': configuration {config} needs a {window:.3g} s window "
                f"to separate its lines, more than {MAX_SEPARATING_WINDOW:g} s: give a fixed "
                f"simulation.window, lower spectrum.max_frequency or leave out low speeds"
            )
        # whole samples: the record is a whole number of sample intervals
        window = math.ceil(window * sim["sample_rate"]) / sim["sample_rate"]
        simulation = {**sim, "window": window, "t_end": settle + window}
        return dataclasses.replace(spec, simulation=simulation), []
    have = sim["t_end"] - settle
    if math.isfinite(window) and window > have * (1 + 1e-9):
        return spec, [
            f"{spec.name}: the {have:g} s window after settling cannot separate every line of "
            f"configuration {config}: it needs {window:.3g} s (t_end = {settle + window:.3g} s, or "
            f'simulation.window = "separate"); its close lines are flagged peak_separable = false'
        ]
    return spec, []

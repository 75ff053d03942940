"""The Campbell diagram of the linearised wheel (mwa_kernels.linear.Campbell; docs/model.md section 6, the
paper's Fig. 14): modes against speed with their whirl, the excitation lines named as in the spectra and
their crossings. matplotlib is imported only when the figure is drawn, and no backend is chosen."""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from ..bearing import kinematic_lines
from ._study_common import _axes_or_new, _drop_colliding, _edge_label, _finish, _layout, _spread, peak_label


def plot_campbell(
    campbell,
    path=None,
    *,
    max_frequency_hz: float | None = None,
    lines: dict[str, float] | None = None,
    n_modes: int | None = None,
    ax=None,
):
    """Frequencies against rpm up to ``max_frequency_hz`` (default 1.15 x the highest of the first
    ``n_modes`` modes at the first speed), forward (^) / backward (v) markers, excitation lines
    labelled where they leave the axes (named as in the spectra: Ω, 2Ω, IF₁ ...; of two labels that
    would meet the higher order goes), crossings in view marked. The legend lists only the modes that
    reach into the frequency range shown.

    Parameters
    ----------
    campbell : Campbell
        the modes over speed (mwa_kernels.linear.modal_analysis).
    path : str or path-like, optional
        where to save the figure.
    max_frequency_hz : float, optional
        top of the frequency axis [Hz], > 0.
    lines : dict, optional
        line name -> multiple of the wheel frequency (default the result's, ``campbell.lines()``: the
        wheel's own or those chosen in ``mwa_kernels.linear.modal_analysis``).
    n_modes : int, optional
        the lowest modes drawn (default all).
    ax : matplotlib Axes, optional
        the axes to draw on (default a new figure's).

    Returns
    -------
    matplotlib.figure.Figure
        the figure (saved to ``path`` if given).

    Raises
    ------
    ValueError
        not a Campbell result, or a ``max_frequency_hz`` that is not positive.
    """
    if not hasattr(campbell, "dataset") or not hasattr(campbell, "crossings"):
        raise InputError(f"campbell is a {type(campbell).__name__}: must be a Campbell (linear.modal_analysis)")
    if max_frequency_hz is not None and not max_frequency_hz > 0:
        raise InputError(f"max_frequency_hz = {max_frequency_hz!r} is out of range: must be positive")
    ds = campbell.dataset
    rpm = np.asarray(ds.speed_rpm.values, float)
    n_modes = n_modes or ds.sizes["mode"]
    f = ds.frequency_hz.values[:, :n_modes]
    top = float(max_frequency_hz or 1.15 * float(np.nanmax(f[0])))
    fig, ax = _axes_or_new(ax, (9.0, 6.5))
    markers = {"forward": "^", "backward": "v", "none": "o"}
    step = max(1, len(rpm) // 12)
    for m in range(n_modes):
        if not (f[:, m] <= top).any():
            continue  # above the range shown: neither drawn nor in the legend
        (line,) = ax.plot(rpm, f[:, m], "-", lw=1.5, label=peak_label(f"mode_{m + 1}"), color=f"C{m % 10}")
        for k in range(0, len(rpm), step):
            if f[k, m] <= top:
                ax.plot(rpm[k], f[k, m], markers[str(ds.whirl.values[k, m])], color=line.get_color(), ms=5)
    lines = lines or campbell.lines()
    # the once- and twice-per-revolution lines (Omega, 2Omega) dashed and labelled first
    rotation = {line.name for line in kinematic_lines(0, 0, 0, combinations=False).values() if line.kind == "rotation"}
    x_lo, x_hi = float(rpm[0]), float(rpm[-1])
    top_labels, side_labels = [], []  # (position, text, priority)
    for name, multiple in lines.items():
        y = multiple * rpm / 60.0
        ax.plot(rpm, y, "k--" if name in rotation else "k:", lw=0.8)
        text = peak_label(name)  # the spectra's names (Omega -> Ω, IF_1 -> IF₁)
        priority = (10.0 if name in rotation else 0.0) - multiple  # low orders first
        if y[-1] > top:  # leaves through the top, at the speed where it reaches top
            top_labels.append((top * 60.0 / multiple, text, priority))
        elif y[-1] > 0:
            side_labels.append((y[-1], text, priority))
    for c in campbell.crossings(lines):
        if c["mode"] < n_modes and c["frequency_hz"] <= top:
            ax.plot(c["speed_rpm"], c["frequency_hz"], "o", mfc="none", mec="r", ms=7)
    ax.plot([], [], "^", color="gray", label="forward whirl")
    ax.plot([], [], "v", color="gray", label="backward whirl")
    ax.plot([], [], "o", mfc="none", mec="r", label="crossing")
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(0, top)
    ax.set_xlabel("wheel speed [rpm]")
    ax.set_ylabel("damped natural frequency [Hz]")
    ax.set_title(
        f"Campbell diagram ({ds.attrs['formulation']} formulation, preload {ds.attrs['preload']:g} N); "
        f"dotted: excitation lines",
        fontsize=10,
        pad=30 if top_labels else 6,
    )
    # below the axes: inside it would hide curves, at the right the line labels
    ax.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, -0.11), frameon=False)
    ax.grid(alpha=0.3)
    # the labels last: their spacing is set from the axes' final size
    texts, power = [], []
    # the side labels first: they widen the right margin, which sets the top labels' spacing
    if side_labels:
        yf = np.array([s[0] for s in side_labels]) / top
        ys = _spread(yf, 9.5 * fig.dpi / 72.0 / ax.get_window_extent(_layout(fig)).height, 0.0, 1.0)
        for (y_line, text, p), y_text in zip(side_labels, ys):
            t = _edge_label(ax, text, (1.0, y_line / top), (1.025, y_text), top=False)
            texts.append(t)
            power.append(p)
    if top_labels:
        xf = (np.array([t[0] for t in top_labels]) - x_lo) / (x_hi - x_lo)
        xs = _spread(xf, 10.0 * fig.dpi / 72.0 / ax.get_window_extent(_layout(fig)).width, 0.0, 1.0)
        for (x_line, text, p), x_text in zip(top_labels, xs):
            t = _edge_label(ax, text, ((x_line - x_lo) / (x_hi - x_lo), 1.0), (x_text, 1.015), top=True)
            t.set_in_layout(False)  # the title's pad keeps their room
            texts.append(t)
            power.append(p)
    if texts:
        _drop_colliding(texts, power, _layout(fig))
    return _finish(fig, path)

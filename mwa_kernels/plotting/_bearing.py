"""Figure of one bearing's load distribution: contact loads and angles around the bearing."""

from __future__ import annotations

import numpy as np

_LOAD_COMPONENTS = (("F_u", "N"), ("F_v", "N"), ("F_w", "N"), ("M_u", "N m"), ("M_v", "N m"))


def _load_case(one) -> str:
    """A configuration of a load distribution in words: its speed and the external load's non-zero
    components (``5000 rpm, F_w 82.8 N``)."""
    from ._study_common import _number

    parts = [f"{_number(float(one.speed_rpm))} rpm"] if "speed_rpm" in one.coords else []
    if "external_load" in one:
        load = np.asarray(one.external_load.values, float)
        parts += [f"{name} {_number(v)} {unit}" for (name, unit), v in zip(_LOAD_COMPONENTS, load) if v != 0]
    return ", ".join(parts)


def plot_load_distribution(ds, labels=None, path=None, title=None, *, axes=None):
    """Contact loads Q_i, Q_o [N] and angles beta_i, beta_o [deg] against ball azimuth for every
    configuration of a solve_load_distribution dataset (one line style per configuration, labelled by
    ``labels`` or by its speed and load). ``axes``: two Axes (loads, angles) to draw on (default a new
    figure). Returns the matplotlib Figure; saves it to ``path`` if given.

    Parameters
    ----------
    ds : xarray.Dataset
        a solve_load_distribution result.
    labels : list of str, optional
        one legend label per configuration (default its speed and external load in words).
    path : str, optional
        save the figure there.
    title : str, optional
        the title.
    axes : sequence of matplotlib.axes.Axes, optional
        two axes (loads, angles).

    Returns
    -------
    matplotlib.figure.Figure
        the figure.
    """
    from ._study_common import _axes_or_new, _finish

    fig, (ax_q, ax_b) = _axes_or_new(axes, (7.5, 6.5), n=2, name="axes", sharex=True)
    if labels is None:
        labels = [_load_case(ds.isel(config=c)) for c in range(ds.sizes["config"])]
        if len(set(labels)) < len(labels) or not all(labels):  # cases the speed and load do not tell apart
            labels = [f"load case {c + 1}" + (f" ({t})" if t else "") for c, t in enumerate(labels)]
    for c in range(ds.sizes["config"]):
        one = ds.isel(config=c)
        n = int(one.n_balls)
        azimuth = np.degrees(2 * np.pi * np.arange(n) / n)
        label = labels[c]
        (line,) = ax_q.plot(azimuth, one.Q_outer.values[:n], "o-", label=f"{label}: outer")
        ax_q.plot(azimuth, one.Q_inner.values[:n], "s--", color=line.get_color(), label=f"{label}: inner")
        ax_b.plot(azimuth, np.degrees(one.beta_outer.values[:n]), "o-", color=line.get_color())
        ax_b.plot(azimuth, np.degrees(one.beta_inner.values[:n]), "s--", color=line.get_color())
        lost = (one.contact_lost_inner.values | one.contact_lost_outer.values)[:n]
        if lost.any():
            ax_q.plot(azimuth[lost], np.zeros(lost.sum()), "x", color="k", ms=9)
    ax_q.set_ylabel("contact load Q [N]")
    ax_b.set_ylabel("contact angle beta [deg]")
    ax_b.set_xlabel("ball azimuth phi_j [deg]")
    ax_b.set_xticks(np.arange(0, 361, 60))
    ax_q.legend(fontsize=8, ncol=2)
    ax_q.grid(alpha=0.3)
    ax_b.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return _finish(fig, path)

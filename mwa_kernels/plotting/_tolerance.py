"""Figures of a tolerance design (mwa_kernels.tolerance): the exceedance probability with its
confidence band against the tolerance, the requirement marked; the Pareto set of two tolerances.
matplotlib is imported only when a figure is drawn, and no backend is chosen."""

from __future__ import annotations

import numpy as np

from .._errors import InputError

KINDS = ("exceedance", "pareto")


def _axes(ax):
    if ax is not None:
        if not hasattr(ax, "plot"):
            raise InputError(f"ax = {ax!r} is not valid: must be a matplotlib Axes")
        return ax
    from matplotlib.figure import Figure  # a Figure without pyplot: no backend, no global state

    return Figure(figsize=(7.0, 4.5), layout="constrained").subplots()


def _scale(unit: str) -> tuple[float, str]:
    return (1e9, "nm") if unit == "m" else (1.0, unit)


_SURFACE_WORDS = {
    "inner_radial": "inner-race radial waviness",
    "inner_axial": "inner-race axial waviness",
    "outer_radial": "outer-race radial waviness",
    "outer_axial": "outer-race axial waviness",
    "ball": "ball waviness",
    "static_imbalance": "static imbalance",
}


def variable_labels(ds) -> list[str]:
    """Each tolerance variable of a tolerance dataset in words (surface and order band)."""
    import json

    out = []
    for v in json.loads(ds.attrs["variables"]):
        words = _SURFACE_WORDS.get(v["surface"], v["surface"].replace("_", " "))
        low, high = v["orders"]
        if v["surface"] != "static_imbalance":
            words += f", order {low}" if low == high else f", orders {low}-{high}"
            if v.get("count"):
                words += f" ({v['count']} random per wheel)"
        out.append(words)
    return out


def plot_tolerance(result, *, ax=None, kind: str = "exceedance", direction: int = 0, variable: int = 0):
    """Draw a ToleranceResult (see ToleranceResult.plot for ``kind``, ``direction``, ``variable``).

    Parameters
    ----------
    result : ToleranceResult.
    ax : matplotlib Axes to draw into (default: a new Figure's).
    kind : "exceedance" or "pareto".
    direction : index of the tolerance direction drawn (exceedance).
    variable : index of the tolerance on the x axis (exceedance).

    Returns
    -------
    The Axes.
    """
    ds = getattr(result, "dataset", None)
    if ds is None or "curve_probability" not in ds:
        raise InputError(f"result is a {type(result).__name__}: must be a ToleranceResult (design_tolerance)")
    if kind not in KINDS:
        raise InputError(f"kind = {kind!r} is not valid (valid: {', '.join(KINDS)})")
    if not 0 <= direction < ds.sizes["direction"]:
        raise InputError(f"direction = {direction} is out of range: must be in [0, {ds.sizes['direction'] - 1}]")
    if not 0 <= variable < ds.sizes["variable"]:
        raise InputError(f"variable = {variable} is out of range: must be in [0, {ds.sizes['variable'] - 1}]")
    ax = _axes(ax)
    names, units = variable_labels(ds), [str(u) for u in ds.variable_unit.values]
    if kind == "pareto":
        if ds.sizes["variable"] < 2:
            raise InputError("kind = 'pareto' needs a design of at least two tolerances")
        (fx, ux), (fy, uy) = _scale(units[0]), _scale(units[1])
        tol = ds.tolerance.values
        ok = np.isfinite(tol).all(axis=1)
        front = ds.pareto.values.astype(bool)
        ax.plot(tol[ok, 0] * fx, tol[ok, 1] * fy, "o", mfc="none", color="0.6", label="answer per ratio")
        order = np.argsort(tol[front, 0])
        ax.plot(tol[front, 0][order] * fx, tol[front, 1][order] * fy, "o-", color="C0", label="Pareto set")
        ax.set(
            xscale="log",
            yscale="log",
            xlabel=f"tolerance on {names[0]} [{ux}]",
            ylabel=f"tolerance on {names[1]} [{uy}]",
            title="the largest tolerances per ratio, and the Pareto set",
        )
        ax.legend(loc="best")
        return ax
    f, unit = _scale(units[variable])
    x = ds.curve_tolerance.values[direction, :, variable] * f
    allowed = float(ds.attrs["allowed_exceedance"])
    floor = 0.1 / ds.attrs["wheels"]  # a log axis cannot show 0
    p = np.maximum(ds.curve_probability.values[direction], floor)
    ax.fill_between(
        x,
        np.maximum(ds.curve_low.values[direction], floor),
        np.maximum(ds.curve_high.values[direction], floor),
        color="C0",
        alpha=0.25,
        lw=0,
        label=f"{ds.attrs['confidence']:.0%} {ds.attrs['interval']} interval",
    )
    ax.plot(x, p, color="C0", label="P(exceed), first order")
    ax.axhline(allowed, color="C3", ls="--", label=f"requirement 1 - p = {allowed:.3g}")
    answer = float(ds.tolerance.values[direction, variable]) * f
    fail = float(ds.tolerance_fail.values[direction, variable]) * f
    if np.isfinite(answer):
        ax.axvline(answer, color="k", lw=1.2, label=f"answer {answer:.4g} {unit}")
        lo, hi = (float(ds[k].values[direction, variable]) * f for k in ("tolerance_low", "tolerance_high"))
        if np.isfinite(lo) and np.isfinite(hi):
            ax.axvspan(lo, hi, color="0.5", alpha=0.15, lw=0, label="estimate CI (P = 1 - p)")
    if np.isfinite(fail):
        ax.axvline(fail, color="k", lw=0.8, ls=":")
    title = []
    others = [k for k in range(ds.sizes["variable"]) if k != variable]
    if others and np.isfinite(ds.tolerance.values[direction]).all():
        for k in others:
            fk, uk = _scale(units[k])
            title.append(f"{names[k].split(',')[0]} at {float(ds.tolerance.values[direction, k]) * fk:.3g} {uk}")
    if str(ds.binding_line.values[direction]):
        title.append(
            f"binding line {ds.binding_line.values[direction]} at {float(ds.binding_speed_rpm[direction]):g} rpm"
        )
    title = "\n".join(title)
    ax.set(
        xscale="log",
        yscale="log",
        xlabel=f"tolerance on {names[variable]} [{unit}]",
        ylabel="P(exceed)",
        ylim=(floor, 1.05),
        title=title,
    )
    ax.legend(loc="lower right", fontsize="small")
    return ax

"""ToleranceResult: the answer of a tolerance design, as a NetCDF-able dataset with a text summary and a plot."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ._spec import Requirement

#: Waviness amplitudes [m] below which a tolerance cannot be manufactured or inspected: super-finished
#: races of precision bearings show race waviness of the order of 0.01-0.1 um per harmonic, and
#: roundness instruments resolve a few nanometres (a rule of thumb, not a standard: ISO 492 and ABMA
#: tolerance run-out, not waviness). The summary says when an answer lies below it.
FINEST_WAVINESS_M = 10e-9


def _fmt(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "-"
    if unit == "m":
        return f"{value * 1e9:.4g} nm"
    return f"{value:.4g} {unit}"


def _describe(r: dict) -> str:
    """A requirement's lines in words, from its attrs record (Requirement.describe)."""
    band = r.get("frequency_hz")
    return Requirement(
        tuple(r["lines"]),
        r["channel"],
        r["limit"],
        tuple(r["speeds_rpm"]),
        tuple(r.get("driven_by", ())),
        tuple(r.get("exclude", ())),
        tuple(band) if band else None,
    ).describe()


@dataclass(frozen=True)
class ToleranceResult:
    """A tolerance design's answer. ``dataset`` has dims (direction, variable) for the answers, (direction,
    point) for the exceedance curves and (direction, step) for the bisection trace; units in attrs
    (tolerances in the ``variable_unit`` coordinate, m or kg m)."""

    dataset: xr.Dataset

    @property
    def best(self) -> int:
        """The direction reported first: for one variable the only one; else the Pareto point with
        the largest product of tolerances relative to their upper bounds."""
        ds = self.dataset
        if ds.sizes["direction"] == 1:
            return 0
        rel = np.log(ds.tolerance / ds.direction_vector.max("direction")).sum("variable").values
        rel = np.where(ds.pareto.values.astype(bool) & np.isfinite(rel), rel, -np.inf)
        return int(np.argmax(rel))

    def answer(self, direction: int | None = None) -> dict[str, float]:
        """Variable name -> tolerance [m or kg m] of ``direction`` (default: best)."""
        d = self.best if direction is None else direction
        return {str(v): float(x) for v, x in zip(self.dataset.variable.values, self.dataset.tolerance.values[d])}

    def summary(self) -> str:
        """The answer, its intervals, P(exceed) at the answer, the binding line and speed, the
        verification, and for several variables the Pareto set."""
        ds, d = self.dataset, self.best
        a = ds.attrs
        units = [str(u) for u in ds.variable_unit.values]
        names = [str(v) for v in ds.variable.values]
        lines = [
            f"Tolerance design{' of ' + a['study'] if 'study' in a else ''}: P(meets) >= {a['probability']:g} at "
            f"{a['confidence']:g} confidence ({a['interval']} bound on P(exceed) <= {a['allowed_exceedance']:.3g}), "
            f"{a['wheels']} wheels, seed {a['seed']}, speeds {', '.join(f'{s:g}' for s in np.atleast_1d(a['speeds_rpm']))} rpm"
        ]
        coverage = {c["requirement"]: c for c in json.loads(a.get("coverage", "[]"))}
        for k, r in enumerate(json.loads(a["requirement"])):
            unit = "N m" if r["channel"].endswith(("_Mx", "_My", "_tilt")) else "N"
            lines.append(
                f"  requirement: {_describe(r)} on {r['channel']} <= {r['limit']:g} {unit} "
                f"at {', '.join(f'{s:g}' for s in r['speeds_rpm'])} rpm"
            )
            if k in coverage:
                c = coverage[k]
                low, high = c["frequency_range_hz"]
                band = f", {low:.4g}-{high:.4g} Hz" if math.isfinite(low) else ""
                lines.append(f"    covers {len(c['lines'])} lines{band}: {', '.join(c['lines'])}")
        status = str(ds.status.values[d])
        lines.append("")
        if status == "infeasible" and float(a.get("base_margin", 0.0)) > 1.0:
            lines.append(
                f"  infeasible: the base wheel alone breaks the requirement ({a['base_binding']}, "
                f"{float(a['base_margin']):.3g} x the limit, with every tolerance at 0): reduce what no "
                "tolerance covers (its imbalance, its other waviness) or tolerance it too"
            )
        elif status == "infeasible":
            lines.append("  no tolerance within the bounds meets the requirement (the lowest fails)")
        for k, (name, unit) in enumerate(zip(names, units)):
            g = lambda key: float(ds[key].values[d, k])  # noqa: E731
            lines.append(
                f"  {name:<22} tolerance {_fmt(g('tolerance'), unit):>12}  (bracket {_fmt(g('tolerance'), unit)}"
                f" - {_fmt(g('tolerance_fail'), unit)}; estimate {_fmt(g('tolerance_estimate'), unit)}, "
                f"{a['confidence']:.0%} CI {_fmt(g('tolerance_low'), unit)} - {_fmt(g('tolerance_high'), unit)})"
            )
            if math.isfinite(g("tolerance_corrected")):
                lines.append(f"  {'':<22} corrected by the harmonic balance: {_fmt(g('tolerance_corrected'), unit)}")
            if unit == "m" and 0 < g("tolerance") < FINEST_WAVINESS_M:
                lines.append(
                    f"  {'':<22} below the ~{FINEST_WAVINESS_M * 1e9:g} nm that race finishing can make and "
                    "roundness instruments resolve: not a tolerance a bearing can be built to"
                )
        if status == "upper_bound":
            lines.append(
                "  the upper tolerance bound meets the requirement: the answer may be larger (widen "
                "tolerance_bounds; the estimate extrapolates the first order beyond them)"
            )
        if int(ds.exceed_count.values[d]) >= 0:
            lines.append(
                f"  P(exceed) at the answer {float(ds.exceed_probability[d]):.4g} ({int(ds.exceed_count[d])} of "
                f"{a['wheels']}), interval {float(ds.exceed_low[d]):.4g} - {float(ds.exceed_high[d]):.4g}"
            )
            lines.append(
                f"  binding: {ds.binding_line.values[d]} on {ds.binding_channel.values[d]} at "
                f"{float(ds.binding_speed_rpm[d]):g} rpm (exceeds in {int(ds.binding_count[d])} wheels; "
                f"p-quantile amplitude / limit {float(ds.binding_quantile_ratio[d]):.3g})"
            )
        if int(ds.verify_wheels.values[d]) > 0:
            lines.append(
                f"  harmonic balance on {int(ds.verify_wheels[d])} wheels: HB / first-order margin median "
                f"{float(ds.verify_ratio_median[d]):.4f}, max {float(ds.verify_ratio_max[d]):.4f}, deviation "
                f"{float(ds.verify_deviation[d]):.3g}; {int(ds.verify_exceed_count[d])} exceed under the HB"
                + (f"; {int(ds.verify_failed[d])} did not converge" if int(ds.verify_failed[d]) > 0 else "")
            )
        if d == self.best and "integrator_wheels" in a and int(a["integrator_wheels"]) > 0:
            lines.append(
                f"  time integrator on {int(a['integrator_wheels'])} of them: largest |HB / integrator - 1| "
                f"{float(a['integrator_deviation']):.3g} over {int(a['integrator_lines'])} line-channels >= 20 dB "
                f"above its floor ({float(a['integrator_deviation_60dB']):.3g} over those >= 60 dB), "
                f"{float(a['integrator_binding_deviation']):.3g} on the binding line"
            )
        if ds.sizes["direction"] > 1:
            lines += [
                "",
                "  Pareto set (" + ", ".join(f"{n} [{'nm' if u == 'm' else u}]" for n, u in zip(names, units)) + "):",
            ]
            front = np.flatnonzero(ds.pareto.values)
            for k in front[np.argsort(ds.tolerance.values[front, 0])]:
                row = ds.tolerance.values[k]
                lines.append(
                    "    "
                    + "  ".join(f"{x * 1e9 if u == 'm' else x:10.4g}" for x, u in zip(row, units))
                    + f"   binding {ds.binding_line.values[k]} @ {float(ds.binding_speed_rpm[k]):g} rpm"
                )
        if a.get("notes", "none") != "none":
            lines += ["", f"  notes: {a['notes']}"]
        return "\n".join(lines)

    def plot(self, ax=None, *, kind: str = "exceedance", direction: int | None = None, variable: int = 0):
        """Draw into ``ax`` (default: a new Figure's axes). kind "exceedance": P(exceed) with its band
        against the tolerance of ``variable`` along ``direction`` (default best), the requirement marked;
        "pareto": the Pareto set of the first two variables. Returns the Axes."""
        from ..plotting import plot_tolerance

        return plot_tolerance(
            self, ax=ax, kind=kind, direction=self.best if direction is None else direction, variable=variable
        )

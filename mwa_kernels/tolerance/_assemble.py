"""Stage 6 of a tolerance design, the result: the search's answers, the verification's checks and the
line model's coverage gathered in the NetCDF-able dataset of a ToleranceResult (its layout: ToleranceResult)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import xarray as xr

from ._channels import COMBINED_CHANNELS
from ._line_model import LineModel
from ._result import ToleranceResult
from ._search import Search
from ._spec import ToleranceSpec
from ._verify import Verification


def assemble_result(spec: ToleranceSpec, model: LineModel, search: Search, checks: Verification) -> ToleranceResult:
    """The ToleranceResult of a search and its verification.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design (its settings go to the attrs).
    model : LineModel
        the first-order line model (its notes and coverage).
    search : Search
        the search's answers (``search_tolerances``).
    checks : Verification
        the harmonic-balance checks (``verify_pareto``).

    Returns
    -------
    ToleranceResult
        the answer's dataset.
    """
    n_dir = search.u.shape[0]
    out = {
        "tolerance": search.tolerance,
        "tolerance_fail": search.tolerance_fail,
        "tolerance_estimate": search.tolerance_estimate,
        "tolerance_low": search.tolerance_low,
        "tolerance_high": search.tolerance_high,
        "tolerance_corrected": checks.tolerance_corrected,
    }
    bound = [d for d in range(n_dir) if search.binding[d]]
    scalars = {
        "exceed_probability": search.exceed_probability,
        "exceed_low": search.exceed_low,
        "exceed_high": search.exceed_high,
        "binding_speed_rpm": _per_direction(n_dir, np.nan, {d: search.binding[d]["speed_rpm"] for d in bound}),
        "binding_quantile_ratio": _per_direction(
            n_dir, np.nan, {d: search.binding[d]["quantile_ratio"] for d in bound}
        ),
        **{
            f"verify_{k}": _per_direction(n_dir, np.nan, {d: v[key] for d, v in checks.checked.items()})
            for k, key in (("ratio_median", "median"), ("ratio_max", "max"), ("deviation", "deviation"))
        },
    }
    ints = {
        "exceed_count": search.exceed_count,
        "binding_requirement": _per_direction(n_dir, -1, {d: search.binding[d]["requirement"] for d in bound}),
        "binding_count": _per_direction(n_dir, -1, {d: search.binding[d]["count"] for d in bound}),
        **{
            f"verify_{k}": _per_direction(n_dir, -1, {d: v[key] for d, v in checks.checked.items()})
            for k, key in (("wheels", "wheels"), ("failed", "failed"), ("exceed_count", "exceed"))
        },
    }
    texts = {
        "status": list(search.status),
        "binding_line": [b.get("line", "") for b in search.binding],
        "binding_channel": [b.get("channel", "") for b in search.binding],
    }
    curve = {
        "curve_probability": search.curve_probability,
        "curve_low": search.curve_low,
        "curve_high": search.curve_high,
    }
    notes = list(model.notes) + list(search.notes) + list(checks.notes)
    ds = _dataset(spec, search.u, search.curve_t, out, scalars, ints, texts, curve, search.traces, search.pareto, notes)
    ds.attrs["base_margin"] = search.base_margin
    if search.base_where:
        ds.attrs["base_binding"] = "{line} on {channel} at {speed_rpm:g} rpm: {amplitude:.6g}".format(
            **search.base_where
        )
    ds.attrs["coverage"] = json.dumps(
        [
            {
                "requirement": item.index,
                "lines": list(item.peaks),
                "speeds_rpm": list(item.speeds_rpm),
                "frequency_range_hz": list(item.frequency_range_hz),
            }
            for item in model.items
        ]
    )
    return ToleranceResult(ds)


def with_integrator_check(result: ToleranceResult, direction: int, check: dict) -> ToleranceResult:
    """``result`` with the time integrator's check of ``direction`` (``integrate_answer``) in its attrs
    (``integrator_direction``, ``integrator_wheels``, ...).

    Parameters
    ----------
    result : ToleranceResult
        the assembled result.
    direction : int
        the direction the integrator checked (the reported one).
    check : dict
        ``integrator_check``'s dict.

    Returns
    -------
    ToleranceResult
        a result whose dataset carries the check.
    """
    attrs = {"integrator_direction": direction, **{f"integrator_{k}": v for k, v in check.items()}}
    return ToleranceResult(result.dataset.assign_attrs(attrs))


def _per_direction(n_dir: int, fill, values: dict) -> np.ndarray:
    """(direction,) of ``fill`` (NaN or -1: not computed) but at the directions ``values`` gives."""
    out = np.full(n_dir, fill)
    for d, v in values.items():
        out[d] = v
    return out


def _dataset(spec, u, curve_t, out, scalars, ints, texts, curve, traces, pareto, notes) -> xr.Dataset:
    """The result dataset of the per-direction arrays (see ToleranceResult for its layout)."""
    units = [v.unit for v in spec.variables]
    dv = ("direction", "variable")
    longs = {
        "tolerance": "largest tolerance meeting the requirement at confidence (last passing scale)",
        "tolerance_fail": "smallest failing tolerance of the bisection (first failing scale)",
        "tolerance_estimate": "tolerance where the sample P(exceed) = 1 - p (1 / p-quantile of the margins)",
        "tolerance_low": "order-statistic confidence interval of tolerance_estimate, low",
        "tolerance_high": "order-statistic confidence interval of tolerance_estimate, high",
        "tolerance_corrected": "tolerance divided by the median harmonic-balance / first-order margin ratio",
    }
    # m or kg m by variable: no one valid unit, a pointer to variable_unit instead (io/_cf.py)
    per_variable = {"units_by_variable": "variable_unit"}
    data = {k: (dv, v, {**per_variable, "long_name": longs[k]}) for k, v in out.items()}
    data["direction_vector"] = (dv, u, {**per_variable, "long_name": "tolerances at scale 1"})
    one = {
        "exceed_probability": "P(exceed) at tolerance",
        "exceed_low": "interval on P(exceed), low",
        "exceed_high": "interval on P(exceed), high (<= 1 - p)",
        "binding_speed_rpm": "speed of the binding line",
        "binding_quantile_ratio": "p-quantile of the binding line's amplitude / limit",
        "verify_ratio_median": "median HB / first-order margin",
        "verify_ratio_max": "largest HB / first-order margin",
        "verify_deviation": "largest |HB / first-order margin - 1|",
    }
    for k, v in scalars.items():
        data[k] = ("direction", v, {"units": "rpm" if k.endswith("rpm") else "1", "long_name": one[k]})
    for k, v in ints.items():
        data[k] = ("direction", v, {"units": "1", "long_name": k.replace("_", " ") + " (-1: not computed)"})
    for k, v in texts.items():
        data[k] = ("direction", np.array(v, dtype=str), {"long_name": k.replace("_", " ")})
    data["pareto"] = ("direction", pareto.astype(np.int8), {"units": "1", "long_name": "1: on the Pareto set"})
    curve_tol = curve_t[:, :, None] * u[:, None, :]
    data["curve_tolerance"] = (("direction", "point", "variable"), curve_tol, per_variable)
    for k, v in curve.items():
        data[k] = (("direction", "point"), v, {"units": "1", "long_name": k.replace("curve_", "P(exceed) ")})
    steps = max(len(t) for t in traces)
    trace = np.full((len(traces), steps, 3), np.nan)
    for d, t in enumerate(traces):
        trace[d, : len(t)] = np.array(t, float)
    data["search_scale"] = (("direction", "step"), trace[..., 0], {"units": "1", "long_name": "bisection scale t"})
    data["search_count"] = (("direction", "step"), trace[..., 1], {"units": "1", "long_name": "wheels exceeding"})
    data["search_meets"] = (("direction", "step"), trace[..., 2], {"units": "1", "long_name": "1: meets"})
    requirement = [
        dataclasses.asdict(r) | {"channel_components": list(COMBINED_CHANNELS.get(r.channel, (r.channel,)))}
        for r in spec.requirements
    ]
    attrs = {
        "title": "mwa_kernels tolerance design",
        "summary": "the bearing tolerances that keep a wheel's disturbance lines under their requirements with "
        f"probability {spec.probability:g} at confidence {spec.confidence:g} (docs/guide.md): the answer, the "
        "Pareto set, the exceedance curves and the search",
        "probability": spec.probability,
        "confidence": spec.confidence,
        "allowed_exceedance": 1 - spec.probability,
        "interval": spec.interval,
        "wheels": spec.wheels,
        "seed": spec.seed,
        "rtol": spec.rtol,
        "speeds_rpm": list(spec.all_speeds),
        "requirement": json.dumps(requirement),
        "variables": json.dumps([dataclasses.asdict(v) for v in spec.variables]),
        "method": "first-order gains, common random numbers, bisection on log scale; "
        f"{spec.interval} interval on P(exceed); order statistics for the estimate",
        "notes": "; ".join(notes) or "none",
    }
    if spec.study is not None:
        attrs["study"] = spec.study.name
    coords = {
        "direction": np.arange(u.shape[0]),
        "variable": [v.name for v in spec.variables],
        "variable_unit": ("variable", units),
        "variable_surface": ("variable", [v.surface for v in spec.variables]),
        "point": np.arange(curve_t.shape[1]),
        "step": np.arange(steps),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)

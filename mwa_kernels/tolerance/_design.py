"""design_tolerance: the search along every tolerance direction, the answer's intervals, the binding
line, the exceedance curve and the harmonic-balance verification, gathered in a ToleranceResult."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import xarray as xr

from ..study import tolerance_statistics
from ._model import build_line_model
from ._result import ToleranceResult
from ._search import binding, binomial_interval, bisect_scale, directions, pareto_mask
from ._spec import COMBINED_CHANNELS, ToleranceSpec
from ._verify import Verifier, integrator_check, verify_answer

CURVE_POINTS = 81  # half over the whole search range, half within a factor 1.5 of the answer


def design_tolerance(
    spec: ToleranceSpec,
    gains: xr.Dataset,
    *,
    verify: Verifier | None = None,
    integrate: Verifier | None = None,
    base=None,
) -> ToleranceResult:
    """The largest tolerances meeting ``spec``'s requirement at first order (see the package docstring).

    Parameters
    ----------
    spec : the tolerance design (parse_tolerance / load_tolerance_study).
    gains : first-order gains (mwa_kernels.steady.first_order_gains layout) at the requirement's speeds.
    verify : the harmonic-balance hook (Verifier); None skips the verification.
    integrate : the time-integrator hook (``integrator_verifier``): the first ``spec.verify_integrator``
        wheels the harmonic balance verified at the reported answer (``ToleranceResult.best``) are run by
        the integrator and compared line by line with the harmonic balance; None skips it.
    base : the Parameters of the wheel verified (default: the study's base wheel).

    Returns
    -------
    ToleranceResult
    """
    model = build_line_model(spec, gains)  # refuses a search too large for memory before drawing
    draws = model.draws
    u, t_low = directions(spec)
    n_dir, n_var = u.shape
    curve_t = np.zeros((n_dir, CURVE_POINTS))
    out = {
        k: np.full((n_dir, n_var), np.nan)
        for k in (
            "tolerance",
            "tolerance_fail",
            "tolerance_estimate",
            "tolerance_low",
            "tolerance_high",
            "tolerance_corrected",
        )
    }
    scalars = {
        k: np.full(n_dir, np.nan)
        for k in (
            "exceed_probability",
            "exceed_low",
            "exceed_high",
            "binding_speed_rpm",
            "binding_quantile_ratio",
            "verify_ratio_median",
            "verify_ratio_max",
            "verify_deviation",
        )
    }
    ints = {
        k: np.full(n_dir, -1)
        for k in (
            "exceed_count",
            "binding_requirement",
            "binding_count",
            "verify_wheels",
            "verify_failed",
            "verify_exceed_count",
        )
    }
    texts = {k: [""] * n_dir for k in ("status", "binding_line", "binding_channel")}
    curve = {k: np.full((n_dir, CURVE_POINTS), np.nan) for k in ("curve_probability", "curve_low", "curve_high")}
    traces, notes = [], list(model.notes)
    checked: dict[int, dict] = {}
    n = spec.wheels
    base_margin, base_where = model.base_margin()
    if base_margin > 1.0:
        notes.append(
            "the base wheel alone breaks the requirement: {line} on {channel} at {speed_rpm:g} rpm is "
            "{amplitude:.4g} against {limit:g} with every tolerance at 0 (its imbalance or the waviness no "
            "tolerance replaces): no tolerance can meet it".format(**base_where)
        )
    linear = model.linear
    scale_at = {}
    for d in range(n_dir):
        margins_at = _margin_function(model, u[d], linear)
        scale_at[d] = margins_at
        t_pass, t_fail, status, trace = bisect_scale(margins_at, spec, t_low)
        if base_margin > 1.0:
            t_pass, t_fail, status = math.nan, t_low, "infeasible"
        traces.append(trace)
        texts["status"][d] = status
        out["tolerance"][d], out["tolerance_fail"][d] = t_pass * u[d], t_fail * u[d]
        # the point estimate: the scale where the sample P(exceed) is 1 - p (the p-quantile of the
        # margins is 1), with its distribution-free (order-statistic) interval
        est, est_low, est_high, st_notes = _estimates(margins_at, spec, t_low, linear)
        out["tolerance_estimate"][d] = est * u[d]
        out["tolerance_low"][d], out["tolerance_high"][d] = est_low * u[d], est_high * u[d]
        notes += [f"direction {d}: {x}" for x in st_notes]
        curve_t[d] = _curve_scales(t_low, t_pass if math.isfinite(t_pass) else t_fail)
        counts = np.array([np.count_nonzero(margins_at(t) > 1.0) for t in curve_t[d]])
        curve["curve_probability"][d] = counts / n
        for j, c in enumerate(counts):
            curve["curve_low"][d, j], curve["curve_high"][d, j] = binomial_interval(
                c, n, spec.confidence, spec.interval
            )
        if math.isfinite(t_pass):
            count = int(np.count_nonzero(margins_at(t_pass) > 1.0))
            ints["exceed_count"][d] = count
            scalars["exceed_probability"][d] = count / n
            scalars["exceed_low"][d], scalars["exceed_high"][d] = binomial_interval(
                count, n, spec.confidence, spec.interval
            )
            b = binding(model, t_pass * u[d], spec)
            ints["binding_requirement"][d], ints["binding_count"][d] = b["requirement"], b["count"]
            scalars["binding_speed_rpm"][d], scalars["binding_quantile_ratio"][d] = b["speed_rpm"], b["quantile_ratio"]
            texts["binding_line"][d], texts["binding_channel"][d] = b["line"], b["channel"]
    pareto = pareto_mask(out["tolerance"]) if n_var > 1 else np.isfinite(out["tolerance"][:, 0])
    # the harmonic balance checks the Pareto set only: a dominated direction is never an answer
    for d in np.flatnonzero(pareto) if verify is not None and spec.verify_wheels > 0 else ():
        t_pass = float(out["tolerance"][d][0] / u[d][0])
        if texts["status"][d] == "upper_bound":
            # the answer is the search's bound, not the requirement's: widen the bounds first (a
            # harmonic balance at the largest amplitudes searched is also the slowest to converge)
            notes.append(f"direction {d}: not verified: the upper tolerance bound meets the requirement")
            continue
        v = verify_answer(spec, draws, model, scale_at[d](t_pass), t_pass, u[d], verify, base)
        checked[d] = v
        scalars["verify_ratio_median"][d], scalars["verify_ratio_max"][d] = v["median"], v["max"]
        scalars["verify_deviation"][d] = v["deviation"]
        ints["verify_wheels"][d], ints["verify_exceed_count"][d] = v["wheels"], v["exceed"]
        ints["verify_failed"][d] = v["failed"]
        if v["median"] > 0:  # 0: the harmonic balance shows none of the lines, nothing to scale by
            out["tolerance_corrected"][d] = out["tolerance"][d] / v["median"]
    if verify is None or spec.verify_wheels == 0:
        notes.append("no harmonic-balance verification (no solver given or verify_wheels = 0)")
    ds = _dataset(spec, u, curve_t, out, scalars, ints, texts, curve, traces, pareto, notes)
    ds.attrs["base_margin"] = base_margin
    if base_where:
        ds.attrs["base_binding"] = "{line} on {channel} at {speed_rpm:g} rpm: {amplitude:.6g}".format(**base_where)
    ds.attrs["coverage"] = json.dumps(
        [
            {
                "requirement": item.index,
                "lines": list(item.peaks),
                "speeds_rpm": list(item.speeds),
                "frequency_range_hz": list(item.frequency_range_hz),
            }
            for item in model.items
        ]
    )
    result = ToleranceResult(ds)
    best = result.best
    if integrate is not None and spec.verify_integrator > 0 and best in checked:
        check = integrator_check(
            checked[best], spec.verify_integrator, len(model.speeds), integrate, texts["binding_line"][best]
        )
        ds.attrs.update({"integrator_direction": best, **{f"integrator_{k}": v for k, v in check.items()}})
    return result


def _margin_function(model, direction: np.ndarray, linear: bool):
    """t -> the wheels' margins at the tolerances t ``direction``: with no base line on a requirement
    they are t times those at scale 1 (computed once), else the model's at each t."""
    if linear:
        at_one = model.margins(direction)
        return lambda t: t * at_one
    return lambda t: model.margins(t * direction)


def _estimates(margins_at, spec, t_low: float, linear: bool) -> tuple[float, float, float, list]:
    """(estimate, low, high, notes): the scales [1] where the p-quantile of the margins, and the ends of
    its order-statistic interval (study.tolerance_statistics), reach 1. Linear margins: 1 / the
    quantile at scale 1, exactly; else a bisection on log t of each (the quantiles grow with t: the base
    lines are fixed, the toleranced ones scale)."""

    def quantiles(t):
        st = tolerance_statistics(margins_at(t), percentiles=(100 * spec.probability,), confidence=spec.confidence)
        return [float(st[k][0]) for k in ("value", "upper", "lower")], st["notes"]

    (q, q_hi, q_lo), notes = quantiles(1.0)
    if linear:
        return tuple(1.0 / x if x > 0 else (np.inf if k == 0 else np.nan) for k, x in enumerate((q, q_hi, q_lo))) + (
            notes,
        )
    out = []
    at_low, at_high = quantiles(t_low * 1e-3)[0], quantiles(1e3)[0]
    for k in range(3):
        lo, hi = t_low * 1e-3, 1e3
        if at_low[k] > 1 or not math.isfinite(at_high[k]):
            out.append(math.nan)
            continue
        if at_high[k] <= 1:
            out.append(np.inf if k == 0 else math.nan)
            continue
        while hi / lo - 1 > spec.rtol:
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if quantiles(mid)[0][k] <= 1 else (lo, mid)
        out.append(lo)
    return out[0], out[1], out[2], notes


def _curve_scales(t_low: float, t_answer: float) -> np.ndarray:
    """CURVE_POINTS scales [1]: log-spaced over [t_low, 1], and as many again near ``t_answer``, sorted."""
    half = CURVE_POINTS // 2
    wide = np.geomspace(t_low, 1.0, CURVE_POINTS - half)
    near = np.geomspace(max(t_low, t_answer / 1.5), min(1.0, t_answer * 1.5), half)
    return np.sort(np.concatenate([wide, near]))


def _dataset(spec, u, curve_t, out, scalars, ints, texts, curve, traces, pareto, notes) -> xr.Dataset:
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

"""Stage 5 of a tolerance design, the verification: the harmonic balance on sample wheels of every
Pareto answer (``verify_pareto``, through a Verifier of ``_verifiers``), its margins against the first
order's and the correction they give the tolerance; then the time integrator on the wheels of the
reported answer, line by line against the harmonic balance (``integrate_answer``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from .._status import Status
from ._channels import semi_major
from ._draw import wheel_parameters
from ._line_model import LineModel
from ._search import Search
from ._spec import ToleranceSpec
from ._verifiers import Verifier


@dataclass(frozen=True)
class Verification:
    """The harmonic-balance checks of a search: ``checked`` direction -> ``verify_answer``'s dict (the
    directions verified), ``tolerance_corrected`` (direction, variable) [m or kg m] (NaN: not
    corrected), and ``notes`` on the directions left unverified."""

    checked: dict[int, dict]
    tolerance_corrected: np.ndarray
    notes: tuple[str, ...] = ()


def verify_pareto(
    spec: ToleranceSpec, model: LineModel, search: Search, verify: Verifier | None, base=None
) -> Verification:
    """The harmonic balance (``verify_answer``) on ``spec.verify_wheels`` wheels of each Pareto answer of
    ``search`` (a dominated direction is never an answer), and the tolerances it corrects.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design (verify_wheels, its study's base wheel).
    model : LineModel
        the first-order line model of the search.
    search : Search
        the search's answers.
    verify : Verifier or None
        the harmonic-balance hook (``steady_verifier``); None: no verification.
    base : Parameters, optional
        the wheel verified (default: the study's base wheel).

    Returns
    -------
    Verification
        the checks per verified direction and the corrected tolerances.

    Raises
    ------
    ValueError
        no wheel to verify (``verify_answer``), or a verifier's output that does not fit (``hb_margins``).
    """
    checked: dict[int, dict] = {}
    corrected = np.full(search.tolerance.shape, np.nan)
    notes = []
    for d in np.flatnonzero(search.pareto) if verify is not None and spec.verify_wheels > 0 else ():
        # the scale as the answer states it (its tolerance over the direction's)
        t_pass = float(search.tolerance[d][0] / search.u[d][0])
        if search.status[d] == "upper_bound":
            # the answer is the search's bound, not the requirement's: widen the bounds first (a
            # harmonic balance at the largest amplitudes searched is also the slowest to converge)
            notes.append(f"direction {d}: not verified: the upper tolerance bound meets the requirement")
            continue
        v = verify_answer(spec, model.draws, model, search.margins[d](t_pass), t_pass, search.u[d], verify, base)
        checked[d] = v
        if v["median"] > 0:  # 0: the harmonic balance shows none of the lines, nothing to scale by
            corrected[d] = search.tolerance[d] / v["median"]
    if verify is None or spec.verify_wheels == 0:
        notes.append("no harmonic-balance verification (no solver given or verify_wheels = 0)")
    return Verification(checked, corrected, tuple(notes))


def verify_answer(spec, draws, model, margins, t_pass, u, verify, base) -> dict:
    """Harmonic balance on the wheels whose first-order margin at the answer is nearest 1 (those decide
    the exceedance): the ratio of their HB margin to the first-order one, its median (the correction
    factor of the tolerance), largest value and largest |ratio - 1| (the deviation), and how many of
    them exceed under the HB.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance study (verify_wheels, wheels and its study's base wheel).
    draws : UnitDraws
        the search's unit draws (``draw_units``).
    model : LineModel
        the first-order line model of the search.
    margins : numpy.ndarray
        (wheel,) first-order margins [1] at the answer, the tolerances ``t_pass u``.
    t_pass : float
        the answer's scale [1].
    u : numpy.ndarray
        (variable,) the tolerance direction [m or kg m].
    verify : Verifier
        the harmonic-balance hook (``steady_verifier``).
    base : Parameters or None
        the wheel; None: the base wheel of ``spec``'s study.

    Returns
    -------
    dict
        wheels (verified), failed (those whose harmonic balance failed), median and max of the ratio
        of HB to first-order margin, deviation (the largest abs(ratio - 1)) and exceed (wheels above
        1 under the HB; -1 where no wheel could be compared); params (the verified wheels' Parameters,
        wheel by wheel, each at every speed, nearest margin 1 first) and result (the verifier's
        Dataset for them), for ``integrator_check``.

    Raises
    ------
    ValueError
        no wheel: ``base`` None and ``spec`` not read from a study file.
    """
    base = base if base is not None else (spec.study.base if spec.study is not None else None)
    if base is None:
        raise InputError("verify needs the wheel's Parameters: pass base= or a spec read from a study file")
    m = min(spec.verify_wheels, spec.wheels)
    wheels = np.argsort(np.abs(np.asarray(margins) - 1.0), kind="stable")[:m]
    params, speeds = [], list(model.speeds_rpm)
    for w in wheels:
        wheel = wheel_parameters(base, spec, draws, t_pass * u, int(w))
        params += [wheel.with_values("operation", speed_rpm=s) for s in speeds]
    result = verify(params)
    checked = {"params": params, "result": result}
    first = model.margins(t_pass * u, wheels)
    hb = hb_margins(result, model, len(wheels))
    ok = np.isfinite(hb) & (first > 0)  # a wheel with no first-order line has no ratio to compare
    ratio = hb[ok] / first[ok]
    if not ok.any():  # every wheel failed in the harmonic balance: nothing to compare
        return {
            "wheels": len(wheels),
            "failed": len(wheels),
            "median": np.nan,
            "max": np.nan,
            "deviation": np.nan,
            "exceed": -1,
            **checked,
        }
    return {
        **checked,
        "wheels": len(wheels),
        "failed": int(np.count_nonzero(~ok)),
        "median": float(np.median(ratio)),
        "max": float(np.max(ratio)),
        "deviation": float(np.max(np.abs(ratio - 1.0))),
        "exceed": int(np.count_nonzero(hb[ok] > 1.0)),
    }


def hb_margins(result: xr.Dataset, model: LineModel, n_wheels: int) -> np.ndarray:
    """Per wheel, the largest line amplitude / limit of a harmonic-balance result whose configs are
    (wheel, speed) in the order _verify built them; a combined channel is the ellipse semi-major axis
    when peak_phase is given, else the larger component. NaN for a wheel with a config whose
    ``status`` (if given) is not 0: a harmonic balance that did not converge says nothing.

    Parameters
    ----------
    result : xarray.Dataset
        the verifier's output: peak_amplitude (config, peak, channel), optionally peak_phase [rad]
        and status (config).
    model : LineModel
        the first-order line model (its items, speeds and limits).
    n_wheels : int
        the number of wheels: the configs are n_wheels x len(model.speeds_rpm).

    Returns
    -------
    numpy.ndarray
        (wheel,) margins [1]; NaN for a wheel whose harmonic balance failed.

    Raises
    ------
    ValueError
        ``result`` without peak_amplitude (config, peak, channel) or with another number of configs.
    """
    if "peak_amplitude" not in result or set(result.peak_amplitude.dims) != {"config", "peak", "channel"}:
        raise InputError("the verifier must return a Dataset with peak_amplitude (config, peak, channel)")
    n_speed = len(model.speeds_rpm)
    if result.sizes["config"] != n_wheels * n_speed:
        raise InputError(f"the verifier returned {result.sizes['config']} configs for {n_wheels * n_speed} asked")
    out = np.zeros(n_wheels)
    failed = np.zeros(n_wheels, bool)
    if "status" in result and result.status.dims == ("config",):
        failed = (result.status.values != Status.CONVERGED).reshape(n_wheels, n_speed).any(axis=1)
    missing = sorted({p for item in model.items for p in item.peaks} - set(map(str, result.peak.values)))
    if missing:
        # a line the check cannot see would count as 0: the comparison would miss it silently
        raise InputError(f"the verifier's catalogue lacks the requirement's lines {missing[:8]}: build it with them")
    for item in model.items:
        amp = result.peak_amplitude.sel(peak=list(item.peaks)).sel(channel=list(item.channels))
        a = amp.transpose("config", "peak", "channel").values.reshape(n_wheels, n_speed, len(item.peaks), -1)
        if len(item.channels) == 2 and "peak_phase" in result:
            ph = result.peak_phase.sel(peak=list(item.peaks)).sel(channel=list(item.channels))
            z = a * np.exp(1j * ph.transpose("config", "peak", "channel").values.reshape(a.shape))
            a = semi_major(z[..., 0], z[..., 1])
        else:
            a = a.max(axis=-1)
        s = [model.speeds_rpm.index(x) for x in item.speeds_rpm]
        a = np.nan_to_num(a[:, s], nan=0.0)  # NaN: a line the wheel's sources cannot make
        if item.within is not None:
            a = np.where(item.within[None], a, 0.0)
        out = np.maximum(out, a.reshape(n_wheels, -1).max(axis=1, initial=0.0) / item.limit)
    return np.where(failed, np.nan, out)


#: Lines the integrator check compares: at least this far above the integrator's floor [1] (20 dB) and
#: separable in its window; 1000 (60 dB) for the figure its own floor no longer blurs (study/_lines.py).
INTEGRATOR_ABOVE_FLOOR = 10.0
INTEGRATOR_CLEAR = 1000.0


def integrator_check(checked: dict, count: int, n_speeds: int, integrate: Verifier, binding: str = "") -> dict:
    """The time integrator on the first ``count`` wheels a harmonic-balance check verified (those whose
    first-order margin is nearest 1), line by line against the harmonic balance.

    Parameters
    ----------
    checked : dict
        ``verify_answer``'s params and result.
    count : int
        the wheels to integrate (each at its ``n_speeds`` speeds).
    n_speeds : int
        the speeds per wheel.
    integrate : Verifier
        the integrator hook (``integrator_verifier``).
    binding : str
        the binding line's name: its own largest deviation is reported too.

    Returns
    -------
    dict
        wheels (integrated), lines (line-channels compared, >= 20 dB above the integrator's floor and
        separable), deviation (the largest abs(HB / integrator - 1) over them), deviation_60dB (over
        those >= 60 dB above the floor), binding_deviation (over the binding line's channels; NaN if
        it is not compared) [1].
    """
    k = min(count, len(checked["params"]) // max(n_speeds, 1))
    if k <= 0:
        return {"wheels": 0, "lines": 0, "deviation": np.nan, "deviation_60dB": np.nan, "binding_deviation": np.nan}
    ref = integrate(checked["params"][: k * n_speeds])
    mine = checked["result"].isel(config=slice(0, k * n_speeds))
    common = [p for p in mine.peak.values if p in set(ref.peak.values)]
    order = ("config", "peak", "channel")
    r_amp = ref.peak_amplitude.sel(peak=common).transpose(*order).values
    floor = ref.peak_above_floor.sel(peak=common).transpose(*order).values
    separable = ref.peak_separable.sel(peak=common).transpose("config", "peak").values[..., None]
    channels = list(ref.channel.values)
    m_amp = mine.peak_amplitude.sel(peak=common, channel=channels).transpose(*order).values
    ok = np.isfinite(m_amp) & np.isfinite(r_amp) & (r_amp > 0)
    if "status" in mine:
        ok &= (mine.status.values == Status.CONVERGED)[:, None, None]
    with np.errstate(all="ignore"):
        dev = np.abs(m_amp / r_amp - 1)

    def largest(mask):
        return float(dev[mask].max()) if mask.any() else float("nan")

    strong = ok & separable & (floor >= INTEGRATOR_ABOVE_FLOOR)
    at_binding = strong & (np.asarray(common) == binding)[None, :, None]
    return {
        "wheels": k,
        "lines": int(strong.sum()),
        "deviation": largest(strong),
        "deviation_60dB": largest(strong & (floor >= INTEGRATOR_CLEAR)),
        "binding_deviation": largest(at_binding),
    }


def integrate_answer(
    spec: ToleranceSpec, model: LineModel, checks: Verification, best: int, binding: str, integrate: Verifier | None
) -> dict | None:
    """The time integrator on the first ``spec.verify_integrator`` wheels the harmonic balance verified
    at the reported answer ``best`` (``integrator_check``); None where it does not run (no hook, none
    asked, or that direction not verified).

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design (verify_integrator).
    model : LineModel
        the first-order line model (its speeds).
    checks : Verification
        the harmonic-balance checks (``verify_pareto``).
    best : int
        the reported direction (``ToleranceResult.best``).
    binding : str
        the binding line of that direction.
    integrate : Verifier or None
        the integrator hook (``integrator_verifier``).

    Returns
    -------
    dict or None
        ``integrator_check``'s dict, or None.
    """
    if integrate is None or spec.verify_integrator <= 0 or best not in checks.checked:
        return None
    return integrator_check(checks.checked[best], spec.verify_integrator, len(model.speeds_rpm), integrate, binding)

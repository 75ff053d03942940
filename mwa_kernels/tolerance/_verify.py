"""The harmonic-balance check of a first-order tolerance answer: a hook that solves sample wheels
(``steady_verifier``: mwa_kernels.steady), and the comparison of its margins with the first order."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from ._model import LineModel, semi_major, wheel_harmonics

#: verify(params) -> Dataset with peak_amplitude (config, peak, channel) [N or N m] (and optionally
#: peak_phase [rad]) of the harmonic balance, one config per Parameters given, in their order.
Verifier = Callable[[Sequence], xr.Dataset]


def steady_verifier(*, inner_orders: int | None = None, outer_orders: int | None = None) -> Verifier:
    """A Verifier from mwa_kernels.steady: harmonic_balance of the wheels, steady_lines on their line
    catalogue (spectra.wheel_line_catalogue with ``inner_orders``, ``outer_orders``).

    Parameters
    ----------
    inner_orders : int, optional
        the inner-race orders of the line catalogue (IF_1 .. IF_n); default: enough for every
        first-order line of the wheels' harmonics (their largest order plus one, at least 30).
    outer_orders : int, optional
        the outer-race orders of the line catalogue (OF_1 .. OF_m); default as ``inner_orders``.

    Returns
    -------
    Verifier
        verify(params) -> Dataset of peak_amplitude, peak_phase (config, peak, channel) and status
        (config) (0: converged), one config per Parameters.

    Raises
    ------
    RuntimeError
        mwa_kernels.steady is not available.
    """
    try:
        from ..steady import harmonic_balance, steady_lines
    except ImportError:
        raise RuntimeError("mwa_kernels.steady (harmonic_balance) is not available: no verification") from None
    from ..spectra import wheel_line_catalogue

    def verify(params: Sequence) -> xr.Dataset:
        # a race harmonic of order n makes its first-order lines up to order n + 1 (IF_{n+1}, Omega+OF_{n+1})
        top = max(
            [30]
            + [
                h.order + 1
                for p in params
                for s in ("inner_radial", "inner_axial", "outer_radial", "outer_axial")
                for h in getattr(p.waviness, s)
            ]
        )
        lines = wheel_line_catalogue(
            list(params),
            inner_orders=inner_orders or top,
            outer_orders=outer_orders or top,
            natural_hz=None,
        )
        lattice = np.stack([lines[f"peak_{k}_order"].values for k in ("cage", "outer", "spin")], axis=1)
        state = harmonic_balance(list(params), lattice=lattice)
        out = steady_lines(state, lines)
        return out.assign(
            status=("config", np.asarray(state.status), {"long_name": "harmonic balance status (0: converged)"})
        )

    return verify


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
    from .._params import Harmonic

    base = base if base is not None else (spec.study.base if spec.study is not None else None)
    if base is None:
        raise InputError("verify needs the wheel's Parameters: pass base= or a spec read from a study file")
    m = min(spec.verify_wheels, spec.wheels)
    wheels = np.argsort(np.abs(np.asarray(margins) - 1.0), kind="stable")[:m]
    params, speeds = [], list(model.speeds)
    for w in wheels:
        harmonics = wheel_harmonics(spec, draws, t_pass * u, int(w))
        wheel = base
        changes = {s: tuple(Harmonic(*h) for h in hs) for s, hs in harmonics.items() if s != "static_imbalance"}
        if changes:
            wheel = wheel.replace(waviness=dataclasses.replace(wheel.waviness, **changes))
        if "static_imbalance" in harmonics:
            ((_, amount, phase),) = harmonics["static_imbalance"]
            wheel = wheel.with_values("wheel", static_imbalance=amount, static_imbalance_phase=phase)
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
        the number of wheels: the configs are n_wheels x len(model.speeds).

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
    n_speed = len(model.speeds)
    if result.sizes["config"] != n_wheels * n_speed:
        raise InputError(f"the verifier returned {result.sizes['config']} configs for {n_wheels * n_speed} asked")
    out = np.zeros(n_wheels)
    failed = np.zeros(n_wheels, bool)
    if "status" in result and result.status.dims == ("config",):
        failed = (result.status.values != 0).reshape(n_wheels, n_speed).any(axis=1)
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
        s = [model.speeds.index(x) for x in item.speeds]
        a = np.nan_to_num(a[:, s], nan=0.0)  # NaN: a line the wheel's sources cannot make
        if item.within is not None:
            a = np.where(item.within[None], a, 0.0)
        out = np.maximum(out, a.reshape(n_wheels, -1).max(axis=1, initial=0.0) / item.limit)
    return np.where(failed, np.nan, out)


def integrator_verifier(study, *, orders: int = 30) -> Verifier:
    """A Verifier from the time integrator: the ``study``'s ``response`` analysis (mwa_kernels.study
    run_chunk: its simulation settings, its line fit) of the wheels, with the line catalogue extended
    to ``orders`` inner and outer orders (the tolerance's lines). Its output carries the fit's
    peak_above_floor and peak_separable, which ``integrator_check`` uses to compare only the lines the
    integrator measures.

    Parameters
    ----------
    study : StudySpec
        the tolerance's study (its base wheel, simulation and spectrum settings).
    orders : int
        the inner- and outer-race orders of the line catalogue.

    Returns
    -------
    Verifier
        integrate(params) -> the response analysis' Dataset (config, peak, channel), one config per
        Parameters.
    """
    from ..study import run_chunk

    spectrum = dict(study.spectrum)
    spectrum["inner_orders"] = max(int(spectrum["inner_orders"]), orders)
    spectrum["outer_orders"] = max(int(spectrum["outer_orders"]), orders)
    response = dataclasses.replace(study, analysis="response", spectrum=spectrum)

    def integrate(params: Sequence) -> xr.Dataset:
        return run_chunk(response, list(params), list(range(len(params))))

    return integrate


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
        ok &= (mine.status.values == 0)[:, None, None]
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

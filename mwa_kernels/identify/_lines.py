"""From each record of a test campaign to its measured lines (docs/identification.md, issue 22 section 2).

Per record, in this order:

1. The speed (``estimate_speed``): the frequency of the 1x line (Omega) by a least-squares frequency fit,
   jointly over the radial interface channels (Fx, Fy, Mx, My: the imbalance's line), each channel with
   its own amplitude, phase and offset and a weight of 1 / its local noise variance; started from a coarse
   search of the zero-padded Hann spectrum within ``search`` of the stated speed (or the tacho's mean),
   then Gauss-Newton on the frequency with the linear parameters projected out (variable projection), on
   the record cleaned of the other catalogue lines. Its standard uncertainty is the fit's (the sandwich
   of the Hann-weighted least squares with the local noise: Hann weighting costs a factor ~1.5 in standard
   deviation over the Cramer-Rao bound of a boxcar fit, for a tenfold lower leakage from the other lines).
   The drift: the same fit in ``n_windows`` sub-windows; a spread beyond ``max_drift`` relative (by more
   than three of its standard uncertainties: a spread the noise explains is no drift) is an InputError.
2. The kinematics (``fit_cage_ratio``): the lines' frequencies are f_Omega |p r + q (1 - r) + s sigma(r)|,
   r = f_c / f_Omega the cage ratio (bearing.ball_kinematics: r = (1 + gamma) / 2, sigma the spin ratio
   of the same gamma). A built wheel's contact angle is not the drawing's, and 0.1 % on r moves a 600 Hz
   inner-race line by two bins of a 3 s record, where a fit at the model's frequency loses most of the
   line. So r is fitted: the power of the cage-tied lines (those whose frequency depends on r), summed
   with weights 1 / local noise, is maximised over r within ``search`` of the model's ratio; the lines
   standing clear of the floor there (CLEAR_ABOVE_FLOOR) then have their frequency fitted (as the speed)
   and r is the inverse-variance mean of what each gives. No clear line: the model's ratio.
3. The lines (``record_lines``): amplitude and phase of every catalogue line by the package's joint
   least-squares line fit (spectra.fit_lines, Hann weight, separation 1 / T) at those frequencies, phases
   relative to the record's first sample (t = 0 there). The noise floor and the uncertainty of each line
   come from the spectrum of the fit's residual in a band of +-FLOOR_BINS bins (1 / T) about the line,
   without the bins within EXCLUDE_BINS of any catalogue line (where the fit has taken the noise out with
   the line) and the lowest EXCLUDE_BINS bins: sigma^2, the white-noise variance per sample equivalent to
   the local noise density, is the band's median Hann periodogram / ln 2 (the median of an exponential
   variate; robust to an unmodelled line in the band) / sum(w^2). A fitted cosine or sine coefficient
   then has the variance u^2 = 2 sigma^2 sum(w^2) / (sum w)^2 x its variance inflation (the line fit's
   line_variance_inflation: neighbours within a few bins), the amplitude's standard uncertainty is u (for
   an amplitude well above it; at the floor the amplitude is Rice distributed, biased up), and the floor
   is the RMS amplitude that the fit returns from noise alone at that frequency, sqrt(2) u: a line
   amplitude in the fit's own normalisation, which the flat-top spectrum's median (spectra.analyse_lines)
   is not. ``peak_above_floor`` = amplitude / floor.

``measured_lines`` runs them over a campaign (the cage ratio pooled over its records by default: one wheel,
one contact angle, so every line stays a fixed multiple of the speed as the empirical disturbance model
needs), checks that records at the same speed agree on their Omega line, and returns the dataset in the
run-up layout that ``disturbance.fit_disturbance_model`` reads. The steps live in their own modules: the
speed in _speed.py, the cage ratio in _cage.py, the spectra, floors and fits they share in _record_signal.py.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._status import Status, status_attrs
from ..steady import first_order_lattice, lines_named, named_points
from ..steady._gains import _peak_coords
from ..system import CHANNEL_UNITS, CHANNELS
from ._cage import CageRatioFit, _model_ratio, _multiples, fit_cage_ratio
from ._record_signal import _floor_factor, _line_fit, _signal, _Spectrum
from ._speed import SpeedEstimate, estimate_speed

__all__ = [
    "CageRatioFit",
    "SpeedEstimate",
    "estimate_speed",
    "fit_cage_ratio",
    "measured_lines",
    "record_lines",
]

#: Records are at the same speed within this many combined standard uncertainties of their speeds, or within
#: SAME_SPEED_RTOL relative (a repeat run at one set speed: a speed controller holds it to ~1e-4, far more
#: than the ~1e-6 uncertainty of a speed estimate).
SAME_SPEED_SIGMAS = 3.0
SAME_SPEED_RTOL = 1e-4
#: Records at the same speed disagree where an Omega amplitude differs by more than this many combined
#: standard uncertainties in a channel.
DISAGREE_SIGMAS = 5.0
#: How the cage ratio of the lines' frequencies is chosen (measured_lines).
KINEMATICS = ("pooled", "record", "model")
_METHOD = (
    "per record: the speed from the 1x line (Hann-weighted least-squares frequency fit, radial interface "
    "channels jointly); the cage ratio fitted to the cage-tied lines clear of the floor; every catalogue line "
    "by spectra.fit_lines (hann, separation 1/T) at f_Omega |p r + q (1 - r) + s sigma(r)|, t = 0 at the "
    "record's first sample; floor sqrt(2) u and uncertainty u from the residual's local spectrum "
    "(mwa_kernels/identify/_lines.py)"
)


# ----------------------------------------------------------------------------- lines


def record_lines(
    time_s,
    channels: Mapping[str, np.ndarray],
    line_frequency,
    *,
    names: Sequence[str] | None = None,
    record: str = "the record",
) -> xr.Dataset:
    """Every line's amplitude, phase, noise floor and uncertainty in one record (module docstring, step 3).

    Parameters
    ----------
    time_s : array_like
        (N,) uniform sample times [s]; phases are relative to the first (t = 0 there).
    channels : mapping
        model channel name -> (N,) samples [N, N m].
    line_frequency : array_like
        (m,) the lines' frequencies [Hz]; NaN, <= 0 or above Nyquist: absent (NaN values).
    names : sequence of str, optional
        the lines' names (the ``peak`` coordinate; default peak_0, peak_1, ...).
    record : str
        the record's name, for the errors.

    Returns
    -------
    xarray.Dataset
        dims (peak, channel): ``peak_amplitude`` (single-sided peak, the channel's unit), ``peak_phase``
        [rad] (A cos(2 pi f t + phase)), ``peak_floor``, ``peak_amplitude_uncertainty``,
        ``peak_above_floor`` [1]; (peak,) ``line_frequency`` [Hz] (NaN where absent), ``peak_found``,
        ``peak_separable``, ``peak_coincident_with``.

    Raises
    ------
    ValueError
        bad input.
    """
    t, chans, x = _signal(time_s, channels, record)
    hz = np.asarray(line_frequency, float).ravel()
    names = [f"peak_{k}" for k in range(hz.size)] if names is None else [str(n) for n in names]
    if len(names) != hz.size:
        raise InputError(f"record {record}: names has {len(names)} entries for {hz.size} line frequencies")
    fit = _line_fit(t, x, hz)
    found = fit["line_fitted"].values[0]
    fitted_hz = np.where(found, hz, np.nan)
    residual = _Spectrum.of(t, fit["residual"].values)
    sigma2 = residual.noise(fitted_hz, fitted_hz)  # (m, C)
    vif = fit["line_variance_inflation"].values[0][:, None]
    u = _floor_factor(residual) * np.sqrt(sigma2 * vif)
    amplitude = fit["line_amplitude"].values[0]
    floor = math.sqrt(2.0) * u
    with np.errstate(divide="ignore", invalid="ignore"):
        above = np.where(floor > 0, amplitude / floor, np.where(amplitude > 0, np.inf, np.nan))
    pc, p = ("peak", "channel"), ("peak",)
    by_channel = {"units_by_channel": "channel_unit"}
    return xr.Dataset(
        {
            "peak_amplitude": (pc, amplitude, {**by_channel, "long_name": "line amplitude, single-sided peak"}),
            "peak_phase": (
                pc,
                fit["line_phase"].values[0],
                {"units": "rad", "long_name": "line phase, t = 0 at the first sample"},
            ),
            "peak_floor": (pc, floor, {**by_channel, "long_name": "local noise floor as a line amplitude"}),
            "peak_amplitude_uncertainty": (pc, u, {**by_channel, "long_name": "standard uncertainty of the amplitude"}),
            "peak_above_floor": (pc, above, {"units": "1", "long_name": "line amplitude over its floor"}),
            "line_frequency": (p, fitted_hz, {"units": "Hz", "long_name": "line frequency (NaN: not fitted)"}),
            "peak_found": (p, found, {"units": "1", "long_name": "line fitted (below Nyquist)"}),
            "peak_separable": (
                p,
                fit["line_separable"].values[0] & found,
                {"units": "1", "long_name": "line separable"},
            ),
            "peak_coincident_with": (
                p,
                fit["line_coincident_with"].values[0].astype(str),
                {"long_name": "lines at the same frequency"},
            ),
        },
        coords={
            "peak": names,
            "channel": chans,
            "channel_unit": ("channel", [CHANNEL_UNITS[CHANNELS.index(c)] for c in chans]),
        },
    )


# ----------------------------------------------------------------------------- campaign


def _catalogue(params: Parameters, surfaces, orders) -> tuple[np.ndarray, list[str], dict]:
    """(lattice (m, 3), names, peak coordinates) as first_order_gains holds them with lines=["Omega",
    "2Omega"]: the first-order lattice of the surfaces and orders, the two rotation lines after it where it
    lacks them (steady/_gains.py)."""
    lattice, _ = first_order_lattice(params, surfaces, orders)
    extra = [pt for pt in named_points(["Omega", "2Omega"]) if not (lattice == pt).all(axis=1).any()]
    if extra:
        lattice = np.concatenate([lattice, np.array(extra, int)])
    names = lines_named(lattice)
    return lattice, names, _peak_coords(lattice, names)


def _check_same_speed(speeds: list[SpeedEstimate], lines: list[xr.Dataset], labels: list[str], k_omega: int) -> None:
    """InputError where two records at the same speed (SAME_SPEED_SIGMAS or SAME_SPEED_RTOL) disagree on
    their Omega line beyond their noise (DISAGREE_SIGMAS in a channel), the second record's amplitudes
    taken to the first's speed by the imbalance's Omega^2 law."""
    for i in range(len(speeds)):
        for j in range(i + 1, len(speeds)):
            a, b = speeds[i], speeds[j]
            apart = abs(a.speed_rpm - b.speed_rpm)
            if apart > max(
                SAME_SPEED_SIGMAS * math.hypot(a.standard_uncertainty_rpm, b.standard_uncertainty_rpm),
                SAME_SPEED_RTOL * a.speed_rpm,
            ):
                continue
            amp_i, amp_j = (d["peak_amplitude"].values[k_omega] for d in (lines[i], lines[j]))
            amp_j = amp_j * (a.speed_rpm / b.speed_rpm) ** 2
            u_i, u_j = (d["peak_amplitude_uncertainty"].values[k_omega] for d in (lines[i], lines[j]))
            score = np.abs(amp_i - amp_j) / np.hypot(u_i, u_j)
            if np.any(score > DISAGREE_SIGMAS):
                c = int(np.nanargmax(score))
                channel = str(lines[i].channel.values[c])
                raise InputError(
                    f"records {labels[i]} and {labels[j]} are at the same speed ({a.speed_rpm:.6g} and "
                    f"{b.speed_rpm:.6g} rpm) but their Omega lines disagree beyond their noise: {channel} "
                    f"{amp_i[c]:.6g} and {amp_j[c]:.6g} ({score[c]:.3g} combined standard uncertainties, more than "
                    f"{DISAGREE_SIGMAS:g}): the wheel or its mounting changed between them"
                )


def measured_lines(
    campaign,
    *,
    surfaces: Sequence[str] = ("inner_radial", "outer_radial"),
    orders=range(1, 31),
    max_drift: float = 2e-3,
    kinematics: str = "pooled",
) -> xr.Dataset:
    """The measured lines of every record of a campaign, in the run-up layout that
    ``disturbance.fit_disturbance_model`` reads (module docstring).

    Parameters
    ----------
    campaign : Campaign
        ``read_campaign``'s (any object with ``name``, ``path``, ``params``, ``channels`` and ``records``,
        each record with ``name``, ``speed_rpm``, ``time_s``, ``channels``, ``tacho_rpm`` and ``sha256``).
    surfaces : sequence of str
        the waviness surfaces whose first-order lines make the catalogue (steady.first_order_lattice).
    orders : iterable of int
        their orders.
    max_drift : float
        the largest speed drift over a record, relative (estimate_speed).
    kinematics : str
        the cage ratio of the lines' frequencies: "pooled" (default) the records' fitted ratios' inverse-
        variance mean (one wheel, one contact angle: every line a fixed multiple of the speed), "record"
        each record's own fit, "model" the parameter file's; a record (or campaign) without a line clear of
        the floor takes the model's.

    Returns
    -------
    xarray.Dataset
        dims (config, peak, channel), config = record index: per record ``speed_rpm`` (estimated),
        ``speed_rpm_stated``, ``speed_standard_uncertainty``, ``speed_drift``, ``speed_source``,
        ``record_name``, ``record_sha256``, ``cage_ratio`` (used), ``cage_ratio_model``,
        ``cage_ratio_fitted``, ``cage_ratio_standard_uncertainty``, ``status``, ``status_message``;
        ``line_frequency``, ``peak_found``, ``peak_separable``, ``peak_coincident_with`` (config, peak);
        ``peak_amplitude``, ``peak_phase``, ``peak_floor``, ``peak_amplitude_uncertainty``,
        ``peak_above_floor`` (config, peak, channel); the catalogue's peak coordinates (peak_kind,
        peak_order, peak_cage_order, peak_outer_order, peak_spin_order); ``channel_unit``. Attributes:
        ``campaign`` (its name), ``campaign_file``, ``method``, ``kinematics``, ``cage_ratio_pooled`` and
        ``cage_ratio_consistency`` (chi^2 per degree of freedom of the records' fitted ratios about the
        pooled one: well above 1, the ratio changes with the speed, and kinematics="record" fits each
        record's own), ``surfaces``, ``orders``.

    Raises
    ------
    ValueError
        bad settings, a record whose speed drifts or whose 1x line is at the floor, two records at the same
        speed whose Omega lines disagree.
    """
    if kinematics not in KINEMATICS:
        raise InputError(f"kinematics = {kinematics!r} is not valid: must be one of {', '.join(KINEMATICS)}")
    records = tuple(getattr(campaign, "records", ()))
    if not records:
        raise InputError("the campaign has no records: must have at least one [[record]]")
    params = campaign.params
    channels = [str(c) for c in campaign.channels]
    lattice, names, peak_coords = _catalogue(params, tuple(surfaces), orders)
    h_model = _multiples(params, lattice)
    labels = [str(r.name) for r in records]
    speeds, ratios = [], []
    for rec, label in zip(records, labels):
        data = {c: rec.channels[c] for c in channels}
        speed = estimate_speed(
            rec.time_s,
            data,
            rec.speed_rpm,
            tacho_rpm=rec.tacho_rpm,
            line_ratios=h_model,
            max_drift=max_drift,
            record=label,
        )
        speeds.append(speed)
        fitted = (
            fit_cage_ratio(rec.time_s, data, speed.speed_rpm, params, lattice, names=names, record=label)
            if kinematics != "model"
            else CageRatioFit(math.nan, math.nan, _model_ratio(params), (), math.nan)
        )
        ratios.append(fitted)
    model = _model_ratio(params)
    fitted = np.array([r.fitted for r in ratios])
    u_fit = np.array([r.standard_uncertainty for r in ratios])
    seen = np.isfinite(fitted) & (u_fit > 0)
    pooled, consistency = model, math.nan
    if seen.any():
        w = 1.0 / u_fit[seen] ** 2
        pooled = float(w @ fitted[seen] / w.sum())
        if seen.sum() > 1:
            consistency = float(w @ (fitted[seen] - pooled) ** 2 / (seen.sum() - 1))
    used = {
        "pooled": np.full(len(records), pooled),
        "record": np.where(np.isfinite(fitted), fitted, model),
        "model": np.full(len(records), model),
    }[kinematics]
    per_record = []
    for rec, label, speed, r in zip(records, labels, speeds, used):
        hz = speed.speed_rpm / 60.0 * _multiples(params, lattice, None if r == model else float(r))
        data = {c: rec.channels[c] for c in channels}
        per_record.append(record_lines(rec.time_s, data, hz, names=names, record=label))
    _check_same_speed(speeds, per_record, labels, names.index("Omega"))
    return _dataset(
        campaign,
        records,
        speeds,
        ratios,
        used,
        per_record,
        names,
        peak_coords,
        channels,
        kinematics,
        pooled,
        consistency,
        surfaces,
        orders,
    )


def _dataset(
    campaign,
    records,
    speeds,
    ratios,
    used,
    per_record,
    names,
    peak_coords,
    channels,
    kinematics,
    pooled,
    consistency,
    surfaces,
    orders,
) -> xr.Dataset:
    """measured_lines' dataset (its Returns) from the per-record pieces."""
    n = len(records)
    stack = xr.concat(per_record, dim="config")
    c, cp, cpc = ("config",), ("config", "peak"), ("config", "peak", "channel")
    by_channel = {"units_by_channel": "channel_unit"}
    data = {
        "speed_rpm": (
            c,
            [s.speed_rpm for s in speeds],
            {"units": "rpm", "long_name": "wheel speed estimated from the record's 1x line (or tacho)"},
        ),
        "speed_rpm_stated": (
            c,
            [s.speed_rpm_stated for s in speeds],
            {"units": "rpm", "long_name": "wheel speed stated in the campaign file"},
        ),
        "speed_standard_uncertainty": (
            c,
            [s.standard_uncertainty_rpm for s in speeds],
            {"units": "rpm", "long_name": "standard uncertainty of the estimated speed"},
        ),
        "speed_drift": (
            c,
            [s.drift for s in speeds],
            {
                "units": "1",
                "long_name": "spread (max - min) of the 1x line's speed over sub-windows of the record, relative",
            },
        ),
        "speed_source": (
            c,
            np.array([s.source for s in speeds]),
            {"long_name": "what the speed was estimated from: 1x line or tacho"},
        ),
        "record_name": (
            c,
            np.array([str(r.name) for r in records]),
            {"long_name": "record: its path as written in the campaign file"},
        ),
        "record_sha256": (
            c,
            np.array([str(r.sha256) for r in records]),
            {"long_name": "SHA-256 checksum of the record's file"},
        ),
        "cage_ratio": (
            c,
            np.asarray(used, float),
            {"units": "1", "long_name": "cage ratio f_c / f_Omega of the line frequencies"},
        ),
        "cage_ratio_model": (
            c,
            [r.model for r in ratios],
            {"units": "1", "long_name": "cage ratio of the parameter file's kinematics"},
        ),
        "cage_ratio_fitted": (
            c,
            [r.fitted for r in ratios],
            {
                "units": "1",
                "long_name": "cage ratio fitted to the record's cage-tied lines (NaN: none clear of the floor)",
            },
        ),
        "cage_ratio_standard_uncertainty": (
            c,
            [r.standard_uncertainty for r in ratios],
            {"units": "1", "long_name": "standard uncertainty of the fitted cage ratio"},
        ),
        "line_frequency": (
            cp,
            stack["line_frequency"].values,
            {"units": "Hz", "long_name": "line frequency fitted at (NaN: above Nyquist, not fitted)"},
        ),
        "peak_found": (cp, stack["peak_found"].values, {"units": "1", "long_name": "line fitted (below Nyquist)"}),
        "peak_separable": (
            cp,
            stack["peak_separable"].values,
            {"units": "1", "long_name": "line separable from every other line in the record (spectra.fit_lines)"},
        ),
        "peak_coincident_with": (
            cp,
            stack["peak_coincident_with"].values,
            {"long_name": "other lines at exactly the same frequency (one line, several names)"},
        ),
        "peak_amplitude": (
            cpc,
            stack["peak_amplitude"].values,
            {
                **by_channel,
                "long_name": "line amplitude, single-sided peak (joint least-squares fit at the line frequency)",
            },
        ),
        "peak_phase": (
            cpc,
            stack["peak_phase"].values,
            {
                "units": "rad",
                "long_name": "line phase: the line is A cos(2 pi f t + phase), t = 0 at the record's first sample",
            },
        ),
        "peak_floor": (
            cpc,
            stack["peak_floor"].values,
            {
                **by_channel,
                "long_name": "local noise floor as a line amplitude: the RMS amplitude the fit returns from the local noise alone",
            },
        ),
        "peak_amplitude_uncertainty": (
            cpc,
            stack["peak_amplitude_uncertainty"].values,
            {**by_channel, "long_name": "standard uncertainty of the line amplitude (from the local noise)"},
        ),
        "peak_above_floor": (
            cpc,
            stack["peak_above_floor"].values,
            {"units": "1", "long_name": "line amplitude over its local noise floor"},
        ),
        "status": (c, np.full(n, int(Status.CONVERGED), np.int32), status_attrs()),
        "status_message": (c, np.full(n, Status.CONVERGED.message), {"long_name": "status of the record in words"}),
    }
    orders = [int(o) for o in orders]
    return xr.Dataset(
        data,
        coords={
            "config": (
                "config",
                np.arange(n),
                {"units": "1", "long_name": "record number (the campaign file's order)"},
            ),
            "peak": ("peak", np.array(names), {"long_name": "line name"}),
            "channel": ("channel", channels),
            "channel_unit": ("channel", [CHANNEL_UNITS[CHANNELS.index(ch)] for ch in channels]),
            **peak_coords,
        },
        attrs={
            "title": "lines measured in a test campaign",
            "summary": f"the disturbance lines measured in the records of test campaign {campaign.name}: their "
            "amplitudes and phases per channel at the wheel speeds estimated from the records (docs/campaign.md)",
            "campaign": str(campaign.name),
            "campaign_file": str(getattr(campaign, "path", "")),
            "method": _METHOD,
            "kinematics": kinematics,
            "cage_ratio_pooled": pooled,
            "cage_ratio_consistency": consistency,
            "surfaces": ", ".join(surfaces),
            "orders": ", ".join(map(str, orders)),
        },
    )

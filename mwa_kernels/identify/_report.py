"""The result of ``identify_wheel``: the REPORT dataset, the identified wheel and its parameter file."""

from __future__ import annotations

import dataclasses

import numpy as np
import xarray as xr

from .._params import Harmonic, Parameters
from .._version import __version__
from ..system import CHANNEL_UNITS, CHANNELS
from ._unknowns import ABOVE_FLOOR

#: An estimate is written into the identified wheel where it is at least this many standard uncertainties.
DETECTION = 2.0
#: Two amplitudes on a shared line whose estimates correlate beyond this are reported as their combination.
COMBINE_CORRELATION = 0.95
#: A line that stands this far above its floor somewhere and that no fitted source makes is flagged unexplained.
UNEXPLAINED_FLOOR = 2 * ABOVE_FLOOR
#: The SI unit of each kind of parameter.
IMBALANCE_UNITS = {"static_imbalance": "kg m", "dynamic_imbalance": "kg m^2", "preload": "N"}
#: Per-record variables copied from the measured lines.
RECORD_VARIABLES = ("speed_rpm", "speed_rpm_stated", "speed_standard_uncertainty", "record_name", "record_sha256")


@dataclasses.dataclass(frozen=True)
class Identification:
    """An identified wheel (``identify_wheel``).

    ``dataset``: the REPORT (dims record, peak, channel, parameter, parameter_other: per record the speed,
    per line the measured and predicted amplitudes and normalised residuals, per parameter ``estimate``,
    ``standard_uncertainty`` (SI, ``parameter_unit``), ``observable``, ``detected``, ``phase``, the
    ``correlation`` matrix; attributes ``unobservable``, ``shared_lines``, ``unexplained_lines``, the
    variance scale, the preload's and the refinement's notes, provenance). ``parameters``: the drawing's
    wheel with the identified harmonics (those detected: >= DETECTION standard uncertainties), imbalance
    and (where fitted and determined) preload.
    """

    dataset: xr.Dataset
    parameters: Parameters

    def to_toml(self) -> str:
        """The identified wheel as a complete parameter file (``mwa config --dump``'s layout, loadable by
        ``--config``), each estimate with its standard uncertainty and the unobservable orders in a comment
        block at the top.

        Returns
        -------
        str
            the TOML text.
        """
        from .._config_io import parameters_to_toml

        ds = self.dataset
        head = ["# Identified by mwa_kernels.identify.identify_wheel (mwa identify): estimate +- standard uncertainty"]
        head += _wrapped(
            f"(k = 1, SI units; {ds.attrs['uncertainty_scaled']}); correlations in the report (REPORT.nc)."
        )
        if ds.attrs.get("campaign"):
            head.append(f"# campaign: {ds.attrs['campaign']}")
        for name in ds.parameter.values:
            v = ds.sel(parameter=name)
            if not np.isfinite(float(v.estimate)):
                continue
            mark = "" if bool(v.detected) else "  (not written: below its detection or not determined)"
            phase = (
                f", phase {float(v.phase):+.3f} +- {float(v.phase_standard_uncertainty):.2g} rad"
                if np.isfinite(float(v.phase))
                else ""
            )
            head.append(
                f"#   {name} = {float(v.estimate):.5g} +- {float(v.standard_uncertainty):.2g} {str(v.parameter_unit.values)}"
                f"{phase}{mark}"
            )
        for key in ("unobservable", "shared_lines", "unexplained_lines", "phases", "preload"):
            head += _wrapped(f"{key.replace('_', ' ')}: {ds.attrs[key]}")
        return "\n".join(head) + "\n\n" + parameters_to_toml(self.parameters)

    def plot(self, ax=None, fig=None):
        """The identification's figure (mwa_kernels.plotting.plot_identification: measured against predicted
        lines over speed, the identified spectrum of each surface with its uncertainty bars).

        Parameters
        ----------
        ax : matplotlib Axes or sequence of Axes, optional
            where to draw (plot_identification's ``ax``).
        fig : matplotlib Figure, optional
            the figure to draw into.

        Returns
        -------
        object
            what plot_identification returns.
        """
        from ..plotting._identify import plot_identification

        return plot_identification(self.dataset, ax=ax, fig=fig)


def _wrapped(text: str, width: int = 116) -> list[str]:
    import textwrap

    return ["# " + line for line in textwrap.wrap(text, width, subsequent_indent="    ")]


def _unit(label: str) -> str:
    return IMBALANCE_UNITS.get(label, "m")


def _ranges(orders: list[int]) -> str:
    """'1-10, 14, 26-30' of sorted orders."""
    out, start = [], None
    for i, n in enumerate(orders):
        if start is None:
            start = n
        if i + 1 == len(orders) or orders[i + 1] != n + 1:
            out.append(f"{start}" if start == n else f"{start}-{n}")
            start = None
    return ", ".join(out)


def build_report(
    *,
    lines,
    params,
    surfaces,
    orders,
    problem,
    model,
    fit,
    covariance,
    variance_scale,
    dof,
    preload,
    preload_note,
    refinement,
    notes,
    wall_s,
) -> Identification:
    """The REPORT dataset and the identified wheel from the fit (``identify_wheel``'s last step)."""
    data = problem.data
    harmonic_labels = [f"{s}_{n}" for s in surfaces for n in orders]
    labels = harmonic_labels + ["static_imbalance", "dynamic_imbalance"] + (["preload"] if preload is not None else [])
    n_p = len(labels)
    estimate, sigma = np.full(n_p, np.nan), np.full(n_p, np.nan)
    phase, phase_sigma = np.full(n_p, np.nan), np.full(n_p, np.nan)
    correlation = np.full((n_p, n_p), np.nan)
    position = {label: i for i, label in enumerate(labels)}
    index = [position[label] for label in problem.labels]  # fitted sources' rows
    rows = list(index)
    if model is not None:
        n_s = model.n_sources
        estimate[index], sigma[index] = fit.amplitudes, np.sqrt(np.diag(covariance)[:n_s])
        free = np.flatnonzero(model.free_phase)
        for f, j in enumerate(free):
            if fit.amplitudes[j] > 0:
                phase[index[j]] = fit.phases[j]
                phase_sigma[index[j]] = np.sqrt(covariance[n_s + f, n_s + f])
        cov_index = list(range(n_s))
        if preload is not None:
            estimate[-1], sigma[-1] = preload, np.sqrt(covariance[-1, -1])
            rows.append(n_p - 1)
            cov_index.append(covariance.shape[0] - 1)
        sub = covariance[np.ix_(cov_index, cov_index)]
        d = np.sqrt(np.diag(sub))
        with np.errstate(invalid="ignore", divide="ignore"):
            correlation[np.ix_(rows, rows)] = sub / np.outer(d, d)
    fitted = np.zeros(n_p, bool)
    fitted[index] = True
    observable = fitted.copy()
    combinations, shared = _shared(problem, model, fit, covariance, observable, labels, position)
    preload_determined = preload is not None and np.isfinite(estimate[-1]) and "NOT DETERMINED" not in preload_note
    if preload is not None:
        if np.isfinite(sigma[-1]) and sigma[-1] > 0.25 * preload:
            preload_note += f"; NOT DETERMINED: its standard uncertainty {sigma[-1]:.3g} N exceeds 25 %"
            preload_determined = False
        observable[-1] = preload_determined
        fitted[-1] = True
    detected = observable & (estimate >= DETECTION * np.nan_to_num(sigma, nan=np.inf))
    for members, value, s in combinations:
        if value >= DETECTION * s:
            detected[[position[m] for m in members]] = True
    if preload is not None:
        detected[-1] = preload_determined
    parameters = _parameters(params, surfaces, orders, labels, estimate, phase, detected, fitted, preload_determined)
    report = _dataset(lines, data, model, fit, problem, labels, estimate, sigma, phase, phase_sigma, correlation)
    report["observable"] = ("parameter", observable, {"units": "1", "long_name": "the data determine the parameter"})
    report["detected"] = (
        "parameter",
        detected,
        {"units": "1", "long_name": f"written into the identified wheel (>= {DETECTION:g} standard uncertainties)"},
    )
    # "clearly" above: twice the observability threshold, which noise alone does not reach (7.5 sigma)
    clearly = (data.valid & (np.nan_to_num(data.above) >= UNEXPLAINED_FLOOR)).any(axis=(0, 2))
    modelled = model.modelled() if model is not None else np.zeros(len(data.peaks), bool)
    unexplained = [p for k, p in enumerate(data.peaks) if clearly[k] and not modelled[k]]
    report.attrs.update(
        {
            "unobservable": _unobservable(surfaces, orders, labels, fitted, observable, estimate, sigma, combinations),
            "shared_lines": "; ".join(shared) or "none",
            "unexplained_lines": ", ".join(unexplained) or "none",
            "phases": "the phase of a harmonic is the fitted one where it shares a line with another source (relative "
            "to the static imbalance's or its partners', the data fix no more), else 0: a line of one source "
            "carries each record's arbitrary start angle",
            "preload": preload_note,
            "refinement": refinement,
            "reduced_chi2": float(fit.chi2 / dof) if fit is not None and dof > 0 else np.nan,
            "degrees_of_freedom": int(dof),
            "uncertainty_scaled": _scaling(variance_scale, refinement),
            "channel_phases": "used" if problem.channel_phases else "not used (magnitudes alone)",
            "notes": "; ".join(notes) or "none",
            "identification_wall_time_s": float(wall_s),
            "identified_by": f"mwa_kernels {__version__} identify_wheel",
        }
    )
    return Identification(dataset=report, parameters=parameters)


def _scaling(variance_scale: float, refinement: str) -> str:
    """The uncertainties' scaling, saying where the data disagree with the model beyond their noise."""
    if not variance_scale > 1:
        return "uncertainties not scaled (reduced chi^2 <= 1: the model fits the data within their noise)"
    model = "the refined model" if refinement.startswith("harmonic balance") else "the first-order model"
    return (
        f"uncertainties scaled by sqrt(reduced chi^2) = {np.sqrt(variance_scale):.3g}: the data disagree with "
        f"{model} beyond their noise (reduced chi^2 {variance_scale:.3g}; see line_adequacy)"
    )


def _shared(problem, model, fit, covariance, observable, labels, position):
    """(combinations [(members, sqrt(sum a^2), its standard uncertainty)], shared-line descriptions): the
    fitted sources on each line that several make; amplitudes of equal unit correlated beyond
    COMBINE_CORRELATION become one combination, its members not observable alone."""
    if model is None:
        return [], []
    on = np.abs(model.gains).max(axis=(0, 3)) > 0  # (j, k)
    n_s = model.n_sources
    cov = covariance[:n_s, :n_s]
    d = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(d, d)
    parent = list(range(n_s))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    shared = []
    for k in np.flatnonzero(on.sum(axis=0) > 1):
        members = np.flatnonzero(on[:, k])
        pairs = [(i, j) for a, i in enumerate(members) for j in members[a + 1 :]]
        worst = max(pairs, key=lambda ij: abs(np.nan_to_num(corr[ij]))) if pairs else None
        for i, j in pairs:
            same_unit = _unit(problem.labels[i]) == _unit(problem.labels[j])
            if same_unit and abs(np.nan_to_num(corr[i, j])) > COMBINE_CORRELATION:
                parent[root(i)] = root(j)
        r = float(corr[worst]) if worst is not None else np.nan
        verdict = "not separated: see unobservable" if abs(r) > COMBINE_CORRELATION else "separated by the fit"
        shared.append(
            f"{problem.data.peaks[k]}: {', '.join(problem.labels[j] for j in members)} (largest correlation of their "
            f"estimates {r:+.2f}: {verdict})"
        )
    groups: dict[int, list[int]] = {}
    for i in range(n_s):
        groups.setdefault(root(i), []).append(i)
    combinations = []
    for members in groups.values():
        if len(members) < 2:
            continue
        a = fit.amplitudes[members]
        value = float(np.sqrt(np.sum(a**2)))
        grad = a / value if value > 0 else np.ones(len(members)) / np.sqrt(len(members))
        s = float(np.sqrt(grad @ cov[np.ix_(members, members)] @ grad))
        names = [problem.labels[j] for j in members]
        combinations.append((names, value, s))
        for name in names:
            observable[position[name]] = False
    return combinations, shared


def _unobservable(surfaces, orders, labels, fitted, observable, estimate, sigma, combinations) -> str:
    out = []
    for s in surfaces:
        missing = [n for n in orders if not fitted[labels.index(f"{s}_{n}")]]
        if missing:
            out.append(f"{s} orders {_ranges(missing)}: no first-order line above its floor at any record")
    for name in ("static_imbalance", "dynamic_imbalance"):
        if not fitted[labels.index(name)]:
            out.append(f"{name}: the Omega line is not above its floor on a channel it reaches (the drawing's kept)")
    for members, value, s in combinations:
        unit = _unit(members[0])
        out.append(
            f"{' + '.join(members)}: only sqrt({' + '.join(f'A_{m}^2' for m in members)}) = {value:.4g} +- {s:.2g} {unit} "
            "is observable (they share their lines; the split written is the fit's)"
        )
    for i, label in enumerate(labels):
        if observable[i] and label in _harmonic_set(surfaces, orders) and not estimate[i] >= DETECTION * sigma[i]:
            out.append(
                f"{label}: {estimate[i]:.3g} +- {sigma[i]:.2g} m, below {DETECTION:g} standard uncertainties (not written)"
            )
    return "; ".join(out) or "none"


def _harmonic_set(surfaces, orders) -> set:
    return {f"{s}_{n}" for s in surfaces for n in orders}


def _parameters(params, surfaces, orders, labels, estimate, phase, detected, fitted, preload_determined) -> Parameters:
    """The drawing's wheel with the detected harmonics (phase where the data fix it, else 0), the imbalance
    where fitted (static phase 0, dynamic the fitted relative phase) and the preload where determined."""
    considered = set(orders)
    waviness = {}
    for s in surfaces:
        kept = [h for h in getattr(params.waviness, s) if h.order not in considered]
        found = [
            Harmonic(n, float(estimate[i]), float(np.nan_to_num(phase[i])))
            for n in orders
            if detected[i := labels.index(f"{s}_{n}")] and estimate[i] > 0
        ]
        waviness[s] = tuple(sorted(kept + found, key=lambda h: h.order))
    wheel = params.wheel
    i_s, i_d = labels.index("static_imbalance"), labels.index("dynamic_imbalance")
    if fitted[i_s]:
        wheel = dataclasses.replace(wheel, static_imbalance=float(estimate[i_s]), static_imbalance_phase=0.0)
    if fitted[i_d]:
        wheel = dataclasses.replace(
            wheel, dynamic_imbalance=float(estimate[i_d]), dynamic_imbalance_phase=float(np.nan_to_num(phase[i_d]))
        )
    out = params.replace(waviness=params.waviness.with_surfaces(**waviness), wheel=wheel)
    if "preload" in labels and preload_determined:
        out = out.with_values("operation", preload=float(estimate[-1]))
    return out


def _dataset(lines, data, model, fit, problem, labels, estimate, sigma, phase, phase_sigma, correlation) -> xr.Dataset:
    n_r, n_k, n_c = data.measured.shape
    if model is not None:
        predicted = np.abs(model.predict(fit.amplitudes, fit.phases))
    else:
        predicted = np.zeros((n_r, n_k, n_c))
    dims = ("config", "peak", "channel")
    measured = lines["peak_amplitude"].transpose(*dims).values.astype(float)
    floor = (
        lines["peak_floor"].transpose(*dims).values.astype(float)
        if "peak_floor" in lines
        else np.full_like(measured, np.nan)
    )
    residual = np.where(data.valid, (measured - predicted) / data.sigma, np.nan)
    above = data.seen
    count = above.sum(axis=(0, 2))
    squares = np.where(above, np.nan_to_num(residual), 0.0) ** 2
    adequacy = np.where(count > 0, np.sqrt(squares.sum(axis=(0, 2)) / np.maximum(count, 1)), np.nan)
    per_channel = {"units_by_channel": "channel_unit"}
    rdims = ("record", "peak", "channel")
    units = [IMBALANCE_UNITS.get(label, "m") for label in labels]
    channel_unit = (
        [str(u) for u in lines["channel_unit"].values]
        if "channel_unit" in lines.coords or "channel_unit" in lines
        else [CHANNEL_UNITS[CHANNELS.index(c)] for c in data.channels]
    )
    ds = xr.Dataset(
        {
            "line_frequency": (
                ("record", "peak"),
                lines["line_frequency"].transpose("config", "peak").values
                if "line_frequency" in lines
                else np.full((n_r, n_k), np.nan),
                {"units": "Hz", "long_name": "line frequency at the record's estimated speed"},
            ),
            "measured_amplitude": (
                rdims,
                measured,
                {"long_name": "measured line amplitude, single-sided peak", **per_channel},
            ),
            "measured_floor": (rdims, floor, {"long_name": "local noise floor as a line amplitude", **per_channel}),
            "predicted_amplitude": (
                rdims,
                predicted,
                {
                    "long_name": "line amplitude of the identified wheel (first order, refined where done)",
                    **per_channel,
                },
            ),
            "normalised_residual": (
                rdims,
                residual,
                {"units": "1", "long_name": "(measured - predicted amplitude) / its standard uncertainty"},
            ),
            "line_adequacy": (
                "peak",
                adequacy,
                {
                    "units": "1",
                    "long_name": "RMS normalised residual where the line stands above its floor (about 1: the model fits)",
                },
            ),
            "estimate": (
                "parameter",
                estimate,
                {"units_by_parameter": "parameter_unit", "long_name": "estimate (NaN: not observable)"},
            ),
            "standard_uncertainty": (
                "parameter",
                sigma,
                {"units_by_parameter": "parameter_unit", "long_name": "standard uncertainty (k = 1)"},
            ),
            "phase": (
                "parameter",
                phase,
                {
                    "units": "rad",
                    "long_name": "fitted phase where the data fix it (a source on a shared line), else NaN",
                },
            ),
            "phase_standard_uncertainty": (
                "parameter",
                phase_sigma,
                {"units": "rad", "long_name": "standard uncertainty of the phase"},
            ),
            "correlation": (
                ("parameter", "parameter_other"),
                correlation,
                {"units": "1", "long_name": "correlation of the estimates"},
            ),
        },
        coords={
            "record": np.arange(n_r),
            "peak": data.peaks,
            "channel": data.channels,
            "channel_unit": ("channel", channel_unit),
            "parameter": labels,
            "parameter_other": labels,
            "parameter_unit": ("parameter", units),
        },
    )
    for name in RECORD_VARIABLES:
        if name in lines:
            ds[name] = ("record", lines[name].values, dict(lines[name].attrs))
    for name in ("peak_kind", "peak_order", "peak_cage_order", "peak_outer_order", "peak_spin_order"):
        if name in lines.coords:
            ds = ds.assign_coords({name: ("peak", lines[name].values)})
    ds.attrs = {k: v for k, v in lines.attrs.items()}
    return ds

"""identify_wheel (mwa_kernels/identify/_fit.py): waviness, imbalance and preload from measured lines.

The measured lines are made here from a known wheel's first-order lines (steady.wheel_first_order_lines)
in the layout of identify._lines.measured_lines: each record starts at a random rotor and cage angle (a
random phase per record and line, common to its channels), complex noise of 1 % of each line plus a floor
of 1e-3 of the record's largest line per channel. The truth's preload is 11 % above the drawing's.
"""

import dataclasses
import tomllib

import numpy as np
import pytest
import xarray as xr

import mwa_kernels as mk
from mwa_kernels import steady
from mwa_kernels._config_io import parameters_from_toml
from mwa_kernels._errors import InputError
from mwa_kernels.identify._fit import identify_wheel

CHANNELS = ["interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My"]
H = mk.Harmonic
COORDS = ("peak_kind", "peak_order", "peak_cage_order", "peak_outer_order", "peak_spin_order")


def _truth(drawing, waviness, preload=92.0):
    wheel = dataclasses.replace(
        drawing.wheel, static_imbalance=6e-6, dynamic_imbalance=3e-6, dynamic_imbalance_phase=1.0
    )
    return drawing.replace(waviness=waviness, wheel=wheel).with_values("operation", preload=preload)


def _clean_lines(truth, speeds):
    """(gains with the catalogue's peaks, the truth's complex lines (record, peak, channel), 0 off its lines)."""
    gains = steady.first_order_gains(
        truth,
        speeds,
        surfaces=("inner_radial", "outer_radial"),
        orders=range(1, 31),
        channels=CHANNELS,
        lines=["Omega", "2Omega"],
    )
    return gains, np.nan_to_num(steady.wheel_first_order_lines(truth, gains).values)


def _measured(gains, clean, rng, *, noise=0.01, floor=1e-3, extra=None):
    """A measured-lines dataset (measured_lines' layout) from clean lines: random record angles, noise."""
    n_r, n_k, _ = clean.shape
    clean = clean.copy()
    if extra is not None:  # a line the model has no source for
        name, amplitude = extra
        clean[:, list(gains.peak.values).index(name), :2] = amplitude
    lattice = np.stack([gains[n].values for n in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], axis=1)
    angles = rng.uniform(0, 2 * np.pi, (n_r, 3))
    shifted = clean * np.exp(1j * (angles @ lattice.T))[..., None]
    base = floor * np.abs(clean).max(axis=1, keepdims=True)
    sigma = np.sqrt((noise * np.abs(clean)) ** 2 + base**2)
    m = shifted + sigma * (rng.standard_normal(clean.shape) + 1j * rng.standard_normal(clean.shape))
    noise_floor = 1.25 * base * np.ones_like(sigma)  # the mean amplitude of noise alone
    dims = ("config", "peak", "channel")
    speeds = gains.speed_rpm.values
    return xr.Dataset(
        {
            "peak_amplitude": (dims, np.abs(m), {"units_by_channel": "channel_unit"}),
            "peak_phase": (dims, np.angle(m), {"units": "rad"}),
            "peak_amplitude_uncertainty": (dims, sigma, {"units_by_channel": "channel_unit"}),
            "peak_floor": (dims, noise_floor, {"units_by_channel": "channel_unit"}),
            "peak_above_floor": (dims, np.abs(m) / noise_floor, {"units": "1"}),
            "peak_separable": (("config", "peak"), np.ones((n_r, n_k), bool)),
            "speed_rpm": ("config", speeds, {"units": "rpm"}),
            "speed_rpm_stated": ("config", np.round(speeds, -1), {"units": "rpm"}),
            "speed_standard_uncertainty": ("config", np.full(n_r, 0.05), {"units": "rpm"}),
            "record_name": ("config", [f"run_{v:.0f}rpm.csv" for v in speeds]),
            "record_sha256": ("config", ["0" * 64] * n_r),
            "line_frequency": (("config", "peak"), gains.line_frequency.values, {"units": "Hz"}),
            "status": ("config", np.zeros(n_r, np.int32)),
        },
        coords={
            "peak": gains.peak.values,
            "channel": CHANNELS,
            "channel_unit": ("channel", ["N", "N", "N", "N m", "N m"]),
            **{n: ("peak", gains[n].values) for n in COORDS},
        },
        attrs={"campaign": "synthetic campaign.toml"},
    )


PAPER_DRAWING = mk.Parameters.paper().replace(waviness=mk.Waviness())
PAPER_WAVINESS = mk.Waviness(
    inner_radial=[H(3, 1e-7, 0.4), H(5, 6e-8, 1.0), H(8, 4e-8, -2.0)],
    outer_radial=[H(2, 8e-8, 0.3), H(6, 5e-8, 2.0)],
)
GEOMETRIC_DRAWING = mk.Parameters()
GEOMETRIC_WAVINESS = mk.Waviness(
    inner_radial=[H(11, 1e-7, 0.4), H(13, 6e-8, 1.0)], outer_radial=[H(12, 8e-8, 0.3), H(13, 5e-8, 2.0)]
)
SPEEDS = np.linspace(1500.0, 4800.0, 6)


def _truth_values(truth):
    out = {f"{s}_{h.order}": h.amplitude for s in ("inner_radial", "outer_radial") for h in getattr(truth.waviness, s)}
    out["static_imbalance"] = truth.wheel.static_imbalance
    out["dynamic_imbalance"] = truth.wheel.dynamic_imbalance
    return out


@pytest.fixture(scope="module")
def paper_case():
    truth = _truth(PAPER_DRAWING, PAPER_WAVINESS)
    gains, clean = _clean_lines(truth, SPEEDS)
    lines = _measured(gains, clean, np.random.default_rng(11))
    return truth, gains, clean, lines, identify_wheel(lines, PAPER_DRAWING, refine=False)


@pytest.fixture(scope="module")
def geometric_case():
    truth = _truth(GEOMETRIC_DRAWING, GEOMETRIC_WAVINESS)
    gains, clean = _clean_lines(truth, SPEEDS)
    lines = _measured(gains, clean, np.random.default_rng(12))
    return truth, lines, identify_wheel(lines, GEOMETRIC_DRAWING, refine=False)


def _check_accuracy(truth, result):
    ds = result.dataset
    for name, value in _truth_values(truth).items():
        est = float(ds.estimate.sel(parameter=name))
        sigma = float(ds.standard_uncertainty.sel(parameter=name))
        limit = 0.10 if name == "dynamic_imbalance" else 0.05
        assert abs(est - value) <= limit * value, (name, est, value)
        assert abs(est - value) <= 3 * sigma, (name, est, value, sigma)
        assert sigma < 0.1 * value, (name, sigma, value)
        assert bool(ds.detected.sel(parameter=name)), name
    preload = float(ds.estimate.sel(parameter="preload"))
    assert abs(preload - truth.operation.preload) <= 3 * float(ds.standard_uncertainty.sel(parameter="preload"))
    assert abs(result.parameters.operation.preload - truth.operation.preload) < 0.02 * truth.operation.preload
    # nothing invented: every harmonic written is the truth's
    truth_orders = {(s, h.order) for s in ("inner_radial", "outer_radial") for h in getattr(truth.waviness, s)}
    written = {(s, h.order) for s in ("inner_radial", "outer_radial") for h in getattr(result.parameters.waviness, s)}
    assert written == truth_orders
    w = result.parameters.wheel
    assert abs(w.static_imbalance - truth.wheel.static_imbalance) <= 0.05 * truth.wheel.static_imbalance
    assert abs(w.dynamic_imbalance_phase - truth.wheel.dynamic_imbalance_phase) < 0.05
    assert w.static_imbalance_phase == 0.0


def test_paper_convention_identified_within_uncertainty(paper_case):
    truth, _, _, _, result = paper_case
    _check_accuracy(truth, result)
    ds = result.dataset
    # inner order 1 makes no line in the paper convention (IF_0): unobservable, not estimated, named
    assert not bool(ds.observable.sel(parameter="inner_radial_1"))
    assert np.isnan(float(ds.estimate.sel(parameter="inner_radial_1")))
    assert "inner_radial orders 1-2, 4" in ds.attrs["unobservable"]
    # the model fits: residuals within the noise on the lines above the floor
    for name in ("IF_2", "IF_4", "Omega"):
        assert float(ds.line_adequacy.sel(peak=name)) < 2.0
    assert ds.attrs["unexplained_lines"] == "none"


def test_geometric_convention_shared_line_reported(geometric_case):
    truth, _, result = geometric_case
    _check_accuracy(truth, result)
    shared = result.dataset.attrs["shared_lines"]
    # inner orders N_b - 1 and N_b + 1 (and N_b, axially) share IF_12; the channels' phases separate them
    # (opposite whirl of the radial force)
    assert "IF_12: inner_radial_11, inner_radial_12, inner_radial_13" in shared
    assert "Omega: outer_radial_1, static_imbalance, dynamic_imbalance" in shared
    phases = result.dataset.phase
    assert np.isfinite(float(phases.sel(parameter="inner_radial_13")))  # relative phases fixed by the data
    # the identified wheel reproduces the measured magnitudes of the shared line
    pred = result.dataset.predicted_amplitude.sel(peak="IF_12", channel="interface_Fx").values
    gains = steady.first_order_gains(
        truth, SPEEDS, surfaces=("inner_radial",), orders=[11, 12, 13], channels=CHANNELS, lines=["Omega"]
    )
    exact = np.abs(
        steady.wheel_first_order_lines(
            truth.replace(waviness=mk.Waviness(inner_radial=truth.waviness.inner_radial)), gains
        )
    )
    assert np.allclose(pred, exact.sel(peak="IF_12", channel="interface_Fx").values, rtol=0.03)


def test_magnitudes_alone_report_the_combination(geometric_case):
    """Without the channels' phases, inner orders 11 and 13 on IF_12 differ only in the speed dependence of
    their gains: the fit cannot split them, and only their combination is reported."""
    truth, lines, _ = geometric_case
    result = identify_wheel(lines, GEOMETRIC_DRAWING, fit_preload=False, refine=False, channel_phases=False)
    ds = result.dataset
    text = ds.attrs["unobservable"]
    assert ds.attrs["channel_phases"].startswith("not used")
    assert "inner_radial_11 + inner_radial_13" in text
    assert not bool(ds.observable.sel(parameter="inner_radial_11"))
    combined = float(text.split("inner_radial_11 + inner_radial_13")[1].split("= ")[1].split(" ")[0])
    assert combined == pytest.approx(np.hypot(1e-7, 6e-8), rel=0.1)


def test_absent_order_not_invented():
    """A wheel without inner order 5 (the paper convention: its own line IF_4) gets no estimate for it."""
    waviness = PAPER_WAVINESS.with_surfaces(inner_radial=[H(3, 1e-7, 0.4), H(8, 4e-8, -2.0)])
    truth = _truth(PAPER_DRAWING, waviness)
    gains, clean = _clean_lines(truth, SPEEDS)
    result = identify_wheel(
        _measured(gains, clean, np.random.default_rng(5)), PAPER_DRAWING, fit_preload=False, refine=False
    )
    ds = result.dataset
    est, sigma = (
        float(ds.estimate.sel(parameter="inner_radial_5")),
        float(ds.standard_uncertainty.sel(parameter="inner_radial_5")),
    )
    assert np.isnan(est) or est < 2 * sigma
    assert not bool(ds.detected.sel(parameter="inner_radial_5"))
    assert 5 not in [h.order for h in result.parameters.waviness.inner_radial]
    assert "inner_radial orders 1-2, 4-7" in ds.attrs["unobservable"]


@pytest.mark.slow
def test_uncertainty_matches_monte_carlo_scatter(paper_case):
    """The reported standard uncertainties match the scatter of the estimates over noisy draws of one
    dataset (within 25 %; 60 draws: the scatter's own error is ~9 %)."""
    truth, gains, clean, _, _ = paper_case
    drawing = PAPER_DRAWING.with_values("operation", preload=truth.operation.preload)
    names = list(_truth_values(truth))
    rng = np.random.default_rng(2024)
    estimates, sigmas = [], []
    for _ in range(60):
        ds = identify_wheel(_measured(gains, clean, rng), drawing, fit_preload=False, refine=False).dataset
        estimates.append([float(ds.estimate.sel(parameter=n)) for n in names])
        sigmas.append([float(ds.standard_uncertainty.sel(parameter=n)) for n in names])
    scatter = np.std(estimates, axis=0, ddof=1)
    reported = np.sqrt(np.mean(np.square(sigmas), axis=0))
    ratio = scatter / reported
    assert np.all((ratio > 0.75) & (ratio < 1.25)), dict(zip(names, ratio.round(3)))
    bias = np.abs(np.mean(estimates, axis=0) - [_truth_values(truth)[n] for n in names])
    assert np.all(bias < 3 * scatter / np.sqrt(60)), dict(zip(names, bias / scatter))


def test_report_layout(paper_case):
    *_, lines, result = paper_case
    ds = result.dataset
    assert set(ds.dims) == {"record", "peak", "channel", "parameter", "parameter_other"}
    for name in ("measured_amplitude", "measured_floor", "predicted_amplitude"):
        assert ds[name].dims == ("record", "peak", "channel")
        assert ds[name].attrs["units_by_channel"] == "channel_unit"
    assert ds.normalised_residual.attrs["units"] == "1"
    assert ds.estimate.attrs["units_by_parameter"] == "parameter_unit"
    units = dict(zip(ds.parameter.values, ds.parameter_unit.values))
    assert units["inner_radial_3"] == "m" and units["static_imbalance"] == "kg m"
    assert units["dynamic_imbalance"] == "kg m^2" and units["preload"] == "N"
    assert list(ds.parameter.values[:2]) == ["inner_radial_1", "inner_radial_2"]
    fitted = ds.observable.values
    corr = ds.correlation.values[np.ix_(fitted, fitted)]
    assert np.allclose(corr, corr.T) and np.allclose(np.diag(corr), 1.0)
    assert np.all(np.isnan(ds.correlation.sel(parameter="inner_radial_1").values))
    assert list(ds.record_name.values) == list(lines.record_name.values)
    assert ds.speed_rpm.attrs["units"] == "rpm"
    assert ds.attrs["campaign"] == "synthetic campaign.toml"
    for var in ds.data_vars:
        attrs = ds[var].attrs
        assert (
            ds[var].dtype.kind in "OUSb"
            or "units" in attrs
            or "units_by_channel" in attrs
            or "units_by_parameter" in attrs
        ), var


def test_toml_round_trip(paper_case):
    *_, result = paper_case
    text = result.to_toml()
    head = text.split("\n\n")[0]
    assert "inner_radial_3 = " in head and "+-" in head and "not observable" not in head.split("unobservable")[0]
    assert "# unobservable: inner_radial orders 1-2" in head
    back = parameters_from_toml(text)
    assert back == result.parameters
    assert tomllib.loads(text)["operation"]["preload"] == pytest.approx(result.parameters.operation.preload)


def test_unexplained_line_flagged(paper_case):
    truth, gains, clean, _, _ = paper_case
    lines = _measured(gains, clean, np.random.default_rng(3), extra=("2Omega", 0.05))
    result = identify_wheel(
        lines, PAPER_DRAWING.with_values("operation", preload=92.0), fit_preload=False, refine=False
    )
    assert result.dataset.attrs["unexplained_lines"] == "2Omega"
    assert float(result.dataset.line_adequacy.sel(peak="2Omega")) > 10


def test_plot_draws(paper_case):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    *_, result = paper_case
    assert isinstance(result.plot(), Figure)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda ds: ds.drop_vars("peak_amplitude_uncertainty"), "lacks peak_amplitude_uncertainty"),
        (lambda ds: ds.drop_vars("peak_phase"), "channel_phases = False"),
        (lambda ds: ds.assign(speed_rpm=ds.speed_rpm * np.nan), "speed_rpm"),
        (
            lambda ds: ds.assign_coords(channel=["interface_Fx", "interface_Fy", "interface_Fz", "Mx", "interface_My"]),
            "'Mx'",
        ),
    ],
)
def test_bad_lines_refused(paper_case, change, message):
    *_, lines, _ = paper_case
    with pytest.raises(InputError, match=message):
        identify_wheel(change(lines), PAPER_DRAWING)


def test_bad_arguments_refused(paper_case):
    *_, lines, _ = paper_case
    with pytest.raises(InputError, match="surface = 'inner'"):
        identify_wheel(lines, PAPER_DRAWING, surfaces=("inner",))
    with pytest.raises(InputError, match="orders = \\[0, 1\\]"):
        identify_wheel(lines, PAPER_DRAWING, orders=[0, 1])
    with pytest.raises(InputError, match="preload_bounds"):
        identify_wheel(lines, PAPER_DRAWING, preload_bounds=(100.0, 200.0))
    with pytest.raises(InputError, match="params"):
        identify_wheel(lines, "wheel.toml")


@pytest.mark.slow
def test_refinement_by_harmonic_balance(paper_case):
    """Lines made by the nonlinear model (the truth's harmonic balance at three speeds): the refinement
    (the harmonic balance's ratio to the first order) recovers the truth within its uncertainty, and
    closer than the first order alone on the estimate it moves most."""
    from mwa_kernels.steady._lines import line_harmonics
    from mwa_kernels.system import CHANNELS as ALL

    truth, gains, _, _, _ = paper_case
    idx = [0, 2, 5]
    sub = gains.isel(speed_rpm=idx)
    speeds = sub.speed_rpm.values
    catalogue = xr.Dataset(
        {"line_frequency": (("config", "peak"), sub.line_frequency.values)},
        coords={"peak": sub.peak.values, **{n: ("peak", sub[n].values) for n in COORDS}},
    )
    state = steady.harmonic_balance([truth.with_values("operation", speed_rpm=v) for v in speeds], speed_rpm=speeds)
    amp, _ = line_harmonics(state, catalogue)
    clean = np.nan_to_num(amp[..., [ALL.index(c) for c in CHANNELS]])
    lines = _measured(sub, clean, np.random.default_rng(8))
    drawing = PAPER_DRAWING.with_values("operation", preload=truth.operation.preload)
    plain = identify_wheel(lines, drawing, fit_preload=False, refine=False).dataset
    refined = identify_wheel(lines, drawing, fit_preload=False, refine=True).dataset
    assert refined.attrs["refinement"].startswith("harmonic balance (steady.harmonic_balance) at the 3 measured speeds")
    errors = {}
    for name, value in _truth_values(truth).items():
        est, sigma = (
            float(refined.estimate.sel(parameter=name)),
            float(refined.standard_uncertainty.sel(parameter=name)),
        )
        assert abs(est - value) <= 3 * sigma, (name, est, value, sigma)
        errors[name] = (abs(float(plain.estimate.sel(parameter=name)) - value), abs(est - value))
    # where the two models differ most (the largest change the refinement made): the refined is closer
    moved = max(
        errors,
        key=lambda n: (
            abs(float(plain.estimate.sel(parameter=n)) - float(refined.estimate.sel(parameter=n)))
            / float(refined.standard_uncertainty.sel(parameter=n))
        ),
    )
    assert errors[moved][1] < errors[moved][0], errors
    assert refined.attrs["reduced_chi2"] <= plain.attrs["reduced_chi2"]


@pytest.fixture(scope="module")
def resonance_case():
    """The accuracy campaign's wheel (identify.example_wheels) at five speeds, its first-order lines, and
    the record and line whose first order is the most sensitive to the preload (the one nearest a
    resonance)."""
    from mwa_kernels.identify import example_wheels

    truth, drawing = example_wheels()
    speeds = np.array([1500.0, 2160.0, 3141.0, 3810.0, 4800.0])
    gains, clean = _clean_lines(truth, speeds)
    _, shifted = _clean_lines(truth.with_values("operation", preload=1.01 * truth.operation.preload), speeds)
    strong = np.abs(clean) > 0.05 * np.abs(clean).max()
    sensitivity = np.where(strong, np.abs(np.abs(shifted) / np.where(strong, np.abs(clean), 1) - 1), 0)
    record, line, _ = np.unravel_index(np.argmax(sensitivity), sensitivity.shape)
    return truth, drawing, gains, clean, record, line


def test_resonance_record_leaves_the_preload_fit(resonance_case, monkeypatch):
    """One record's line on a resonance carries a nonlinear factor (1.3) that the first order lacks: a
    first-order fit buys it with a wrong preload; the refinement (a stand-in for the harmonic balance that
    makes exactly those lines, so that no integrator or balance runs) leaves that entry out of the preload's
    fit, refits the preload and recovers the truth within its (honest) uncertainty."""
    from mwa_kernels.identify import _fit

    truth, drawing, gains, clean, record, line = resonance_case
    factor = np.ones(clean.shape)
    factor[record, line] = 1.3
    lines = _measured(gains, clean * factor, np.random.default_rng(21))

    def balance_lines(problem, params, fit, preload, balance, speeds=None):
        """The first order of the fitted wheel at ``preload``, times the factor (the records' speeds are the
        unique speeds here)."""
        first = _fit._model_at(problem, params, preload).predict(fit.amplitudes, fit.phases)
        out = first * factor
        if speeds is not None:
            out[~np.isin(problem.record_speed, speeds)] = np.nan
        return out, set()

    monkeypatch.setattr(_fit, "_balance_lines", balance_lines)
    first_order = identify_wheel(lines, drawing, refine=False).dataset
    refined = identify_wheel(lines, drawing).dataset
    p_true = truth.operation.preload
    # the first order alone: the preload pulled off by the resonance record, beyond its uncertainty
    p1, s1 = (float(first_order[v].sel(parameter="preload")) for v in ("estimate", "standard_uncertainty"))
    assert abs(p1 - p_true) > 3 * s1, (p1, s1, p_true)
    assert "left out of the preload's fit" in refined.attrs["preload"], refined.attrs["preload"]
    p2, s2 = (float(refined[v].sel(parameter="preload")) for v in ("estimate", "standard_uncertainty"))
    assert abs(p2 - p_true) <= 3 * s2 and abs(p2 - p_true) < 0.01 * p_true, (p2, s2, p_true, refined.attrs["preload"])
    for name, value in _truth_values(truth).items():
        est = float(refined.estimate.sel(parameter=name))
        sigma = float(refined.standard_uncertainty.sel(parameter=name))
        limit = 0.10 if name == "dynamic_imbalance" else 0.05
        assert abs(est - value) <= limit * value and abs(est - value) <= 3 * sigma, (name, est, value, sigma)
        assert sigma < 0.1 * value, (name, sigma, value)
    # the model (with its correction) fits the data within their noise
    assert refined.attrs["reduced_chi2"] < 1.5


def test_no_entry_off_the_first_order_keeps_the_preload_fit(resonance_case, monkeypatch):
    """Lines the first order makes (a stand-in harmonic balance equal to it): no entry leaves the preload's
    fit, the preload is the first-order search's, and the uncertainties are those of the joint fit."""
    from mwa_kernels.identify import _fit

    truth, drawing, gains, clean, *_ = resonance_case

    def balance_lines(problem, params, fit, preload, balance, speeds=None):
        return _fit._model_at(problem, params, preload).predict(fit.amplitudes, fit.phases), set()

    monkeypatch.setattr(_fit, "_balance_lines", balance_lines)
    ds = identify_wheel(_measured(gains, clean, np.random.default_rng(22)), drawing).dataset
    assert ds.attrs["preload"].endswith("every entry follows the first order within the noise"), ds.attrs["preload"]
    p, s = (float(ds[v].sel(parameter="preload")) for v in ("estimate", "standard_uncertainty"))
    assert abs(p - truth.operation.preload) <= 3 * s and s < 0.01 * p, (p, s)
    assert ds.attrs["uncertainty_scaled"].startswith("uncertainties not scaled"), ds.attrs["uncertainty_scaled"]

"""The measured lines of a campaign (mwa_kernels/identify/_lines.py): synthetic records made here with numpy
(sums of sinusoids at the catalogue's frequencies plus white noise and an offset) give back their speed
within its uncertainty, their cage ratio, amplitudes and phases; the reported uncertainties and floors are
the scatter of a Monte Carlo; a drifting speed and two records at one speed that disagree are refused; the
dataset is the run-up layout that fit_disturbance_model reads and the catalogue first_order_gains holds."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mwa_kernels import InputError, Parameters, Status
from mwa_kernels.disturbance import fit_disturbance_model
from mwa_kernels.identify._lines import (
    CageRatioFit,
    _catalogue,
    _model_ratio,
    _multiples,
    estimate_speed,
    fit_cage_ratio,
    measured_lines,
    record_lines,
)
from mwa_kernels.io import read_dataset, write_dataset

PARAMS = Parameters()
SURFACES = ("inner_radial", "outer_radial")
LATTICE, NAMES, _ = _catalogue(PARAMS, SURFACES, range(1, 31))
MODEL_RATIO = _model_ratio(PARAMS)
CHANNELS = ("interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My")
IMBALANCE = 1e-5  # [kg m]: the Omega line U Omega^2 in Fx, Fy
LINE = 0.05  # [N] every other line's amplitude in Fx (scaled in the other channels)
NOISE = 0.01  # [N] white noise in Fx


def _amplitudes(speed_rpm: float) -> dict:
    """name -> complex amplitude per channel (5,) of the synthetic wheel's lines at ``speed_rpm``."""
    omega = speed_rpm * math.pi / 30
    out = {}
    for k, name in enumerate(NAMES):
        a = IMBALANCE * omega**2 if name == "Omega" else LINE
        phase = 0.4 * k + 0.1
        # radial lines whirl (Fy a quarter period behind Fx), moments smaller, the axial force smaller still
        out[name] = a * np.exp(1j * phase) * np.array([1, -1j, 0.2, 0.03j, 0.03])
    return out


def _record(speed_rpm, *, stated=None, ratio=MODEL_RATIO, seed=0, duration_s=2.0, fs=5000.0, scale=1.0, drift=0.0):
    """A synthetic record: SimpleNamespace with Record's attributes (identify/_campaign.py). The time column
    starts at an arbitrary bench clock value; the lines' phases are at the first sample. ``drift``: the
    speed ramps linearly by this fraction over the record."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * fs)
    t = np.arange(n) / fs
    f = speed_rpm / 60.0
    # phase of the speed: f (t + drift (t^2 / 2T - t / 2)), the mean speed f
    turns = f * (t + drift * (t**2 / (2 * duration_s) - t / 2))
    h = _multiples(PARAMS, LATTICE, ratio)
    x = np.zeros((n, len(CHANNELS)))
    for k, (name, a) in enumerate(_amplitudes(speed_rpm).items()):
        if name == "Omega":
            a = a * scale
        x += np.abs(a) * np.cos(2 * np.pi * h[k] * turns[:, None] + np.angle(a))
    noise = NOISE * np.array([1, 1, 0.2, 0.03, 0.03])
    x += noise * rng.standard_normal(x.shape) + np.array([0.5, -0.2, 3.0, 0.01, 0.02])  # offsets
    return SimpleNamespace(
        name=f"run_{speed_rpm:g}rpm_{seed}.csv",
        speed_rpm=float(stated if stated is not None else speed_rpm),
        time_s=t + 1234.5,
        sample_rate_hz=fs,
        channels={c: x[:, i] for i, c in enumerate(CHANNELS)},
        tacho_rpm=None,
        sha256=f"{seed:064x}",
    )


def _campaign(records):
    return SimpleNamespace(
        name="synthetic", path="campaign.toml", params=PARAMS, channels=CHANNELS, records=tuple(records)
    )


SPEEDS = (1500.0, 3000.0, 4500.0)
BUILT_RATIO = MODEL_RATIO * (1 + 1e-3)  # a built wheel's contact angle: the cage ratio 0.1 % off the drawing's


@pytest.fixture(scope="module")
def campaign():
    """Three records, stated speeds 0.8 % off the true ones, lines at the built wheel's cage ratio."""
    return _campaign(
        _record(s, stated=s * (1 + 0.008 * (-1) ** k), ratio=BUILT_RATIO, seed=k) for k, s in enumerate(SPEEDS)
    )


@pytest.fixture(scope="module")
def lines(campaign):
    return measured_lines(campaign)


def test_speed_is_back_within_its_uncertainty(lines):
    error = lines["speed_rpm"].values - np.array(SPEEDS)
    u = lines["speed_standard_uncertainty"].values
    assert np.all(np.abs(error) < 4 * u), (error, u)
    assert np.all(u < 1e-5 * np.array(SPEEDS))
    assert np.allclose(lines["speed_rpm_stated"].values, [s * (1 + 0.008 * (-1) ** k) for k, s in enumerate(SPEEDS)])


def test_speed_uncertainty_is_the_scatter_and_near_the_cramer_rao_bound():
    """Monte Carlo of a noisy sinusoid in two channels (with a second line fitted out): the reported
    standard uncertainty is the scatter (within 20 %), and between the Cramer-Rao bound of the frequency
    and the Hann weighting's factor ~1.53 over it."""
    rng = np.random.default_rng(7)
    fs, n, f_true, a, sigma = 2000.0, 4000, 30.37, 0.2, 0.1
    t = np.arange(n) / fs
    errors, reported = [], []
    for _ in range(100):
        x = a * np.cos(2 * np.pi * f_true * t + 1) + 0.05 * np.cos(2 * np.pi * 3.3 * f_true * t)
        y = a * np.sin(2 * np.pi * f_true * t + 1)
        noisy = {"interface_Fx": x + sigma * rng.standard_normal(n), "interface_Fy": y + sigma * rng.standard_normal(n)}
        s = estimate_speed(t, noisy, 60 * f_true * 1.01, line_ratios=[3.3], max_drift=None)
        errors.append(s.speed_rpm / 60 - f_true)
        reported.append(s.standard_uncertainty_rpm / 60)
    scatter, u = np.std(errors), np.mean(reported)
    assert abs(u / scatter - 1) < 0.2, (u, scatter)
    # real sinusoid A cos, white noise sigma^2, N samples: var(omega) = 24 sigma^2 / (A^2 N (N^2 - 1)) per
    # channel [rad/sample]^2, two channels halve it
    crb = math.sqrt(24 * sigma**2 / (a**2 * n * (n**2 - 1)) / 2) * fs / (2 * np.pi)
    assert crb < u < 1.7 * crb, (u, crb)


def test_drifting_speed_is_refused_naming_the_record():
    record = _record(3000.0, drift=0.01, seed=3)
    with pytest.raises(InputError, match=r"record run_3000rpm_3\.csv: the speed drifts by 0\.0075 relative"):
        estimate_speed(record.time_s, record.channels, 3000.0, max_drift=2e-3, record=record.name)
    steady = estimate_speed(record.time_s, record.channels, 3000.0, max_drift=None)
    assert abs(steady.drift - 0.0075) < 1e-4  # the 4 windows' centres span 3/4 of the 1 % ramp
    calm = _record(3000.0, seed=4)
    quiet = estimate_speed(calm.time_s, calm.channels, 3000.0, max_drift=2e-3)
    assert quiet.drift * quiet.speed_rpm < 5 * quiet.window_uncertainties_rpm.max()  # the noise's spread
    with pytest.raises(InputError, match="record run_3000rpm_3.csv"):
        measured_lines(_campaign([record]), max_drift=2e-3)


def test_cage_ratio_is_fitted_and_the_lines_come_back(lines, campaign):
    """Lines 0.1 % off the model's cage ratio: the fitted ratio is the built one, every amplitude comes
    back within 1 % and every phase within a few of its uncertainties; at the model's ratio the fast lines
    lose most of their amplitude."""
    fitted = lines["cage_ratio_fitted"].values
    u = lines["cage_ratio_standard_uncertainty"].values
    assert np.all(np.abs(fitted - BUILT_RATIO) < 4 * u) and np.all(u < 1e-5)
    assert np.allclose(lines["cage_ratio"].values, lines.attrs["cage_ratio_pooled"])
    assert abs(lines.attrs["cage_ratio_pooled"] - BUILT_RATIO) < 1e-5 * BUILT_RATIO
    assert np.allclose(lines["cage_ratio_model"].values, MODEL_RATIO)
    for c, speed in enumerate(SPEEDS):
        truth = np.array(list(_amplitudes(speed).values()))  # (peak, channel)
        amp = lines["peak_amplitude"].isel(config=c).values
        big = np.abs(truth) > 20 * lines["peak_floor"].isel(config=c).values
        assert big[:, 0].all()
        assert np.all(np.abs(amp[big] / np.abs(truth[big]) - 1) < 0.01)
        phase = lines["peak_phase"].isel(config=c).values
        u_phase = lines["peak_amplitude_uncertainty"].isel(config=c).values / np.abs(truth)
        miss = np.angle(np.exp(1j * (phase - np.angle(truth))))
        assert np.all(np.abs(miss[big]) < 5 * u_phase[big])
    model = measured_lines(campaign, kinematics="model")
    amp = model["peak_amplitude"].sel(channel="interface_Fx").isel(config=2)
    assert float(amp.sel(peak="IF_24")) < 0.5 * LINE  # the same record, the drawing's ratio: the line lost
    assert np.allclose(model["cage_ratio"].values, MODEL_RATIO)
    assert np.isnan(model["cage_ratio_fitted"].values).all()


def test_no_line_clear_of_the_floor_takes_the_models_ratio():
    record = _record(3000.0, seed=5)
    t = record.time_s - record.time_s[0]
    rng = np.random.default_rng(5)
    omega = _amplitudes(3000.0)["Omega"]
    quiet = {  # the Omega line and noise only
        c: np.abs(omega[i]) * np.cos(2 * np.pi * 50.0 * t + np.angle(omega[i])) + NOISE * rng.standard_normal(t.size)
        for i, c in enumerate(CHANNELS)
    }
    fit = fit_cage_ratio(record.time_s, quiet, 3000.0, PARAMS, LATTICE)
    assert isinstance(fit, CageRatioFit) and math.isnan(fit.fitted) and fit.model == MODEL_RATIO
    ds = measured_lines(_campaign([SimpleNamespace(**{**vars(record), "channels": quiet})]))
    assert ds["cage_ratio"].values[0] == MODEL_RATIO and np.isnan(ds["cage_ratio_fitted"].values[0])


def test_amplitude_uncertainty_and_floor_are_the_monte_carlo_scatter():
    """A strong line, a weak one and a frequency without a line: the reported amplitude uncertainty is the
    amplitudes' scatter (within 20 %), the floor the RMS amplitude fitted where there is only noise."""
    rng = np.random.default_rng(11)
    fs, n, sigma = 2000.0, 4000, 0.1
    t = np.arange(n) / fs
    hz = [30.37, 100.2, 153.9]
    amps, u, floor, above = [], [], [], []
    for _ in range(150):
        x = (
            0.2 * np.cos(2 * np.pi * hz[0] * t + 1)
            + 0.05 * np.cos(2 * np.pi * hz[1] * t)
            + sigma * rng.standard_normal(n)
        )
        d = record_lines(t, {"interface_Fx": x}, hz, names=["a", "b", "none"])
        amps.append(d["peak_amplitude"].values[:, 0])
        u.append(d["peak_amplitude_uncertainty"].values[:, 0])
        floor.append(d["peak_floor"].values[:, 0])
        above.append(
            d["peak_above_floor"].values[:, 0] * d["peak_floor"].values[:, 0] / d["peak_amplitude"].values[:, 0]
        )
    amps, u, floor = np.array(amps), np.array(u), np.array(floor)
    assert np.all(np.abs(u.mean(axis=0)[:2] / amps.std(axis=0)[:2] - 1) < 0.2), (u.mean(axis=0), amps.std(axis=0))
    assert abs(floor[:, 2].mean() / np.sqrt(np.mean(amps[:, 2] ** 2)) - 1) < 0.2
    assert np.allclose(above, 1.0)
    # Hann-weighted fit of a cosine coefficient in white noise: u = sigma sqrt(2 sum w^2) / sum w = sigma sqrt(3 / N)
    assert abs(u.mean() / (sigma * math.sqrt(3 / n)) - 1) < 0.1


def test_records_at_one_speed_must_agree_on_their_omega_line():
    same = [_record(3000.0, seed=1), _record(3000.0, seed=2)]
    ds = measured_lines(_campaign(same))  # two noise draws of one wheel: no disagreement
    assert ds.sizes["config"] == 2
    changed = [_record(3000.0, seed=1), _record(3000.0, seed=2, scale=1.05)]
    with pytest.raises(InputError, match=r"records run_3000rpm_1\.csv and run_3000rpm_2\.csv are at the same speed"):
        measured_lines(_campaign(changed))
    apart = [_record(3000.0, seed=1), _record(3000.3, seed=2, scale=1.05)]  # 0.3 rpm apart: another speed
    assert measured_lines(_campaign(apart)).sizes["config"] == 2


def test_dataset_layout_provenance_and_disturbance_model(lines, tmp_path):
    assert dict(lines.sizes) == {"config": 3, "peak": len(NAMES), "channel": len(CHANNELS)}
    assert list(lines["peak"].values) == NAMES and NAMES[-1] == "2Omega" and "Omega" in NAMES
    assert lines["peak_amplitude"].dims == ("config", "peak", "channel")
    assert list(lines["channel_unit"].values) == ["N", "N", "N", "N m", "N m"]
    assert (lines["status"].values == Status.CONVERGED).all()
    assert list(lines["record_sha256"].values) == [f"{k:064x}" for k in range(3)]
    assert lines.attrs["campaign"] == "synthetic" and lines.attrs["campaign_file"] == "campaign.toml"
    assert "fit_lines" in lines.attrs["method"]
    for name, var in lines.variables.items():
        assert (
            "long_name" in var.attrs
            or name in ("channel", "channel_unit", "peak_kind", "peak_order")
            or name.startswith("peak_")
            and name.endswith("_order")
        ), name
        if var.dtype.kind in "fi" and name not in ("peak_order",) and not name.endswith("_order"):
            assert "units" in var.attrs or "units_by_channel" in var.attrs, name
    assert np.allclose(lines["peak_above_floor"], lines["peak_amplitude"] / lines["peak_floor"], equal_nan=True)
    model = fit_disturbance_model(lines)
    table = model.table("radial_force").set_index("line")
    # the Omega line is U Omega^2 in Fx and Fy, a circle: semi-major axis U Omega^2, C = U
    assert abs(table.loc["Omega", "C"] / IMBALANCE - 1) < 1e-3
    assert abs(table.loc["Omega", "h"] - 1) < 1e-12
    assert "IF_12" in table.index  # a cage-tied line a fixed multiple of the speed (the pooled ratio)
    # record_sha256 left out: io/_cf.py names its text dimension "record_sha256_strlen", whose digits xarray
    # reads as a width and warns about (reported to the lead: a _cf.py fix, not this module's)
    path = write_dataset(lines.drop_vars("record_sha256"), tmp_path / "lines.nc")
    back = read_dataset(path)
    assert np.allclose(back["peak_amplitude"].values, lines["peak_amplitude"].values)
    assert list(back["record_name"].values) == list(lines["record_name"].values)


def test_catalogue_and_frequencies_are_first_order_gains(campaign):
    """The peak names, coordinates and (at the model's ratio) frequencies are first_order_gains' with
    lines=["Omega", "2Omega"] at the same speed."""
    from mwa_kernels.steady import first_order_gains

    ds = measured_lines(campaign, kinematics="model")
    speed = float(ds["speed_rpm"].values[1])
    gains = first_order_gains(
        PARAMS, [speed], surfaces=SURFACES, orders=range(1, 31), channels=["interface_Fx"], lines=["Omega", "2Omega"]
    )
    assert list(gains["peak"].values) == list(ds["peak"].values)
    for coord in ("peak_kind", "peak_order", "peak_cage_order", "peak_outer_order", "peak_spin_order"):
        assert list(gains[coord].values) == list(ds[coord].values), coord
    np.testing.assert_allclose(ds["line_frequency"].values[1], gains["line_frequency"].values[0], rtol=1e-12)


def test_bad_input_is_refused_with_the_record_named():
    record = _record(3000.0, seed=6, duration_s=0.5)
    with pytest.raises(InputError, match="kinematics = 'cage' is not valid"):
        measured_lines(_campaign([record]), kinematics="cage")
    with pytest.raises(InputError, match=r"record r1: channels \['Fx'\] are not valid"):
        estimate_speed(record.time_s, {"Fx": record.channels["interface_Fx"]}, 3000.0, record="r1")
    with pytest.raises(InputError, match="record r1: channel interface_Fx"):
        estimate_speed(record.time_s, {"interface_Fx": record.channels["interface_Fx"][:-1]}, 3000.0, record="r1")
    with pytest.raises(InputError, match=r"record r1: speed_rpm_stated = -1"):
        estimate_speed(record.time_s, record.channels, -1.0, record="r1")
    noise = {"interface_Fx": np.random.default_rng(0).standard_normal(record.time_s.size)}
    with pytest.raises(InputError, match="record r1: the 1x line .* give a tachometer channel"):
        estimate_speed(record.time_s, noise, 3000.0, record="r1")
    tacho = np.full(record.time_s.size, 2999.0)
    assert estimate_speed(record.time_s, noise, 3000.0, tacho_rpm=tacho, record="r1").source == "tacho"


def test_a_weak_line_beside_loud_ones_scatters_as_its_uncertainty_says():
    """Issue 22's accuracy campaign at 1500 rpm: the Omega line (0.19 N) shares Fx and Fy with lines 13 and
    70 times stronger (IF_24 near its resonance, Omega+OF_24), and the noise, 1 % of the channel's RMS, is
    theirs: the line scatters by ~1 % of itself there (the moments carry a clean Omega line, which fixes the
    speed). Through the record path (speed estimated, the loud lines fitted with it) every line is unbiased
    and the reported uncertainty is its scatter, so a 2 % miss of the weak line at that speed is a 2-3 sigma
    noise draw, not a leak."""
    rng = np.random.default_rng(22)
    fs, n, f = 2000.0, 6000, 1503.7 / 60
    t = np.arange(n) / fs
    h = _multiples(PARAMS, LATTICE)
    ratios = np.array([h[NAMES.index(name)] for name in ("Omega", "IF_24", "Omega+OF_24")])
    # the campaign's amplitudes [N, N m] and noise per sample
    truth = {"interface_Fx": [0.19, 2.4, 13.9], "interface_Mx": [0.0706, 0.044, 0.061]}
    sigma = {"interface_Fx": 0.1, "interface_Mx": 7.4e-4}
    z, rel = [], []
    for _ in range(60):
        phase = 2 * np.pi * f * ratios * t[:, None] + rng.uniform(0, 2 * np.pi, 3)
        noisy = {}
        for c, a in truth.items():  # whirling lines: the y channel a quarter period behind the x one
            noisy[c] = np.cos(phase) @ a + sigma[c] * rng.standard_normal(n)
            noisy[c.replace("x", "y")] = np.sin(phase) @ a + sigma[c] * rng.standard_normal(n)
        speed = estimate_speed(t, noisy, 1500.0, line_ratios=ratios[1:], max_drift=None)
        d = record_lines(t, noisy, speed.speed_rpm / 60 * ratios)
        amp, u = d["peak_amplitude"].values, d["peak_amplitude_uncertainty"].values  # (3, 4)
        expected = np.array([truth[c.replace("y", "x")] for c in noisy]).T
        z.append((amp - expected) / u)
        rel.append(u[0, 0] / truth["interface_Fx"][0])
    z = np.array(z)  # (60, 3, 4)
    weak = z[:, 0, [0, 1]].ravel()  # Omega in Fx, Fy
    assert abs(weak.mean()) < 0.3 and 0.8 < weak.std() < 1.2, (weak.mean(), weak.std())
    assert abs(z.mean()) < 0.15 and 0.9 < z.std() < 1.1, (z.mean(), z.std())
    assert 0.008 < np.mean(rel) < 0.016  # sigma sqrt(3 / N) / 0.19 N: a 2 % miss is within 3 of them

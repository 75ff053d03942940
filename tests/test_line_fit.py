"""Joint weighted least-squares fit of the catalogue lines at their known frequencies (mwa_kernels.spectra
fit_lines, separating_window). Synthetic signals only: nothing here runs the model or Taichi."""

import numpy as np
import pytest
import xarray as xr
from scipy.signal import get_window

from mwa_kernels.spectra import _fit, amplitude_spectrum, fit_lines, identify_peaks, line_catalogue, separating_window

RNG = np.random.default_rng(20170406)


def record(tones, n, fs, t0=0.0, noise=0.0, offset=0.0):
    """offset + sum of a cos(2 pi f t + phase) over (a, f [Hz], phase [rad]) + white noise, at the absolute
    times t = t0 + k / fs [s] (a record that starts after a settling time)."""
    t = t0 + np.arange(n) / fs
    x = offset + sum(a * np.cos(2 * np.pi * f * t + ph) for a, f, ph in tones) + noise * RNG.normal(size=n)
    return xr.DataArray(x, dims="time", coords={"time": t}, attrs={"units": "N"})


def lines(names_hz, configs=1):
    """A (config, peak) line_frequency [Hz] from {name: frequency}, the same for every config."""
    hz = np.tile(np.array(list(names_hz.values()), dtype=float), (configs, 1))
    return xr.DataArray(hz, dims=("config", "peak"), coords={"peak": list(names_hz)}, attrs={"units": "Hz"})


def one(ds, name, peak):
    return ds[name].sel(peak=peak).squeeze().values


@pytest.mark.parametrize("spacing_bins", [1.5, 2.5])
def test_two_lines_inside_the_flattop_resolution_are_recovered_which_the_flattop_spectrum_cannot(spacing_bins):
    fs, n = 1000.0, 2000
    duration = n / fs
    f1 = 50.37  # 100.74 bins: off the FFT grid, and so is f2
    f2 = f1 + spacing_bins / duration
    sig = record([(1.0, f1, 0.7), (0.3, f2, -2.1)], n, fs, t0=0.25, noise=1e-3)
    lf = lines({"A": f1, "B": f2})
    fit = fit_lines(sig, lf)
    np.testing.assert_allclose(fit["line_amplitude"].squeeze().values, [1.0, 0.3], rtol=0.01)
    np.testing.assert_allclose(fit["line_phase"].squeeze().values, [0.7, -2.1], atol=0.01)
    assert fit["line_separable"].all() and fit["line_fitted"].all()
    # the flat-top spectrum of the same record: both lines fall inside one 4.6-bin main lobe
    peaks = identify_peaks(amplitude_spectrum(sig, window="flattop"), xr.Dataset({"line_frequency": lf}))
    assert not peaks["peak_resolved"].any()
    assert abs(float(one(peaks, "peak_amplitude", "B")) - 0.3) > 0.5  # reads the strong line's lobe


@pytest.mark.parametrize("strong_offset_bins", [30.4, 5.5])
def test_hann_weight_keeps_an_unmodelled_strong_tone_out_of_a_weak_fitted_line(strong_offset_bins):
    fs, n = 1000.0, 2000
    duration = n / fs
    f_weak, f_strong = 100.37, 100.37 + strong_offset_bins / duration
    lf = lines({"weak": f_weak})
    error = {"hann": [], "boxcar": [], "modelled": []}
    for phase in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):  # the leak depends on the relative phase
        sig = record([(10.0, f_strong, phase), (0.01, f_weak, 0.4)], n, fs, noise=1e-4)
        for window in ("hann", "boxcar"):
            amp = float(fit_lines(sig, lf, window=window)["line_amplitude"].squeeze())
            error[window].append(abs(amp - 0.01) / 0.01)
        both = fit_lines(sig, lines({"weak": f_weak, "strong": f_strong}))
        error["modelled"].append(abs(float(one(both, "line_amplitude", "weak")) - 0.01) / 0.01)
    hann, boxcar = max(error["hann"]), max(error["boxcar"])
    assert boxcar > 5 * hann
    # Hann sidelobes fall as 1/df^3, boxcar ones as 1/df: 30 bins away the Hann fit holds the weak line to
    # 2 %; 5.5 bins away a Hann sidelobe of the 1000x stronger tone (2e-3) still swamps it, and only
    # putting that tone in the model (its frequency is known too) recovers the weak line
    if strong_offset_bins > 20:
        assert hann < 0.02
    else:
        assert hann > 0.5
    assert max(error["modelled"]) < 0.02


def test_smooth_bearing_omega_does_not_leak_into_absent_catalogue_lines_as_in_the_flattop_spectrum():
    fs, n = 2000.0, 3000  # a 1.5 s record
    sig = record([(0.26, 10.0, 0.4)], n, fs, t0=0.5, noise=1e-3, offset=12.0)  # preload offset, no waviness
    lf = lines({"Omega": 10.0, "IF_2": 11.9, "OF_3": 12.2})
    fit = fit_lines(sig, lf)
    omega = float(one(fit, "line_amplitude", "Omega"))
    assert abs(omega - 0.26) < 1e-3 * 0.26
    assert float(one(fit, "line_amplitude", "IF_2")) < 1e-3 * omega
    assert float(one(fit, "line_amplitude", "OF_3")) < 1e-3 * omega
    # IF_2 and OF_3 are 0.3 Hz < 1 / T apart: one pair, flagged, each naming the other
    assert list(fit["line_separable"].squeeze().values) == [True, False, False]
    assert list(fit["line_neighbour"].squeeze().values) == ["", "OF_3", "IF_2"]
    # the flat-top spectrum reads Omega's main lobe at IF_2 and OF_3 (1.9 and 2.2 Hz away)
    peaks = identify_peaks(amplitude_spectrum(sig), xr.Dataset({"line_frequency": lf}))
    assert float(one(peaks, "peak_amplitude", "IF_2")) > 0.5 * 0.26


def test_amplitudes_and_absolute_phases_do_not_depend_on_the_record_length_once_it_separates_the_lines():
    spacing = 0.8  # [Hz] the closest pair
    tones = [
        (1.0, 20.0, 0.3),
        (0.3, 20.0 + spacing, -1.0),
        (0.05, 23.1, 2.0),
        (0.5, 27.4, -2.5),
        (0.12, 31.0, 1.1),
        (0.8, 35.55, 0.0),
    ]
    lf = lines({f"L{i}": f for i, (_, f, _) in enumerate(tones)})
    fs = 500.0
    amplitude, phase = [], []
    for cycles in (1.2, 2.0, 4.0):
        n = int(round(cycles / spacing * fs))
        fit = fit_lines(record(tones, n, fs, t0=0.4, noise=1e-4), lf)
        assert fit["line_separable"].all()
        assert fit.attrs["record_length_s"] == pytest.approx(cycles / spacing)
        amplitude.append(fit["line_amplitude"].squeeze().values)
        phase.append(fit["line_phase"].squeeze().values)
    amplitude, phase = np.array(amplitude), np.array(phase)
    np.testing.assert_allclose(amplitude, amplitude[[0]].repeat(3, axis=0), rtol=0.005)
    np.testing.assert_allclose(amplitude[0], [a for a, _, _ in tones], rtol=0.005)
    np.testing.assert_allclose(phase, np.array([[p for _, _, p in tones]] * 3), atol=0.01)


def test_coincident_lines_share_one_fit_inseparable_lines_are_flagged_and_conditioning_is_reported():
    fs, n = 2000.0, 4000
    duration = n / fs
    speed, cage, spin = 50.0, 20.3, 130.7
    cat = line_catalogue(speed, cage, spin, inner_orders=1, outer_orders=1, spin_orders=1)
    # Omega - OF_1 = IF_1 and Omega - IF_1 = OF_1 are the same lattice points
    tones = [
        (1.0, speed, 0.2),
        (0.4, cage, 1.0),
        (0.25, speed - cage, -0.5),
        (0.1, spin, 2.0),
        (0.05, 2 * speed, 0.0),
        (0.08, speed + cage, 0.9),
        (0.06, 2 * speed - cage, -2.0),
    ]
    fit = fit_lines(record(tones, n, fs, offset=1.0), cat["line_frequency"])
    assert one(fit, "line_amplitude", "IF_1") == one(fit, "line_amplitude", "Omega-OF_1")
    assert one(fit, "line_phase", "OF_1") == one(fit, "line_phase", "Omega-IF_1")
    np.testing.assert_allclose(one(fit, "line_amplitude", ["IF_1", "OF_1", "Omega"]), [0.4, 0.25, 1.0], rtol=1e-9)
    assert one(fit, "line_coincident_with", "IF_1") == "Omega-OF_1"
    assert one(fit, "line_coincident_with", "Omega-IF_1") == "OF_1"
    assert one(fit, "line_coincident_with", "Omega") == ""
    assert fit["peak_kind"].sel(peak="IF_1") == "inner"  # coordinates along peak are kept
    # lines 10 bins or more apart are nearly orthogonal under the Hann weight
    np.testing.assert_allclose(fit["line_variance_inflation"].squeeze().values, 1.0, atol=1e-3)
    assert float(fit["fit_condition_number"].squeeze()) < 1.1

    close = 0.3 / duration
    sig = record([(1.0, 50.37, 0.7), (0.5, 50.37 + close, -2.1), (0.2, 80.1, 1.0)], n, fs)
    lf = lines({"A": 50.37, "B": 50.37 + close, "C": 80.1})
    grouped = fit_lines(sig, lf, separation=2.0)
    assert list(grouped["line_separable"].squeeze().values) == [False, False, True]
    assert list(grouped["line_neighbour"].squeeze().values) == ["B", "A", ""]
    np.testing.assert_allclose(
        one(grouped, "line_window_needed", ["A", "B", "C"]),
        [2.0 / close, 2.0 / close, 2.0 / (80.1 - 50.37 - close)],
        rtol=1e-9,
    )
    assert one(grouped, "line_amplitude", "A") == one(grouped, "line_amplitude", "B")
    kept = fit_lines(sig, lf, separation=0.1)  # 0.3 / T apart: kept as two pairs, nearly collinear
    assert kept["line_separable"].all()
    np.testing.assert_allclose(kept["line_amplitude"].squeeze().values, [1.0, 0.5, 0.2], rtol=1e-8)
    vif = kept["line_variance_inflation"].squeeze().values
    assert vif[0] > 5 and vif[1] > 5 and abs(vif[2] - 1) < 1e-3
    assert float(kept["fit_condition_number"].squeeze()) > 5


def test_ill_conditioned_design_falls_back_to_qr_and_agrees_with_lstsq(monkeypatch):
    fs, n = 1000.0, 2000
    close = 1e-4 / (n / fs)  # a pair nearly collinear: condition number above the normal-equation limit
    sig = record([(1.0, 50.37, 0.7), (0.5, 50.37 + close, -2.1), (0.2, 80.1, 1.0)], n, fs, offset=0.5)
    lf = lines({"A": 50.37, "B": 50.37 + close, "C": 80.1})
    fit = fit_lines(sig, lf, separation=1e-6)
    assert float(fit["fit_condition_number"].squeeze()) > _fit._NORMAL_MAX_COND
    t = sig["time"].values
    design = np.column_stack([np.ones(n)] + [g(2 * np.pi * f * t) for f in lf.values[0] for g in (np.cos, np.sin)])
    sw = np.sqrt(get_window("hann", n, fftbins=False))
    coef = np.linalg.lstsq(design * sw[:, None], sig.values * sw, rcond=None)[0]
    np.testing.assert_allclose(fit["line_amplitude"].squeeze().values, np.hypot(coef[1::2], coef[2::2]), rtol=1e-6)
    # a well-conditioned case gives the same answer on both paths
    sig = record([(1.0, 50.37, 0.7), (0.3, 51.12, -2.1), (0.2, 80.1, 1.0)], n, fs, noise=1e-3, offset=0.5)
    lf = lines({"A": 50.37, "B": 51.12, "C": 80.1})
    normal = fit_lines(sig, lf, return_residual=True)
    monkeypatch.setattr(_fit, "_NORMAL_MAX_COND", 1.0)
    qr = fit_lines(sig, lf, return_residual=True)
    for name in ("line_amplitude", "line_phase", "line_variance_inflation", "fit_condition_number", "fit_residual_rms"):
        np.testing.assert_allclose(qr[name].values, normal[name].values, rtol=1e-9, err_msg=name)


def test_residual_holds_only_what_the_lines_do_not_explain_and_its_weighted_rms_is_reported():
    fs, n = 1000.0, 3000
    tones = [(1.0, 40.3, 0.5), (0.2, 41.1, 1.5), (0.6, 97.7, -1.0)]
    channels = [record(tones, n, fs, t0=1.0, noise=1e-3, offset=o) for o in (2.0, -3.0)]
    sig = xr.concat(channels, dim=xr.DataArray(["Fx", "Fy"], dims="channel", name="channel"))
    sig.attrs["units"] = "N"
    fit = fit_lines(sig, lines({"a": 40.3, "b": 41.1, "c": 97.7}), return_residual=True)
    assert fit["residual"].dims == sig.dims and "config" not in fit["residual"].dims
    assert fit["line_amplitude"].dims == ("config", "peak", "channel") and fit.sizes["config"] == 1
    assert fit["line_amplitude"].attrs["units"] == "N" and fit["line_phase"].attrs["units"] == "rad"
    assert list(fit["channel"].values) == ["Fx", "Fy"]
    t = sig["time"]
    model = sum(
        fit["line_amplitude"].isel(config=0, peak=p)
        * np.cos(
            2 * np.pi * fit["line_frequency"].isel(config=0, peak=p) * t + fit["line_phase"].isel(config=0, peak=p)
        )
        for p in range(3)
    )
    constant = sig - fit["residual"] - model  # the fitted offset: constant in time, per channel
    np.testing.assert_allclose(constant.std("time").values, 0.0, atol=1e-9)
    np.testing.assert_allclose(constant.mean("time").values, [2.0, -3.0], atol=1e-4)
    w = get_window("hann", n, fftbins=False)
    rms = np.sqrt((fit["residual"] ** 2 * xr.DataArray(w, dims="time")).sum("time") / w.sum())
    np.testing.assert_allclose(fit["fit_residual_rms"].isel(config=0).values, rms.values, rtol=1e-12)
    np.testing.assert_allclose(rms.values, 1e-3, rtol=0.1)  # the white noise, nothing else
    # no line left for the floor estimate: the residual spectrum's largest bin is a noise maximum (~3.5
    # times the median for 1500 Rayleigh bins), where the lines stood at 0.2 N and more
    floor = amplitude_spectrum(fit["residual"])
    assert (floor.max("frequency") < 5 * floor.median("frequency")).all()


def test_absent_lines_nonfinite_configs_batch_independence_and_bad_input():
    fs, n = 1000.0, 2000
    tones = [(1.0, 50.37, 0.7), (0.3, 51.12, -2.1)]
    sig = xr.concat([record(tones, n, fs, noise=1e-3) for _ in range(3)], dim="config")
    sig = sig.expand_dims(channel=["Fx"], axis=-1).assign_coords(config=[10, 20, 30])
    hz = np.array([[50.37, 51.12, np.nan, 0.0, 500.0, 700.0]] * 3)
    hz[2, 1] = -1.0
    lf = xr.DataArray(
        hz,
        dims=("config", "peak"),
        coords={
            "config": [10, 20, 30],
            "speed_rpm": ("config", [1.0, 2.0, 3.0]),
            "peak": ["A", "B", "nan", "zero", "nyquist", "above"],
            "peak_kind": ("peak", ["extra"] * 6),
        },
    )
    sig[1, 7, 0] = np.nan
    fit = fit_lines(sig, lf, return_residual=True)
    assert list(fit["line_fitted"].sel(config=10).values) == [True, True, False, False, False, False]
    assert list(fit["line_fitted"].sel(config=30).values) == [True, False, False, False, False, False]
    assert np.isnan(fit["line_amplitude"].sel(config=10).values[2:]).all()
    assert np.isnan(fit["line_frequency"].sel(config=10).values[2:]).all()
    assert not fit["line_fitted"].sel(config=20).any() and not fit["line_separable"].sel(config=20).any()
    for name in (
        "line_amplitude",
        "line_phase",
        "line_window_needed",
        "line_variance_inflation",
        "fit_condition_number",
        "fit_residual_rms",
        "residual",
    ):
        assert np.isnan(fit[name].sel(config=20).values).all(), name
    assert np.isfinite(fit["residual"].sel(config=[10, 30]).values).all()
    assert float(fit["speed_rpm"].sel(config=30)) == 3.0 and (fit["peak_kind"] == "extra").all()
    assert fit["line_window_needed"].sel(config=30, peak="A").isnull()  # the only line: nothing to separate
    for c in (0, 1, 2):
        alone = fit_lines(sig.isel(config=[c]), lf.isel(config=[c]), return_residual=True)
        xr.testing.assert_identical(alone, fit.isel(config=[c]))  # bitwise: exact equality, NaN == NaN

    bad = [
        (dict(signal=sig.values), "signal"),
        (dict(dim="sample"), "dim"),
        (dict(signal=sig.rename(channel="peak")), "peak"),
        (dict(signal=sig.isel(time=slice(0, 15))), "15 samples"),
        (dict(signal=sig.assign_coords(time=sig["time"].values ** 1.1)), "uniformly"),
        (dict(signal=sig.astype(complex)), "dtype"),
        (dict(window="flattop"), "window"),
        (dict(separation=0.0), "separation"),
        (dict(separation=float("nan")), "separation"),
        (dict(separation=True), "separation"),
        (dict(return_residual="yes"), "return_residual"),
        (dict(line_frequency=hz), "line_frequency"),
        (dict(line_frequency=lf.expand_dims(channel=1)), "line_frequency dims"),
        (dict(line_frequency=lf.isel(config=[0, 1])), "line_frequency config"),
        (dict(line_frequency=lf.assign_coords(config=[1, 2, 3])), "'config' coordinate"),
        (dict(signal=sig.isel(config=0), line_frequency=lf), "line_frequency config"),
    ]
    for change, text in bad:
        args = {"signal": sig, "line_frequency": lf, **change}
        with pytest.raises(ValueError, match=text):
            fit_lines(args.pop("signal"), args.pop("line_frequency"), **args)


def test_separating_window_is_separation_over_the_smallest_distinct_spacing_and_separates_the_fit():
    hz = np.array(
        [[10.0, 12.0, 12.5, 20.0, 20.0 * (1 + 1e-12), np.nan, 0.0], [10.0, np.nan, np.nan, np.nan, np.nan, np.nan, 0.0]]
    )
    lf = xr.DataArray(hz, dims=("config", "peak"), coords={"config": [1, 2], "peak": list("abcdefg")})
    window = separating_window(lf)
    assert window.attrs["units"] == "s" and list(window["config"].values) == [1, 2]
    np.testing.assert_allclose(window.values, [1.0 / 0.5, np.nan])
    np.testing.assert_allclose(separating_window(lf, separation=3.0).values, [3.0 / 0.5, np.nan])
    np.testing.assert_allclose(separating_window(lf, min_hz=0.6).values, [1.0 / 2.0, np.nan])
    # a record just longer than the separating window fits every line on its own
    fs = 200.0
    n = int(np.ceil(1.01 * float(window[0]) * fs))
    fit = fit_lines(record([(1.0, 10.0, 0.0), (0.5, 12.5, 1.0)], n, fs), lf.isel(config=[0]))
    assert fit["line_separable"].sum() == 5 and one(fit, "line_coincident_with", "d") == "e"
    for change in (dict(separation=-1.0), dict(min_hz=-0.1), dict(min_hz=np.inf)):
        with pytest.raises(ValueError, match=next(iter(change))):
            separating_window(lf, **change)
    with pytest.raises(ValueError, match="line_frequency"):
        separating_window(hz)

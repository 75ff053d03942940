"""Amplitude spectra, the line catalogue and peak identification (mwa_kernels.spectra; docs/model.md
sections 1 and 8). Synthetic signals only: nothing here runs the model or Taichi."""

import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from scipy.signal import windows

import mwa_kernels as mk
from mwa_kernels.bearing import ball_kinematics
from mwa_kernels.spectra import (
    PAPER_LINES,
    WINDOWS,
    amplitude_spectrum,
    identify_peaks,
    line_catalogue,
    paper_lines,
    waterfall,
)

RNG = np.random.default_rng(20170406)


def record(tones, n, fs, lead=None):
    """Sum of cosines (amplitude, frequency [Hz], phase at the record centre [rad]) over time [s]; with
    lead = (dim, size) the tone parameters may vary along a leading dim."""
    t = np.arange(n) / fs
    x = np.zeros((() if lead is None else (lead[1],)) + (n,))
    for a, f, ph in tones:
        a, f, ph = (np.asarray(v, dtype=float)[..., None] for v in (a, f, ph))
        x = x + a * np.cos(2 * np.pi * f * (t - n / (2 * fs)) + ph)
    dims = ("time",) if lead is None else (lead[0], "time")
    return xr.DataArray(x, dims=dims, coords={"time": t}, attrs={"units": "N"})


def maxima(values, depth=0.01):
    """Number of separate maxima (>= half the largest, split by a dip of >= depth) in a 1-D spectrum:
    the same criterion the resolution constants were measured with."""
    big = [
        i
        for i in range(1, len(values) - 1)
        if values[i] > values[i - 1] and values[i] >= values[i + 1] and values[i] >= 0.5 * values.max()
    ]
    count = 1 if big else 0
    for i, j in zip(big[:-1], big[1:]):
        if values[i : j + 1].min() < (1 - depth) * min(values[i], values[j]):
            count += 1
    return count


def kinematics_hz(speed_rpm):
    p = mk.Parameters.paper()
    k = [ball_kinematics(p.bearing, p.material, s) for s in np.atleast_1d(speed_rpm)]
    return tuple(
        np.array([getattr(q, a) / (2 * math.pi) for q in k])
        for a in ("speed_rad_s", "cage_speed_rad_s", "spin_speed_rad_s")
    )


@pytest.mark.parametrize("n, fs", [(1000, 1000.0), (4096, 512.0), (6001, 2000.0)])
def test_flattop_reads_a_tone_anywhere_between_bins_within_one_percent_and_hann_does_not(n, fs):
    offsets = np.linspace(0.0, 1.0, 50)
    freq = (n // 8 + offsets) * fs / n
    amplitude = 2.5
    sig = record([(amplitude, freq, RNG.uniform(0, 2 * np.pi, 50))], n, fs, lead=("tone", 50))
    flat = amplitude_spectrum(sig).max("frequency") / amplitude
    hann = amplitude_spectrum(sig, window="hann").max("frequency") / amplitude
    assert np.abs(flat - 1).max() < 0.01
    assert np.abs(flat - 1).max() <= WINDOWS["flattop"].scalloping + 1e-4
    # hann is exact on a bin and loses up to ~15 % half-way between bins: why flattop is the default
    assert abs(float(hann[0]) - 1) < 1e-6
    assert 0.12 < 1 - float(hann.min()) <= WINDOWS["hann"].scalloping + 1e-3


def test_two_tones_mean_removed_units_dims_and_coords_of_a_config_time_channel_signal():
    n, fs = 4000, 1000.0  # T = 4 s, bin 0.25 Hz
    amps = np.array([[3.0, 0.02], [1.5, 0.04]])  # (config, channel): N and N m
    t = np.arange(n) / fs
    x = (
        7.0
        + amps[:, None, :] * np.cos(2 * np.pi * 40.1 * t)[None, :, None]
        + 0.1 * amps[:, None, :] * np.sin(2 * np.pi * 123.37 * t)[None, :, None]
    )
    sig = xr.DataArray(
        x,
        dims=("config", "time", "channel"),
        coords={
            "time": t,
            "speed_rpm": ("config", [3000.0, 5000.0]),
            "channel": ["Fy", "Mx"],
            "channel_unit": ("channel", ["N", "N m"]),
        },
        attrs={"units": "N or N m", "long_name": "bearing-pair load"},
    )
    spec = amplitude_spectrum(sig)
    assert spec.dims == ("config", "frequency", "channel")
    assert spec.sizes["frequency"] == n // 2 + 1
    np.testing.assert_array_equal(spec.speed_rpm, [3000.0, 5000.0])
    assert list(spec.channel_unit.values) == ["N", "N m"] and spec.channel_unit.dims == ("channel",)
    assert "time" not in spec.coords
    assert spec.frequency.attrs["units"] == "Hz" and spec.frequency.attrs["long_name"]
    assert float(spec.frequency[-1]) == pytest.approx(fs / 2)
    assert spec.attrs["units"] == "N or N m" and spec.attrs["window"] == "flattop"
    assert spec.attrs["long_name"] == "single-sided amplitude spectrum of bearing-pair load"
    assert spec.attrs["bin_hz"] == pytest.approx(0.25) and spec.attrs["duration_s"] == pytest.approx(4.0)
    assert spec.attrs["resolution_hz"] == pytest.approx(WINDOWS["flattop"].resolution_bins * 0.25)
    # the 7.0 offset is gone: the DC bin and the bins of the window's main lobe around it hold ~0
    assert float(spec.isel(frequency=slice(0, 6)).max()) < 1e-4
    low = spec.sel(frequency=slice(35, 45)).max("frequency")
    high = spec.sel(frequency=slice(118, 128)).max("frequency")
    np.testing.assert_allclose(low, amps, rtol=0.01)
    np.testing.assert_allclose(high, 0.1 * amps, rtol=0.01)


@pytest.mark.parametrize("window", ["flattop", "hann"])
def test_two_equal_tones_are_two_peaks_just_beyond_the_resolution_and_one_clearly_inside(window):
    n, fs = 2048, 2048.0  # bin 1 Hz
    res = amplitude_spectrum(record([(1.0, 300.0, 0.0)], n, fs), window=window).attrs["resolution_hz"]
    assert res == pytest.approx(WINDOWS[window].resolution_bins)
    for f1 in 300.0 + np.linspace(0, 1, 7)[:-1]:
        for phase in np.linspace(0, 2 * np.pi, 9)[:-1]:
            sig = record([(1.0, f1, 0.0), (1.0, f1 + 1.03 * res, phase)], n, fs)
            spec = amplitude_spectrum(sig, window=window).sel(frequency=slice(285, 320)).values
            assert maxima(spec) == 2, (f1, phase)
        # in phase at the window centre is the hardest case: there two close tones merge into one peak
        sig = record([(1.0, f1, 0.0), (1.0, f1 + 0.7 * res, 0.0)], n, fs)
        assert maxima(amplitude_spectrum(sig, window=window).sel(frequency=slice(285, 320)).values) == 1


def test_catalogue_at_5000_rpm_matches_model_md_and_combinations_hold_by_construction():
    f, fc, fs = kinematics_hz(5000.0)
    gamma = 6e-3 * math.cos(math.radians(15)) / 31e-3  # docs/model.md section 1
    omega_hz = 5000 / 60
    np.testing.assert_allclose(fc, (1 + gamma) / 2 * omega_hz, rtol=1e-12)
    np.testing.assert_allclose(fs, 31 / 12 * (1 - gamma**2) * omega_hz, rtol=1e-12)
    cat = line_catalogue(f, fc, fs)
    hz = cat.line_frequency.isel(config=0).to_series()
    assert hz["Omega"] == pytest.approx(83.33, abs=0.01)
    assert hz["IF_1"] == pytest.approx(49.46, abs=0.01)
    assert hz["OF_1"] == pytest.approx(33.88, abs=0.01)
    assert hz["BS_1"] == pytest.approx(207.8, abs=0.05)  # docs/model.md quotes it to 0.1 Hz: 207.75
    assert hz["2Omega"] == pytest.approx(2 * hz["Omega"])
    for n in range(1, 13):
        assert hz[f"IF_{n}"] == pytest.approx(n * hz["IF_1"])
        assert hz[f"OF_{n}"] == pytest.approx(n * hz["OF_1"])
        assert hz[f"Omega+IF_{n}"] == pytest.approx(hz["Omega"] + hz[f"IF_{n}"])
        assert hz[f"Omega-IF_{n}"] == pytest.approx(abs(hz["Omega"] - hz[f"IF_{n}"]))
        assert hz[f"Omega+OF_{n}"] == pytest.approx(hz["Omega"] + hz[f"OF_{n}"])
        assert hz[f"Omega-OF_{n}"] == pytest.approx(abs(hz["Omega"] - hz[f"OF_{n}"]))
    assert hz["BS_2"] == pytest.approx(2 * hz["BS_1"])
    assert hz["Omega-IF_1"] == pytest.approx(hz["OF_1"])  # Omega - omega_c: the two coincide exactly
    kinds = cat.peak_kind.to_series()
    assert kinds["Omega"] == "rotation" and kinds["IF_3"] == "inner" and kinds["OF_8"] == "outer"
    assert kinds["BS_2"] == "spin" and kinds["Omega-OF_3"] == "combination"
    assert int(cat.peak_order.sel(peak="Omega+IF_7")) == 7 and int(cat.peak_order.sel(peak="2Omega")) == 2
    assert cat.sizes["peak"] == 2 + 12 + 12 + 2 + 4 * 12 and cat.line_frequency.attrs["units"] == "Hz"
    assert set(PAPER_LINES) <= set(cat.peak.values)
    assert list(paper_lines(cat).peak.values) == list(PAPER_LINES) == paper_lines()


def test_catalogue_over_configs_with_modes_extra_lines_and_zero_speed():
    speeds = np.array([0.0, 2500.0, 5000.0])
    f, fc, fs = kinematics_hz(speeds)
    natural = np.array([[100.0, 250.0], [80.0, np.nan], [50.0, 200.0]])
    cat = line_catalogue(
        f,
        fc,
        fs,
        inner_orders=2,
        outer_orders=3,
        spin_orders=1,
        combinations=False,
        natural_hz=natural,
        extra={"OF_3-IF_1": 3 * (f - fc) - fc, "fixed": 60.0},
    )
    assert list(cat.peak.values) == [
        "Omega",
        "2Omega",
        "IF_1",
        "IF_2",
        "OF_1",
        "OF_2",
        "OF_3",
        "BS_1",
        "mode_1",
        "mode_2",
        "OF_3-IF_1",
        "fixed",
    ]
    assert cat.line_frequency.dims == ("config", "peak")
    np.testing.assert_array_equal(cat.line_frequency.isel(config=0).values[:8], 0.0)
    np.testing.assert_array_equal(cat.line_frequency.sel(peak="mode_2"), [250.0, np.nan, 200.0])
    np.testing.assert_allclose(cat.line_frequency.sel(peak="fixed"), 60.0)
    assert list(cat.peak_kind.values[-4:]) == ["natural", "natural", "extra", "extra"]
    assert list(cat.peak_order.values[-4:]) == [1, 2, 0, 0]
    with pytest.raises(ValueError, match="paper lines"):
        paper_lines(cat)
    da = xr.DataArray(f, dims="config", coords={"speed_rpm": ("config", speeds)})
    assert "speed_rpm" in line_catalogue(da, fc, fs).coords


def test_catalogue_rejects_bad_input():
    with pytest.raises(ValueError, match="speed_hz = -1.0 Hz is out of range"):
        line_catalogue(-1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="inner_orders = -2"):
        line_catalogue(10.0, 5.0, 20.0, inner_orders=-2)
    with pytest.raises(ValueError, match="extra line name = 'IF_1'"):
        line_catalogue(10.0, 5.0, 20.0, extra={"IF_1": 3.0})
    with pytest.raises(ValueError, match="natural_hz shape"):
        line_catalogue([10.0, 20.0], [5.0, 10.0], [20.0, 40.0], natural_hz=np.ones((3, 2)))
    with pytest.raises(ValueError, match="do not broadcast"):
        line_catalogue([10.0, 20.0], [5.0, 10.0, 2.0], 1.0)


def synthetic_case():
    """Three configs (0, 4000, 5000 rpm) x three channels with known lines at catalogue frequencies."""
    speeds = np.array([0.0, 4000.0, 5000.0])
    n, fs = 8192, 2048.0  # T = 4 s, bin 0.25 Hz, Nyquist 1024 Hz
    f, fc, fspin = kinematics_hz(speeds)
    res = WINDOWS["flattop"].resolution_bins * fs / n
    cat = line_catalogue(
        f,
        fc,
        fspin,
        inner_orders=3,
        outer_orders=3,
        spin_orders=1,
        combinations=False,
        extra={"near_IF_1": fc + 0.5 * res, "beyond_nyquist": 2000.0},
    )
    present = ["Omega", "2Omega", "IF_1", "IF_2", "OF_3", "BS_1"]
    scale = np.array([1.0, 1.0, 0.05])  # Fx, Fy [N], Mx [N m]
    amps = RNG.uniform(0.5, 2.0, (len(present), 3, 3)) * scale  # (line, config, channel)
    sigma = 0.01 * scale
    t = np.arange(n) / fs
    x = RNG.normal(size=(3, n, 3)) * sigma
    for i, name in enumerate(present):
        hz = cat.line_frequency.sel(peak=name).values
        x += amps[i][:, None, :] * np.cos(2 * np.pi * hz[:, None, None] * t[None, :, None] + RNG.uniform(0, 6.3))
    sig = xr.DataArray(
        x,
        dims=("config", "time", "channel"),
        coords={
            "time": t,
            "speed_rpm": ("config", speeds),
            "channel": ["Fx", "Fy", "Mx"],
            "channel_unit": ("channel", ["N", "N", "N m"]),
        },
        attrs={"units": "N or N m"},
    )
    w = windows.flattop(n, sym=False)
    noise_median = math.sqrt(math.log(2)) * 2 * sigma * math.sqrt((w**2).sum()) / w.sum()  # Rayleigh median
    return amplitude_spectrum(sig), cat, present, amps, noise_median


def test_identify_peaks_recovers_known_lines_floors_and_flags():
    spec, cat, present, amps, noise_median = synthetic_case()
    peaks = identify_peaks(spec, cat)
    assert peaks.peak_amplitude.dims == ("config", "peak", "channel")
    assert peaks.attrs["window"] == "flattop" and peaks.attrs["resolution_hz"] == spec.attrs["resolution_hz"]
    assert peaks.attrs["search_bins"] == pytest.approx(2.3)
    assert peaks.peak_amplitude.attrs["units"] == "N or N m" and peaks.peak_frequency.attrs["units"] == "Hz"
    assert all("long_name" in v.attrs for v in peaks.data_vars.values())
    assert list(peaks.channel_unit.values) == ["N", "N", "N m"] and "speed_rpm" in peaks.coords
    assert list(peaks.peak_kind.values) == list(cat.peak_kind.values)
    running = peaks.isel(config=[1, 2])
    for i, name in enumerate(present):
        line = running.sel(peak=name)
        np.testing.assert_allclose(line.peak_amplitude, amps[i][1:], rtol=0.01)
        err_bins = (line.peak_frequency - line.line_frequency) / spec.attrs["bin_hz"]
        assert float(np.abs(err_bins).max()) < 0.05, name
        assert float(line.peak_above_floor.min()) > 100
        ratio = line.peak_floor / noise_median
        assert 0.5 < float(ratio.min()) and float(ratio.max()) < 2.0, name
    for name in ["OF_1", "OF_2", "IF_3"]:  # in the catalogue, absent from the signal
        line = running.sel(peak=name)
        assert float(line.peak_above_floor.max()) < 4.0, name
        assert 0.5 < float((line.peak_floor / noise_median).min()) and float((line.peak_floor / noise_median).max()) < 2
    unresolved = running.peak_unresolved_with.to_pandas()
    assert (unresolved["IF_1"] == "near_IF_1").all() and (unresolved["near_IF_1"] == "IF_1").all()
    assert not running.peak_resolved.sel(peak=["IF_1", "near_IF_1"]).any()
    others = running.drop_sel(peak=["IF_1", "near_IF_1"])
    assert others.peak_resolved.sel(peak=others.peak_found.any("config")).all()
    # the shared peak is still reported for both names (off-centre in near_IF_1's band, so a few % low)
    np.testing.assert_allclose(running.peak_amplitude.sel(peak="near_IF_1"), amps[2][1:], rtol=0.05)
    # 0 rpm puts every kinematic line at 0 Hz; 2000 Hz is above the 1024 Hz Nyquist frequency
    not_found = peaks.peak_found.to_pandas()
    assert not not_found.iloc[0, :8].any() and not not_found["beyond_nyquist"].any()
    assert not_found.iloc[1:, :-1].all().all()
    assert peaks.peak_amplitude.sel(peak="beyond_nyquist").isnull().all()
    assert peaks.peak_frequency.isel(config=0, peak=slice(0, 8)).isnull().all()
    assert peaks.peak_resolved.isel(config=0).all()


@pytest.mark.parametrize("window", ["flattop", "hann"])
def test_interpolated_frequency_is_unbiased_across_a_bin(window):
    n, fs = 2048, 1024.0
    freq = (200 + np.linspace(0, 1, 41)) * fs / n
    sig = record([(1.0, freq, RNG.uniform(0, 6.3, 41))], n, fs, lead=("config", 41))
    spec = amplitude_spectrum(sig, window=window)
    peaks = identify_peaks(
        spec, line_catalogue(freq, 0.0, 0.0, inner_orders=0, outer_orders=0, spin_orders=0, combinations=False)
    )
    err = (peaks.peak_frequency.sel(peak="Omega") - freq) / spec.attrs["bin_hz"]
    assert float(np.abs(err).max()) < 0.01
    assert peaks.attrs["search_bins"] == pytest.approx(max(1.5, WINDOWS[window].resolution_bins / 2))


def test_waterfall_orders_configs_by_speed():
    sig = record([(1.0, 50.0, 0.0)], 256, 512.0, lead=("config", 3))
    sig = sig.assign_coords(speed_rpm=("config", [5000.0, 0.0, 3000.0]))
    wf = waterfall(amplitude_spectrum(sig))
    assert wf.dims == ("speed_rpm", "frequency")
    np.testing.assert_array_equal(wf.speed_rpm, [0.0, 3000.0, 5000.0])
    with pytest.raises(ValueError, match="by = 'rpm' is not a coordinate"):
        waterfall(amplitude_spectrum(sig), by="rpm")
    with pytest.raises(ValueError, match="must be a 1-D coordinate along"):
        waterfall(amplitude_spectrum(sig), by="frequency")


def test_bad_input_raises_value_errors_naming_the_parameter():
    t = np.arange(64) / 100.0
    good = xr.DataArray(np.cos(2 * np.pi * 10 * t), dims="time", coords={"time": t})
    jittered = good.assign_coords(time=t + np.r_[0.0, 0.003, np.zeros(62)])
    with pytest.raises(ValueError, match="not uniformly sampled"):
        amplitude_spectrum(jittered)
    with pytest.raises(ValueError, match="15 samples is too short: must be >= 16"):
        amplitude_spectrum(good.isel(time=slice(0, 15)))
    with pytest.raises(ValueError, match="window = 'blackman' is not supported"):
        amplitude_spectrum(good, window="blackman")
    with pytest.raises(ValueError, match="dim = 'sample' is not a dimension"):
        amplitude_spectrum(good, dim="sample")
    with pytest.raises(ValueError, match="has no coordinate"):
        amplitude_spectrum(good.drop_vars("time"))
    spec = amplitude_spectrum(good.expand_dims(config=2))
    with pytest.raises(ValueError, match="does not match lines config = 3"):
        identify_peaks(spec, line_catalogue([10.0, 10.0, 10.0], 5.0, 20.0))
    lines = line_catalogue(xr.DataArray([10.0, 10.0], dims="config", coords={"config": [7, 8]}), 5.0, 20.0)
    with pytest.raises(ValueError, match="different 'config' coordinate values"):
        identify_peaks(spec.assign_coords(config=[1, 2]), lines)
    with pytest.raises(ValueError, match="search_bins = 0.1 is out of range"):
        identify_peaks(spec, line_catalogue([10.0, 10.0], 5.0, 20.0), search_bins=0.1)


def test_importing_spectra_does_not_import_taichi():
    code = "import sys, mwa_kernels.spectra; assert 'taichi' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)

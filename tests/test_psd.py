"""Power spectral densities by Welch's method and the cumulative RMS (mwa_kernels.spectra._psd).
Synthetic records only: nothing here runs the model or Taichi."""

import numpy as np
import pytest
import xarray as xr
from scipy.signal import lfilter, welch

from mwa_kernels.spectra import PSD_DIM, amplitude_spectrum, cumulative_rms, power_spectral_density

FS = 2000.0  # Hz


def signal(x, units="N", lead=None):
    """A record (or records along a leading dim) sampled at FS."""
    x = np.asarray(x, float)
    t = np.arange(x.shape[-1]) / FS
    dims = ("time",) if x.ndim == 1 else (lead or "config", "time")
    return xr.DataArray(x, dims=dims, coords={"time": t}, attrs={"units": units})


def rng(seed=2002):
    return np.random.default_rng(seed)


def tones(n, parts, noise=0.0, offset=0.0, seed=2002):
    """Sum of cosines (amplitude, frequency [Hz], phase [rad]) + white noise of std ``noise`` + offset."""
    t = np.arange(n) / FS
    x = offset + noise * rng(seed).standard_normal(n)
    for a, f, ph in parts:
        x = x + a * np.cos(2 * np.pi * f * t + ph)
    return x


def wheel_record(n, speed_rpm=3000.0, seed=2002):
    """A realistic interface force at one wheel speed: the rotation line and its harmonic, inner and
    outer race lines and a combination (amplitudes over three decades), a lightly damped structural
    resonance driven by broadband noise, a static preload offset and a measurement floor."""
    f = speed_rpm / 60.0
    fc = 0.6 * f  # cage rate (1 + gamma) f / 2
    parts = [(0.5, f, 0.3), (0.05, 2 * f, 1.1), (0.004, 8 * (f - fc), -0.4), (0.002, 3 * (f - fc), 2.0)]
    parts += [(0.02 / k, k * fc, 0.7 * k) for k in range(1, 8)]
    parts += [(0.006, f + 2 * fc, -1.3)]
    x = tones(n, parts, noise=1e-3, offset=20.0, seed=seed)
    # a 195 Hz mode (between IF_6 and IF_7 at 3000 rpm), damping ratio 2 %, driven by white noise
    # through a two-pole digital resonator
    w0, zeta, dt = 2 * np.pi * 195.0, 0.02, 1 / FS
    r = np.exp(-zeta * w0 * dt)
    b, a = [1 - r], [1, -2 * r * np.cos(w0 * dt * np.sqrt(1 - zeta**2)), r * r]
    x += 0.05 * lfilter(b, a, rng(seed + 1).standard_normal(n))
    return x


def psd_integral(psd):
    return cumulative_rms(psd).isel({PSD_DIM: -1}) ** 2


# A tapered window weights the record unevenly (the ends of the record and the segments' edges count
# less), so the estimate scatters around the variance: measured over 60 seeds at this length, the
# standard deviation is 0.06-0.2 % for these settings (flattop needs >= 75 % overlap to get there; at
# 50 % it is 0.7 %).
@pytest.mark.parametrize(
    "window, segment_s, overlap",
    [
        ("hann", None, 0.5),
        ("hann", 2.0, 0.5),
        ("hann", 4.096, 0.75),
        ("flattop", 2.0, 0.8),
        ("blackman", 1.0, 0.67),
        ("boxcar", None, 0.0),
        ("hamming", 8.0, 0.5),
    ],
)
def test_parseval_white_noise(window, segment_s, overlap):
    x = signal(0.7 * rng().standard_normal(2**17) + 3.0)
    psd = power_spectral_density(x, window=window, segment_s=segment_s, overlap=overlap)
    assert float(psd_integral(psd)) == pytest.approx(float(np.var(x.values)), rel=0.01)
    # the integral is the rectangle rule on Welch's own bins: sum(psd) * bin_hz
    assert float(psd.sum() * psd.attrs["bin_hz"]) == pytest.approx(float(psd_integral(psd)), rel=1e-12)


@pytest.mark.parametrize("window", ["hann", "flattop", "blackmanharris"])
def test_parseval_tones_plus_noise(window):
    x = signal(tones(40_000, [(1.0, 37.3, 0.2), (0.3, 211.77, 1.0), (0.05, 640.1, -2.0)], noise=0.1, offset=-5.0))
    psd = power_spectral_density(x, window=window)
    assert float(psd_integral(psd)) == pytest.approx(float(np.var(x.values)), rel=0.01)


def test_parseval_realistic_multi_line_record_in_mixed_units():
    n = 60_000
    records = np.stack(
        [wheel_record(n, 3000.0, seed=1), 0.1 * wheel_record(n, 3000.0, seed=3), wheel_record(n, 4500.0, seed=5)]
    )
    x = signal(records, lead="channel")
    x.attrs = {"units_by_channel": "channel_unit"}  # N or N m by channel (io/_cf.py)
    x = x.assign_coords(
        channel=["interface_Fx", "interface_Mx", "interface_Fy"], channel_unit=("channel", ["N", "N m", "N"])
    )
    psd = power_spectral_density(x, segment_s=2.0)
    np.testing.assert_allclose(psd_integral(psd).values, np.var(records, axis=1), rtol=0.01)
    assert list(psd.psd_unit.values) == ["N2 Hz-1", "N2 m2 Hz-1", "N2 Hz-1"]
    assert psd.attrs["units_by_channel"] == "psd_unit" and "channel_unit squared per Hz" in psd.attrs["long_name"]
    assert "units" not in psd.attrs  # no one valid unit for all channels
    assert list(psd.channel_unit.values) == ["N", "N m", "N"]
    rms = cumulative_rms(psd)
    assert rms.attrs["units_by_channel"] == "channel_unit" and "psd_unit" not in rms.coords
    assert "units" not in rms.attrs
    # the 195 Hz mode is the density maximum between the lines around it
    band = psd.isel(channel=0).sel({PSD_DIM: slice(185.0, 205.0)})
    assert 192.0 < float(band[PSD_DIM][int(np.argmax(band.values))]) < 198.0


@pytest.mark.parametrize("window", ["hann", "flattop", "blackman"])
@pytest.mark.parametrize("amplitude, f0", [(2.0, 123.4), (0.01, 517.77)])
def test_a_tone_steps_the_cumulative_rms_by_a_over_sqrt_2(window, amplitude, f0):
    x = signal(tones(50_000, [(amplitude, f0, 0.4)], noise=1e-6 * amplitude))
    rms = cumulative_rms(power_spectral_density(x, window=window))
    bin_hz = rms.attrs["bin_hz"]
    below = float(rms.sel({PSD_DIM: f0 - 12 * bin_hz}, method="nearest"))
    above = float(rms.sel({PSD_DIM: f0 + 12 * bin_hz}, method="nearest"))
    assert below < 1e-3 * amplitude
    assert above - below == pytest.approx(amplitude / np.sqrt(2), rel=0.01)
    assert rms.attrs["units"] == "N"


def test_each_tone_of_a_sum_steps_the_mean_square_by_a_squared_over_2():
    parts = [(1.0, 37.3, 0.2), (0.3, 211.77, 1.0), (0.05, 640.1, -2.0)]
    noise = 0.002
    x = signal(tones(80_000, parts, noise=noise))
    rms = cumulative_rms(power_spectral_density(x))
    bin_hz = rms.attrs["bin_hz"]
    for a, f0, _ in parts:
        lo = float(rms.sel({PSD_DIM: f0 - 10 * bin_hz}, method="nearest")) ** 2
        hi = float(rms.sel({PSD_DIM: f0 + 10 * bin_hz}, method="nearest")) ** 2
        floor = noise**2 * 20 * bin_hz / (FS / 2)  # the white noise inside the +-10-bin band
        assert hi - lo - floor == pytest.approx(a * a / 2, rel=0.01)


def test_layout_units_and_welch_settings():
    n = 10_000
    x = signal(rng().standard_normal((3, n)), units="N m")
    x = x.assign_coords(config=[10, 11, 12], speed_rpm=("config", [1000.0, 2000.0, 3000.0], {"units": "rpm"}))
    x = x.transpose("time", "config")  # the time dim need not be last
    psd = power_spectral_density(x)
    assert psd.dims == (PSD_DIM, "config")
    assert psd.attrs["units"] == "N2 m2 Hz-1" and psd.attrs["signal_units"] == "N m"
    assert psd[PSD_DIM].attrs["units"] == "Hz"
    assert list(psd.speed_rpm.values) == [1000.0, 2000.0, 3000.0] and "time" not in psd.coords
    a = psd.attrs
    assert a["nperseg"] == 2048  # n / 4 = 2500 -> the nearest power of two
    assert a["noverlap"] == 1024 and a["n_segments"] == 1 + (n - 2048) // 1024
    assert a["method"] == "welch" and a["window"] == "hann" and a["detrend"] == "constant"
    assert a["scaling"] == "density" and a["overlap"] == 0.5
    assert a["segment_s"] == pytest.approx(2048 / FS) and a["bin_hz"] == pytest.approx(FS / 2048)
    assert a["enbw_hz"] == pytest.approx(1.5 * FS / 2048)  # Hann: 1.5 bins
    f, p = welch(x.values[:, 1], fs=FS, window="hann", nperseg=2048, noverlap=1024, detrend="constant")
    np.testing.assert_allclose(psd.isel(config=1).values, p, rtol=1e-12)
    np.testing.assert_allclose(psd[PSD_DIM].values, f, rtol=1e-9)
    # an amplitude spectrum and a density fit in one dataset: their frequency dims differ
    both = xr.Dataset({"spectrum": amplitude_spectrum(x), "psd": psd})
    assert both.sizes["frequency"] == n // 2 + 1 and both.sizes[PSD_DIM] == 1025
    seg = power_spectral_density(x, segment_s=0.5, overlap=0.25)
    assert seg.attrs["nperseg"] == 1000 and seg.attrs["noverlap"] == 250
    assert "units" not in power_spectral_density(x.drop_attrs()).attrs
    assert power_spectral_density(signal(rng().standard_normal(64), units="m/s^2")).attrs["units"] == "m2 s-4 Hz-1"


def test_a_failed_record_is_nan_and_leaves_the_others_alone():
    records = rng().standard_normal((4, 4096))
    records[1, 100] = np.nan
    records[3, :] = np.inf
    x = signal(records)
    psd = power_spectral_density(x)
    assert np.isnan(psd.isel(config=[1, 3])).all()
    alone = power_spectral_density(signal(records[[0, 2]]))
    np.testing.assert_array_equal(psd.isel(config=[0, 2]).values, alone.values)
    rms = cumulative_rms(psd)
    assert np.isnan(rms.isel(config=1)).all() and np.isfinite(rms.isel(config=[0, 2])).all()
    none = power_spectral_density(signal(np.full((2, 256), np.nan)))
    assert none.sizes[PSD_DIM] == 33 and np.isnan(none).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"window": "kaiser"}, "window = 'kaiser' is not supported"),
        ({"overlap": 1.0}, r"overlap = 1.0 is out of range: must be a fraction in \[0, 1\)"),
        ({"overlap": -0.1}, "overlap = -0.1 is out of range"),
        ({"overlap": 0.9, "segment_s": 0.002}, "noverlap = 4 of nperseg = 4"),
        ({"segment_s": 10.0}, r"segment_s = 10.0 s gives 20000 samples: must be in \[4, 4096\]"),
        ({"segment_s": 0.001}, "segment_s = 0.001 s gives 2 samples"),
        ({"segment_s": float("nan")}, "segment_s = nan is not a finite number"),
        ({"dim": "t"}, "dim = 't' is not a dimension"),
    ],
)
def test_bad_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        power_spectral_density(signal(rng().standard_normal(4096)), **kwargs)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="x is a ndarray"):
        power_spectral_density(np.zeros(64))
    with pytest.raises(ValueError, match="must be real"):
        power_spectral_density(signal(np.zeros(64)).astype(complex))
    uneven = signal(np.zeros(64)).assign_coords(time=np.r_[np.arange(63), 70.0])
    with pytest.raises(ValueError, match="not uniformly sampled"):
        power_spectral_density(uneven)
    with pytest.raises(ValueError, match="too short"):
        power_spectral_density(signal(np.zeros(8)))
    with pytest.raises(ValueError, match="lack 'psd_frequency'"):
        cumulative_rms(amplitude_spectrum(signal(np.zeros(64))))
    with pytest.raises(ValueError, match="psd is a Dataset"):
        cumulative_rms(xr.Dataset())

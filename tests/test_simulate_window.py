"""What ``mwa simulate`` says about its record (study/_window.py): a window that cannot separate the lines,
a start transient that has not decayed below their floor, the lines it flags, and the settled-window
analysis it shares with the study path."""

import json
import re

import numpy as np
import pytest
import xarray as xr

import mwa_kernels as mk
from mwa_kernels.study._window import SETTLED_SHARE, settling_time

GUIDE = ["simulate", "--speed", "3000,5000", "--t-end", "0.05", "--settle", "0.01"]  # docs/guide.md


def test_the_guides_short_window_warns_and_flags_the_omega_line(mwa):
    # the paper's case at 5000 rpm: every line within 25 Hz of another is fitted as one group, the Omega line
    # read as 12-14 N where the wheel's is 1.6 N; it must not be presented as a resolved line
    code, out, err = mwa(*GUIDE, "--paper", "--json")
    assert code == 0
    summary = json.loads(out)
    for config in summary["configs"]:
        omega = config["lines"]["Omega"]
        assert not omega["resolved"] and not omega["settled"] and omega["unresolved_with"]
        assert "Omega" not in config["channels"]["bearing_Fx"]["lines"]
        (warning,) = config["warnings"]
        assert "Omega among them" in warning and "cannot separate" in warning and "start transient" in warning
        assert f"warning: config {config['config']}, {warning}" in err
        # the window it names separates the kinematic lines: Omega and Omega-OF_5 are 2.72 Hz apart at 5000 rpm
        assert config["window_needed_s"] > 1 / 2.72 and config["window_s"] == pytest.approx(0.04, abs=1e-4)
        # the settings it advises give both: the settle the lines need and, after it, the window
        settle, t_end = _advice(warning)
        assert settle >= config["settle_needed_s"] > 0.01 and t_end >= settle + config["window_needed_s"]
    fast = summary["configs"][1]
    assert fast["channels"]["bearing_Fx"]["omega_amplitude"] > 5  # what the 0.04 s window reads, flagged
    assert sum(not line["resolved"] for line in fast["lines"].values()) > 50  # of its 60 lines
    # the text says the same: the warning on stderr, the Omega line marked
    code, out, err = mwa(*GUIDE, "--paper", "-q")
    assert code == 0 and err.count("warning: ") == 2 and "s of settling at least: --settle" in err
    assert "Omega line" in out and out.count("(not resolved, not settled)") == 20  # 10 channels, 2 speeds


def test_the_guides_example_on_the_default_wheel_flags_the_omega_line_next_to_the_first_mode(mwa):
    # the smooth default wheel at 3000 rpm: Omega (50 Hz) is 4.3 Hz from the first mode (54.3 Hz), which the
    # 0.04 s window cannot separate; at 5000 rpm Omega is 42 Hz from it and resolved
    code, out, err = mwa(*GUIDE, "--json")
    assert code == 0
    slow, fast = json.loads(out)["configs"]
    assert not slow["lines"]["Omega"]["resolved"] and slow["lines"]["Omega"]["unresolved_with"] == "mode_1"
    assert slow["warnings"] and "Omega among them" in slow["warnings"][0]
    assert 1 / 4.4 < slow["window_needed_s"] < 1 / 4.2
    assert fast["lines"]["Omega"]["resolved"] and fast["lines"]["Omega"]["settled"]
    assert "Omega" in fast["channels"]["bearing_Fx"]["lines"]


def test_a_long_enough_window_gives_the_linear_imbalance_line_and_no_warning(mwa):
    params = mk.Parameters().with_values("operation", speed_rpm=5000.0)
    linear = np.abs(mk.linear.imbalance_response(mk.linear.linearize(params, [5000.0]))["bearing_force"][0])
    code, out, err = mwa("simulate", "--speed", "5000", "--t-end", "1.5", "--settle", "1.0", "--json")
    assert code == 0 and "warning" not in err
    (config,) = json.loads(out)["configs"]
    assert config["warnings"] == [] and config["lines"]["Omega"]["resolved"] and config["lines"]["Omega"]["settled"]
    assert config["window_needed_s"] < config["window_s"] and config["settle_needed_s"] <= 1.0
    for k, name in enumerate(("bearing_Fx", "bearing_Fy")):
        channel = config["channels"][name]
        # measured: 1.6002 N against the linear model's 1.6055 N (the bearings' nonlinearity)
        assert channel["omega_amplitude"] == pytest.approx(linear[k], rel=0.01), name
        assert channel["lines"]["Omega"] == channel["omega_amplitude"]


def test_the_start_transient_flags_the_line_next_to_a_slow_mode(mwa):
    # the paper's case at 5000 rpm, 0.1 s of settling: IF_4 (197.8 Hz) is 1.3 Hz from the second mode
    # (196.5 Hz, decay time 0.17 s), whose ringing reads it 14 % high in bearing_Fx (measured: 5.40 N against
    # the harmonic balance's 4.74 N); the Omega line, far from every mode, is right and not flagged
    code, out, err = mwa("simulate", "--paper", "--speed", "5000", "--t-end", "0.6", "--settle", "0.1", "--json")
    assert code == 0
    (config,) = json.loads(out)["configs"]
    if4, omega = config["lines"]["IF_4"], config["lines"]["Omega"]
    assert not if4["settled"] and if4["settle_needed_s"] > 1.0
    assert omega["resolved"] and omega["settled"] and omega["settle_needed_s"] <= 0.1
    assert "IF_4" not in config["channels"]["bearing_Fx"]["lines"]
    assert config["channels"]["bearing_Fx"]["lines"]["Omega"] == pytest.approx(1.6002, rel=0.01)
    (warning,) = config["warnings"]
    assert "start transient" in warning and _advice(warning)[0] >= config["settle_needed_s"] > 0.5


def _advice(warning: str) -> tuple[float, float]:
    """(settle, t_end) [s] that a warning advises."""
    found = re.search(r"--settle ([0-9.e+-]+) --t-end ([0-9.e+-]+)$", warning)
    assert found, warning
    return float(found[1]), float(found[2])


_FS = 1000.0  # Hz
_T = np.arange(0, 4.0, 1 / _FS)
# two steady lines and a mode at 100 Hz ringing from 1 at t = 0, decaying at 5 /s
_STEADY = 0.01 * np.cos(2 * np.pi * 101.5 * _T) + np.cos(2 * np.pi * 130.0 * _T + 0.3)
_STEADY = _STEADY + 1e-4 * np.random.default_rng(1).standard_normal(_T.size)  # a floor
_RING = np.exp(-5.0 * _T) * np.cos(2 * np.pi * 100.0 * _T + 0.7)
_LINES = xr.Dataset(
    {"line_frequency": (("config", "peak"), [[101.5, 130.0, 100.0]])},
    coords={"peak": ["IF_1", "IF_2", "mode_1"], "peak_kind": ("peak", ["inner", "inner", "natural"])},
)


def _fit(x, settle, window=1.0):
    """spectra.analyse_lines of x over [settle, settle + window) and the record's times."""
    keep = (_T >= settle - 1e-12) & (_T < settle + window - 1e-9)
    signal = xr.DataArray(
        x[None, keep, None], dims=("config", "time", "channel"), coords={"time": _T[keep]}, attrs={"units": "N"}
    )
    return mk.spectra.analyse_lines(signal, _LINES), _T[keep]


def _bias_over_floor(settle, line):
    """What the ringing adds to ``line`` fitted over [settle, settle + 1 s), over its floor or SETTLED_SHARE
    of the line, the higher (the truth)."""
    ringing, steady = _fit(_STEADY + _RING, settle)[0], _fit(_STEADY, settle)[0]
    bias = abs(ringing.peak_amplitude.sel(peak=line) - steady.peak_amplitude.sel(peak=line))
    limit = np.fmax(ringing.peak_floor.sel(peak=line), SETTLED_SHARE * steady.peak_amplitude.sel(peak=line))
    return float((bias / limit).squeeze())


def test_settling_time_is_when_the_ringing_on_a_line_falls_below_its_floor():
    analysis, record = _fit(_STEADY + _RING, 1.0)
    needed = settling_time(analysis, np.array([[5.0]]), settle=1.0, time=record).sel(config=0)
    after = float(needed.sel(peak="IF_1"))
    # IF_1, 1.5 Hz from the mode: after 1 s the ringing still moves it above its floor; at the time the
    # ringing measured on mode_1 predicts (the worst phase) it is below
    assert _bias_over_floor(1.0, "IF_1") > 1 and after > 1.0
    assert _bias_over_floor(after, "IF_1") < 1
    assert float(needed.sel(peak="IF_2")) < 1.0  # 28.5 Hz away: fitted beside the natural-frequency line
    assert np.isnan(float(needed.sel(peak="mode_1")))  # not a kinematic line
    # the fit is linear: a ringing 10x smaller needs ln(10) / 5 s less
    quieter, _ = _fit(_STEADY + 0.1 * _RING, 1.0)
    less = float(settling_time(quieter, np.array([[5.0]]), settle=1.0, time=record).sel(config=0, peak="IF_1"))
    assert after - less == pytest.approx(np.log(10) / 5.0, abs=0.05)
    # a longer record to judge (the same start) reaches less far from the mode
    longer = settling_time(analysis, np.array([[5.0]]), settle=1.0, time=1.0 + np.arange(3000) / _FS)
    assert float(longer.sel(config=0, peak="IF_1")) < after
    # no mode given, or one that does not ring above its floor: nothing to wait for
    assert np.nanmax(settling_time(analysis, np.array([[np.nan]]), settle=1.0, time=record).values) == 0.0
    steady, _ = _fit(_STEADY, 1.0)
    assert np.nanmax(settling_time(steady, np.array([[5.0]]), settle=1.0, time=record).values) < 1.0
    with pytest.raises(ValueError, match="time has 3 samples"):
        settling_time(analysis, np.array([[5.0]]), settle=1.0, time=record[:3])

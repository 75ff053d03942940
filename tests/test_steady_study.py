"""analysis = "lines": a study whose lines come from the harmonic balance (or the first-order gains),
in the output layout of the response analysis."""

import numpy as np
import pytest

from mwa_kernels.study import parse_study, run_study

STUDY = """
[study]
name = "lines_small"
wheel = "paper"
analysis = "lines"
[simulation]
t_end = 1.5
settle = 0.5
[spectrum]
max_frequency = 1000.0
natural_frequencies = {natural}
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = [3000.0, 5000.0]
[harmonic_balance]
method = "{method}"
verify = {verify}
"""


@pytest.fixture(scope="module")
def lines_result():
    return run_study(parse_study(STUDY.format(method="harmonic_balance", verify=1, natural="true")))


@pytest.mark.slow
def test_lines_study_has_the_response_variables(lines_result):
    ds = lines_result
    assert ds.attrs["analysis"] == "lines"
    for name in (
        "peak_amplitude",
        "peak_phase",
        "peak_frequency",
        "peak_floor",
        "peak_above_floor",
        "line_frequency",
        "peak_found",
        "peak_separable",
        "peak_resolved",
        "status",
        "status_message",
        "rms",
        "spectrum",
        "line_possible",
        "ball_failures",
        "balls_lost_contact",
    ):
        assert name in ds.variables, name
    assert ds.peak_amplitude.dims == ("config", "peak", "channel")
    assert (ds.status.values == 0).all()
    assert ds.peak_found.sel(peak="IF_1").all() and ds.peak_separable.sel(peak="IF_1").all()
    assert not ds.peak_found.sel(peak="mode_1").any()  # no start transient in a steady state
    assert np.isfinite(ds.peak_amplitude.sel(peak="Omega")).all()
    assert list(ds.speed_rpm.values) == [3000.0, 5000.0]


@pytest.mark.slow
def test_lines_study_verify_compares_with_the_integrator(lines_result):
    ds = lines_result
    assert ds.sizes["verify"] == 1
    dev = ds.verify_deviation.values
    assert np.isfinite(dev).sum() > 50
    # a 1 s window of the default integrator (one-step inner solves, dt = 5e-5 s): the strong lines agree
    strong = np.abs(np.nanmedian(np.abs(dev)))
    assert strong < 5e-3
    assert np.isfinite(ds.attrs["verify_max_deviation"])


@pytest.mark.slow
def test_first_order_method_gives_the_same_layout_and_close_lines(lines_result):
    fo = run_study(parse_study(STUDY.format(method="first_order", verify=0, natural="true")))
    assert fo.attrs["analysis"] == "lines" and (fo.status.values == 0).all()
    assert set(lines_result.data_vars) - set(fo.data_vars) <= {
        "hb_iterations",
        "hb_change",
        "verify_config",
        "verify_deviation",
        "verify_max_deviation",
    }
    a = fo.peak_amplitude.sel(peak=["IF_1", "IF_2", "IF_5", "Omega", "OF_3"], channel="bearing_Fy").values
    b = lines_result.peak_amplitude.sel(peak=["IF_1", "IF_2", "IF_5", "Omega", "OF_3"], channel="bearing_Fy").values
    ok = b > 1e-3 * b.max()
    assert np.all(np.abs(a[ok] / b[ok] - 1) < 0.3)


def test_harmonic_balance_table_is_checked():
    with pytest.raises(ValueError, match="harmonic_balance.method"):
        parse_study(STUDY.format(method="nonsense", verify=0, natural="true"))
    with pytest.raises(ValueError, match="only a lines analysis"):
        parse_study(
            STUDY.format(method="harmonic_balance", verify=0, natural="true").replace(
                'analysis = "lines"', 'analysis = "response"'
            )
        )


def test_line_spectrum_keeps_the_largest_line_of_each_bin():
    """study/_lines.py's line spectrum against a plain loop over configurations and lines."""
    import xarray as xr

    from mwa_kernels.study._lines import _line_spectrum

    rng = np.random.default_rng(1)
    amp = rng.uniform(0, 1, (7, 40, 10))
    amp[rng.uniform(size=amp.shape) < 0.2] = np.nan
    hz = rng.uniform(0, 1200, (7, 40))
    hz[rng.uniform(size=hz.shape) < 0.3] = np.nan
    hz[:, :5] = hz[:, 5:10]  # lines that share a bin
    ds = xr.Dataset(
        {"peak_amplitude": (("config", "peak", "channel"), amp), "line_frequency": (("config", "peak"), hz)}
    )
    got = _line_spectrum(ds, 1000.0, 2.0)
    expected = np.zeros(got.shape)
    for c in range(7):
        for k in range(40):
            if np.isfinite(hz[c, k]) and hz[c, k] <= 1001.0:
                b = min(int(np.round(hz[c, k] / 2.0)), got.sizes["frequency"] - 1)
                expected[c, b] = np.maximum(expected[c, b], np.nan_to_num(amp[c, k]))
    np.testing.assert_array_equal(got.values, expected)

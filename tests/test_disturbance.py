"""The empirical harmonic disturbance model (mwa_kernels.disturbance; Masterson et al. 2002) fitted to a
synthetic run-up built by hand in the study output format: no simulation, no Taichi."""

import re
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")  # the test picks the backend; the package never does

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from mwa_kernels.disturbance import TABLE_COLUMNS, DisturbanceModel, fit_disturbance_model  # noqa: E402
from mwa_kernels.io import read_dataset, read_table, write_dataset, write_table  # noqa: E402
from mwa_kernels.plotting import plot_disturbance_model  # noqa: E402

SPEEDS = np.linspace(500.0, 5000.0, 40)
CHANNELS = ("interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My", "bearing_Fy")
GAMMA = 0.2  # d_b cos(alpha) / d_e of the synthetic bearing: f_c = (1 + gamma) f / 2
FC = (1 + GAMMA) / 2
FAILED = 20  # a configuration whose simulation failed (status != 0, NaN outputs)
NOT_SEPARABLE = range(8, 13)  # OF_8 shares its peak with a neighbour at these configurations
BAND = (2400.0, 2800.0)  # rpm: Omega+IF_2 amplified x4 here, as a mode crossing it would
FLOOR = 1e-6  # N or N m: the spectrum floor a line reads in a channel it is absent from
NOISE = 0.003  # relative scatter of every amplitude
# name, kind, h, {family: (C_forward, C_backward) for radial (kg m, kg m2), C for axial (kg m)}; a radial
# line given as (C, None) is planar (a straight-line load, half forward and half backward)
LINES = (
    ("Omega", "rotation", 1.0, {"radial_force": (2e-6, 0.0), "radial_moment": (3e-7, 0.0)}),
    ("2Omega", "rotation", 2.0, {"axial_force": 4e-8}),
    ("IF_3", "inner", 3 * FC, {"radial_force": (6e-8, 2e-8)}),
    ("OF_8", "outer", 8 * (1 - FC), {"radial_force": (5e-8, None)}),
    ("Omega+IF_2", "combination", 1 + 2 * FC, {"radial_force": (4e-8, 0.0)}),
    ("Omega-OF_4", "combination", abs(1 - 4 * (1 - FC)), {"radial_moment": (0.0, 1e-8)}),
    ("BS_1", "spin", 2.35, {"axial_force": 9e-9}),
    ("IF_5", "inner", 5 * FC, {"radial_force": (3e-8, 0.0)}),  # present at two speeds only
    ("drift", "extra", None, {"axial_force": 1e-7}),  # frequency not tied to the speed
    ("mode_1", "natural", None, {"radial_force": (1e-3, 0.0), "axial_force": 1e-3}),  # ignored
)
EXPECTED = {  # family, line -> C (the sum forward + backward for a radial line)
    ("radial_force", "Omega"): 2e-6,
    ("radial_moment", "Omega"): 3e-7,
    ("axial_force", "2Omega"): 4e-8,
    ("radial_force", "IF_3"): 8e-8,
    ("radial_force", "OF_8"): 5e-8,
    ("radial_moment", "Omega-OF_4"): 1e-8,
    ("axial_force", "BS_1"): 9e-9,
}


def runup(seed=7):
    """A run-up dataset in the study output format with the lines of LINES."""
    rng = np.random.default_rng(seed)
    n, p = SPEEDS.size, len(LINES)
    f_omega = SPEEDS / 60.0
    w2 = (2 * np.pi * f_omega) ** 2
    line_hz = np.empty((n, p))
    amp = FLOOR * (1 + rng.uniform(-0.2, 0.2, (n, p, len(CHANNELS))))
    phase = rng.uniform(-np.pi, np.pi, (n, p, len(CHANNELS)))
    separable = np.ones((n, p), bool)
    ch = {c: k for k, c in enumerate(CHANNELS)}
    for j, (name, kind, h, families) in enumerate(LINES):
        if kind == "natural":
            line_hz[:, j] = 180.0
        elif h is None:
            line_hz[:, j] = 1.5 * f_omega + 2e-4 * f_omega**2
        else:
            line_hz[:, j] = h * f_omega
        gain = np.where((SPEEDS >= BAND[0]) & (SPEEDS <= BAND[1]), 4.0, 1.0) if name == "Omega+IF_2" else 1.0
        for family, c in families.items():
            if family == "axial_force":
                amp[:, j, ch["interface_Fz"]] = c * w2 * gain
                continue
            cx, cy = ("interface_Fx", "interface_Fy") if family == "radial_force" else ("interface_Mx", "interface_My")
            c_plus, c_minus = c
            if c_minus is None:  # planar: one direction, one phase
                theta, ph = rng.uniform(0, np.pi), rng.uniform(-np.pi, np.pi)
                x = c_plus * w2 * gain * np.cos(theta) * np.exp(1j * ph)
                y = c_plus * w2 * gain * np.sin(theta) * np.exp(1j * ph)
            else:  # x + i y = P e^{iwt} + Q e^{-iwt}: X = P + conj(Q), Y = -i P + i conj(Q)
                big_p = c_plus * w2 * gain * np.exp(1j * rng.uniform(-np.pi, np.pi))
                big_q = c_minus * w2 * gain * np.exp(1j * rng.uniform(-np.pi, np.pi))
                x, y = big_p + np.conj(big_q), -1j * big_p + 1j * np.conj(big_q)
            amp[:, j, ch[cx]], phase[:, j, ch[cx]] = np.abs(x), np.angle(x)
            amp[:, j, ch[cy]], phase[:, j, ch[cy]] = np.abs(y), np.angle(y)
        if name == "IF_5":  # present at two configurations only
            line_hz[:, j] = np.where(np.isin(np.arange(n), [2, n - 2]), line_hz[:, j], np.nan)
    amp *= 1 + NOISE * rng.standard_normal(amp.shape)
    of8 = [name for name, *_ in LINES].index("OF_8")
    separable[list(NOT_SEPARABLE), of8] = False
    amp[list(NOT_SEPARABLE), of8, :] *= 10.0  # a shared peak reads the neighbour too
    status = np.zeros(n, np.int64)
    status[FAILED] = 3
    amp[FAILED], phase[FAILED] = np.nan, np.nan
    names = [name for name, *_ in LINES]
    return xr.Dataset(
        {
            "line_frequency": (("config", "peak"), line_hz, {"units": "Hz"}),
            "peak_amplitude": (("config", "peak", "channel"), amp, {"units": "N, N m (see channel_unit)"}),
            "peak_phase": (("config", "peak", "channel"), phase, {"units": "rad"}),
            "peak_separable": (("config", "peak"), separable),
            "status": ("config", status),
        },
        coords={
            "config": np.arange(n),
            "speed_rpm": ("config", SPEEDS, {"units": "rpm"}),
            "peak": names,
            "peak_kind": ("peak", [kind for _, kind, *_ in LINES]),
            "channel": list(CHANNELS),
            "channel_unit": ("channel", ["N", "N", "N", "N m", "N m", "N"]),
        },
    )


@pytest.fixture(scope="module")
def data():
    return runup()


@pytest.fixture(scope="module")
def model(data):
    return fit_disturbance_model(data)


def test_every_coefficient_is_recovered_within_one_percent(model):
    c = model.coefficient
    for (family, line), expected in EXPECTED.items():
        assert float(c.sel(family=family, line=line)) == pytest.approx(expected, rel=0.01), (family, line)
    ds = model.dataset
    for name, kind, h, _ in LINES:
        if kind != "natural" and h is not None and name != "IF_5":
            assert float(ds.harmonic_number.sel(line=name)) == pytest.approx(h, rel=1e-12)
    assert ds.force_coefficient.attrs["units"] == "kg m" and ds.moment_coefficient.attrs["units"] == "kg m2"
    assert np.isnan(ds.force_coefficient.sel(family="radial_moment")).all()
    assert np.isnan(ds.moment_coefficient.sel(family="radial_force")).all()
    for name in ds.variables:  # every units attribute is a UDUNITS string (no "see ..." placeholders)
        units = ds[name].attrs.get("units")
        assert units is None or re.fullmatch(r"[A-Za-z0-9 ]+", units), (name, units)


def test_the_fit_uses_only_usable_configurations(model):
    ds = model.dataset
    n = SPEEDS.size
    assert int(ds.n_speeds.sel(family="radial_force", line="Omega")) == n - 1  # the failed one left out
    assert int(ds.n_speeds.sel(family="radial_force", line="OF_8")) == n - 1 - len(NOT_SEPARABLE)
    assert not ds.usable.sel(family="radial_force", line="OF_8", config=list(NOT_SEPARABLE)).any()
    assert float(ds.speed_min_rpm.sel(family="radial_force", line="Omega")) == SPEEDS[0]
    assert float(ds.speed_max_rpm.sel(family="radial_force", line="Omega")) == SPEEDS[-1]
    assert float(ds.fit_residual.sel(family="radial_force", line="Omega")) < 0.01


def test_radial_amplitude_is_the_ellipse_semi_major_axis_with_its_whirl_split(data, model):
    """Brute force: the largest radius of the line's (x, y) path over a period."""
    t = np.linspace(0, 1, 20001)[:, None]
    j = list(data.peak.values).index("IF_3")
    a = data.peak_amplitude.isel(peak=j).sel(channel=["interface_Fx", "interface_Fy"]).values
    ph = data.peak_phase.isel(peak=j).sel(channel=["interface_Fx", "interface_Fy"]).values
    x = a[:, 0] * np.cos(2 * np.pi * t + ph[:, 0])
    y = a[:, 1] * np.cos(2 * np.pi * t + ph[:, 1])
    radius = np.sqrt(x**2 + y**2).max(axis=0)
    fitted = model.amplitudes.sel(family="radial_force", line="IF_3").values
    ok = np.isfinite(radius)
    np.testing.assert_allclose(fitted[ok], radius[ok], rtol=1e-6)
    whirl = model.whirl.sel(family="radial_force", line="IF_3")
    np.testing.assert_allclose((whirl.forward + whirl.backward).values[ok], fitted[ok], rtol=1e-12)
    share = model.dataset.forward_fraction.sel(family="radial_force")
    assert float(share.sel(line="Omega")) == pytest.approx(1.0, abs=0.01)  # forward circular whirl
    assert float(share.sel(line="IF_3")) == pytest.approx(0.75, abs=0.01)
    assert float(share.sel(line="OF_8")) == pytest.approx(0.5, abs=0.01)  # planar
    assert float(model.dataset.forward_fraction.sel(family="radial_moment", line="Omega-OF_4")) < 0.01
    assert np.isnan(model.dataset.forward_fraction.sel(family="axial_force")).all()


def test_the_amplified_line_reports_its_band_and_a_large_residual(model):
    ds = model.dataset.sel(family="radial_force", line="Omega+IF_2")
    inside = SPEEDS[(SPEEDS >= BAND[0]) & (SPEEDS <= BAND[1])]
    text = str(ds.amplified_ranges.values)
    match = re.fullmatch(r"(\d+)-(\d+) rpm \(x([\d.]+)\)", text)
    assert match, text
    assert (float(match[1]), float(match[2])) == (round(inside[0]), round(inside[-1]))
    assert 3.0 < float(match[3]) < 4.0  # x4 over a fit that the band pulls up a little
    assert float(ds.fit_residual) > 0.2
    assert str(ds.attenuated_ranges.values) == ""
    others = model.dataset.sel(family="radial_force", line=["Omega", "IF_3", "OF_8"])
    assert (others.fit_residual < 0.02).all()
    assert (others.amplified_ranges == "").all() and (others.attenuated_ranges == "").all()


def test_natural_unlinked_and_sparse_lines_are_left_out_with_a_reason(model):
    ds = model.dataset
    assert "mode_1" not in ds.line.values
    assert ds.attrs["ignored_lines"] == "mode_1"
    reasons = model.skipped()
    drift = reasons[reasons.line == "drift"]
    assert len(drift) == len(model.families) and drift.reason.str.contains("not a fixed multiple").all()
    assert np.isnan(ds.harmonic_number.sel(line="drift"))
    sparse = reasons[(reasons.line == "IF_5") & (reasons.family == "radial_force")]
    assert "too few usable speeds (2 < min_speeds = 3" in sparse.reason.iloc[0]
    table = model.table()
    assert not {"mode_1", "drift", "IF_5"} & set(table.line)
    loose = fit_disturbance_model(runup(), min_speeds=2)
    assert "IF_5" in set(loose.table("radial_force").line)


def test_the_table_is_sorted_by_family_then_coefficient(model):
    table = model.table()
    assert tuple(table.columns) == TABLE_COLUMNS
    assert list(dict.fromkeys(table.family)) == list(model.families)
    for family, group in table.groupby("family", sort=False):
        assert (np.diff(group.C.values) <= 0).all()
        assert set(group.unit) == {"kg m2" if family == "radial_moment" else "kg m"}
    one = model.table("axial_force")
    assert set(one.family) == {"axial_force"} and one.line.iloc[0] == "2Omega"
    with pytest.raises(ValueError, match="family = 'tilt' is not in this model"):
        model.table("tilt")


def test_csv_and_netcdf_round_trip(model, tmp_path):
    table = model.table()
    path = write_table(table, tmp_path / "model.csv")
    back = read_table(path)
    pd.testing.assert_frame_equal(back, table)
    write_dataset(model.dataset, tmp_path / "model.nc")
    again = DisturbanceModel(read_dataset(tmp_path / "model.nc"))
    pd.testing.assert_frame_equal(again.table(), table)
    xr.testing.assert_allclose(again.amplitudes, model.amplitudes)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda ds: ds.isel(config=[0, 1]), "2 distinct positive speeds in 2 configurations: not a run-up"),
        (lambda ds: ds.drop_sel(channel=["interface_Mx", "interface_My"]), "no interface channel"),
        (lambda ds: ds.drop_vars("peak_phase"), r"lacks \['peak_phase'\]"),
        (lambda ds: ds.line_frequency, "runup is a DataArray"),
    ],
)
def test_bad_runups_are_refused(data, change, message):
    with pytest.raises(ValueError, match=message):
        fit_disturbance_model(change(data))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"families": ("radial_force", "tilt")}, "families = .* is not valid"),
        ({"families": ()}, "families = .* is not valid"),
        ({"amplification_factor": 1.0}, "amplification_factor = 1.0 is out of range"),
        ({"min_speeds": 1}, "min_speeds = 1 is out of range"),
    ],
)
def test_bad_settings_are_refused(data, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fit_disturbance_model(data, **kwargs)


def test_one_family_needs_only_its_channels(data):
    only = fit_disturbance_model(data.drop_sel(channel=["interface_Mx", "interface_My"]), families=("axial_force",))
    assert only.families == ("axial_force",)
    assert "moment_coefficient" not in only.dataset
    with pytest.raises(ValueError, match="no radial family"):
        only.whirl


def test_plot_draws_both_panels(model, tmp_path):
    fig = plot_disturbance_model(model, family="radial_force", top=4)
    left, right = fig.axes[:2]
    assert left.get_yscale() == "log" and right.get_yscale() == "log"
    assert "harmonic number" in left.get_xlabel() and "kg m" in left.get_ylabel()
    assert "speed" in right.get_xlabel() and "[N]" in right.get_ylabel()
    labels = [t.get_text() for t in left.texts]
    assert "Ω" in labels  # the largest line is labelled
    assert any(p.get_gid() == "amplified" for p in right.patches)  # Omega+IF_2's band
    assert len(right.get_legend().get_texts()) >= 4
    fig.savefig(tmp_path / "model.png", dpi=80)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2)
    assert model.plot(family="radial_moment", top=2, axes=axes) is fig
    plt.close(fig)
    with pytest.raises(ValueError, match="top = 0 is out of range"):
        plot_disturbance_model(model, top=0)


def _cli(argv):
    from mwa_kernels.cli import main

    return main(argv)


def test_cli_prints_the_table_and_writes_csv_netcdf_and_figure(data, tmp_path, capsys):
    source = write_dataset(data, tmp_path / "runup.nc")
    code = _cli(
        [
            "disturbance",
            str(source),
            "-o",
            str(tmp_path / "out" / "model.csv"),
            "--dataset",
            str(tmp_path / "out" / "model.nc"),
            "--plot",
            str(tmp_path / "model.png"),
            "--top",
            "3",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "radial_force" in out and "Omega+IF_2" in out and "kg m2" in out
    inside = SPEEDS[(SPEEDS >= BAND[0]) & (SPEEDS <= BAND[1])]
    assert re.search(rf"Omega\+IF_2 .* up {inside[0]:.0f}-{inside[-1]:.0f} rpm \(x3\.\d\)", out)
    assert str(tmp_path / "out" / "model.csv") in err and str(tmp_path / "out" / "model.nc") in err
    table = read_table(tmp_path / "out" / "model.csv")
    pd.testing.assert_frame_equal(table, fit_disturbance_model(data).table())
    assert DisturbanceModel(read_dataset(tmp_path / "out" / "model.nc")).families == (
        "radial_force",
        "axial_force",
        "radial_moment",
    )
    assert (tmp_path / "model.png").stat().st_size > 10_000
    code = _cli(["disturbance", str(source), "--family", "axial_force"])
    out, _ = capsys.readouterr()
    assert code == 0 and "2Omega" in out and "radial_force" not in out


@pytest.mark.parametrize(
    "setup, extra, message",
    [
        (lambda p, ds: p / "missing.nc", [], "no such dataset"),
        (lambda p, ds: write_dataset(ds.isel(config=[0, 1]), p / "short.nc"), [], "not a run-up"),
        (
            lambda p, ds: write_dataset(ds.drop_sel(channel=list(CHANNELS[:5])), p / "bearing.nc"),
            [],
            "no interface channel",
        ),
        (lambda p, ds: (p / "text.nc").write_text("not netcdf") and p / "text.nc", [], "not a readable NetCDF"),
        (lambda p, ds: write_dataset(ds, p / "ok.nc"), ["-o", "table.nc"], "names the CSV table"),
        (lambda p, ds: write_dataset(ds, p / "ok.nc"), ["--top", "0"], "--top = 0 is out of range"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(data, tmp_path, capsys, setup, extra, message):
    code = _cli(["disturbance", str(setup(tmp_path, data)), *extra])
    out, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("mwa: error: ") and message in err


def test_importing_the_model_and_its_command_does_not_import_matplotlib():
    code = (
        "import sys, mwa_kernels.disturbance, mwa_kernels.plotting, mwa_kernels._cli_disturbance; "
        "assert 'matplotlib' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_runup_on_a_structure_names_where_each_line_crosses_its_modes(data, tmp_path, capsys):
    """A run-up of a wheel on a mounting structure records its modes (system.structure_attrs); the model
    names, per line, the speeds at which the line (h f_Omega) crosses one inside the run-up."""
    on_panel = data.assign_attrs(structure_kind="modal", structure_mode_frequency_hz="48,95,160")
    table = fit_disturbance_model(on_panel).table()
    omega = table[table.line == "Omega"].iloc[0]
    low, high = SPEEDS.min(), SPEEDS.max()
    expected = [f"{f:g} Hz at {60 * f:.0f} rpm" for f in (48.0, 95.0, 160.0) if low <= 60 * f <= high]
    assert omega.structure_crossings == "; ".join(expected) and expected
    assert (fit_disturbance_model(data).table().structure_crossings == "").all()  # the rigid base: none
    code = _cli(["disturbance", str(write_dataset(on_panel, tmp_path / "panel.nc"))])
    out = capsys.readouterr().out
    assert code == 0 and "mounting structure (modal): modes at 48,95,160 Hz" in out and f"Omega: {expected[0]}" in out

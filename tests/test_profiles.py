"""Measured waviness profiles (issue 13, part 2; docs/model.md, Measured waviness): reading CSV and
NetCDF profiles, the least-squares Fourier fit, the profile tables of a parameter file, the kernels
reading the fitted harmonics at the contacts in both phase conventions, and ``mwa waviness``."""

import json
import math

import numpy as np
import pytest
import xarray as xr

import mwa_kernels as mk
from mwa_kernels._config_io import parameters_from_dict
from mwa_kernels.bearing import fit_profile
from mwa_kernels.cli import main
from mwa_kernels.io import read_profile

# a synthetic profile: order 0 (mean) and 1 (eccentricity), then waviness of several orders [m, rad]
TRUE = {
    0: (0.3e-6, 0.0),
    1: (0.5e-6, 0.2),
    2: (0.08e-6, -2.5),
    3: (0.05e-6, -1.0),
    12: (0.02e-6, 2.0),
    13: (0.01e-6, 0.7),
    25: (0.004e-6, -0.3),
}


def profile_of(angle, true=TRUE):
    return sum(a * np.cos(n * angle + p) for n, (a, p) in true.items())


def write_csv(path, angle_deg, deviation_um, header="angle [deg], deviation [um]", comment=True):
    with open(path, "w", encoding="utf-8") as fh:
        if comment:
            fh.write("# a roundness trace\n")
        fh.write(header + "\n")
        for a, d in zip(angle_deg, deviation_um):
            fh.write(f"{float(a)!r}, {float(d)!r}\n")
    return path


def check_recovered(fit, true=TRUE, lowest=2):
    kept = {int(n): (a, p) for n, a, p in zip(fit.orders, fit.amplitudes, fit.phases)}
    assert set(kept) == {n for n in true if n >= lowest}
    for n, (a, p) in kept.items():
        assert a == pytest.approx(true[n][0], rel=1e-9)
        assert math.remainder(p - true[n][1], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert fit.mean == pytest.approx(true[0][0], rel=1e-9)
    assert [n for n, _, _ in fit.removed] == list(range(1, lowest))
    for n, a, p in fit.removed:
        assert a == pytest.approx(true[n][0], rel=1e-9) and p == pytest.approx(true[n][1], abs=1e-9)


@pytest.mark.parametrize("spacing", ["equal", "unequal"])
def test_synthetic_profile_is_recovered(tmp_path, spacing):
    rng = np.random.default_rng(7)
    if spacing == "equal":
        angle = np.arange(720) * (2 * np.pi / 720)
    else:  # random angles, shuffled, beyond one turn in part (taken modulo one turn)
        angle = np.sort(rng.uniform(0, 2 * np.pi, 900)) + 2 * np.pi * rng.integers(-1, 2, 900)
        rng.shuffle(angle)
    path = write_csv(tmp_path / "race.csv", np.degrees(angle), profile_of(angle) * 1e6)
    profile = read_profile(path)
    assert profile.equally_spaced == (spacing == "equal")
    fit = fit_profile(profile, (2, 40), threshold=1e-12)
    check_recovered(fit)
    assert fit.residual_rms < 1e-15 and fit.dropped == 40 - 2 + 1 - 5


def test_netcdf_profile_and_units_from_options(tmp_path):
    angle = np.arange(400) * (2 * np.pi / 400)
    ds = xr.Dataset(
        {"deviation": ("angle", profile_of(angle) * 1e9, {"units": "nm"})},
        coords={"angle": ("angle", angle, {"units": "rad"})},
    )
    ds.to_netcdf(tmp_path / "race.nc")
    check_recovered(fit_profile(read_profile(tmp_path / "race.nc"), (2, 30), 1e-12))
    # no units in the file: given as options
    xr.Dataset({"r": ("theta", profile_of(angle) * 1e3)}, coords={"theta": angle}).to_netcdf(tmp_path / "bare.nc")
    profile = read_profile(tmp_path / "bare.nc", angle_unit="rad", deviation_unit="mm", deviation_column="r")
    check_recovered(fit_profile(profile, (2, 30), 1e-12))
    # and the closing point at 360 deg of a CSV is dropped
    deg = np.linspace(0.0, 360.0, 361)
    path = write_csv(tmp_path / "closed.csv", deg, profile_of(np.radians(deg)) * 1e6, header="angle_deg,deviation_um")
    assert read_profile(path).angle.size == 360


def test_threshold_and_default_orders(tmp_path):
    angle = np.arange(200) * (2 * np.pi / 200)
    path = write_csv(tmp_path / "race.csv", np.degrees(angle), profile_of(angle) * 1e6)
    fit = fit_profile(read_profile(path), threshold=0.015e-6)
    assert fit.order_range == (1, 60) and list(fit.orders) == [1, 2, 3, 12]
    few = write_csv(tmp_path / "few.csv", np.degrees(angle[::8]), profile_of(angle[::8]) * 1e6)
    assert fit_profile(read_profile(few)).order_range == (1, 12)  # 25 points determine 12 orders
    with pytest.raises(ValueError, match="25 points cannot determine orders up to 20"):
        fit_profile(read_profile(few), (2, 20))
    # a gap too wide for the orders asked for
    gap = write_csv(tmp_path / "gap.csv", np.degrees(angle[:60]), profile_of(angle[:60]) * 1e6)
    with pytest.raises(ValueError, match="do not determine the orders"):
        fit_profile(read_profile(gap), (2, 25))


@pytest.mark.parametrize(
    "lines, where, message",
    [
        (["angle [deg], height [um]", "0, 1", "90, 2", "180, 3"], "line 2", "no deviation column"),
        (["angle [deg], deviation [um]", "0, 1", "90, nan", "180, 3"], "line 4", "deviation = nan is not finite"),
        (["angle [deg], deviation [um]", "0, 1"], "1 point", "at least 3"),
        (
            ["angle [deg], deviation [furlong]", "0, 1", "90, 2", "180, 3"],
            "line 2",
            "'furlong', which is not a length unit",
        ),
        (["angle, deviation [um]", "0, 1", "90, 2", "180, 3"], "line 2", "column 'angle' has no unit"),
        (["angle [deg], deviation [um]", "0, 1", "90", "180, 3"], "line 4", "missing the 'deviation' value"),
        (["angle [deg], deviation [um]", "0, 1", "90, x", "180, 3"], "line 4", "deviation = 'x' is not a number"),
        (["angle [deg], deviation [um]", "0, 1", "90, 2", "450, 3"], "line 5", "repeats that of line 4"),
    ],
)
def test_bad_profile_files_are_clear_errors(tmp_path, lines, where, message):
    path = tmp_path / "bad.csv"
    path.write_text("# comment\n" + "\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ValueError) as info:
        read_profile(path)
    text = str(info.value)
    assert str(path) in text and where in text and message in text, text


def test_bad_units_option_and_missing_file(tmp_path):
    path = write_csv(tmp_path / "p.csv", [0, 90, 180], [1, 2, 3])
    with pytest.raises(ValueError, match="in 'um' by its header but deviation_unit = 'mm'"):
        read_profile(path, deviation_unit="mm")
    with pytest.raises(FileNotFoundError, match="no such profile file"):
        read_profile(tmp_path / "none.csv")


def test_profile_tables_in_a_parameter_file(tmp_path):
    angle = np.arange(360) * (2 * np.pi / 360)
    (tmp_path / "profiles").mkdir()
    write_csv(tmp_path / "profiles" / "inner_race.csv", np.degrees(angle), profile_of(angle) * 1e6)
    (tmp_path / "wheel.toml").write_text(
        '[waviness]\ninner_radial = {profile = "profiles/inner_race.csv", orders = [2, 60], threshold = 1e-12}\n'
        'outer_radial = {profile = "profiles/inner_race.csv", orders = [3, 30], threshold = 1e-12}\n',
        encoding="utf-8",
    )
    p = mk.load_parameters(tmp_path / "wheel.toml")
    assert [h.order for h in p.waviness.inner_radial] == [2, 3, 12, 13, 25]
    assert [h.order for h in p.waviness.outer_radial] == [3, 12, 13, 25]
    assert p.waviness.profile_surfaces == ("inner_radial", "outer_radial")
    # the paper convention turns the outer race's phases; the geometric one takes them as they are
    paper, geometric = (
        p.waviness.surface_harmonics("outer_radial", "paper"),
        p.waviness.surface_harmonics("outer_radial", "geometric"),
    )
    assert [h.phase for h in paper] == [-h.phase for h in geometric]
    assert p.waviness.surface_harmonics("inner_radial", "paper") == p.waviness.inner_radial
    # the dump keeps the fitted harmonics and which surfaces are measured: an equal Parameters back
    assert mk.parameters_from_toml(mk.parameters_to_toml(p)) == p
    # a surface given as harmonics afterwards is no longer a measured one
    q = p.with_overrides({"waviness": {"outer_radial": [{"order": 3, "amplitude": 1e-8}]}})
    assert q.waviness.profile_surfaces == ("inner_radial",)
    # errors name the key path and the file
    (tmp_path / "bad.toml").write_text('[waviness]\nball = {profile = "none.csv"}\n', encoding="utf-8")
    with pytest.raises(FileNotFoundError, match="waviness.ball: .*none.csv"):
        mk.load_parameters(tmp_path / "bad.toml")
    with pytest.raises(
        ValueError,
        match=r"waviness.ball.order: unknown key, did you mean 'waviness.ball.orders'\? \(valid in a profile table: ",
    ):
        mk.parameters_from_toml('[waviness]\nball = {profile = "x.csv", order = 3}\n')
    # the parameter objects read no files: from Python the fit is called, and gives the file's wheel
    with pytest.raises(ValueError, match="waviness.ball is a table .*mwa_kernels.bearing.fit_profile"):
        mk.Waviness(ball={"profile": "x.csv"})
    fit = mk.bearing.fit_profile(read_profile(tmp_path / "profiles" / "inner_race.csv"), (2, 60), 1e-12)
    measured = mk.Waviness(inner_radial=fit.harmonics(), profile_surfaces=("inner_radial",))
    assert measured == p.waviness.with_surfaces(outer_radial=()), "the Python path differs from the file's"


# --------------------------------------------------------------------------- the kernels read the profile


def _waviness_kernel():
    from mwa_kernels.kernels import _layout as L
    from mwa_kernels.kernels import _waviness as W
    from mwa_kernels.kernels._taichi import ti

    @ti.kernel
    def evaluate(
        prm: ti.types.ndarray(ndim=2),
        harm: ti.types.ndarray(ndim=4),
        per_ball: ti.types.ndarray(ndim=2),
        out: ti.types.ndarray(ndim=3),
    ):
        for c in range(prm.shape[0]):
            clock = W.waviness_clock(prm, harm, c, prm[c, L.TIME])
            slot = ti.math.vec2(1.0, 0.0)
            for j in range(ti.cast(prm[c, L.N_BALLS] + 0.5, ti.i32)):
                wav = W.ball_waviness(prm, harm, clock, c, slot, per_ball[c, j * L.N_PER_BALL + L.PER_BALL_PHASE], j)
                out[c, j, 0], out[c, j, 1] = wav.p_inner, wav.q_inner
                out[c, j, 2], out[c, j, 3] = wav.p_outer, wav.q_outer
                out[c, j, 4], out[c, j, 5] = wav.w_inner, wav.w_outer
                slot = W.complex_product(slot, clock.slot_step)

    return evaluate


BALL_TRUE = {0: (0.0, 0.0), 2: (0.03e-6, 0.4), 3: (0.02e-6, -1.2), 5: (0.01e-6, 2.2)}


@pytest.mark.parametrize("convention", ["geometric", "paper"])
def test_kernels_read_the_fitted_profile_at_the_ball_positions(tmp_path, convention):
    from mwa_kernels._runtime import ensure_runtime
    from mwa_kernels.bearing._batch import pack_batch

    runtime = ensure_runtime()
    angle = np.sort(np.random.default_rng(3).uniform(0, 2 * np.pi, 500))  # unequally spaced
    write_csv(tmp_path / "race.csv", np.degrees(angle), profile_of(angle) * 1e6)
    write_csv(tmp_path / "ball.csv", np.degrees(angle), profile_of(angle, BALL_TRUE) * 1e6)
    each = [{**{n: (a * (1 + 0.1 * j), p + j) for n, (a, p) in BALL_TRUE.items()}} for j in range(12)]
    for j, true in enumerate(each):
        write_csv(tmp_path / f"ball{j}.csv", np.degrees(angle), profile_of(angle, true) * 1e6)
    table = {"profile": str(tmp_path / "race.csv"), "orders": [2, 30]}
    waviness = dict(
        inner_radial=table,
        inner_axial=table,
        outer_radial=table,
        outer_axial=table,
        ball={"profile": str(tmp_path / "ball.csv"), "orders": [1, 10]},
        balls=[{"profile": str(tmp_path / f"ball{j}.csv"), "orders": [1, 10]} for j in range(12)],
    )
    # the profile tables as a parameter file gives them, fitted where it is read
    p = parameters_from_dict({"waviness": waviness, "model": {"waviness_phase": convention}}, mk.Parameters.paper())
    assert set(p.waviness.profile_surfaces) == {"inner_radial", "inner_axial", "outer_radial", "outer_axial", "ball"}
    times = np.array([0.0, 0.00123, 0.0171])
    batch = pack_batch(
        [p] * 3, np.zeros((3, 5)), np.full(3, 5000.0), times, np.zeros(3, bool), 1e-10, runtime.dtype, runtime.precision
    )
    out = np.zeros((3, 12, 6), runtime.dtype)
    _waviness_kernel()(batch.table, batch.harmonics, batch.ball_phase, out)
    kin = mk.ball_kinematics(p.bearing, p.material, 5000.0)

    def race(x):  # the fit removes orders 0, 1
        return profile_of(x) - profile_of(x, {0: TRUE[0], 1: TRUE[1]})

    scale = 1e-9 * 0.2e-6
    for k, t in enumerate(times):
        phi = kin.cage_speed_rad_s * t + 2 * np.pi * np.arange(12) / 12  # the balls' azimuths
        theta_outer = phi - kin.speed_rad_s * t  # the contact's angle on the turning outer race
        spin = kin.spin_speed_rad_s * t

        def ball(x, each=each):
            return profile_of(x, BALL_TRUE) + np.array([profile_of(x, e) for e in each])

        balls = slice(None) if convention == "geometric" else slice(0, 1)  # paper: the reference ball
        for column, expected in ((0, race(phi)), (1, race(phi)), (2, race(theta_outer)), (3, race(theta_outer))):
            np.testing.assert_allclose(out[k, balls, column], expected[balls], rtol=0, atol=scale)
        np.testing.assert_allclose(out[k, :, 4], ball(spin), rtol=0, atol=scale)
        if convention == "geometric":
            np.testing.assert_allclose(out[k, :, 5], ball(spin + np.pi), rtol=0, atol=scale)
        else:  # the printed pi not multiplied by the order
            np.testing.assert_allclose(out[k, :, 5], -out[k, :, 4], rtol=0, atol=1e-30)
            # ... and the other balls read the race at the printed phase n omega t + 2 pi j / N_b + psi
            fit = fit_profile(read_profile(tmp_path / "race.csv"), (2, 30))
            slots = 2 * np.pi * np.arange(12) / 12
            printed = sum(
                a * np.cos(n * kin.cage_speed_rad_s * t + slots + ph)
                for n, a, ph in zip(fit.orders, fit.amplitudes, fit.phases)
            )
            np.testing.assert_allclose(out[k, :, 0], printed, rtol=0, atol=scale)


# --------------------------------------------------------------------------- the command


def test_waviness_command(tmp_path, capsys):
    angle = np.arange(720) * (2 * np.pi / 720)
    path = write_csv(tmp_path / "race.csv", np.degrees(angle), profile_of(angle) * 1e6)
    figure = tmp_path / "fig" / "race.png"
    assert (
        main(["waviness", str(path), "--orders", "2:40", "--threshold", "1e-12", "--plot", str(figure), "--json"]) == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert [h["order"] for h in report["harmonics"]] == [2, 3, 12, 13, 25]
    assert report["removed"][0]["order"] == 1 and report["removed"][0]["amplitude"] == pytest.approx(0.5e-6, rel=1e-9)
    assert figure.stat().st_size > 10_000
    assert main(["waviness", str(path), "--orders", "3:20", "--surface", "outer_radial", "--convention", "paper"]) == 0
    text = capsys.readouterr().out
    assert (
        "order 1 (eccentricity) 0.5 um" in text
        and "order 2 (low order)" in text
        and "outer_radial in the paper" in text
    )
    assert main(["waviness", str(path), "--orders", "2-40"]) == 2
    assert "LOW:HIGH" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("angle [deg], deviation [um]\n0, 1\n", encoding="utf-8")
    assert main(["waviness", str(bad)]) == 2
    assert "bad.csv" in capsys.readouterr().err


def test_plot_profile_draws_into_given_axes():
    from matplotlib.figure import Figure

    from mwa_kernels.plotting import plot_profile

    angle = np.arange(360) * (2 * np.pi / 360)
    profile = mk.io.Profile(angle, profile_of(angle), "synthetic", tuple(str(i) for i in range(360)))
    fit = fit_profile(profile, (2, 30))
    fig = Figure()
    axes = (fig.add_subplot(1, 2, 1, projection="polar"), fig.add_subplot(1, 2, 2))
    assert plot_profile(profile, fit, ax=axes) is fig
    assert len(axes[1].lines) == 2
    with pytest.raises(ValueError, match="first polar"):
        plot_profile(profile, fit, ax=(axes[1], axes[1]))

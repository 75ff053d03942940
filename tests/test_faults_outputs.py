"""Outputs that must not destroy anything (issue 20, section 3: lost data, and the smaller faults): no
command writes a file it was not named, overwrites its own input or replaces what is not a regular
file; a full disk is one line and no partial file; a closed pipe ends quietly; ``--orders -3:5`` gets
the package's message; measured profiles with a byte-order mark, in degrees declared as rad, or of many
points."""

import errno
import fcntl
import math
import os
import shutil
import stat
import subprocess
import sys
import tracemalloc
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from test_disturbance import runup
from test_tolerance import ONE_LINE, synthetic_gains

from mwa_kernels.bearing import _profile as profile_fit
from mwa_kernels.bearing import fit_profile
from mwa_kernels.io import Profile, _netcdf, _profiles, read_dataset, read_profile, read_table, write_dataset


def one_line_error(err: str, code: int, expected: str, exit_code: int = 2) -> None:
    lines = [line for line in err.splitlines() if line.startswith("mwa:")]
    assert code == exit_code and len(lines) == 1 and "Traceback" not in err, (code, err)
    assert expected in lines[0], (expected, lines[0])


def files(folder) -> set[str]:
    """The names in ``folder``, hidden temporary files included."""
    return {p.name for p in folder.iterdir()}


@pytest.fixture(scope="module")
def runup_file(tmp_path_factory):
    """A run-up result (tests/test_disturbance.py's synthetic one) in a folder of its own."""
    return write_dataset(runup(), tmp_path_factory.mktemp("runup") / "R.nc")


@pytest.fixture
def own_runup(tmp_path, runup_file):
    """A copy of the run-up in tmp_path, alone there."""
    return Path(shutil.copy(runup_file, tmp_path / "R.nc"))


# lost data: the companion file that overwrote the input


def test_disturbance_writes_only_the_table_it_is_named_never_its_run_up(tmp_path, own_runup, mwa):
    before = own_runup.read_bytes()
    code, _, err = mwa("disturbance", own_runup, "-o", tmp_path / "R.csv")
    assert code == 0, err
    assert files(tmp_path) == {"R.nc", "R.csv"} and own_runup.read_bytes() == before  # no R.nc beside the table
    assert len(read_table(tmp_path / "R.csv")) > 0
    code, _, err = mwa("disturbance", own_runup, "--dataset", os.path.join(tmp_path, ".", "R.nc"))  # same file
    one_line_error(err, code, f"./R.nc: is {own_runup}, an input of this command")
    code, _, err = mwa("disturbance", own_runup, "-o", tmp_path / "T.csv", "--plot", tmp_path / "T.csv")
    one_line_error(err, code, "name the same file")
    code, _, err = mwa("disturbance", own_runup, "--dataset", tmp_path / "model.nc")
    assert code == 0 and f"wrote {tmp_path / 'model.nc'}" in err
    assert "force_coefficient" in read_dataset(tmp_path / "model.nc") and own_runup.read_bytes() == before
    assert files(tmp_path) == {"R.nc", "R.csv", "model.nc"}


def test_a_study_is_not_written_under_another_formats_name(tmp_path, small_study, mwa):
    # the writer registry owns the suffixes: a study writes NetCDF, never a file named as a table or a figure
    study = tmp_path / "s.toml"
    study.write_text(small_study("suffix"), encoding="utf-8")
    for name, kind in (("out.csv", "csv"), ("out.png", "figure")):
        code, _, err = mwa("run", study, "-o", tmp_path / name)
        one_line_error(err, code, f"names a {kind} file: a study writes a NetCDF dataset")
    assert files(tmp_path) == {"s.toml"}


def test_the_gain_table_is_written_alone_never_over_its_gains(tmp_path, mwa):
    source = write_dataset(synthetic_gains(ONE_LINE), tmp_path / "X.nc")
    before = source.read_bytes()
    code, _, err = mwa("tolerance", "--gains", "--gains-from", source, "-o", tmp_path / "X.csv")
    assert code == 0, err
    assert files(tmp_path) == {"X.nc", "X.csv"} and source.read_bytes() == before
    code, _, err = mwa("tolerance", "--gains", "--gains-from", source, "--dataset", source)
    one_line_error(err, code, f"--dataset {source}: is --gains-from {source}, an input of this command")
    code, _, err = mwa("tolerance", "--gains", "--gains-from", source, "--dataset", tmp_path / "G.nc")
    assert code == 0, err
    assert set(read_dataset(tmp_path / "G.nc").data_vars) == set(read_dataset(source).data_vars)
    code, _, err = mwa("tolerance", tmp_path / "s.toml", "--dataset", tmp_path / "G2.nc")
    one_line_error(err, code, "--dataset")  # the result dataset is -o: refused, not ignored


# -o naming what is not a regular file: every command that writes, before any work


def _commands(tmp_path, runup_path, study_text):
    study = tmp_path / "study.toml"
    study.write_text(study_text)
    return {
        "run -o": ["run", study, "-o"],
        "simulate -o": ["simulate", "--t-end", "0.01", "--settle", "0", "-o"],
        "disturbance -o": ["disturbance", runup_path, "-o"],
        "disturbance --dataset": ["disturbance", runup_path, "--dataset"],
        "disturbance --plot": ["disturbance", runup_path, "--plot"],
        "tolerance -o": ["tolerance", tmp_path / "tol.toml", "-o"],
        "tolerance --plot": ["tolerance", tmp_path / "tol.toml", "--plot"],
        "tolerance --gains -o": ["tolerance", "--gains", "--speeds", "3000", "-o"],
        "tolerance --gains --dataset": ["tolerance", "--gains", "--speeds", "3000", "--dataset"],
        "waviness --plot": ["waviness", tmp_path / "p.csv", "--plot"],
        "plot -o": ["plot", runup_path, "--kind", "spectrum", "-o"],
        "config --dump": ["config", "--dump"],
        "bearing --plot": ["bearing", "--plot"],
        "campbell --plot": ["campbell", "--speeds", "0,1000", "--plot"],
    }


WRITERS = [
    "run -o",
    "simulate -o",
    "disturbance -o",
    "disturbance --dataset",
    "disturbance --plot",
    "tolerance -o",
    "tolerance --plot",
    "tolerance --gains -o",
    "tolerance --gains --dataset",
    "waviness --plot",
    "plot -o",
    "config --dump",
    "bearing --plot",
    "campbell --plot",
]


@pytest.mark.parametrize("target", ["/dev/null", "/dev/full", "fifo"])
@pytest.mark.parametrize("command", WRITERS)
def test_no_command_replaces_a_device_or_a_fifo(tmp_path, runup_file, small_study, mwa, command, target):
    commands = _commands(tmp_path, runup_file, small_study("outputs"))
    assert sorted(commands) == sorted(WRITERS)
    if target == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    kind = "is a FIFO (named pipe)" if str(target).endswith("pipe") else "is a character device"
    test = stat.S_ISFIFO if kind.startswith("is a FIFO") else stat.S_ISCHR
    code, out, err = mwa(*commands[command], target)
    option = commands[command][-1]
    one_line_error(err, code, f"{option} {target}: {kind}, not a regular file")
    assert "wrote" not in out + err and test(os.stat(target).st_mode)  # still what it was, nothing run


def test_a_read_only_file_is_kept(tmp_path, mwa):
    kept = tmp_path / "wheel.toml"
    kept.write_text("# mine\n")
    kept.chmod(0o444)
    code, _, err = mwa("config", "--dump", kept)
    one_line_error(err, code, f"--dump {kept}: is read-only")
    assert kept.read_text() == "# mine\n" and files(tmp_path) == {"wheel.toml"}


# a full disk: one line naming the file, exit 1, no partial file


def _fill_then_fail(path):
    with open(path, "wb") as fh:
        fh.write(b"partial")
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def _hdf_fail(path):
    with open(path, "wb") as fh:
        fh.write(b"partial")
    raise RuntimeError("NetCDF: HDF error")


@pytest.mark.parametrize(
    "writer, option, name",
    [
        ("table", "-o", "T.csv"),
        ("dataset", "--dataset", "T.nc"),
        ("hdf", "--dataset", "T.nc"),
        ("figure", "--plot", "T.png"),
    ],
)
def test_a_full_disk_is_one_line_exit_1_and_leaves_no_partial_file(
    tmp_path, own_runup, mwa, monkeypatch, writer, option, name
):
    import matplotlib.figure
    import pandas as pd

    if writer == "table":
        monkeypatch.setattr(pd.DataFrame, "to_csv", lambda self, path, **kw: _fill_then_fail(path))
    elif writer == "dataset":
        monkeypatch.setattr(xr.Dataset, "to_netcdf", lambda self, path, **kw: _fill_then_fail(path))
    elif writer == "hdf":  # netCDF's word for it, and the folder out of space
        monkeypatch.setattr(xr.Dataset, "to_netcdf", lambda self, path, **kw: _hdf_fail(path))
        monkeypatch.setattr(_netcdf.shutil, "disk_usage", lambda path: types.SimpleNamespace(free=0))
    else:
        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, path, **kw: _fill_then_fail(path))
    target = tmp_path / name
    code, out, err = mwa("disturbance", own_runup, option, target)
    one_line_error(err, code, f"{target}: no space left on device", exit_code=1)
    assert "wrote" not in err and files(tmp_path) == {"R.nc"}  # neither the file nor its temporary


def test_a_genuine_hdf_error_is_not_called_a_full_disk(tmp_path, own_runup, mwa, monkeypatch):
    monkeypatch.setattr(xr.Dataset, "to_netcdf", lambda self, path, **kw: _hdf_fail(path))
    code, _, err = mwa("disturbance", own_runup, "--dataset", tmp_path / "T.nc")
    assert code == 1 and "internal error: NetCDF: HDF error" in err and "no space" not in err
    assert files(tmp_path) == {"R.nc"}


# a reader of stdout that has gone


def _profile_csv(path, n=1001, header="angle [deg], deviation [um]", bom=False, degrees=True):
    angle = np.arange(n) * (360.0 / n)
    deviation = 0.5 * np.cos(3 * np.radians(angle) + 0.3) + 0.1 * np.sin(7 * np.radians(angle))
    angle = angle if degrees else np.radians(angle)
    text = header + "\n" + "".join(f"{float(a)!r}, {float(d)!r}\n" for a, d in zip(angle, deviation))
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


def test_a_closed_pipe_ends_quietly(tmp_path):
    profile = _profile_csv(tmp_path / "p.csv")
    read, write = os.pipe()
    # a pipe of one page: the 500 lines (20 kB) cannot all be in it when head has gone
    fcntl.fcntl(write, fcntl.F_SETPIPE_SZ, 4096)
    command = [sys.executable, "-m", "mwa_kernels.cli", "waviness", str(profile), "--orders", "1:500"]
    mwa = subprocess.Popen(command, stdout=write, stderr=subprocess.PIPE)
    head = subprocess.Popen(["head", "-c1"], stdin=read, stdout=subprocess.PIPE)
    os.close(read)
    os.close(write)
    out, _ = head.communicate(timeout=120)
    _, err = mwa.communicate(timeout=120)
    assert out == b"W" and mwa.returncode == 1 and err == b"", err.decode()


# --orders -3:5: the package's message, not argparse's


@pytest.mark.parametrize("command", ["waviness", "gains"])
@pytest.mark.parametrize("form", ["separate", "joined"])
def test_orders_starting_with_a_minus_get_the_range_message(tmp_path, mwa, command, form):
    argv = ["waviness", _profile_csv(tmp_path / "p.csv")] if command == "waviness" else ["tolerance", "--gains"]
    argv += ["--speeds", "3000"] if command == "gains" else []
    orders = ["--orders", "-3:5"] if form == "separate" else ["--orders=-3:5"]
    code, _, err = mwa(*argv, *orders)
    one_line_error(err, code, "--orders '-3:5' is out of range: must have 1 <=")


# measured profiles


def test_a_byte_order_mark_is_accepted(tmp_path):
    plain = fit_profile(read_profile(_profile_csv(tmp_path / "plain.csv")), (1, 10))
    marked = fit_profile(read_profile(_profile_csv(tmp_path / "excel.csv", bom=True)), (1, 10))
    assert np.array_equal(marked.orders, plain.orders) and np.array_equal(marked.amplitudes, plain.amplitudes)
    assert list(marked.orders[marked.amplitudes > 1e-9]) == [3, 7]


def test_degrees_declared_as_rad_are_refused(tmp_path, mwa):
    path = _profile_csv(tmp_path / "p.csv", n=360, header="angle [rad], deviation [um]")
    with pytest.raises(ValueError, match=r"column 'angle' is in 'rad' by its header, but its values span 0 \.\. 359"):
        read_profile(path)
    code, _, err = mwa("waviness", path)
    one_line_error(err, code, "likely a profile in deg; declare it 'angle [deg]' in the header")
    bare = _profile_csv(tmp_path / "bare.csv", n=360, header="angle, deviation [um]")
    with pytest.raises(ValueError, match=r"is taken as 'rad' \(angle_unit\), but its values span 0 \.\. 359"):
        read_profile(bare, angle_unit="rad")
    radians = _profile_csv(tmp_path / "r.csv", n=360, header="angle [deg], deviation [um]", degrees=False)
    with pytest.raises(ValueError, match=r"in 'deg' by its header, but its values span 0 \.\. 6\.26.*likely .* rad"):
        read_profile(radians)
    angle = np.arange(360) * 1.0
    nc = tmp_path / "p.nc"
    xr.Dataset(
        {"deviation": ("angle", np.cos(np.radians(angle)), {"units": "um"})},
        coords={"angle": ("angle", angle, {"units": "rad"})},
    ).to_netcdf(nc)
    with pytest.raises(ValueError, match="variable 'angle': column 'angle' is in 'rad' by its units attribute"):
        read_profile(nc)
    good = _profile_csv(tmp_path / "good.csv", n=360, header="angle [rad], deviation [um]", degrees=False)
    assert fit_profile(read_profile(good), (1, 10)).residual_rms < 1e-15  # the same profile, in its unit


def _lstsq_fit(angle, deviation, highest):
    """The fit as it was (one matrix of every point, numpy's lstsq): coefficients, condition number."""
    matrix = profile_fit._design_matrix(angle, highest)
    norms = np.linalg.norm(matrix, axis=0)
    coefficients, _, _, singular = np.linalg.lstsq(matrix / norms, deviation, rcond=None)
    return coefficients / norms, singular[0] / singular[-1]


@pytest.mark.parametrize("chunk", [profile_fit._CHUNK, 64])
@pytest.mark.parametrize("spacing", ["equal", "unequal"])
def test_the_fit_gives_the_harmonics_of_lstsq(monkeypatch, spacing, chunk):
    monkeypatch.setattr(profile_fit, "_CHUNK", chunk)  # 64: the QR built of 15 blocks
    rng = np.random.default_rng(3)
    n = 720 if spacing == "equal" else 900
    angle = np.arange(n) * (2 * np.pi / n) if spacing == "equal" else np.sort(rng.uniform(0, 2 * np.pi, n))
    rng.shuffle(angle)
    deviation = 2e-6 * np.cos(3 * angle + 0.2) + 3e-7 * np.sin(7 * angle) + 1e-8 * rng.standard_normal(n) + 1e-3
    fit = fit_profile(Profile(angle, deviation, "synthetic", tuple(map(str, range(n)))), (1, 40))
    coefficients, condition = _lstsq_fit(angle, deviation, 40)
    a, b = coefficients[1::2], coefficients[2::2]
    round_off = 1e-13 * np.max(np.abs(deviation))  # what the mean of 1 mm leaves of the digits
    assert np.allclose(fit.amplitudes, np.hypot(a, b), rtol=0, atol=round_off)
    strong = fit.amplitudes > 1e-7  # the two harmonics: a noise-level order's phase is as uncertain as it is small
    assert np.allclose(fit.phases[strong], np.arctan2(-b, a)[strong], rtol=0, atol=1e-9)
    assert fit.mean == pytest.approx(coefficients[0], rel=1e-12) and fit.condition == pytest.approx(condition)
    residual = deviation - profile_fit._design_matrix(angle, 40) @ coefficients
    assert fit.residual_rms == pytest.approx(math.sqrt(np.mean(residual**2)), rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("spacing, n, limit_mb", [("equal", 1_000_000, 150), ("unequal", 100_000, 100)])
def test_the_fit_of_many_points_is_memory_bounded(spacing, n, limit_mb):
    # the whole least-squares matrix was n x 121 x 8 bytes, twice (scaled) and lstsq's copy: 2.9 GB for
    # 10^6 points at 60 orders, 0.3 GB for 10^5
    rng = np.random.default_rng(5)
    angle = np.arange(n) * (2 * np.pi / n) if spacing == "equal" else rng.uniform(0, 2 * np.pi, n)
    deviation = 1e-6 * np.cos(5 * angle + 0.4)
    profile = Profile(angle, deviation, "many", _profiles._Where("line ", np.arange(n)))
    tracemalloc.start()
    try:
        fit = fit_profile(profile)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < limit_mb * 1e6, peak
    assert fit.order_range == (1, 60) and list(fit.orders[fit.amplitudes > 1e-12]) == [5]
    assert fit.amplitudes[4] == pytest.approx(1e-6, rel=1e-12) and fit.phases[4] == pytest.approx(0.4, abs=1e-12)


def test_a_profile_of_too_many_points_is_refused_while_read(tmp_path, monkeypatch):
    monkeypatch.setattr(_profiles, "MAX_PROFILE_POINTS", 100)
    path = _profile_csv(tmp_path / "p.csv", n=101)
    with pytest.raises(ValueError, match=r"p\.csv: line 102: more than 100 points \(MAX_PROFILE_POINTS\)"):
        read_profile(path)
    assert read_profile(_profile_csv(tmp_path / "q.csv", n=100)).angle.size == 100

"""Fault injection on the inputs (issue 11, items 3-6, 11, 14, 15): absurd steps and sizes refused
before any work, f32 runs, failed configurations NaN, one validation and one physical screen for every
entry point, a Dask cluster that dies, and one-line errors for broken files and unwritable places."""

import dataclasses
import errno
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import xarray as xr

import mwa_kernels as mk
from mwa_kernels import cli
from mwa_kernels.dynamics import MEMORY_BUDGET, check_time_settings, physical_screen, simulate
from mwa_kernels.io import read_dataset, write_dataset
from mwa_kernels.study import _execute, _run, parse_study
from mwa_kernels.study._design import Design
from mwa_kernels.study._execute import ExecutorLost, run_dask
from mwa_kernels.study._screen import screen

P = mk.Parameters.paper()
LOW = P.with_values("operation", preload=1.5)  # 12 of 24 balls lose contact under the weight
HUGE_WAVE = "[waviness]\ninner_radial = [{order = 3, amplitude = 0.01, phase = 0.0}]\n"  # larger than the ball


@pytest.fixture(scope="session")
def inputs_text(small_study):
    """This module's study: the shared small study (conftest.py) named "inputs"."""
    return small_study("inputs")


def one_line_error(err: str, code: int, expected: str) -> None:
    lines = [line for line in err.splitlines() if line.startswith("mwa:")]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert expected in lines[0], (expected, lines[0])


# 3: the step count: 64-bit in the kernel, bounded on the host, an absurd step refused


def test_an_absurd_step_or_length_is_refused_before_any_work(mwa):
    with pytest.raises(ValueError, match=r"^dt = 1e-12 s is out of range: must be >= 1e-07 s"):
        simulate(dt=1e-12, t_end=0.05)
    with pytest.raises(
        ValueError,
        match=r"^t_end = 1000000000.0 s at dt = 5e-05 s is 2e\+13 RK4 steps per "
        r"configuration: more than the limit of 1e\+09 \(MAX_STEPS",
    ):
        simulate(t_end=1e9)
    started = time.perf_counter()
    code, out, err = mwa("simulate", "--dt", "1e-12", "--t-end", "0.05", "--settle", "0", "--json")
    one_line_error(err, code, "--dt = 1e-12 s is out of range: must be >= 1e-07 s")
    code, out, err = mwa("simulate", "--t-end", "1e9")  # was a MemoryError traceback
    one_line_error(err, code, "--t-end = 1000000000.0 s at --dt = 5e-05 s is 2e+13 RK4 steps")
    assert out == "" and "simulate:" not in err and time.perf_counter() - started < 5  # nothing ran


def test_the_kernel_counts_steps_in_64_bits(monkeypatch):
    # a 1 mg bracket on its 1e9 N/m spring turns non-finite at its second RK4 step: asked for 2**32 + 1
    # steps, a 64-bit loop runs into it at once, a 32-bit one (2**32 + 1 -> 1) would stop after one step
    from mwa_kernels.kernels import _integrator as K

    unstable = P.replace(wheel=dataclasses.replace(P.wheel, bracket_mass=1e-6))
    real, seen = K.integrator_kernels(), []

    class Spy:
        def advance(self, *args):
            args = list(args)
            n_steps, channels = args[16], args[18]
            if not seen:
                args[16] = 2**32 + n_steps
                args[18] = np.zeros((channels.shape[0], 16, channels.shape[2]), channels.dtype)  # room for the samples
            real.advance(*args)
            channels[:] = args[18][:, : channels.shape[1]]
            seen.append(int(args[21][0]))

    monkeypatch.setattr(K, "integrator_kernels", lambda *layout: Spy())
    ds = simulate(unstable, t_end=5e-4, sample_rate=20_000.0, chunk_samples=1, waviness=False)
    assert seen[0] == mk.Status.NON_FINITE and int(ds.status[0]) == mk.Status.NON_FINITE


# 4: f32 runs, its tolerances follow the precision


F32_RUN = ["simulate", "--paper", "--speed", "5000", "--t-end", "0.3", "--settle", "0.1", "--json"]
# after the run, in the same process (one runtime, compiled once): the study screen of the module's study
# (inputs_text, on stdin) on stderr
F32_SCREEN = (
    "import sys\nfrom mwa_kernels.cli import main\nfrom mwa_kernels.study import parse_study, prepare_design\n"
    "code = main(sys.argv[1:])\nd = prepare_design(parse_study(sys.stdin.read()), skip_invalid=True)\n"
    "print('screen', len(d.params), len(d.invalid), file=sys.stderr)\nsys.exit(code)\n"
)


@pytest.mark.slow
def test_f32_runs_the_paper_case_as_f64_does(inputs_text):
    # Taichi's runtime is process-wide and this session's is f64: both precisions in fresh processes,
    # side by side. Measured (5000 rpm, 0.3 s, settled after 0.1 s): the Omega lines agree to 4e-5
    # (bearing_Fx 1.60028 N in f32 against 1.60021 N in f64) and every line to 1e-3 of its channel's Omega line
    def start(precision, *command):
        return subprocess.Popen(
            [sys.executable, *command],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, MWA_PRECISION=precision),
        )

    runs = {"f32": start("f32", "-c", F32_SCREEN, *F32_RUN), "f64": start("f64", "-m", "mwa_kernels.cli", *F32_RUN)}
    results, errors = {}, {}
    for precision, proc in runs.items():
        out, errors[precision] = proc.communicate(inputs_text, timeout=600)
        assert proc.returncode == 0, errors[precision]
        results[precision] = json.loads(out)["configs"][0]
    assert "\nscreen 3 0\n" in errors["f32"]  # the study screen passes every configuration in f32 too
    single, double = results["f32"], results["f64"]
    assert single["status"] == double["status"] == "converged"
    for name, reference in double["channels"].items():
        mine = single["channels"][name]
        scale = reference["omega_amplitude"]
        if scale > 0.1:
            assert mine["omega_amplitude"] == pytest.approx(scale, rel=1e-3), name
        for line in set(mine["lines"]) & set(reference["lines"]):
            assert abs(mine["lines"][line] - reference["lines"][line]) <= 1e-3 * max(scale, reference["lines"][line])


# 5: a failed configuration's channels are NaN


def test_failed_configurations_are_nan_in_the_dataset_and_the_file(tmp_path, mwa):
    unstable = P.replace(wheel=dataclasses.replace(P.wheel, bracket_mass=1e-6))
    ds = simulate([P, unstable, LOW], t_end=0.005, record_dofs=True)
    assert list(ds.status.values) == [mk.Status.CONVERGED, mk.Status.NON_FINITE, mk.Status.SCREENED]
    assert np.isfinite(ds.channels.values[0]).all()
    for name in ("channels", "dofs", "velocities", "accelerations"):
        assert np.isnan(ds[name].values[1:]).all(), name  # frozen mid-way and never run: no zeros left
    config = tmp_path / "low.toml"
    config.write_text("[operation]\npreload = 1.5\n")
    out = tmp_path / "low.nc"
    code, text, _ = mwa(
        "simulate", "--paper", "--config", config, "--t-end", "0.005", "--settle", "0", "--json", "-o", out
    )
    assert code == 1
    summary = json.loads(text)["configs"][0]
    assert summary["channels"]["bearing_Fy"]["rms"] is None and summary["contact_lost"]
    assert np.isnan(read_dataset(out).channels.values).all()


# 6: one validation, one physical screen, lost contacts said everywhere


def test_one_physical_screen_serves_the_study_the_api_and_the_commands(tmp_path, mwa):
    huge = mk.parameters_from_toml(HUGE_WAVE, base=P)
    design = Design([P, LOW, huge], {}, {}, {}, None, {})
    found = screen(design)
    direct = physical_screen([P, LOW, huge])
    assert sorted(found) == [1, 2] and direct.reasons == found and direct.contact_lost == {1}
    assert found[1].startswith(
        "12 balls lose contact at the static equilibrium under gravity: "
        "operation.preload = 1.5 N is too low for the weight"
    )
    assert found[2].startswith("the waviness is too large for the contacts")
    # simulate(): the same reasons, the configurations not run
    ds = simulate([P, LOW, huge], t_end=0.002)
    assert list(ds.status.values) == [mk.Status.CONVERGED, mk.Status.SCREENED, mk.Status.SCREENED]
    assert [str(s) for s in ds.screen.values] == ["", found[1], found[2]]
    assert str(ds.status_message.values[1]) == f"fails the physical screen: {found[1]} (allow_contact_loss runs it)"
    assert list(ds.contact_lost.values) == [False, True, False] and ds.attrs["configs_with_contact_loss"] == 1
    # mwa bearing, mwa simulate, mwa campbell: the same screen, exit code 1 (the same wheels: the paper's case)
    wavy, low = tmp_path / "wavy.toml", tmp_path / "low.toml"
    wavy.write_text(HUGE_WAVE)
    low.write_text("[operation]\npreload = 1.5\n")
    code, out, _ = mwa("bearing", "--paper", "--config", wavy, "--json")
    report = json.loads(out)
    assert code == 1 and report["screen"] == found[2] and report["status"] == f"fails the physical screen: {found[2]}"
    code, out, _ = mwa("simulate", "--paper", "--config", low, "--t-end", "0.005", "--settle", "0")
    assert code == 1 and f"fails the physical screen: {found[1]}" in out
    code, out, _ = mwa("campbell", "--paper", "--config", low, "--speeds", "5000", "--json")
    assert code == 1 and json.loads(out)["screen"] == [{"speed_rpm": 5000.0, "reason": found[1], "contact_lost": True}]
    code, out, _ = mwa("campbell", "--paper", "--config", low, "--speeds", "5000", "--allow-contact-loss")
    assert code == 0 and f"physical screen at 5000 rpm: {found[1]}" in out


def test_lost_contacts_run_when_allowed_and_say_so_in_every_output(tmp_path, mwa):
    low = tmp_path / "low.toml"
    low.write_text("[operation]\npreload = 1.5\n")
    argv = ["simulate", "--paper", "--config", low, "--t-end", "0.005", "--settle", "0", "--allow-contact-loss"]
    code, out, err = mwa(*argv, "-o", tmp_path / "low.nc")
    assert code == 0 and "balls lost contact during the run" in out and "physical screen (allowed" in out
    ds = read_dataset(tmp_path / "low.nc")
    assert int(ds.status[0]) == 0 and int(ds.balls_lost_contact[0]) == 12 and bool(ds.contact_lost[0])
    assert ds.attrs["allow_contact_loss"] == 1 and ds.attrs["configs_with_contact_loss"] == 1
    code, out, _ = mwa(*argv, "--json")
    summary = json.loads(out)
    assert code == 0 and summary["allow_contact_loss"] and summary["configs"][0]["balls_lost_contact"] == 12
    assert summary["configs"][0]["contact_lost"] and summary["configs"][0]["screen"].startswith("12 balls lose")


def test_dt_zero_is_an_error_not_the_default_step(mwa):
    code, _, err = mwa("simulate", "--dt", "0")
    one_line_error(err, code, "--dt = 0.0 s is out of range: must be finite and > 0")
    code, _, err = mwa("simulate", "--dt", "3e-5", "--t-end", "0.01")  # 1/dt = 33 kHz: 10 kHz no divisor
    one_line_error(err, code, "--sample-rate = 10000.0 Hz must divide 1/dt = 33333.3 Hz")


# 11: sizes limited before anything is built


def test_sizes_are_limited_before_anything_is_built(tmp_path, inputs_text, mwa, write_study):
    random = inputs_text.split("[design]")[0] + (
        '[design]\nkind = "random"\nn = 4\n[[design.input]]\npath = '
        '"operation.preload"\ndistribution = {kind = "uniform", low = 60.0, high = 90.0}\n'
    )
    study = write_study(random, "random.toml")
    started = time.perf_counter()
    code, _, err = mwa("run", study, "--n", "100000000", "-o", tmp_path / "r.nc")
    one_line_error(
        err,
        code,
        "--n = 100000000: the random design would have 100000000 configurations, more than the "
        "limit of 1000000 (MAX_CONFIGS)",
    )
    with pytest.raises(
        ValueError, match=r"linspace\[2\] = 100000000 is out of range: must be an integer in \[1, 1000000\]"
    ):
        parse_study(inputs_text.replace("values = [3000.0, 4000.0, 5000.0]", "linspace = [0.0, 5000.0, 100000000]"))
    grid = inputs_text + '[[design.input]]\npath = "operation.preload"\nlinspace = [60.0, 90.0, 1000000]\n'
    with pytest.raises(ValueError, match=r"design: makes 3000000 configurations: more than the limit of 1000000"):
        parse_study(grid)
    code, _, err = mwa("campbell", "--speeds", "0:5000:100000000")
    one_line_error(err, code, "--speeds '0:5000:100000000': 100000000 speeds is more than the limit of 10000")
    with pytest.raises(
        ValueError, match=r"campbell.speeds\[2\] = 100000000 is out of range: must be an integer in \[2, 10000\]"
    ):
        parse_study(inputs_text.split("[design]")[0] + "[campbell]\nspeeds = [0.0, 5000.0, 100000000]\n")
    wavy = inputs_text.split("[design]")[0] + (
        '[design]\nkind = "random"\nn = 2\n[[design.waviness]]\nsurface = '
        '"inner_radial"\ncount = 1\norders = [2, 1000000000]\n'
        'amplitude = {kind = "uniform", low = 1e-9, high = 1e-8}\n'
    )
    with pytest.raises(ValueError, match=r"orders\[1\] = 1000000000 is out of range: must be an integer in \[2, 500\]"):
        parse_study(wavy)
    with pytest.raises(ValueError, match=r"order = 1000000000 is out of range: must be <= 500 \(MAX_WAVINESS_ORDER"):
        mk.Harmonic(10**9, 1e-8)
    assert time.perf_counter() - started < 10  # refused, not built


def test_a_simulation_is_limited_in_memory_and_chunks():
    with pytest.raises(ValueError, match=r"chunk_samples = 0 is out of range: must be an integer >= 1"):
        simulate(t_end=0.01, chunk_samples=0)  # looped forever
    with pytest.raises(
        ValueError,
        match=r"is 100000000 samples x 100 configurations of the channels: 74\d GiB, "
        r"more than the memory budget of 4 GiB \(MEMORY_BUDGET\)",
    ):
        simulate(speed_rpm=np.full(100, 5000.0), t_end=1e4)
    every, n_samples = check_time_settings(0.5, 5e-5, 10_000.0, n_configs=1024)
    assert (every, n_samples) == (2, 5000) and 1024 * 5000 * 10 * 8 < MEMORY_BUDGET  # a realistic batch fits


# 14: a Dask cluster that goes away


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_worker(address, path=None):
    """A worker process (no nanny: once killed it stays dead; ``path`` on its PYTHONPATH) that has joined
    the scheduler at ``address``."""
    from distributed import Client

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(path or ""), os.environ.get("PYTHONPATH")])))
    worker = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny", "--nthreads", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    with Client(address, timeout=60) as client:
        client.wait_for_workers(1, timeout=60)
    return worker


# a chunk that kills its worker once another chunk has finished (as a machine that goes away would): a
# module of its own, importable by the worker (Dask pickles the tasks by reference)
DYING_CHUNK = """
import os, time
import numpy as np
import xarray as xr

MARKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "first-done")


def run_chunk(spec, params, indices, arch=None):
    if os.path.exists(MARKER):
        time.sleep(2.0)  # the first result, held by this worker, reaches the client before the worker dies
        os._exit(1)
    open(MARKER, "w").close()
    return xr.Dataset({"x": ("config", np.ones(len(indices)))}, coords={"config": indices})
"""


@pytest.mark.slow
def test_when_every_worker_dies_the_run_stops_with_one_line_and_keeps_its_parts(
    tmp_path, monkeypatch, inputs_text, write_study, mwa
):
    from distributed import LocalCluster

    code_path = tmp_path / "code"
    code_path.mkdir()
    (code_path / "mwa_dying_chunk.py").write_text(DYING_CHUNK)
    monkeypatch.syspath_prepend(str(code_path))
    import mwa_dying_chunk

    study = write_study(inputs_text, "s.toml")
    out = tmp_path / "out.nc"
    monkeypatch.setattr(_run, "run_chunk", mwa_dying_chunk.run_chunk)
    monkeypatch.setattr(_execute, "NO_WORKER_TIMEOUT", 2.0)
    with LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:  # its scheduler on tcp
        worker = _start_worker(cluster.scheduler_address, code_path)
        try:
            started = time.perf_counter()
            code, _, err = mwa("run", study, "-o", out, "--scheduler", cluster.scheduler_address, "--no-progress")
            elapsed = time.perf_counter() - started
        finally:
            worker.kill()
            worker.wait()
    parts = tmp_path / "out.nc.parts"
    one_line_error(
        err,
        code,
        f"--scheduler {cluster.scheduler_address}: no worker for 2 s (every worker died, or "
        f"none joined): 2 of 3 chunks not run; the finished chunks are kept in {parts}, "
        "add --resume to continue",
    )
    assert elapsed < 60 and len(list(parts.glob("part_*.nc"))) == 1
    assert not out.exists() and not (tmp_path / "out.nc.lock").exists()


@pytest.mark.slow
def test_a_killed_scheduler_stops_the_run_with_one_line():
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--dashboard-address",
            ":0",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = _start_worker(address)
    got = []
    try:
        with pytest.raises(ExecutorLost) as info:
            for chunk, _ in run_dask(time.sleep, [(k, (0.5,)) for k in range(6)], scheduler=address):
                got.append(chunk)
                if len(got) == 2:
                    started = time.perf_counter()
                    os.kill(scheduler.pid, signal.SIGKILL)
        elapsed = time.perf_counter() - started
    finally:
        for proc in (worker, scheduler):
            proc.kill()
            proc.wait()
    assert str(info.value) == (
        f"scheduler {address}: lost the connection to the scheduler (killed, or the network): 4 of 6 chunks not run"
    )
    assert len(got) == 2 and elapsed < 30


# 15: one line where a traceback was


def test_unreadable_datasets_and_unwritable_places_are_one_line(tmp_path, monkeypatch, mwa):
    text = tmp_path / "notes.nc"
    text.write_text("not a netcdf file\n")
    truncated = tmp_path / "cut.nc"
    whole = write_dataset(xr.Dataset({"x": ("config", np.arange(1000.0))}), tmp_path / "whole.nc")
    truncated.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    for path in (text, truncated):
        code, _, err = mwa("info", path)
        one_line_error(err, code, f"{path}: not a readable NetCDF dataset (truncated, damaged or another format)")
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o555)
    real = tempfile.TemporaryFile

    def refused(*args, dir=None, **kwargs):  # root writes anywhere: the read-only file system, as EROFS says
        if dir is not None and str(dir).startswith(str(read_only)):
            raise OSError(errno.EROFS, "Read-only file system", str(dir))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "TemporaryFile", refused)
    real_mkstemp = tempfile.mkstemp

    def refused_mkstemp(*args, dir=None, **kwargs):
        if dir is not None and str(dir).startswith(str(read_only)):
            raise OSError(errno.EROFS, "Read-only file system", str(dir))
        return real_mkstemp(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", refused_mkstemp)
    with pytest.raises(OSError) as info:  # a writer names the file meant, not its temporary name
        write_dataset(xr.Dataset({"x": ("config", [1.0])}), read_only / "x.nc")
    assert cli.error_message(info.value) == f"cannot write {read_only / 'x.nc'} (Read-only file system)"
    code, _, err = mwa("simulate", "--t-end", "0.01", "--settle", "0", "-o", read_only / "x.nc")
    one_line_error(err, code, f"-o {read_only / 'x.nc'}: cannot write there ({read_only}:")
    assert "simulate:" not in err  # refused before the run
    assert (
        cli.error_message(PermissionError(errno.EACCES, "Permission denied", "/x/out.nc"))
        == "/x/out.nc: Permission denied"
    )

    def exhausted(args):
        raise MemoryError("Unable to allocate 8.00 TiB for an array with shape (1099511627776,)")

    monkeypatch.setitem(cli._COMMANDS, "config", exhausted)
    code, _, err = mwa("config", "--dump")
    one_line_error(err, code, "out of memory (Unable to allocate")


def test_toml_files_errors_name_the_file_and_a_byte_order_mark_is_read(tmp_path, inputs_text, mwa, write_study):
    bad, deep, bom, binary = (tmp_path / f"{n}.toml" for n in ("bad", "deep", "bom", "binary"))
    bad.write_text("[operation\npreload = 50.0\n")
    deep.write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
    bom.write_bytes("\ufeff[operation]\npreload = 60.0\n".encode())
    binary.write_bytes(b"\xff\xfe\x00[operation]")
    for path, message in (
        (bad, "invalid TOML"),
        (deep, "invalid TOML: nested too deeply"),
        (binary, "not a UTF-8 text file"),
    ):
        code, _, err = mwa("bearing", "--config", path)
        one_line_error(err, code, f"{path}: {message}")
    assert mk.load_parameters(bom).operation.preload == 60.0
    study = tmp_path / "study.toml"
    study.write_bytes(("\ufeff" + inputs_text).encode())
    assert mk.study.load_study(str(study)).name == "inputs"
    deep_study = write_study(inputs_text + "x = " + "[" * 50_000 + "]" * 50_000 + "\n", "deep_study.toml")
    code, _, err = mwa("run", deep_study)
    one_line_error(err, code, f"{deep_study}: not valid TOML: nested too deeply")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--t-end", "0"], "--t-end = 0.0 s is out of range: must be finite and > 0"),
        (["simulate", "--speed", "1,-5"], "--speed = -5 rpm is out of range: must be in [0, 100000] rpm"),
        (["simulate", "--speed", "0:5000"], "--speed '0:5000' is invalid: use A:B:N"),
        (["simulate", "--settle", "0.6"], "--settle = 0.6 s is out of range: must be in [0, --t-end = 0.5 s)"),
    ],
)
def test_simulate_errors_name_the_option_given(argv, message, mwa):
    code, _, err = mwa(*argv)
    one_line_error(err, code, message)

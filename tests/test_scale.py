"""Scale and robustness: hostile inputs, failure isolation, checkpoints and resume after a kill,
Dask workers, the GPU path."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mwa_kernels.io import read_dataset
from mwa_kernels.study import parse_study, prepare_design, run_study, run_study_to_file

SETTINGS = """
[study]
name = "{name}"
wheel = "paper"
chunk_size = {chunk}
[simulation]
t_end = {t_end}
settle = 0.05
[spectrum]
max_frequency = 600.0
natural_frequencies = false
"""
VALID = ["{operation = {speed_rpm = 3000.0}}", "{operation = {speed_rpm = 5000.0}}", "{operation = {preload = 60.0}}"]
HOSTILE = [
    ("{bearing = {n_balls = 0}}", "bearing.n_balls = 0 is out of range"),
    ("{wheel = {flywheel_mass = -5.2}}", "wheel.flywheel_mass = -5.2 kg is out of range"),
    ("{waviness = {inner_radial = [{order = 2, amplitude = nan, phase = 0.0}]}}", "amplitude = nan m is not finite"),
    ("{operation = {speed_rpm = 1e9}}", "operation.speed_rpm = 1000000000 rpm is out of range"),
    ("{bearing = {contact_angle_deg = 50.0}}", "bearing.contact_angle_deg = 50 deg is out of range"),
    ("{operation = {preload = 0.5}}", "too low for the weight"),
    ("{waviness = {inner_radial = [{order = 2, amplitude = 3e-5, phase = 0.0}]}}", "the waviness opens contacts"),
]
# valid parameters that fail numerically: a 1 mg bracket on its 1e9 N/m spring is far past RK4's stability limit
UNSTABLE = "{wheel = {bracket_mass = 1e-6}}"


def _list_study(configs, name="hostile", chunk=4, t_end=0.2):
    tables = "\n".join("[[design.config]]\n" + _inline_to_toml(c) for c in configs)
    return SETTINGS.format(name=name, chunk=chunk, t_end=t_end) + '[design]\nkind = "list"\n' + tables


def _inline_to_toml(inline: str) -> str:
    # '{section = {key = value}}' -> 'section = {key = value}' inside a [[design.config]] table
    return inline.strip()[1:-1].strip() + "\n"


def test_hostile_inputs_are_all_reported_before_anything_runs():
    spec = parse_study(_list_study(VALID[:1] + [h for h, _ in HOSTILE] + VALID[1:]))
    with pytest.raises(ValueError) as info:
        prepare_design(spec)
    text = str(info.value)
    assert text.startswith(f"{len(HOSTILE)} of {len(HOSTILE) + 3} configurations are invalid (nothing was run")
    for k, (_, message) in enumerate(HOSTILE):
        line = [l for l in text.splitlines() if l.startswith(f"  config {k + 1}:")]
        assert line and message in line[0], (k, message, text)


def test_skipped_and_failing_configurations_are_flagged_and_masked_and_the_others_do_not_change(
    tmp_path, without_created
):
    mixed = VALID[:1] + [h for h, _ in HOSTILE[:2]] + [UNSTABLE] + [h for h, _ in HOSTILE[5:]] + VALID[1:]
    spec = parse_study(_list_study(mixed))
    ds = run_study(spec, design=prepare_design(spec, skip_invalid=True))
    alone = run_study(parse_study(_list_study(VALID, chunk=2)))
    status = ds.status.values
    assert list(status) == [0, 7, 7, 4, 7, 7, 0, 0]
    assert "invalid configuration, skipped: bearing.n_balls = 0" in str(ds.status_message.values[1])
    assert "non-finite" in str(ds.status_message.values[3])
    assert np.isnan(ds.peak_amplitude.values[status != 0]).all() and np.isnan(ds.spectrum.values[status != 0]).all()
    for name in ("spectrum", "peak_amplitude", "rms"):  # bit for bit what they are without the others beside them
        np.testing.assert_array_equal(ds[name].values[status == 0], alone[name].values)
    # the same through checkpoints: parts of 2 valid configurations, invalid ones between and after them
    path = run_study_to_file(
        spec.with_settings(chunk_size=2), tmp_path / "mixed.nc", design=prepare_design(spec, skip_invalid=True)
    )
    xr.testing.assert_identical(without_created(read_dataset(path)), without_created(ds))


@pytest.fixture(scope="module")
def study_text():
    grid = (
        '[design]\nkind = "grid"\n[[design.input]]\npath = "operation.speed_rpm"\n'
        "values = [2000.0, 3000.0, 4000.0, 5000.0, 4500.0, 3500.0]\n"
    )
    return SETTINGS.format(name="resume", chunk=1, t_end=1.0) + grid


@pytest.fixture(scope="module")
def uninterrupted(study_text):
    return run_study(parse_study(study_text))


@pytest.mark.slow
def test_a_run_killed_mid_way_resumes_to_the_uninterrupted_result(
    tmp_path, study_text, uninterrupted, without_created, write_study
):
    study = write_study(study_text, "resume.toml")
    out = tmp_path / "out.nc"
    parts = tmp_path / "out.nc.parts"
    command = [sys.executable, "-m", "mwa_kernels.cli", "run", str(study), "-o", str(out), "--no-progress"]
    run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not list(parts.glob("part_*.nc")) and time.time() < deadline and run.poll() is None:
        time.sleep(0.02)
    os.kill(run.pid, signal.SIGKILL)
    run.wait()
    done = sorted(p.name for p in parts.glob("part_*.nc"))
    assert 1 <= len(done) < 6 and not out.exists(), done  # really interrupted, and no half result
    # without --resume the checkpoint is not overwritten
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 2 and "add --resume to continue it" in again.stderr
    resumed = subprocess.run(command + ["--resume"], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    xr.testing.assert_identical(without_created(read_dataset(out)), without_created(uninterrupted))
    assert not parts.exists()


def test_resume_refuses_another_study(tmp_path, study_text):
    spec = parse_study(study_text)
    out = tmp_path / "x.nc"
    (tmp_path / "x.nc.parts").mkdir()
    (tmp_path / "x.nc.parts" / "manifest.json").write_text('{"fingerprint": "other", "n_chunks": 6, "parts": {}}')
    # a finished part of that study: a folder with none holds nothing to keep (tests/test_faults_study.py)
    (tmp_path / "x.nc.parts" / "part_00000.nc").write_bytes(b"a part of the other study")
    with pytest.raises(ValueError, match="belongs to another study"):
        run_study_to_file(spec, out, resume=True)


@pytest.mark.slow
def test_dask_workers_give_the_same_dataset_bit_for_bit(tmp_path, study_text, uninterrupted, without_created):
    spec = parse_study(study_text).with_settings(chunk_size=4)  # other chunks, on two worker processes
    path = run_study_to_file(spec, tmp_path / "dask.nc", workers=2)
    xr.testing.assert_identical(without_created(read_dataset(path)), without_created(uninterrupted))


def _cuda_available() -> bool:
    probe = "import taichi as ti\nti.init(arch=ti.cuda)\nassert ti.lang.impl.current_cfg().arch == ti.cuda\n"
    script = Path(os.environ.get("TMPDIR", "/tmp")) / "mwa_cuda_probe.py"
    script.write_text(probe)
    return subprocess.run([sys.executable, str(script)], capture_output=True).returncode == 0


@pytest.mark.skipif(_cuda_available(), reason="a CUDA device is present")
def test_asking_for_a_missing_gpu_is_an_error_not_a_silent_cpu_run(tmp_path, study_text, write_study):
    study = write_study(study_text, "gpu.toml")
    run = subprocess.run(
        [sys.executable, "-m", "mwa_kernels.cli", "run", str(study), "-o", str(tmp_path / "g.nc"), "--arch", "cuda"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and "arch = 'cuda': no cuda device is available here" in run.stderr


@pytest.mark.skipif(not _cuda_available(), reason="no CUDA device on this machine")
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_gpu_runs_the_same_kernels(tmp_path, precision, study_text, write_study):
    # a fresh process per precision: Taichi's runtime is process-wide
    study = write_study(study_text, "gpu.toml")
    env = dict(os.environ, MWA_PRECISION=precision)
    out = tmp_path / f"gpu_{precision}.nc"
    run = subprocess.run(
        [sys.executable, "-m", "mwa_kernels.cli", "run", str(study), "-o", str(out), "--arch", "cuda", "--no-progress"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    gpu = read_dataset(out)
    cpu = run_study(parse_study(study_text))
    tolerance = 1e-6 if precision == "f64" else 1e-2
    big = cpu.peak_amplitude.values > 1e-2
    np.testing.assert_allclose(gpu.peak_amplitude.values[big], cpu.peak_amplitude.values[big], rtol=tolerance)


def _dying_chunk(marker, *args):
    """A chunk whose worker process dies the first time it is tried (as a killed machine would)."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    from mwa_kernels.study import run_chunk

    return run_chunk(*args)


@pytest.mark.slow
def test_a_worker_that_dies_loses_only_its_chunk_which_is_retried(tmp_path, study_text, uninterrupted):
    import cloudpickle

    from mwa_kernels.study import build_design, resolve_catalogue
    from mwa_kernels.study._execute import run_dask

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import the tests
    spec = parse_study(study_text)
    design = build_design(spec)
    spec = resolve_catalogue(spec, design)  # the study-wide catalogue a run's chunks share
    marker = str(tmp_path / "died-once")
    tasks = [(k, (marker, spec, [design.params[k]], [k], None)) for k in range(len(design.params))]
    results = dict(run_dask(_dying_chunk, tasks, workers=1))
    assert os.path.exists(marker) and sorted(results) == list(range(len(design.params)))
    for k, ds in results.items():
        np.testing.assert_array_equal(ds.peak_amplitude.values, uninterrupted.peak_amplitude.values[[k]])

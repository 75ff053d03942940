"""Fault injection on small studies: runs killed, interrupted and run twice at once; parts and
manifests truncated or corrupted; finished files of other studies and settings; hostile names,
seeds, executor settings and random draws. Every fault is a one-line error naming what to do, or is
repaired; no finished part is lost."""

import functools
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import mwa_kernels
from mwa_kernels.cli import main
from mwa_kernels.io import read_dataset, write_dataset
from mwa_kernels.study import _execute, _lock, _store, build_design, parse_study, run_study_to_file


def _stopping_after(count):
    """A serial executor interrupted (as by Ctrl-C) once ``count`` chunks are done."""

    def run(function, tasks):
        for done, (chunk, args) in enumerate(tasks):
            if done == count:
                raise KeyboardInterrupt
            yield chunk, function(*args)

    return run


def _counting(calls):
    """The serial executor, recording which chunks it ran."""

    def run(function, tasks):
        for chunk, args in tasks:
            calls.append(chunk)
            yield chunk, function(*args)

    return run


def _interrupted(monkeypatch, out, text, done=2):
    """The parts of a run of the study ``text`` interrupted after ``done`` chunks."""
    monkeypatch.setattr(_execute, "run_serial", _stopping_after(done))
    with pytest.raises(KeyboardInterrupt):
        run_study_to_file(parse_study(text), out)
    monkeypatch.undo()
    parts = out.with_name(out.name + ".parts")
    assert len(list(parts.glob("part_*.nc"))) == done and not out.exists()
    assert not out.with_name(out.name + ".lock").exists()  # released on KeyboardInterrupt
    return parts


@pytest.fixture(scope="session")
def faults_text(small_study):
    """``faults_text(seed=0, speeds=...)``: this module's study, the shared small study (conftest.py)
    named "faults"."""
    return functools.partial(small_study, "faults", seed=0)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, faults_text):
    return read_dataset(run_study_to_file(parse_study(faults_text()), tmp_path_factory.mktemp("ref") / "ref.nc"))


# 1, 13: random designs


_WAVY = (
    '[design]\nkind = "random"\nn = 8\n[[design.waviness]]\nsurface = "inner_radial"\ncount = 1\n'
    'orders = [2, 6]\namplitude = {kind = "uniform", low = 1e-9, high = 1e-8}\n'
)


def test_a_waviness_only_monte_carlo_runs_n_wheels(tmp_path, capsys, faults_text, write_study):
    spec = parse_study(faults_text().split("[design]")[0] + _WAVY)
    design = build_design(spec)
    assert len(design.params) == 8 and design.harmonics["inner_radial"][1].shape == (8, 1)
    amplitudes = [p.waviness.inner_radial[0].amplitude for p in design.params]
    assert len(set(amplitudes)) == 8 and amplitudes == list(design.harmonics["inner_radial"][1][:, 0])
    assert len(build_design(spec.with_settings(n=5)).params) == 5
    study = write_study(faults_text().split("[design]")[0] + _WAVY, "wavy.toml")
    assert main(["run", str(study), "-o", str(tmp_path / "w.nc"), "--n", "2", "--no-progress"]) == 0
    assert "2 of 2 configurations ok" in capsys.readouterr().out


def test_an_invalid_random_draw_is_an_invalid_configuration_like_any_other(tmp_path, capsys, faults_text, write_study):
    body = (
        '[design]\nkind = "random"\nn = 6\n[[design.waviness]]\nsurface = "inner_radial"\ncount = 1\n'
        'orders = [2, 6]\namplitude = {kind = "normal", mean = 0.0, std = 5e-9}\n'
    )
    text = faults_text().split("[design]")[0] + body
    with pytest.raises(ValueError) as info:
        build_design(parse_study(text))
    design = build_design(parse_study(text), skip_invalid=True)
    drawn = design.harmonics["inner_radial"][1][:, 0]
    assert sorted(design.invalid) == [c for c in range(6) if drawn[c] < 0] and 0 < len(design.invalid) < 6
    for c, reason in design.invalid.items():
        assert f"  config {c}: design.waviness[0] (inner_radial order " in str(info.value)
        assert reason.endswith(f"drawn amplitude = {float(drawn[c])!r} m is out of range: must be >= 0 m")
    # a random input is checked the same way, naming its parameter path
    body = (
        '[design]\nkind = "random"\nn = 6\n[[design.input]]\npath = "waviness.inner_radial.amplitude"\n'
        'distribution = {kind = "normal", mean = 0.0, std = 5e-9}\n'
    )
    inputs = build_design(parse_study(faults_text().split("[design]")[0] + body), skip_invalid=True)
    assert inputs.invalid and all(r.startswith("waviness.inner_radial.amplitude = -") for r in inputs.invalid.values())
    # and --skip-invalid runs the others
    study = write_study(text.replace("n = 6", "n = 3"), "draws.toml")
    assert main(["run", str(study), "-o", str(tmp_path / "d.nc"), "--no-progress"]) == 2
    assert "configurations are invalid (nothing was run" in capsys.readouterr().err
    # some configurations skipped: the run says how many by reason and exits 3
    assert main(["run", str(study), "-o", str(tmp_path / "d.nc"), "--no-progress", "--skip-invalid"]) == 3
    status = read_dataset(tmp_path / "d.nc").status.values
    assert sorted(np.nonzero(status == 7)[0]) == sorted(
        build_design(parse_study(text.replace("n = 6", "n = 3")), skip_invalid=True).invalid
    )


# 12, 16: seeds and names


@pytest.mark.parametrize("seed", [2**64 + 1, 2**63, -1, 10**400])
def test_a_seed_out_of_range_is_refused_when_the_study_is_read(seed, faults_text):
    with pytest.raises(ValueError, match=rf"^s\.toml: study\.seed = {seed} is out of range"):
        parse_study(faults_text(seed=seed), "s.toml")
    with pytest.raises(ValueError, match=rf"^seed = {seed} is out of range"):
        parse_study(faults_text()).with_settings(seed=seed)


def test_the_largest_seed_is_drawn_and_stored(tmp_path, capsys, faults_text, write_study):
    largest = 2**63 - 1
    for kind in ("random", "sobol"):
        body = f'[design]\nkind = "{kind}"\nn = 2\n[[design.input]]\npath = "operation.preload"\n' + (
            'distribution = {kind = "uniform", low = 60.0, high = 90.0}\n'
            if kind == "random"
            else 'bounds = [60.0, 90.0]\n[[design.input]]\npath = "operation.speed_rpm"\nbounds = [3000.0, 5000.0]\n'
        )
        design = build_design(parse_study(faults_text(seed=largest).split("[design]")[0] + body))
        back = read_dataset(write_dataset(xr.Dataset(attrs=design.attrs), tmp_path / f"{kind}.nc"))
        assert back.attrs["seed"] == largest
    study = write_study(faults_text(), "s.toml")
    assert main(["run", str(study), "-o", str(tmp_path / "s.nc"), "--seed", str(2**64 + 1)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--seed = 18446744073709551617 is out of range" in err
    assert not list(tmp_path.glob("s.nc*"))


@pytest.mark.parametrize("name", ["../ESCAPED", "/srv/absolute", "a/b", "a\\b", ".hidden", "", "two words", 3])
def test_a_study_name_is_a_name_not_a_path(name, faults_text):
    text = faults_text().replace('name = "faults"', f"name = {json.dumps(name)}")
    with pytest.raises(ValueError, match=r"^s\.toml: study\.name = .* must be a name \(letters, digits"):
        parse_study(text, "s.toml")


def test_names_with_dots_dashes_and_underscores_are_names(faults_text):
    assert parse_study(faults_text().replace('name = "faults"', 'name = "fig_22-23.v2"')).name == "fig_22-23.v2"


# 10: validation before anything is made


def test_bad_executor_settings_leave_nothing_behind(tmp_path, capsys, monkeypatch, faults_text, write_study):
    study = write_study(faults_text(), "x.toml")
    out = tmp_path / "x.nc"
    for option in (
        ["--scheduler", "notaurl"],
        ["--scheduler", "tcp://host:99999"],
        ["--workers", "0"],
        ["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"],
    ):
        assert main(["run", str(study), "-o", str(out), *option]) == 2, option
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"mwa: error: {option[0]}"), err
    with pytest.raises(ValueError, match="scheduler = 'notaurl' is not a scheduler address"):
        run_study_to_file(parse_study(faults_text()), out, scheduler="notaurl")

    def failing(function, tasks):  # an executor that fails as it starts (no cluster), before any chunk
        raise RuntimeError("no cluster")
        yield

    monkeypatch.setattr(_execute, "run_serial", failing)
    with pytest.raises(RuntimeError, match="no cluster"):
        run_study_to_file(parse_study(faults_text()), out)
    with pytest.raises(RuntimeError, match="no cluster"):
        run_study_to_file(parse_study(faults_text()), tmp_path / "new" / "folder" / "x.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.toml"]  # no parts folder, no lock, no file, no folder


# 2, 17: a resume is the same computation


def test_resume_keeps_a_finished_file_only_when_it_is_this_computations(
    tmp_path, monkeypatch, capsys, reference, faults_text, without_created, write_study
):
    out = tmp_path / "out.nc"
    run_study_to_file(parse_study(faults_text()), out)
    stamp = out.stat().st_mtime_ns
    assert run_study_to_file(parse_study(faults_text()), out, resume=True) == out and out.stat().st_mtime_ns == stamp
    xr.testing.assert_identical(without_created(read_dataset(out)), without_created(reference))
    assert json.loads(reference.attrs["study_fingerprint_items"])["precision"] == "f64"
    refusals = [
        (lambda: parse_study(faults_text()).with_settings(seed=7), "seed 0 there, 7 here"),
        (lambda: parse_study(faults_text(speeds=[3000.0, 4000.0, 4500.0])), "the study file's text"),
        (lambda: parse_study(faults_text(speeds=[3000.0, 4000.0])), "configurations 3 there, 2 here"),
    ]
    for spec, what in refusals:
        with pytest.raises(
            ValueError,
            match=rf"^output {out}: resume=True found the finished result of another study or "
            rf"settings \(differs: .*{what}.*\): choose another output,",
        ):
            run_study_to_file(spec(), out, resume=True)
    # the command line names its flags
    study = write_study(faults_text(), "s.toml")
    assert main(["run", str(study), "-o", str(out), "--resume", "--seed", "7", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"-o {out}: --resume found the finished result of another study or settings (differs: " in err
    assert "seed 0 there, 7 here): choose another -o, or delete the file" in err
    with monkeypatch.context() as m:
        m.setattr(_store, "runtime_settings", lambda arch=None: ("cpu", "f32"))
        with pytest.raises(ValueError, match="differs: precision 'f64' there, 'f32' here"):
            run_study_to_file(parse_study(faults_text()), out, resume=True)
    with monkeypatch.context() as m:
        m.setattr(_store, "runtime_settings", lambda arch=None: ("cuda", "f64"))
        with pytest.raises(ValueError, match="differs: arch 'cpu' there, 'cuda' here"):
            run_study_to_file(parse_study(faults_text()), out, resume=True)
    with monkeypatch.context() as m:
        m.setattr(mwa_kernels._version, "__version__", "99.0")
        m.setattr(_store, "_git_commit", lambda: "0123abc")
        with pytest.raises(
            ValueError, match="git_commit '.*' there, '0123abc' here; package_version '0.1.0' there, '99.0' here"
        ):
            run_study_to_file(parse_study(faults_text()), out, resume=True)
    assert out.stat().st_mtime_ns == stamp  # the finished file is left as it was
    other = write_dataset(xr.Dataset({"x": ("config", [1.0])}), tmp_path / "other.nc")
    with pytest.raises(ValueError, match="it has no study fingerprint"):
        run_study_to_file(parse_study(faults_text()), other, resume=True)
    (tmp_path / "junk.nc").write_bytes(b"not a netcdf file")
    with pytest.raises(
        ValueError, match=rf"^output {tmp_path / 'junk.nc'}: resume=True found a file that cannot be read"
    ):
        run_study_to_file(parse_study(faults_text()), tmp_path / "junk.nc", resume=True)
    assert main(["run", str(study), "-o", str(tmp_path / "junk.nc"), "--resume", "--no-progress"]) == 2
    assert f"-o {tmp_path / 'junk.nc'}: --resume found a file that cannot be read" in capsys.readouterr().err


def test_resume_refuses_parts_of_other_settings_and_interrupts_keep_the_parts(
    tmp_path, monkeypatch, capsys, reference, faults_text, without_created, write_study
):
    out = tmp_path / "out.nc"
    parts = _interrupted(monkeypatch, out, faults_text())
    with monkeypatch.context() as m:
        m.setattr(_store, "runtime_settings", lambda arch=None: ("cpu", "f32"))
        with pytest.raises(
            ValueError,
            match=rf"^{parts} belongs to another study or settings \(differs: precision "
            r"'f64' there, 'f32' here\)",
        ):
            run_study_to_file(parse_study(faults_text()), out, resume=True)
    with pytest.raises(ValueError, match=r"differs: chunk_size 1 there, 2 here; chunks 3 there, 2 here"):
        run_study_to_file(parse_study(faults_text()).with_settings(chunk_size=2), out, resume=True)
    with pytest.raises(FileExistsError, match="holds the parts of an interrupted run: add resume=True to continue it"):
        run_study_to_file(parse_study(faults_text()), out)
    study = write_study(faults_text(), "s.toml")
    assert main(["run", str(study), "-o", str(out), "--no-progress"]) == 2
    assert "holds the parts of an interrupted run: add --resume to continue it" in capsys.readouterr().err
    # Ctrl-C through the command line: one line, the lock released, the parts kept
    monkeypatch.setattr(_execute, "run_serial", _stopping_after(0))
    assert main(["run", str(study), "-o", str(out), "--resume", "--no-progress"]) == 130
    assert f"mwa: interrupted: the finished chunks are kept in {parts}, add --resume" in capsys.readouterr().err
    assert len(list(parts.glob("part_*.nc"))) == 2 and not (tmp_path / "out.nc.lock").exists()
    calls = []
    monkeypatch.setattr(_execute, "run_serial", _counting(calls))
    run_study_to_file(parse_study(faults_text()), out, resume=True)
    assert calls == [2]  # only the chunk that had not finished
    xr.testing.assert_identical(without_created(read_dataset(out)), without_created(reference))


# 7, 8: damaged parts and manifests


@pytest.mark.slow
def test_damaged_parts_are_found_and_recomputed_and_the_others_kept(
    tmp_path, monkeypatch, capsys, reference, faults_text, without_created
):
    def resumed(out):
        calls = []
        capsys.readouterr()
        monkeypatch.setattr(_execute, "run_serial", _counting(calls))
        run_study_to_file(parse_study(faults_text()), out, resume=True)
        xr.testing.assert_identical(without_created(read_dataset(out)), without_created(reference))
        return calls, capsys.readouterr().err

    out = tmp_path / "truncated.nc"
    part = _interrupted(monkeypatch, out, faults_text()) / "part_000000.nc"
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])
    calls, err = resumed(out)
    assert calls == [0, 2]  # the damaged one and the missing one; chunk 1 is kept
    assert (
        err == f"{part} is damaged (its checksum differs from the manifest's: truncated or overwritten): "
        "recomputing chunk 0\n"
    )

    out = tmp_path / "corrupted.nc"
    part = _interrupted(monkeypatch, out, faults_text()) / "part_000001.nc"
    data = bytearray(part.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = b"\xff" * 64  # in place, same size
    part.write_bytes(bytes(data))
    calls, err = resumed(out)
    assert calls == [1, 2] and f"{part} is damaged (its checksum differs" in err

    # without checksums (the manifest is gone), reading the parts finds the damage
    out = tmp_path / "unlisted.nc"
    parts = _interrupted(monkeypatch, out, faults_text())
    (parts / "manifest.json").unlink()
    (parts / "part_000000.nc").write_bytes((parts / "part_000000.nc").read_bytes()[:3000])
    (parts / "part_000001.nc").write_bytes(b"")
    calls, err = resumed(out)
    assert calls == [0, 1, 2] and err.count("is damaged (it cannot be read: ") == 2, err
    assert f"{parts / 'manifest.json'} is missing: rebuilt from the parts that verify (0 of 3 chunks)" in err
    assert len(err.splitlines()) == 3  # one line each


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["missing", "truncated", "malformed", "not a table"])
def test_a_missing_or_broken_manifest_is_rebuilt_from_the_parts(
    tmp_path, monkeypatch, capsys, reference, damage, faults_text, without_created
):
    out = tmp_path / "out.nc"
    parts = _interrupted(monkeypatch, out, faults_text())
    manifest = parts / "manifest.json"
    if damage == "missing":
        manifest.unlink()
    elif damage == "truncated":
        manifest.write_text(manifest.read_text()[:40])
    elif damage == "malformed":
        manifest.write_text(manifest.read_text().replace('"sha256"', '"sha"'))
    else:
        manifest.write_text("[1, 2]")
    capsys.readouterr()
    calls = []
    monkeypatch.setattr(_execute, "run_serial", _counting(calls))
    run_study_to_file(parse_study(faults_text()), out, resume=True)
    assert calls == [2]  # the verified parts are kept
    err = capsys.readouterr().err
    assert f"{manifest} " in err and "rebuilt from the parts that verify (2 of 3 chunks)" in err
    xr.testing.assert_identical(without_created(read_dataset(out)), without_created(reference))


def test_without_a_manifest_the_parts_of_another_study_are_refused(tmp_path, monkeypatch, faults_text):
    out = tmp_path / "out.nc"
    parts = _interrupted(monkeypatch, out, faults_text(seed=5))
    (parts / "manifest.json").unlink()
    with pytest.raises(
        ValueError,
        match=rf"manifest.json is missing and {parts}/part_000000.nc belongs to another "
        rf"study or settings: delete {parts} to start again",
    ):
        run_study_to_file(parse_study(faults_text()), out, resume=True)
    assert len(list(parts.glob("part_*.nc"))) == 2  # nothing of it is deleted


# 9: one run per output


def test_a_lock_names_its_owner_and_a_stale_one_is_taken_over(tmp_path):
    out = tmp_path / "out.nc"
    lock = tmp_path / "out.nc.lock"
    with _lock.OutputLock(out):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
        with pytest.raises(ValueError, match=rf"^{lock}: {out} is being written by process {os.getpid()}"):
            _lock.OutputLock(out).__enter__()
    assert not lock.exists()
    lock.write_text(json.dumps({"pid": 1, "host": "elsewhere"}))
    with pytest.raises(ValueError, match=rf"^{lock}: {out} is being written by process 1 on elsewhere"):
        _lock.OutputLock(out).__enter__()
    lock.write_text("")
    with pytest.raises(ValueError, match=rf"^{lock} names no owner .*delete {lock}"):
        _lock.OutputLock(out).__enter__()
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    lock.write_text(json.dumps({"pid": gone.pid, "host": __import__("socket").gethostname()}))
    with _lock.OutputLock(out) as taken:
        assert taken.notes == [f"{lock}: took over the stale lock of process {gone.pid} (no longer running)"]
    assert not lock.exists() and sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_second_run_is_refused_while_one_writes_and_a_killed_ones_lock_is_taken_over(
    tmp_path, capsys, reference, faults_text, write_study
):
    # four chunks: time to catch it mid-way
    study = write_study(faults_text(speeds=[3000.0, 4000.0, 5000.0, 3500.0]), "s.toml")
    out, parts, lock = tmp_path / "out.nc", tmp_path / "out.nc.parts", tmp_path / "out.nc.lock"
    command = [sys.executable, "-m", "mwa_kernels.cli", "run", str(study), "-o", str(out), "--no-progress"]
    run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not list(parts.glob("part_*.nc")) and time.time() < deadline and run.poll() is None:
            time.sleep(0.01)
        os.kill(run.pid, signal.SIGSTOP)  # held mid-way: alive, its lock held
        assert run.poll() is None and json.loads(lock.read_text())["pid"] == run.pid
        capsys.readouterr()
        assert main(["run", str(study), "-o", str(out), "--resume", "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert (
            err.endswith(
                f"\nmwa: error: {lock}: {out} is being written by process {run.pid} (one run per output "
                f"at a time): wait for it to finish, or stop it (if {run.pid} is no mwa run, delete the "
                "lock)\n"
            )
            and "Traceback" not in err
        )
    finally:
        os.kill(run.pid, signal.SIGKILL)
        run.wait()
    done = len(list(parts.glob("part_*.nc")))
    assert 1 <= done < 4 and lock.exists() and not out.exists()
    assert main(["run", str(study), "-o", str(out), "--resume", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert f"{lock}: took over the stale lock of process {run.pid} (no longer running)" in captured.err
    assert "wrote" in captured.out and not lock.exists() and not parts.exists()
    four = read_dataset(out)
    assert list(four.status.values) == [0] * 4
    np.testing.assert_array_equal(four.rms.values[:3], reference.rms.values)  # as if never interrupted

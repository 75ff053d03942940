"""Faults of a study's inputs and settings (issue 20, section 3): a resume with a changed profile file,
the precision a result was computed in, a disturbance fit of several wheels, harmonic-balance settings
that cannot resolve the lines or do not fit in memory, an interrupt, and the checkpoint a run that
failed before its first chunk leaves. Every case is a refusal naming what to change, before any work,
or is repaired."""

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from conftest import study_toml
from test_faults import _stopping_after  # the interrupted serial executor, one definition

from mwa_kernels.disturbance import TABLE_COLUMNS, DisturbanceModel, fit_disturbance_model
from mwa_kernels.io import read_dataset, read_table, write_dataset
from mwa_kernels.steady import harmonic_balance
from mwa_kernels.steady._balance import balance_plan
from mwa_kernels.study import _execute, _store, parse_study, prepare_design, run_study_to_file

# one configuration per chunk, 20 ms runs: a chunk is cheap and a run has chunks to interrupt
_STUDY = study_toml("small_grid_study", {"study.name": "faults_study"})
_PROFILE = '[base.waviness]\ninner_radial = {profile = "inner.csv", orders = [1, 6]}\n'
_LINES = _STUDY.replace('wheel = "paper"', 'wheel = "paper"\nanalysis = "lines"')


def _write_profile(path, amplitude_um: float) -> None:
    angle = np.arange(0.0, 360.0, 2.0)
    deviation = amplitude_um * np.cos(np.radians(3 * angle)) + 0.02 * np.cos(np.radians(5 * angle) + 0.4)
    rows = "".join(f"{a},{d}\n" for a, d in zip(angle, deviation))
    path.write_text("angle [deg],deviation [um]\n" + rows, encoding="utf-8")


def _failing(error):
    """A serial executor whose first chunk fails with ``error`` (as one out of memory would)."""

    def run(function, tasks):
        for chunk, args in tasks:
            raise error
            yield chunk, function(*args)

    return run


def test_a_resume_with_a_changed_profile_is_refused_naming_the_file(tmp_path, monkeypatch):
    from mwa_kernels.study import load_study

    profile, study, out = tmp_path / "inner.csv", tmp_path / "s.toml", tmp_path / "out.nc"
    _write_profile(profile, 0.1)
    study.write_text(_STUDY + _PROFILE, encoding="utf-8")
    spec = load_study(str(study))
    assert spec.files == (str(profile),)
    monkeypatch.setattr(_execute, "run_serial", _stopping_after(1))
    with pytest.raises(KeyboardInterrupt):
        run_study_to_file(spec, out)
    monkeypatch.undo()
    parts = tmp_path / "out.nc.parts"
    assert len(list(parts.glob("part_*.nc"))) == 1
    _write_profile(profile, 1.0)  # another wheel under the same file name
    with pytest.raises(
        ValueError, match=rf"^{parts} belongs to another study or settings \(differs: the contents of {profile}\)"
    ):
        run_study_to_file(load_study(str(study)), out, resume=True)
    _write_profile(profile, 0.1)  # the wheel the parts were computed for: the resume goes on
    run_study_to_file(load_study(str(study)), out, resume=True)
    items = json.loads(read_dataset(out).attrs["study_fingerprint_items"])
    assert list(items["files"]) == [str(profile)]
    _write_profile(profile, 1.0)
    with pytest.raises(
        ValueError, match=rf"resume=True found the finished result of another .*the contents of {profile}"
    ):
        run_study_to_file(load_study(str(study)), out, resume=True)
    _write_profile(profile, 0.1)
    # a [[design.config]]'s profile is the study file's too, wherever the design is built
    listed = _STUDY.split("[design]")[0] + (
        '[design]\nkind = "list"\n[[design.config]]\noperation = {speed_rpm = 3000.0}\n'
        'waviness = {outer_radial = {profile = "inner.csv", orders = [1, 6]}}\n'
    )
    study.write_text(listed, encoding="utf-8")
    spec = load_study(str(study))
    monkeypatch.chdir(tmp_path.parent)
    assert spec.files == (str(profile),) and prepare_design(spec).params[0].waviness.outer_radial


def test_the_result_records_its_precision_and_arch_and_a_resume_under_another_is_refused(tmp_path, monkeypatch):
    out = tmp_path / "out.nc"
    spec = parse_study(_STUDY.replace("[3000.0, 4000.0, 5000.0]", "[3000.0]"))
    ds = read_dataset(run_study_to_file(spec, out))
    assert (ds.attrs["precision"], ds.attrs["arch"]) == _store.runtime_settings()[::-1]
    assert json.loads(ds.attrs["study_fingerprint_items"])["precision"] == ds.attrs["precision"]
    other = "f32" if ds.attrs["precision"] == "f64" else "f64"
    monkeypatch.setattr(_store, "runtime_settings", lambda arch=None: (ds.attrs["arch"], other))
    with pytest.raises(ValueError, match=rf"precision '{ds.attrs['precision']}' there, '{other}' here"):
        run_study_to_file(spec, out, resume=True)


# --------------------------------------------------------------------------- a disturbance fit of several wheels


def _grid_runup(speeds, imbalances, c_omega=(2e-6, 4e-5)):
    """A speed x imbalance run-up in the study output format: the Omega line C Omega^2 in the interface
    channels (C per imbalance), 2Omega fixed, the configurations in the grid's order (speed first)."""
    speed = np.repeat(np.asarray(speeds, float), len(imbalances))
    imbalance = np.tile(np.asarray(imbalances, float), len(speeds))
    c = np.tile(np.asarray(c_omega, float)[: len(imbalances)], len(speeds))
    w2 = (2 * np.pi * speed / 60) ** 2
    channels = ["interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My"]
    n = speed.size
    amp = np.full((n, 2, 5), 1e-9)
    phase = np.zeros((n, 2, 5))
    amp[:, 0, 0] = amp[:, 0, 1] = c * w2  # a forward circle: x = A cos, y = A sin
    phase[:, 0, 1] = -np.pi / 2
    amp[:, 1, 2] = 1e-8 * w2
    return xr.Dataset(
        {
            "line_frequency": (("config", "peak"), np.stack([speed / 60, 2 * speed / 60], axis=1), {"units": "Hz"}),
            "peak_amplitude": (("config", "peak", "channel"), amp),
            "peak_phase": (("config", "peak", "channel"), phase, {"units": "rad"}),
            "status": ("config", np.zeros(n, np.int32)),
        },
        coords={
            "config": np.arange(n),
            "speed_rpm": ("config", speed, {"units": "rpm", "long_name": "operation.speed_rpm"}),
            "static_imbalance": ("config", imbalance, {"units": "kg m", "long_name": "wheel.static_imbalance"}),
            "preload": ("config", np.full(n, 82.8), {"units": "N"}),
            "peak": ["Omega", "2Omega"],
            "peak_kind": ("peak", ["rotation", "rotation"]),
            "channel": channels,
        },
    )


def test_a_speed_by_imbalance_grid_is_fitted_per_wheel(tmp_path, mwa):
    runup = _grid_runup([1000.0, 2000.0, 3000.0, 4000.0], [1e-6, 2e-5])
    model = fit_disturbance_model(runup)
    assert model.n_wheels == 2 and list(model.dataset.static_imbalance.values) == [1e-6, 2e-5]
    omega = model.coefficient.sel(family="radial_force", line="Omega").values
    # a forward circle of radius C Omega^2: the semi-major axis is C, each wheel its own (not their mean)
    np.testing.assert_allclose(omega, [2e-6, 4e-5], rtol=1e-9)
    one = model.wheel(1)
    assert one.n_wheels == 1 and list(one.dataset.speed_rpm.values) == [1000.0, 2000.0, 3000.0, 4000.0]
    assert one.dataset.attrs["wheel"] == "wheel 1 of 2: static_imbalance = 2e-05 kg m"
    assert int(one.table().set_index(["family", "line"]).loc[("radial_force", "Omega"), "n_speeds"]) == 4
    table = model.table()
    assert list(table.columns) == ["wheel", "static_imbalance [kg m]", *TABLE_COLUMNS]
    omega_rows = table[(table.family == "radial_force") & (table.line == "Omega")]
    assert omega_rows[["wheel", "static_imbalance [kg m]"]].values.tolist() == [[0, 1e-6], [1, 2e-5]]
    with pytest.raises(ValueError, match="the model holds 2 wheels: name the one to plot"):
        model.plot()
    # the command line: each wheel's table under its inputs, the CSV naming them, the dataset round trip
    source = write_dataset(runup, tmp_path / "runup.nc")
    code, out, err = mwa("disturbance", source, "-o", tmp_path / "t.csv", "--dataset", tmp_path / "m.nc")
    assert code == 0, err
    assert "wheel 0 of 2: static_imbalance = 1e-06 kg m" in out and "wheel 1 of 2: static_imbalance = 2e-05 kg m" in out
    pd.testing.assert_frame_equal(read_table(tmp_path / "t.csv"), table)
    pd.testing.assert_frame_equal(DisturbanceModel(read_dataset(tmp_path / "m.nc")).table(), table)


def test_a_wheel_with_two_distinct_speeds_is_refused_and_a_repeated_speed_counts_once(mwa, tmp_path):
    # three speeds in all, two per wheel: pooled, the old fit counted configurations and passed
    runup = _grid_runup([1000.0, 2000.0, 3000.0], [1e-6, 2e-5]).isel(config=[0, 1, 2, 3, 4])
    with pytest.raises(
        ValueError,
        match=r"runup holds 2 wheels \(configurations that differ in static_imbalance, not only in the speed\) and "
        r"the model is fitted per wheel: wheel 1 \(static_imbalance = 2e-05 kg m\) has 2 distinct positive speeds "
        r"\(1000, 2000 rpm\): must have >= min_speeds = 3",
    ):
        fit_disturbance_model(runup)
    code, _, err = mwa("disturbance", write_dataset(runup, tmp_path / "r.nc"))
    assert code == 2 and err.count("\n") == 1 and "wheel 1 (static_imbalance = 2e-05 kg m) has 2 distinct" in err
    # one wheel with a speed run twice: the line seen at 2 distinct speeds in 3 configurations is not fitted
    single = _grid_runup([1000.0, 2000.0, 2000.0, 3000.0], [1e-6]).assign(
        status=("config", np.array([0, 0, 0, 3], np.int32))
    )
    model = fit_disturbance_model(single)
    assert model.n_wheels == 1 and model.table().empty
    assert "too few usable speeds (2 < min_speeds = 3" in model.skipped().reason.iloc[0]


# --------------------------------------------------------------------------- harmonic-balance settings


def test_harmonic_balance_settings_that_cannot_resolve_the_lines_are_refused():
    # harmonics = 1 leaves the catalogue's lines and the waviness's first-order force out: refused before a run
    with pytest.raises(
        ValueError,
        match=r"^faults_study: \[harmonic_balance\] harmonics = 1 is out of range: must be >= 13, the largest "
        r"torus order .* the default rule \(harmonics not given\) takes \d+ \(configuration 0\); nothing was run",
    ):
        prepare_design(parse_study(_LINES + "[harmonic_balance]\nharmonics = 1\n"))
    # tolerance = 10 "converges" after one Newton step: out of range, in the study and in the library
    with pytest.raises(ValueError, match=r"harmonic_balance\.tolerance = 10 is out of range: must be <= 0\.0001"):
        parse_study(_LINES + "[harmonic_balance]\ntolerance = 10\n")
    from mwa_kernels import Parameters

    with pytest.raises(ValueError, match=r"^tolerance = 10 is out of range: must be <= 0\.0001 \(MAX_TOLERANCE"):
        harmonic_balance(Parameters.paper(), tolerance=10)
    lattice = np.array([[1, 1, 0], [4, 0, 0]])
    with pytest.raises(ValueError, match=r"^harmonics = 2 is out of range: must be >= 12"):
        balance_plan([Parameters.paper()], harmonics=2, lattice=lattice)


def test_oversized_settings_are_refused_before_any_work_with_the_memory_named(tmp_path, mwa):
    with pytest.raises(
        ValueError,
        match=r"harmonic_balance\.harmonics = 400 \(with grid = 1602 \(4 H \+ 2\)\) needs about \d+(\.\d+)? GiB "
        r"for one configuration of the base wheel .*: more than the memory budget of 4 GiB",
    ):
        parse_study(_LINES + "[harmonic_balance]\nharmonics = 400\n")
    with pytest.raises(ValueError, match=r"harmonic_balance\.grid = 3000 \(with harmonics >= 3\) needs about \d+"):
        parse_study(_LINES + "[harmonic_balance]\ngrid = 3000\n")
    from mwa_kernels import Parameters

    with pytest.raises(ValueError, match=r"^harmonic balance: harmonics = 3, grid = 3000 need about \d+(\.\d+)? GiB"):
        balance_plan([Parameters.paper()], harmonics=3, grid=3000)
    # design.n and --n: the configurations' memory with their drawn harmonics
    random = _STUDY.split("[design]")[0] + (
        '[design]\nkind = "random"\nn = 10\n[[design.waviness_spectrum]]\nsurface = "inner_radial"\n'
        "orders = [1, 60]\nreference_amplitude = 1e-8\nexponent = 1.0\n"
    )
    spec = parse_study(random)
    with pytest.raises(ValueError, match=r"^n = 1000000: the random design's 1000000 configurations would hold about"):
        spec.with_settings(n=1_000_000)
    with pytest.raises(ValueError, match=r"design\.n = 1000000: the random design's .* GiB .*MEMORY_BUDGET"):
        parse_study(random.replace("n = 10", "n = 1000000"))
    study = tmp_path / "big.toml"
    study.write_text(_LINES + "[harmonic_balance]\nharmonics = 400\n", encoding="utf-8")
    code, _, err = mwa("run", study, "-o", tmp_path / "big.nc", "--no-progress")
    assert code == 2 and err.count("\n") == 1 and "GiB" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.toml"]  # nothing created


def test_an_interrupt_before_the_run_is_one_line_and_exit_130(tmp_path, monkeypatch, mwa):
    import mwa_kernels.study as study_package

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(study_package, "prepare_design", interrupted)  # as a Ctrl-C while the design is built
    study = tmp_path / "s.toml"
    study.write_text(_STUDY, encoding="utf-8")
    code, _, err = mwa("run", study, "-o", tmp_path / "s.nc", "--no-progress")
    assert (code, err) == (130, "\nmwa: interrupted\n")


# --------------------------------------------------------------------------- the checkpoint of a failed run


def test_a_run_that_fails_before_its_first_chunk_leaves_no_checkpoint_to_block_the_next(tmp_path, monkeypatch, mwa):
    out, parts = tmp_path / "out.nc", tmp_path / "out.nc.parts"
    spec = parse_study(_STUDY)
    monkeypatch.setattr(_execute, "run_serial", _failing(MemoryError("Unable to allocate 74.5 GiB")))
    with pytest.raises(
        MemoryError,
        match=r"^faults_study: a chunk with study\.chunk_size = 1, simulation\.t_end = 0\.02 s, "
        r"simulation\.sample_rate = \d+ Hz; Unable to allocate 74\.5 GiB: lower them",
    ):
        run_study_to_file(spec, out)
    assert not parts.exists() and not out.exists()
    study = tmp_path / "s.toml"
    study.write_text(_STUDY, encoding="utf-8")
    code, _, err = mwa("run", study, "-o", out, "--no-progress")
    last = err.splitlines()[-1]  # after the window's warning
    assert code == 2 and last.startswith("mwa: error: out of memory (faults_study: a chunk with study.chunk_size = 1")
    assert not parts.exists()
    monkeypatch.undo()
    # the empty folder a run killed before its first chunk finished leaves (another study's): started clean
    parts.mkdir()
    (parts / "manifest.json").write_text(json.dumps({"fingerprint": "another study's", "parts": {}}))
    (parts / ".part_000000.nc.tmp").write_bytes(b"half a part")
    code, out_text, err = mwa("run", study, "-o", out, "--no-progress")
    assert code == 0 and "wrote" in out_text
    assert f"{parts} held no finished chunk (a run that stopped before its first chunk finished): removed" in err
    assert not parts.exists() and out.is_file()
    # a folder with a finished part is never removed: without --resume it is refused, the part kept
    out.unlink()
    monkeypatch.setattr(_execute, "run_serial", _stopping_after(1))
    with pytest.raises(KeyboardInterrupt):
        run_study_to_file(spec, out)
    monkeypatch.undo()
    with pytest.raises(FileExistsError, match="holds the parts of an interrupted run"):
        run_study_to_file(spec, out)
    assert len(list(parts.glob("part_*.nc"))) == 1

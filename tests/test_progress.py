"""What a run says while it works (mwa_kernels/_progress.py): the compile phase named before the first kernel
launches, a study's chunk counted configuration by configuration while its integration runs (a run-up of 46
speeds in one chunk does not sit at 0/46), nothing of either with -q or without progress."""

import io
import re
import sys

import pytest
from conftest import study_toml

from mwa_kernels import _progress
from mwa_kernels.cli import main
from mwa_kernels.study import parse_study, run_study

# one chunk of two configurations of the default wheel, 0.3 s each: six integrator calls of 500 samples
STUDY = study_toml(
    "two_speed_list_study",
    {"study.name": "counted", "study.wheel": None, "simulation.t_end": 0.3, "spectrum.max_frequency": 600.0},
)
_LINE = re.compile(r"^counted: +(\d+)% (\d+)/2 configurations")


def test_a_part_moves_the_bar_by_its_share_and_is_counted_once(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    monkeypatch.setattr(_progress, "FILE_INTERVAL_S", 0.0)  # a line per update
    with _progress.progress_bar(4, "study", " configurations", True) as bar:
        with bar.part(3):
            for _ in range(4):
                _progress.report_progress(0.25)
            assert bar.n == pytest.approx(3.0)
            _progress.report_progress(0.5)  # beyond the part's share: not counted
            assert bar.n == pytest.approx(3.0)
        bar.update(3)  # the chunk is back: its three configurations counted once
        assert bar.n == pytest.approx(3.0)
        bar.update(1)  # a chunk that reported nothing (a Dask worker's)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("study:   0% 0/4 configurations") and lines[1].startswith("study:  19% 0/4")
    assert lines[3].startswith("study:  56% 2/4")  # whole configurations: 0.75 shows 0, 2.25 shows 2
    assert lines[-1].startswith("study: 100% 4/4 configurations")
    states = [line.split(" [")[0] for line in lines]
    assert all(a != b for a, b in zip(states, states[1:]))  # closing does not write the last state again
    _progress.report_progress(0.5)  # outside a part: nothing, no error


def test_a_disabled_bar_takes_parts_without_a_word(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    with _progress.progress_bar(2, "study", " configurations", False) as bar:
        with bar.part(2):
            _progress.report_progress(0.5)
        bar.update(2)
    assert stream.getvalue() == ""


def test_a_study_run_names_the_compile_phase_and_counts_its_chunk_as_it_runs(monkeypatch, capsys):
    spec = parse_study(STUDY)
    monkeypatch.setattr(_progress, "FILE_INTERVAL_S", 0.0)
    monkeypatch.setattr(_progress, "_ready", set())  # as in a fresh process: nothing launched yet
    capsys.readouterr()
    ds = run_study(spec, progress=True)
    assert (ds.status.values == 0).all()
    err = capsys.readouterr().err.splitlines()
    assert err[0] == _progress.COMPILING
    assert re.fullmatch(r"kernels ready in \d+ s", err[1]), err[1]
    bar = [_LINE.match(line) for line in err[2:]]
    assert all(bar), err[2:]
    percent = [int(m.group(1)) for m in bar]
    done = [int(m.group(2)) for m in bar]
    # the one chunk moved the bar while it ran: between 0 % and 100 %, never backwards
    assert percent[0] == 0 and percent[-1] == 100 and done[-1] == 2
    assert any(0 < p < 100 for p in percent) and 1 in done
    assert percent == sorted(percent) and done == sorted(done)
    # the kernels are launched now: a second run has no compile phase
    run_study(spec, progress=True)
    assert _progress.COMPILING not in capsys.readouterr().err


def test_quiet_and_no_progress_show_neither_the_phase_nor_the_counts(monkeypatch, tmp_path, capsys):
    study = tmp_path / "counted.toml"
    study.write_text(STUDY.replace("t_end = 0.3", "t_end = 0.02"))
    for options in (["-q"], []):
        monkeypatch.setattr(_progress, "_ready", set())
        extra = [] if options else ["--no-progress"]
        assert main([*options, "run", str(study), "-o", str(tmp_path / f"r{len(options)}.nc"), *extra]) == 0
        err = capsys.readouterr().err
        assert "compiling kernels" not in err and "kernels ready" not in err and "configurations [" not in err
        assert not options or all(line.startswith("warning: ") for line in err.splitlines())
    monkeypatch.setattr(_progress, "_ready", set())
    simulate = ["simulate", "--speed", "3000", "--t-end", "0.02", "--settle", "0.005", "--json"]
    assert main(simulate) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == _progress.COMPILING and err[1].startswith("kernels ready in ")
    assert any(line.startswith("simulate: 100%") and "s simulated" in line for line in err[2:])
    monkeypatch.setattr(_progress, "_ready", set())
    assert main(["-q", *simulate]) == 0
    assert all(line.startswith("warning: ") for line in capsys.readouterr().err.splitlines())  # warnings only

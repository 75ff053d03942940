"""What ``mwa`` writes besides its results: Taichi's start-up lines only with ``--verbose``, no progress
or informational lines with ``-q/--quiet``, a progress bar without carriage returns into a file, the
options several commands share declared once, and ``mwa info`` with units and coincident lines merged."""

import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from conftest import study_toml

from mwa_kernels import _progress
from mwa_kernels._cli_checks import SHARED_OPTIONS
from mwa_kernels._cli_study import info_text
from mwa_kernels._errors import InputError
from mwa_kernels._runtime import set_taichi_output
from mwa_kernels.cli import _build_parser, main

MWA = os.path.join(os.path.dirname(sys.executable), "mwa")
# what Taichi says as it starts: its banner and arch line, and its C++ logger's info lines
TAICHI_CHATTER = ("[Taichi]", "[I ")


def _chatter(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(TAICHI_CHATTER)]


def _env() -> dict:
    # Taichi's own switches left to the code under test; a developer's TI_LOG_LEVEL would be honoured
    return {k: v for k, v in os.environ.items() if k not in ("TI_LOG_LEVEL", "ENABLE_TAICHI_HEADER_PRINT")}


def test_the_library_starts_taichi_without_a_word():
    code = "import mwa_kernels; mwa_kernels.ensure_runtime()"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=_env())
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""


@pytest.mark.slow
@pytest.mark.parametrize("verbose", [False, True])
def test_taichi_start_up_lines_only_with_verbose_and_never_on_stdout(verbose):
    argv = [MWA, *(["--verbose"] if verbose else []), "bearing", "--speed", "0", "--json"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300, env=_env())
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "converged"  # stdout is the result alone, either way
    chatter = _chatter(done.stderr)
    if verbose:
        assert any(line.startswith("[Taichi] version") for line in chatter), done.stderr
        assert any(line.startswith("[Taichi] Starting on arch=") for line in chatter), done.stderr
    else:
        assert chatter == [] and done.stderr == ""
    # the shell line is Taichi's mistake of ensure_runtime's stdout redirect for a graphical shell
    assert "Graphical python shell detected" not in done.stderr


def test_the_taichi_output_level_is_checked():
    with pytest.raises(InputError, match="level = 'loud' is invalid: must be one of quiet, normal, verbose"):
        set_taichi_output("loud")
    assert set_taichi_output("normal") == "normal"  # and it is left as it was


# a record that separates its lines and has settled (no warning: under -q warnings are all that is left)
SIMULATE = ["simulate", "--speed", "5000", "--t-end", "0.1", "--settle", "0.02", "--smooth", "--json"]


def test_simulate_progress_into_a_file_has_no_carriage_return_and_quiet_has_none(capsys):
    assert main(SIMULATE) == 0
    out, err = capsys.readouterr()
    json.loads(out)
    assert "simulate:" in err and "100%" in err and "s simulated" in err
    assert "\r" not in err and err.endswith("\n")  # capsys's stderr is a file, not a terminal
    for quiet in (["-q"], ["--quiet"]):
        assert main(quiet + SIMULATE) == 0
        out, err = capsys.readouterr()
        json.loads(out)
        assert err == ""
    assert main(SIMULATE + ["-q"]) == 0  # after the command too
    assert capsys.readouterr().err == ""


def test_the_progress_bar_redraws_on_a_terminal_and_writes_lines_into_a_file(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for stream, terminal in ((io.StringIO(), False), (Terminal(), True)):
        monkeypatch.setattr(sys, "stderr", stream)
        with _progress.progress_bar(4, "study", " configurations", True, initial=1) as bar:
            for _ in range(3):
                bar.update(1)
        text = stream.getvalue()
        assert "study:" in text and "4/4 configurations" in text and "configurations/s" in text
        assert ("\r" in text) == terminal
        if not terminal:  # one line per state written: the first and the last at least
            lines = text.splitlines()
            assert lines[0].startswith("study:  25% 1/4") and lines[-1].startswith("study: 100% 4/4")
            assert all(line.strip() for line in lines)
    quiet = io.StringIO()
    monkeypatch.setattr(sys, "stderr", quiet)
    with _progress.progress_bar(4, "study", " configurations", False) as bar:
        bar.update(4)
    assert quiet.getvalue() == ""


STUDY = study_toml("two_speed_list_study", {"study.name": "verbosity"})


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("verbosity") / "v.toml"
    path.write_text(STUDY)
    return path


def test_a_quiet_run_prints_its_result_and_warnings_only(study_file, tmp_path, capsys):
    out_nc = tmp_path / "v.nc"
    assert main(["run", str(study_file), "-o", str(out_nc)]) == 0
    out, err = capsys.readouterr()
    assert "wrote" in out
    assert "verbosity: 2 configurations (list design, response)" in err  # informational
    assert "2/2 configurations" in err and "\r" not in err  # the progress bar, into a file
    assert main(["-q", "run", str(study_file), "-o", str(tmp_path / "q.nc")]) == 0
    out, err = capsys.readouterr()
    assert "wrote" in out and "2 of 2 configurations ok" in out
    assert "configurations (" not in err and "2/2" not in err and "%" not in err
    assert all(line.startswith("warning: ") for line in err.splitlines())  # what is left: warnings
    # mwa info on the study's result: units, and the lattice's coincident lines under both names
    assert main(["info", str(out_nc)]) == 0
    text = capsys.readouterr().out
    assert "input speed_rpm [rpm]: 3000 .. 3500" in text
    assert "peak_amplitude (config, peak, channel) [channel_unit: N, N m]" in text
    assert "peak_frequency (config, peak, channel) [Hz]" in text and "speed_rpm (config) [rpm]" in text
    assert "bearing_Fx, bearing_Fy, bearing_Fz [N]; bearing_Mx, bearing_My [N m]" in text
    assert "largest median lines (bearing_Fy) [N]: " in text
    assert "IF_1 = Omega-OF_1" in text  # one lattice point, two names (docs/lines.md)


def _lines_dataset(coincident: bool = True, units_by_channel: bool = False) -> xr.Dataset:
    """Two configurations, three lines (Omega, IF_4 and the natural-mode line mode_2 at IF_4's
    frequency), two channels of different units: named by the variable's units (as older files do)
    or by its ``units_by_channel`` pointer (io/_cf.py)."""
    peaks = ["Omega", "IF_4", "mode_2"]
    hz = np.array([[50.0, 210.0, 210.0], [60.0, 252.0, 252.0]])
    amplitude = np.zeros((2, 3, 2))
    amplitude[:, 0], amplitude[:, 1:] = [0.1, 0.01], [0.5, 0.02]  # IF_4 = mode_2: one fitted line
    partners = np.array([["", "mode_2", "IF_4"]] * 2)
    per_channel = {"units_by_channel": "channel_unit"} if units_by_channel else {"units": "N, N m (see channel_unit)"}
    ds = xr.Dataset(
        {
            "peak_amplitude": (
                ("config", "peak", "channel"),
                amplitude,
                {**per_channel, "long_name": "line amplitude"},
            ),
            "line_frequency": (("config", "peak"), hz, {"units": "Hz"}),
            "peak_found": (("config", "peak"), np.ones((2, 3), bool), {"units": "1"}),
            "peak_separable": (("config", "peak"), np.ones((2, 3), bool), {"units": "1"}),
            "status": ("config", np.zeros(2, np.int32), {"units": "1"}),
        },
        coords={
            "config": [0, 1],
            "peak": peaks,
            "channel": ["bearing_Fy", "bearing_My"],
            "channel_unit": ("channel", ["N", "N m"]),
            "speed_rpm": ("config", [3000.0, 3600.0], {"units": "rpm"}),
        },
    )
    if coincident:
        ds["peak_coincident_with"] = (("config", "peak"), partners)
    return ds


@pytest.mark.parametrize("units_by_channel", [False, True], ids=["units", "units_by_channel"])
@pytest.mark.parametrize("coincident", [True, False], ids=["peak_coincident_with", "line_frequency"])
def test_info_lists_units_and_a_coincident_line_once_under_both_names(coincident, units_by_channel):
    text = info_text(_lines_dataset(coincident, units_by_channel))
    largest = next(line for line in text.splitlines() if "largest median lines" in line)
    assert largest == "  largest median lines (bearing_Fy) [N]: IF_4 = mode_2 0.5, Omega 0.1"
    assert "one line under several names (the same frequency in every configuration): IF_4 = mode_2" in text
    assert "peak_amplitude (config, peak, channel) [channel_unit: N, N m]  line amplitude" in text
    assert "line_frequency (config, peak) [Hz]" in text and "speed_rpm (config) [rpm]" in text
    assert "channels [channel_unit]: bearing_Fy [N]; bearing_My [N m]" in text


def test_lines_coincident_in_one_configuration_only_are_not_merged():
    ds = _lines_dataset()
    ds["line_frequency"][1, 2] = 260.0  # mode_2 moves off IF_4 at the second speed
    ds["peak_coincident_with"][1, 1:] = ""
    ds["peak_amplitude"][1, 2] = [0.3, 0.01]
    text = info_text(ds)
    assert "IF_4 = mode_2" not in text and "IF_4 0.5" in text and "mode_2 0.4" in text


def test_shared_options_are_declared_once_and_the_global_ones_go_anywhere(capsys):
    parser = _build_parser()
    commands = parser._subparsers._group_actions[0].choices
    for option, users in (
        ("--config", ("config", "bearing", "campbell", "simulate")),
        ("--paper", ("config", "bearing", "campbell", "simulate")),
        ("--formulation", ("bearing", "campbell", "simulate")),
        ("--waviness-phase", ("bearing", "simulate")),
        ("--json", ("bearing", "campbell", "simulate", "waviness")),
        ("--allow-contact-loss", ("bearing", "campbell", "simulate")),
    ):
        helps = {next(a.help for a in commands[c]._actions if option in a.option_strings) for c in users}
        assert len(helps) == 1, option  # one declaration (SHARED_OPTIONS), the same help everywhere
    assert set(SHARED_OPTIONS) == {"config", "paper", "formulation", "waviness_phase", "json", "allow_contact_loss"}
    for name, command in commands.items():  # every command takes the global options
        flags = {s for a in command._actions for s in a.option_strings}
        assert {"-q", "--quiet", "--verbose", "--debug"} <= flags, name
    for argv in (["-q", "config", "--dump"], ["config", "--dump", "-q"], ["--verbose", "config", "--dump"]):
        args = parser.parse_args(argv)
        assert (args.quiet, args.verbose) == ("-q" in argv, "--verbose" in argv)
    for argv in (["-q", "config", "--dump", "--verbose"], ["config", "--dump", "-q", "--verbose"]):
        assert main(argv) == 2
        out, err = capsys.readouterr()
        assert out == "" and len(err.strip().splitlines()) == 1 and "--verbose" in err

"""The command line's error contract (_cli_checks.py): bad input is one line and exit 2 (InputError, a
usage error, a missing file), any other failure one line and exit 1 with its traceback under --debug;
`mwa --version`; a study exits 0, 3 or 1 as all, some or none of its configurations succeed."""

import pytest

import mwa_kernels as mk
from mwa_kernels import cli


def test_bad_input_is_an_input_error_and_a_value_error():
    with pytest.raises(mk.InputError) as caught:
        mk.Parameters.paper().with_values("operation", preload=-1.0)
    assert isinstance(caught.value, ValueError) and "operation.preload = -1 N" in str(caught.value)


def test_input_errors_exit_2_and_internal_failures_exit_1_with_the_traceback_on_request(monkeypatch, capsys):
    def bad_input(args):
        raise mk.InputError("--speed = -1 rpm is out of range: must be >= 0")

    def internal(args):
        raise ValueError("operands could not be broadcast together")  # what a bug looks like

    monkeypatch.setitem(cli._COMMANDS, "config", bad_input)
    assert cli.main(["config", "--dump"]) == 2
    err = capsys.readouterr().err
    assert err == "mwa: error: --speed = -1 rpm is out of range: must be >= 0\n"
    monkeypatch.setitem(cli._COMMANDS, "config", internal)
    assert cli.main(["config", "--dump"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mwa: internal error: operands could not be broadcast")
    assert "--debug shows the traceback" in err
    with pytest.raises(ValueError, match="operands could not be broadcast"):
        cli.main(["--debug", "config", "--dump"])
    assert cli.main(["bearing", "--config", "no-such-file.toml"]) == 2  # a missing file is bad input
    assert cli.main(["no-such-command"]) == 2


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"mwa {mk.__version__}"


STUDY = """
[study]
name = "exit_codes"
[simulation]
t_end = 0.02
settle = 0.01
[spectrum]
natural_frequencies = false
[design]
kind = "list"
{configs}
"""
GOOD = "[[design.config]]\noperation = {speed_rpm = 3000.0}\n"
# a 1 mg bracket: the integration diverges (status 4, non-finite), the configuration is flagged and frozen
FAILING = "[[design.config]]\noperation = {speed_rpm = 3000.0}\nwheel = {bracket_mass = 1e-6}\n"


@pytest.mark.parametrize("configs, code", [(GOOD + GOOD, 0), (GOOD + FAILING, 3), (FAILING, 1)])
def test_a_study_exits_0_3_or_1_as_all_some_or_none_of_its_configurations_succeed(
    tmp_path, capsys, configs, code, write_study
):
    study = write_study(STUDY.replace("{configs}", configs), "s.toml")
    assert cli.main(["run", str(study), "-o", str(tmp_path / "s.nc"), "--no-progress"]) == code
    out = capsys.readouterr().out
    assert (" x status " in out) == (code != 0)

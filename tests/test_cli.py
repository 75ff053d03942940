"""The ``mwa`` command line (in-process through main(), and once as the installed console script)."""

import json
import os
import subprocess
import sys
import tomllib

import pytest

from mwa_kernels import Parameters, parameters_from_toml

BALL_KEYS = {"Q_inner", "Q_outer", "beta_inner", "beta_outer", "delta_inner", "delta_outer", "film_inner", "film_outer"}


def test_config_dump_is_the_complete_default_set(tmp_path, mwa):
    code, out, _ = mwa("config", "--dump")
    assert code == 0
    assert parameters_from_toml(out) == Parameters()
    assert "[m]" in out and "[kg]" in out and "[rpm]" in out
    target = tmp_path / "defaults.toml"
    assert mwa("config", "--dump", str(target))[0] == 0
    assert tomllib.loads(target.read_text())["bearing"]["n_balls"] == 12


def test_config_dump_paper_is_the_papers_case_and_config_applies_on_it(tmp_path, mwa):
    default = tomllib.loads(mwa("config", "--dump")[1])
    assert default["waviness"]["inner_radial"] == default["waviness"]["outer_radial"] == []
    assert default["model"]["waviness_phase"] == "geometric"
    code, out, _ = mwa("config", "--dump", "--paper")
    assert code == 0 and parameters_from_toml(out) == Parameters.paper()
    paper = tomllib.loads(out)
    assert [h["order"] for h in paper["waviness"]["inner_radial"]] == list(range(1, 13))
    assert paper["model"]["waviness_phase"] == "paper"
    cfg = tmp_path / "wheel.toml"
    cfg.write_text("[bearing]\nn_balls = 10\n")
    target = tmp_path / "paper10.toml"
    assert mwa("config", "--paper", "--config", str(cfg), "--dump", str(target))[0] == 0
    assert parameters_from_toml(target.read_text()) == Parameters.paper().with_values("bearing", n_balls=10)
    # the file after the other options, and the complete dump of the paper's case, given back as --config,
    # is the paper's case on the default wheel
    assert mwa("config", "--dump", "--paper", str(tmp_path / "paper.toml"))[0] == 0
    again = mwa("config", "--config", str(tmp_path / "paper.toml"), "--dump")[1]
    assert parameters_from_toml(again) == Parameters.paper()
    code, _, err = mwa("config", "--dump", str(tmp_path / "a.toml"), str(tmp_path / "b.toml"))
    assert code == 2 and "name one file to write" in err and not (tmp_path / "a.toml").exists()


def test_paper_option_starts_a_command_from_the_papers_case(mwa):
    args = ("bearing", "--speed", "5000", "--radial", "40", "--json")
    smooth = json.loads(mwa(*args)[1])
    default = json.loads(mwa(*args, "--waviness-at", "0.01")[1])
    paper = json.loads(mwa(*args, "--waviness-at", "0.01", "--paper")[1])
    assert default["waviness_phase"] == "geometric" and paper["waviness_phase"] == "paper"
    # the default wheel has no waviness to freeze (the frozen ball azimuths move the race by 1e-11 m, rad); the
    # paper's case moves it by 4e-8 m across the radial load
    assert default["displacement"] == pytest.approx(smooth["displacement"], abs=1e-10)
    assert abs(paper["displacement"][1] - smooth["displacement"][1]) > 3e-8


def test_bearing_json_has_the_documented_keys(mwa):
    code, out, _ = mwa("bearing", "--preload", "50", "--speed", "0", "--json")
    assert code == 0
    report = json.loads(out)
    for key in ("K_inner", "K_outer", "displacement", "balls", "stiffness", "status"):
        assert key in report
    assert report["status"] == "converged" and len(report["displacement"]) == 5
    assert len(report["balls"]) == 12 and BALL_KEYS <= set(report["balls"][0])
    assert len(report["stiffness"]) == 5 and all(len(row) == 5 for row in report["stiffness"])
    assert report["K_inner"] == pytest.approx(2.371e10, rel=1e-3)
    assert 50 == pytest.approx(-report["restoring_force"][2], rel=1e-10)


def test_bearing_options_reach_the_solver(mwa):
    base = json.loads(mwa("bearing", "--paper", "--speed", "5000", "--json")[1])
    loaded = json.loads(
        mwa(
            "bearing",
            "--paper",
            "--speed",
            "5000",
            "--radial",
            "40",
            "--moment",
            "0.2",
            "--formulation",
            "paper",
            "--waviness-at",
            "0.01",
            "--json",
        )[1]
    )
    assert loaded["formulation"] == "paper" and loaded["waviness_time"] == 0.01
    assert loaded["load"][0] == 40 and loaded["load"][4] == 0.2
    assert abs(loaded["displacement"][0]) > 1e-8 and base["displacement"][0] == pytest.approx(0, abs=1e-15)
    # the paper formulation's stiffness is diagonal
    k = loaded["stiffness"]
    assert all(k[i][j] == 0 for i in range(5) for j in range(5) if i != j)


def test_bearing_table_is_readable(mwa):
    code, out, _ = mwa("bearing", "--speed", "0")
    assert code == 0
    for text in ("K_inner", "pre-deflection", "beta_i", "stiffness", "axial", "radial", "tilt"):
        assert text in out


def test_config_file_overrides_and_unknown_keys(tmp_path, mwa):
    cfg = tmp_path / "wheel.toml"
    cfg.write_text("[bearing]\ncontact_angle_deg = 25.0\n[operation]\npreload = 80.0\n")
    report = json.loads(mwa("bearing", "--config", str(cfg), "--speed", "0", "--json")[1])
    assert -report["restoring_force"][2] == pytest.approx(80, rel=1e-10)
    assert report["balls"][0]["beta_outer"] > 0.4
    cfg.write_text("[bearing]\ncontact_angel_deg = 25.0\n")
    code, out, err = mwa("bearing", "--config", str(cfg))
    assert code == 2 and out == ""
    assert "bearing.contact_angel_deg" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bearing", "--clearance=-1e-6"], "bearing.diametral_clearance = -1e-06 m is out of range"),
        (["bearing", "--load", "1,2,3"], "--load '1,2,3' has 3 values"),
        (["bearing", "--speed", "abc"], "invalid float value"),
        (["bearing", "--formulation", "literal"], "invalid choice"),
        (["bearing", "--radial", "nan"], "--radial = nan is not finite"),
        (["bearing", "--config", "/nonexistent/x.toml"], "No such file"),
        (["simulate-everything"], "invalid choice"),
        ([], "required"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(argv, message, mwa):
    code, out, err = mwa(*argv)
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_console_script_prints_pure_json(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "mwa")
    done = subprocess.run([exe, "bearing", "--speed", "1000", "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "converged"
    # a bearing takes any load, none axial included (issue 13); the wheel's preload rule is the wheel's
    bad = subprocess.run(
        [exe, "bearing", "--preload", "0", "--radial", "nan"], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == 2 and bad.stderr.strip().startswith("mwa: error: --radial = nan is not finite")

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
    assert parameters_from_toml(out) == Parameters.paper()
    assert "[m]" in out and "[kg]" in out and "[rpm]" in out
    target = tmp_path / "defaults.toml"
    assert mwa("config", "--dump", str(target))[0] == 0
    assert tomllib.loads(target.read_text())["bearing"]["n_balls"] == 12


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
    base = json.loads(mwa("bearing", "--speed", "5000", "--json")[1])
    loaded = json.loads(
        mwa(
            "bearing",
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

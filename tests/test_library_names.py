"""Library errors name the library's own arguments; a caller (the command line) passes its names for them
(``names=``), so that the same check says ``--load`` on the command line and ``text`` from Python."""

import pytest
from test_tolerance import one_line_spec

from mwa_kernels.bearing import bearing_load
from mwa_kernels.cli import main


def test_bearing_load_names_its_arguments_unless_told_the_callers_names():
    assert bearing_load("1,2,3,4,5") == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert bearing_load(preload=30.0, radial=2.0, moment=0.5) == [2.0, 0.0, 30.0, 0.0, 0.5]
    with pytest.raises(ValueError, match=r"^text '1,2,3' has 3 values: must be five"):
        bearing_load("1,2,3")
    with pytest.raises(ValueError, match=r"^text gives the whole load: not together with preload, radial, moment$"):
        bearing_load("1,2,3,4,5", radial=1.0)
    with pytest.raises(ValueError, match=r"^text FW = nan is not finite$"):
        bearing_load("1,2,nan,4,5")
    flags = {"text": "--load", "preload": "--preload/--axial", "radial": "--radial", "moment": "--moment"}
    with pytest.raises(ValueError, match=r"^--load 'a,b' is invalid: must be five numbers FU,FV,FW,MU,MV"):
        bearing_load("a,b", names=flags)
    with pytest.raises(ValueError, match=r"^--load gives the whole load: not together with --preload/--axial, "):
        bearing_load("1,2,3,4,5", preload=3.0, names=flags)


def test_the_bearing_command_still_names_its_flags(capsys):
    assert main(["bearing", "--load", "1,2,3,4,5", "--radial", "1", "--speed", "0"]) == 2
    assert "--load gives the whole load: not together with --preload/--axial, --radial, --moment" in (
        capsys.readouterr().err
    )


def test_tolerance_with_settings_names_its_arguments_unless_told_the_callers_names():
    spec = one_line_spec()
    assert spec.with_settings(wheels=1000, seed=3).wheels == 1000
    with pytest.raises(ValueError, match=r"^wheels = 5 is out of range"):
        spec.with_settings(wheels=5)
    with pytest.raises(ValueError, match=r"^seed = -1 "):
        spec.with_settings(seed=-1)
    with pytest.raises(ValueError, match=r"^--wheels = 5 is out of range"):
        spec.with_settings(wheels=5, names={"wheels": "--wheels", "seed": "--seed"})

"""``mwa export --to basilisk`` (export/_basilisk.py): X.json and the script X.py that creates the wheel with
Basilisk's rwFactory. The files are read back as Basilisk reads them: the JSON's ``rwFactory_create`` as the
keywords of ``rwFactory.create`` (AVSLab/basilisk src/utilities/simIncludeRW.py, ``rwFactory.create``: the
keywords it reads, the types it checks, Omega and Omega_max in RPM), the script run by Python against a stand-in
of that module that checks what create checks, and, where Basilisk is installed (``bsk``), the script run
against Basilisk itself, whose state effector's JitterSimple force (reactionWheelStateEffector.cpp,
``updateContributions``) must be U_s Omega^2."""

import ast
import inspect
import json
import math
import runpy
import sys
import types

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels._errors import InputError
from mwa_kernels.disturbance import fit_disturbance_model
from mwa_kernels.export import FORMATS, MARK, export
from mwa_kernels.export import export_source as make_source
from mwa_kernels.system import interface_reference_z

#: The keywords rwFactory.create reads (simIncludeRW.py, bsk 2.12.1): any other it ignores without a word.
CREATE_KEYWORDS = {
    "RWModel",
    "useRWfriction",
    "useMinTorque",
    "useMaxTorque",
    "maxMomentum",
    "P_max",
    "betaStatic",
    "label",
    "fCoulomb",
    "fStatic",
    "cViscous",
    "u_min",
    "u_max",
    "Omega_max",
    "Js",
    "rWB_B",
    "Omega",
}
#: The types create checks (isinstance; it exits on another): the rest it takes as they come.
CREATE_TYPES = {"RWModel": int, "useMaxTorque": bool, "Omega_max": float, "Js": float, "Omega": float, "rWB_B": list}
#: Basilisk's enum RWModels (simulation/dynamics/reactionWheels/reactionWheelSupport.h).
RW_MODELS = {"BalancedWheels": 0, "JitterSimple": 1, "JitterFullyCoupled": 2}


@pytest.fixture(scope="module")
def exported(export_source, tmp_path_factory):
    """(json dict, the script's path, the script's text, the files export returned) of export_source."""
    path = tmp_path_factory.mktemp("basilisk") / "wheel.json"
    files = export(export_source, "basilisk", path)
    script = path.with_suffix(".py")
    return json.loads(path.read_text(encoding="utf-8")), script, script.read_text(encoding="utf-8"), files


def _line(source, family, line):
    table = source.model.table()
    return table[(table["family"] == family) & (table["line"] == line)].iloc[0]


def test_files_are_the_json_and_its_script(exported, tmp_path):
    doc, script, _, files = exported
    assert files == (script.with_suffix(".json"), script)
    assert FORMATS["basilisk"].files(tmp_path / "w.json") == (tmp_path / "w.json", tmp_path / "w.py")
    with pytest.raises(InputError, match=r"-o .*w\.py: the export writes its \.py file beside it"):
        FORMATS["basilisk"].files(tmp_path / "w.py")


def test_json_holds_the_factory_keywords_and_values_of_the_model(exported, export_source):
    doc, *_ = exported
    wheel = export_source.params.wheel
    create = doc["rwFactory_create"]
    assert doc["rwType"] == "custom"
    assert create == {
        "Omega_max": export_source.max_speed_rpm,
        "Js": wheel.flywheel_polar_inertia,
        "RWModel": RW_MODELS["JitterSimple"],
        "useMaxTorque": False,
    }
    assert create["Omega_max"] == 5000.0  # the run-up's highest speed [RPM], as create takes it
    assert set(create) | set(doc["scenario_keywords"]) <= CREATE_KEYWORDS
    for key, value in create.items():
        assert isinstance(value, CREATE_TYPES[key]), key
    after = doc["set_after_create"]
    assert after == {
        "U_s": _line(export_source, "radial_force", "Omega")["C"],
        "U_d": _line(export_source, "radial_moment", "Omega")["C"],
        "mass": wheel.flywheel_mass,
        "Jt": wheel.flywheel_diametral_inertia,
        "Jg": wheel.flywheel_diametral_inertia,
    }
    # the synthetic run-up's imbalance lines (test_disturbance.EXPECTED), fitted to 1 %
    assert after["U_s"] == pytest.approx(2e-6, rel=0.01)
    assert after["U_d"] == pytest.approx(3e-7, rel=0.01)
    assert doc["imbalance_lines"]["U_s"]["unit"] == "kg m" and doc["imbalance_lines"]["U_d"]["unit"] == "kg m2"
    assert doc["rotor_imbalance"]["U_s"] == wheel.static_imbalance
    assert doc["rotor_imbalance"]["U_d"] == wheel.dynamic_imbalance
    assert doc["moment_reference"]["z_m"] == interface_reference_z(wheel) == -0.03
    units = doc["units"]
    for section in ("rwFactory_create", "set_after_create", "rotor_imbalance"):
        for key in doc[section]:
            if key != "text":
                assert f"{section}.{key}" in units, (section, key)
    assert units["rwFactory_create.Omega_max"].startswith("RPM")
    assert units["set_after_create.U_s"].startswith("kg m ") and units["set_after_create.U_d"].startswith("kg m^2")
    assert "Omega in rad/s" in units["C"]


def test_the_other_lines_are_a_separate_table(exported, export_source):
    doc, *_ = exported
    table = doc["lines_not_in_basilisk"]
    assert "carry the 1x line only" in table["note"] and "1x (Omega) line only" in doc["basilisk"]["only_the_1x_line"]
    expected = [
        row
        for row in export_source.model.table().to_dict("records")
        if (row["family"], row["line"]) not in {("radial_force", "Omega"), ("radial_moment", "Omega")}
    ]
    assert len(table["lines"]) == len(expected) == 6
    for got, want in zip(table["lines"], expected):
        assert list(got) == table["columns"]
        assert {k: got[k] for k in ("family", "line", "h", "C", "unit")} == {
            k: want[k] for k in ("family", "line", "h", "C", "unit")
        }
    by_line = {(r["family"], r["line"]): r for r in table["lines"]}
    assert by_line[("axial_force", "2Omega")]["forward_fraction"] is None  # an axial line has no whirl
    assert by_line[("radial_force", "Omega+IF_2")]["amplified_ranges"].startswith("2462-2692 rpm")
    assert by_line[("radial_moment", "Omega-OF_4")]["amplitude_unit"] == "N m"


def test_provenance_and_resonance_warning_in_both_files(exported, export_source):
    doc, script, text, _ = exported
    json_text = script.with_suffix(".json").read_text(encoding="utf-8")
    assert MARK in json_text[:300] and MARK in text.splitlines()[0]
    header = export_source.header()
    assert doc["provenance"] == {k: v for k, v in header if k != "warning"}
    assert doc["provenance"]["model_version"] == "mwa_kernels 0.0.test"
    assert doc["warnings"] == [v for k, v in header if k == "warning"]
    assert any("radial_force Omega+IF_2" in w and "amplified" in w for w in doc["warnings"])
    comments = [line for line in text.splitlines() if line.startswith("#")]
    for key, value in header:
        assert f"# {key}: {value}" in comments
    assert any(line.startswith("# units:") for line in comments)
    assert any("1x (Omega) line only" in line for line in comments)


def _fake_basilisk(monkeypatch):
    """Stand-ins for Basilisk.utilities.simIncludeRW and Basilisk.architecture.messaging: rwFactory.create
    records its call and checks what the real one checks (simIncludeRW.py: the types, the keywords it reads, a
    positive u_max unless useMaxTorque is False), and returns an object with what create sets from them (Js, and
    Omega, Omega_max converted to rad/s) that takes further attributes."""
    calls = []

    class rwFactory:
        def create(self, rwType, gsHat_B, **kwargs):
            unknown = set(kwargs) - CREATE_KEYWORDS
            assert not unknown, f"rwFactory.create ignores {unknown}"
            for key, kind in CREATE_TYPES.items():
                if key in kwargs:
                    assert isinstance(kwargs[key], kind), (key, kwargs[key])
            assert kwargs.get("useMaxTorque", True) is False or kwargs.get("u_max", -1.0) > 0
            calls.append((rwType, gsHat_B, kwargs))
            rpm = math.pi / 30  # macros.RPM
            return types.SimpleNamespace(
                Js=kwargs["Js"],
                Omega_max=kwargs["Omega_max"] * rpm,
                Omega=kwargs["Omega"] * rpm,
                RWModel=kwargs["RWModel"],
            )

    basilisk = types.ModuleType("Basilisk")
    utilities = types.ModuleType("Basilisk.utilities")
    architecture = types.ModuleType("Basilisk.architecture")
    sim_include_rw = types.ModuleType("Basilisk.utilities.simIncludeRW")
    messaging = types.ModuleType("Basilisk.architecture.messaging")
    sim_include_rw.rwFactory = rwFactory
    for name, value in RW_MODELS.items():
        setattr(messaging, name, value)
    basilisk.utilities, basilisk.architecture = utilities, architecture
    utilities.simIncludeRW, architecture.messaging = sim_include_rw, messaging
    for module in (basilisk, utilities, architecture, sim_include_rw, messaging):
        monkeypatch.setitem(sys.modules, module.__name__, module)
    return rwFactory, calls


def test_script_creates_the_wheel_with_the_json_keywords(exported, monkeypatch, capsys):
    doc, script, text, _ = exported
    imports = [n for n in ast.walk(ast.parse(text)) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert {n.module for n in imports if isinstance(n, ast.ImportFrom)} == {
        "Basilisk.utilities",
        "Basilisk.architecture",
    }
    assert not [n for n in imports if isinstance(n, ast.Import)]
    factory, calls = _fake_basilisk(monkeypatch)
    namespace = runpy.run_path(str(script), run_name="__main__")
    assert f"U_s = {doc['set_after_create']['U_s']} kg m" in capsys.readouterr().out
    scenario = {"Omega": 0.0, "rWB_B": [0.0, 0.0, 0.0]}
    assert calls == [("custom", [0.0, 0.0, 1.0], {**doc["rwFactory_create"], **scenario})]
    # a scenario's own speed and position, given as ints and a tuple, reach create as the floats it demands
    wheel = namespace["create_wheel"](factory(), [1, 0, 0], Omega=3000, rWB_B=(0, 0, -0.03))
    assert calls[-1] == ("custom", [1, 0, 0], {**doc["rwFactory_create"], "Omega": 3000.0, "rWB_B": [0.0, 0.0, -0.03]})
    assert {k: getattr(wheel, k) for k in doc["set_after_create"]} == doc["set_after_create"]
    assert namespace["MOMENT_REFERENCE_Z_M"] == doc["moment_reference"]["z_m"]


def test_companion_script_never_over_a_foreign_file(export_source, tmp_path):
    path = tmp_path / "wheel.json"
    foreign = tmp_path / "wheel.py"
    foreign.write_text("print('my own script')\n")
    with pytest.raises(InputError, match=r"wheel\.py exists and was not written by an export"):
        export(export_source, "basilisk", path)
    assert not path.exists() and foreign.read_text() == "print('my own script')\n"
    foreign.write_text(f"# {MARK}: an earlier export\n")
    export(export_source, "basilisk", path)
    assert "def create_wheel(" in foreign.read_text(encoding="utf-8") and path.exists()


def test_a_parameter_file_is_refused(tmp_path):
    source = make_source(Parameters(), speeds_rpm=[1000.0, 2000.0])
    with pytest.raises(InputError, match="--to basilisk writes the harmonic disturbance model.*not a parameter file"):
        export(source, "basilisk", tmp_path / "wheel.json")
    assert not list(tmp_path.iterdir())


def test_a_model_without_its_wheel_asks_for_the_parameters(export_source, tmp_path):
    ds = export_source.model.dataset.copy()
    del ds.attrs["study_file"]
    with pytest.raises(InputError, match="--to basilisk needs the wheel's parameters.*--config WHEEL.toml"):
        export(make_source(ds), "basilisk", tmp_path / "wheel.json")
    assert not list(tmp_path.iterdir())


def test_a_model_without_the_moment_line_is_refused(export_runup, tmp_path):
    model = fit_disturbance_model(export_runup, families=("radial_force", "axial_force"))
    with pytest.raises(InputError, match="sets U_d from the radial_moment Omega line, which is not in the model"):
        export(make_source(model.dataset), "basilisk", tmp_path / "wheel.json")
    assert not list(tmp_path.iterdir())


def test_basilisk_builds_the_wheel_and_its_imbalance_force_is_U_s_omega_squared(exported):
    """With Basilisk installed: the script builds the wheel in Basilisk's own rwFactory, Basilisk holds the
    exported values (in rad/s where it converts), and the state effector's JitterSimple contribution
    (reactionWheelStateEffector.cpp, updateContributions) is F = U_s Omega^2 and rWB_B x F + U_d Omega^2."""
    pytest.importorskip("Basilisk")
    from Basilisk.architecture import messaging
    from Basilisk.simulation import reactionWheelStateEffector
    from Basilisk.utilities import macros, simIncludeRW

    doc, script, *_ = exported
    after, speed_rpm = doc["set_after_create"], 3000.0
    rWB_B = [0.1, -0.2, 0.3]
    factory = simIncludeRW.rwFactory()
    rw = runpy.run_path(str(script))["create_wheel"](factory, [0.0, 0.0, 1.0], Omega=speed_rpm, rWB_B=rWB_B)
    assert (
        list(factory.rwList) == ["RW1"] and rw.RWModel == messaging.JitterSimple == doc["rwFactory_create"]["RWModel"]
    )
    assert (rw.U_s, rw.U_d, rw.mass, rw.Jt, rw.Jg) == tuple(after[k] for k in ("U_s", "U_d", "mass", "Jt", "Jg"))
    assert rw.Js == doc["rwFactory_create"]["Js"]
    assert rw.Omega_max == pytest.approx(doc["rwFactory_create"]["Omega_max"] * macros.RPM, rel=1e-15)
    # the JSON's keywords, given to create as they are, build the same wheel; create reads every one of them
    from_json = simIncludeRW.rwFactory().create(
        doc["rwType"], [0.0, 0.0, 1.0], Omega=speed_rpm, rWB_B=rWB_B, **doc["rwFactory_create"]
    )
    for key, value in after.items():
        setattr(from_json, key, value)
    same = ("Js", "Jt", "Jg", "mass", "U_s", "U_d", "Omega", "Omega_max", "RWModel", "u_max")
    assert [getattr(from_json, k) for k in same] == [getattr(rw, k) for k in same]
    create_source = inspect.getsource(simIncludeRW.rwFactory.create)
    assert all(f"kwargs['{k}']" in create_source for k in [*doc["rwFactory_create"], *doc["scenario_keywords"]])
    omega = speed_rpm * 2 * math.pi / 60  # [rad/s]
    assert rw.Omega == pytest.approx(omega, rel=1e-15)

    effector = reactionWheelStateEffector.ReactionWheelStateEffector()
    effector.addReactionWheel(rw)
    states = reactionWheelStateEffector.DynParamManager()
    effector.setPropName_vehicleGravity("g_N")
    states.createProperty("g_N", [[0.0], [0.0], [0.0]])
    effector.registerStates(states)
    effector.linkInStates(states)
    effector.Reset(0)
    effector.updateEffectorMassProps(0.0)  # the wheel's axes at its angle theta (0)
    contributions = reactionWheelStateEffector.BackSubMatrices()
    zero = [[0.0], [0.0], [0.0]]
    contributions.vecTrans, contributions.vecRot = zero, zero
    effector.updateContributions(0.0, contributions, zero, zero, zero)  # at rest in N, no gravity
    force = np.ravel(contributions.vecTrans)
    assert np.linalg.norm(force) == pytest.approx(after["U_s"] * omega**2, rel=1e-12)  # 0.1976 N at 3000 rpm
    assert force[2] == 0.0  # radial: perpendicular to the spin axis
    w2 = force / np.linalg.norm(force)
    torque = np.ravel(contributions.vecRot)
    np.testing.assert_allclose(torque, np.cross(rWB_B, force) + after["U_d"] * omega**2 * w2, rtol=1e-12, atol=0)

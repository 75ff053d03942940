"""The ``ross`` export (mwa_kernels/export/_ross.py): the bearing pair as ROSS BearingElement TOML, read back as
ROSS reads it (petrobras/ross: ross/element.py ``Element.load``, the file's first table to
ross/bearing_seal_element.py ``BearingElement.read_toml_data``, which passes its keys to
``BearingElement.__init__``), and the terms ROSS cannot take in the CSV beside it. The coefficients are
checked against linear.linearize computed here at the same speeds."""

import tomllib

import numpy as np
import pandas as pd
import pytest

from mwa_kernels import Parameters
from mwa_kernels.export import MARK, ExportSource, export, export_source
from mwa_kernels.io import read_table
from mwa_kernels.linear import linearize

SPEEDS = (1000.0, 3000.0, 5000.0)  # rpm; three, so that ROSS interpolates quadratically through them
#: The keys BearingElement.save writes for a bearing tied to ground: __init__'s arguments (ross 2.0 - 3.x,
#: bearing_seal_element.py) but n_link, which is None and which toml.dump leaves out.
ROSS_KEYS = {
    "n", "kxx", "cxx", "mxx", "kyy", "kxy", "kyx", "cyy", "cxy", "cyx", "myy", "mxy", "myx",
    "kzz", "czz", "mzz", "frequency", "tag", "scale_factor", "color",
}  # fmt: skip
#: The upper bearing's frame is half a turn about x (docs/model.md section 5, T_U): u, v, w, theta_u, theta_v
#: of the wheel's frame are u, -v, -w, theta_u, -theta_v of the upper bearing's.
TURN = np.diag([1.0, -1.0, -1.0, 1.0, -1.0])
NAMES = ("x", "y", "z", "alpha", "beta")
IN_ROSS = {(0, 0), (0, 1), (1, 0), (1, 1), (2, 2)}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    source = export_source(Parameters.paper(), speeds_rpm=list(SPEEDS))
    paths = export(source, "ross", tmp_path_factory.mktemp("ross") / "wheel_bearings.toml")
    return source, paths


@pytest.fixture(scope="module")
def expected():
    """K of the lower and upper bearing in the wheel's frame (2, speed, 5, 5), from linearize."""
    kb = linearize(Parameters.paper(), SPEEDS).bearing["linear_stiffness"].values
    return np.stack([kb, TURN @ kb @ TURN])


def _table(path):
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    (name,) = data  # one table: Element.load reads the first
    return name, data[name]


def test_the_files_are_the_lower_bearing_the_upper_beside_it_and_the_other_terms(written):
    _, paths = written
    assert [p.name for p in paths] == [
        "wheel_bearings.toml",
        "wheel_bearings.upper_bearing.toml",
        "wheel_bearings.other_terms.csv",
    ]
    assert all(p.is_file() for p in paths)


def test_each_toml_is_one_bearing_element_table_with_the_keys_ross_reads(written):
    _, paths = written
    for path, tag, node in zip(paths[:2], ("lower_bearing", "upper_bearing"), (0, 1)):
        name, table = _table(path)
        assert name == f"BearingElement_{tag}" and set(table) == ROSS_KEYS
        assert (table["tag"], table["n"], table["scale_factor"], table["color"]) == (tag, node, 1, "#355d7a")
        np.testing.assert_allclose(table["frequency"], 2 * np.pi * np.array(SPEEDS) / 60, rtol=1e-15)
        for key in ROSS_KEYS - {"n", "tag", "scale_factor", "color", "frequency"}:
            assert len(table[key]) == len(SPEEDS) and all(isinstance(v, float) for v in table[key]), key


def test_the_coefficients_are_linearizes_in_the_wheels_frame(written, expected):
    _, paths = written
    for b, path in enumerate(paths[:2]):
        _, table = _table(path)
        for key, (i, j) in {"kxx": (0, 0), "kxy": (0, 1), "kyx": (1, 0), "kyy": (1, 1), "kzz": (2, 2)}.items():
            np.testing.assert_array_equal(table[key], expected[b, :, i, j], err_msg=f"{path.name} {key}")
        for key in ("cxx", "cxy", "cyx", "cyy", "czz", "mxx", "mxy", "myx", "myy", "mzz"):
            assert table[key] == [0.0] * len(SPEEDS), key  # the model's bearings have no damping, no mass
    lower, upper = (_table(p)[1] for p in paths[:2])
    assert lower["kxx"][0] > 1e7 and lower["kzz"][0] > 1e6  # a preloaded bearing's stiffness, N/m
    assert upper["kxx"] == lower["kxx"] and upper["kzz"] == lower["kzz"]  # the same bearing and preload
    assert upper["kxy"] == [-k for k in lower["kxy"]]  # turned half a turn about x


def test_the_side_table_holds_the_other_terms_with_their_units(written, expected):
    _, paths = written
    table = pd.read_csv(paths[2], comment="#")
    columns = []
    for i in range(5):
        for j in range(5):
            if (i, j) not in IN_ROSS:
                unit = ("N" if i < 3 else "N m") + "/" + ("m" if j < 3 else "rad")
                columns.append((f"k_{NAMES[i]}_{NAMES[j]} [{unit}]", i, j))
    assert list(table.columns) == ["bearing", "speed [rpm]", "frequency [rad/s]"] + [c for c, _, _ in columns]
    assert list(table.bearing) == ["lower_bearing"] * 3 + ["upper_bearing"] * 3
    np.testing.assert_array_equal(table["speed [rpm]"], SPEEDS * 2)
    np.testing.assert_allclose(table["frequency [rad/s]"], 2 * np.pi * np.array(SPEEDS * 2) / 60, rtol=1e-15)
    for name, i, j in columns:
        np.testing.assert_array_equal(table[name], expected[:, :, i, j].ravel(), err_msg=name)
    tilt = table["k_alpha_alpha [N m/rad]"]
    assert (tilt > 0).all() and np.abs(table["k_x_beta [N/rad]"]).min() > 1e4  # the coupling is no noise
    comments = read_table(paths[2]).attrs["comments"]
    for name in table.columns:  # every column explained
        assert any(c.startswith(f"  {name}: ") for c in comments), name


def test_every_file_states_the_wheel_the_speeds_the_version_and_the_units(written):
    source, paths = written
    for path in paths:
        lines = path.read_text(encoding="utf-8").splitlines()
        assert MARK in lines[0]
        comments = [line[2:] for line in lines if line.startswith("# ")]
        for key, value in source.header():
            assert f"{key}: {value}" in comments, (path.name, key)
        assert "speeds [rpm]: 1000, 3000, 5000" in comments
        assert any(c.startswith("coefficients: computed at export by mwa_kernels ") for c in comments)
        assert any(c.startswith("units (SI, as ROSS assumes): kxx, kxy, kyx, kyy, kzz N/m; cxx") for c in comments)
        assert any(c.startswith("frequency: the wheel speed, 2 pi speed_rpm / 60 [rad/s]") for c in comments)
        assert any(c.startswith("damping: none") and "2e-05 s" in c for c in comments)
        assert any(c.startswith("n: the ROSS rotor node") and "placeholders" in c for c in comments)
    assert dict(source.header())["model_version"].startswith("mwa_kernels ")


def test_a_source_without_the_wheel_or_a_name_ross_misreads_is_refused_before_writing(tmp_path):
    no_wheel = ExportSource(None, None, np.array([1000.0]), {"result": "campaign.nc"})
    with pytest.raises(ValueError, match=r"--to ross needs the wheel's parameters.*--config WHEEL.toml"):
        export(no_wheel, "ross", tmp_path / "b.toml")
    source = export_source(Parameters.paper(), speeds_rpm=[1000.0])
    with pytest.raises(ValueError, match=r"-o .*b\.json: --to ross writes TOML.*name a \.toml file"):
        export(source, "ross", tmp_path / "b.json")
    (tmp_path / "c.upper_bearing.toml").write_text("mine\n")  # a companion an export did not write
    with pytest.raises(ValueError, match="exists and was not written by an export"):
        export(source, "ross", tmp_path / "c.toml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.upper_bearing.toml"]


def test_mwa_export_writes_the_bearings_of_a_parameter_file(tmp_path, mwa):
    from mwa_kernels import dump_parameters

    wheel = tmp_path / "wheel.toml"
    dump_parameters(Parameters.paper(), wheel)
    out = tmp_path / "b.toml"
    code, _, err = mwa("export", wheel, "--to", "ross", "--speeds", "1000,5000", "-o", out)
    assert code == 0, err
    assert f"wrote {out}, {tmp_path / 'b.upper_bearing.toml'}, {tmp_path / 'b.other_terms.csv'}" in err
    assert _table(out)[1]["frequency"] == pytest.approx([2 * np.pi * 1000 / 60, 2 * np.pi * 5000 / 60])
    code, _, err = mwa("export", wheel, "--to", "ross", "--speeds", "1000", "-o", tmp_path / "b.json")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "name a .toml file" in err


def test_ross_loads_each_bearing_with_the_coefficients_at_its_frequencies(written, tmp_path):
    ross = pytest.importorskip("ross")
    _, paths = written
    for path, tag, node in zip(paths[:2], ("lower_bearing", "upper_bearing"), (0, 1)):
        _, table = _table(path)
        bearing = ross.BearingElement.load(path)
        assert (bearing.tag, bearing.n, bearing.n_link) == (tag, node, None)
        np.testing.assert_array_equal(bearing.frequency, table["frequency"])
        for w, index in zip(table["frequency"], range(len(SPEEDS))):
            k = [[table["kxx"][index], table["kxy"][index], 0], [table["kyx"][index], table["kyy"][index], 0]]
            k.append([0, 0, table["kzz"][index]])
            # ROSS interpolates quadratically through three speeds: at them it gives the values written
            np.testing.assert_allclose(bearing.K(w), k, rtol=1e-12, atol=1e-12 * table["kxx"][index])
            np.testing.assert_array_equal(bearing.C(w), np.zeros((3, 3)))
        bearing.save(tmp_path / path.name)  # ROSS writes the same table again
        assert tomllib.loads((tmp_path / path.name).read_text()) == tomllib.loads(path.read_text())


def test_a_runup_exports_its_wheels_bearings_at_its_speeds_with_its_provenance(export_source, tmp_path):
    lower, _, side = export(export_source, "ross", tmp_path / "runup.toml")
    _, table = _table(lower)
    np.testing.assert_allclose(table["frequency"], 2 * np.pi * export_source.speeds_rpm / 60, rtol=1e-15)
    text = lower.read_text(encoding="utf-8")
    assert "# wheel: study runup_disturbance (wheel paper)" in text and "# model_version: mwa_kernels 0.0.test" in text
    assert "# warning: radial_force Omega+IF_2" in text  # the run-up's resonance, stated as every export does
    assert len(pd.read_csv(side, comment="#")) == 2 * export_source.speeds_rpm.size

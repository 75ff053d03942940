"""``mwa export --to s2e``: the directory read back as s2e-core reads it (ut-issl/s2e-core, reimplemented here
from its source), its numbers against the model and the Campbell diagram, its comments, and the companion rule.

s2e's readers, reimplemented below: ExtLibraries/inih/ini.c ``ini_parse_stream`` (with ini.h's settings:
INI_START_COMMENT_PREFIXES and INI_INLINE_COMMENT_PREFIXES "//", INI_MAX_LINE 200, inline comments on) and
cpp/INIReader.cpp (case-folded ``section=name`` keys, GetString / GetInteger / GetReal);
src/setting_file_reader/initialize_file_access.cpp (``ReadString``: the inline ``//`` and SETTINGS_DIR_FROM_EXE;
``ReadEnable``; ``ReadCsvDouble``: every line, split at commas, std::stod per field); and the keys
src/components/real/aocs/reaction_wheel.cpp ``InitParams`` reads from ``REACTION_WHEEL_JITTER_<id>``.
"""

import dataclasses
import math
import re

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels.export import MARK, export
from mwa_kernels.export import export_source as make_source
from mwa_kernels.linear import linearize, modal_analysis

#: reaction_wheel.cpp InitParams: the keys of the jitter section, in the order it reads them
S2E_KEYS = [
    "jitter_calculation",
    "jitter_logging",
    "fast_prescaler",
    "radial_force_harmonics_coefficient_file",
    "radial_torque_harmonics_coefficient_file",
    "harmonics_degree",
    "structural_resonance_frequency_Hz",
    "damping_factor",
    "bandwidth",
    "considers_structural_resonance",
]
SECTION = "REACTION_WHEEL_JITTER_1"  # "REACTION_WHEEL_JITTER_" + actuator_id, the sample's wheel 1
SETTINGS_DIR_FROM_EXE = "../settings"  # the examples' CMakeLists default: relative to the working directory
INI_MAX_LINE = 200


def _fgets_lines(data: bytes):
    """ini_parse_file's reader: fgets into a buffer of INI_MAX_LINE bytes (a longer line comes in pieces)."""
    pos = 0
    while pos < len(data):
        end = data.find(b"\n", pos, pos + INI_MAX_LINE - 1)
        stop = end + 1 if end >= 0 else min(pos + INI_MAX_LINE - 1, len(data))
        yield data[pos:stop].decode("utf-8")
        pos = stop


def _before_comment(s: str, chars: str | None) -> int:
    """ini.c find_chars_or_comment: the index of the first of ``chars``, or of a "/" after whitespace."""
    was_space = False
    for k, c in enumerate(s):
        if (chars and c in chars) or (was_space and c == "/"):
            return k
        was_space = c.isspace()
    return len(s)


def inih_parse(path) -> dict[str, str]:
    """ini.c ini_parse_stream with INIReader's ValueHandler: {"section=name" (lower case): value}; a parse error
    raises, as IniAccess's constructor does (std::runtime_error "Error reading INI file")."""
    values, section = {}, ""
    data = path.read_bytes()
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    for lineno, line in enumerate(_fgets_lines(data), 1):
        start = line.rstrip().lstrip()
        if start == "" or start[0] == "/":  # strchr("//", *start): "/" or the terminating NUL
            continue
        if start[0] == "[":
            end = _before_comment(start[1:], "]")
            if end == len(start) - 1:
                raise ValueError(f"{path}:{lineno}: no ']' on a section line")
            section = start[1 : 1 + end]
            continue
        end = _before_comment(start, "=:")
        if end == len(start) or start[end] not in "=:":
            raise ValueError(f"{path}:{lineno}: no '=' or ':' on a name=value line: {line!r}")
        name, value = start[:end].rstrip(), start[end + 1 :]
        value = value[: _before_comment(value, None)].strip()
        key = f"{section}={name}".lower()
        values[key] = values[key] + "\n" + value if values.get(key) else value
    return values


def read_string(ini: dict, key: str) -> str:
    """IniAccess::ReadString: GetString (default "NULL"), the inline // removed, SETTINGS_DIR_FROM_EXE replaced."""
    value = ini.get(f"{SECTION}={key}".lower()) or "NULL"
    value = re.sub(r"\s*//.*", "", value)
    return value.replace("SETTINGS_DIR_FROM_EXE", SETTINGS_DIR_FROM_EXE)


_NUMBER = re.compile(r"\s*[+-]?(\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?|inf|nan)", re.IGNORECASE)


def read_double(ini: dict, key: str) -> float:
    """INIReader::GetReal: strtod of the value's longest number prefix, 0 without one."""
    match = _NUMBER.match(ini.get(f"{SECTION}={key}".lower(), ""))
    return float(match.group(0)) if match else 0.0


def read_int(ini: dict, key: str) -> int:
    """INIReader::GetInteger: strtol (base 0, decimal here) of the value's prefix, 0 without one."""
    match = re.match(r"\s*[+-]?\d+", ini.get(f"{SECTION}={key}".lower(), ""))
    return int(match.group(0)) if match else 0


def read_enable(ini: dict, key: str) -> bool:
    """IniAccess::ReadEnable."""
    return read_string(ini, key) in ("ENABLE", "1")


def stod(field: str) -> float:
    """std::stod: leading whitespace skipped, the longest number prefix; std::invalid_argument without one."""
    match = _NUMBER.match(field)
    if not match:
        raise ValueError(f"std::stod: invalid_argument: {field!r}")
    return float(match.group(0))


def read_csv_double(path) -> list[list[float]]:
    """IniAccess::ReadCsvDouble: every line (std::getline), split at ',' (IniAccess::Split: no trailing empty
    field), each field through std::stod."""
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        text = f.read()
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # getline yields no line after the final newline
    for line in lines:
        fields = line.split(",")
        while fields and fields[-1] == "":
            fields.pop()
        rows.append([stod(x) for x in fields])
    return rows


@pytest.fixture(scope="module")
def exported(export_source, tmp_path_factory):
    """The export of the paper wheel's synthetic run-up into settings/wheel_s2e, and the s2e working
    directory build/ beside settings/ (SETTINGS_DIR_FROM_EXE = ../settings)."""
    root = tmp_path_factory.mktemp("s2e")
    (root / "build").mkdir()
    files = export(export_source, "s2e", root / "settings" / "wheel_s2e")
    return root, files


@pytest.fixture(scope="module")
def translation_mode(export_source):
    """The wheel's radial translation mode at the top speed, found here by its shape: the lowest mode whose
    modal kinetic energy is mostly the flywheel's translation (u_fw, v_fw). (frequency Hz, damping ratio)."""
    linear = linearize(export_source.params, [export_source.max_speed_rpm])
    ds = modal_analysis(linear).dataset.isel(speed=0)
    shape = ds.mode_shape_real.values + 1j * ds.mode_shape_imag.values  # (dof, mode)
    energy = np.diag(linear.system.mass)[:, None] * np.abs(shape) ** 2
    dofs = list(ds.dof.values)
    translation = (energy[dofs.index("u_fw")] + energy[dofs.index("v_fw")]) / energy.sum(axis=0)
    candidates = np.flatnonzero(translation > 0.5)
    mode = candidates[np.argmin(ds.frequency_hz.values[candidates])]
    return float(ds.frequency_hz.values[mode]), float(ds.damping_ratio.values[mode])


def test_the_directory_holds_the_ini_first_and_the_two_tables(exported):
    root, files = exported
    folder = root / "settings" / "wheel_s2e"
    assert [p.name for p in files] == [
        "reaction_wheel_jitter.ini",
        "radial_force_harmonics_coefficients.csv",
        "radial_torque_harmonics_coefficients.csv",
    ]
    assert all(p.parent == folder and p.is_file() for p in files)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in files)


def test_s2e_reads_the_tables_the_ini_names_with_the_models_h_and_c(exported, export_source, monkeypatch):
    root, files = exported
    ini = inih_parse(files[0])
    monkeypatch.chdir(root / "build")  # s2e opens the paths relative to its working directory
    table = export_source.model.table()
    for key, family in (
        ("radial_force_harmonics_coefficient_file", "radial_force"),
        ("radial_torque_harmonics_coefficient_file", "radial_moment"),
    ):
        path = read_string(ini, key)
        assert path.startswith("../settings/wheel_s2e/")
        rows = read_csv_double(path)
        expected = table[table.family == family]
        assert rows == [[h, c] for h, c in zip(expected.h, expected.C)], family  # h then C, exactly (kg m, kg m^2)
    assert read_int(ini, "harmonics_degree") == max(
        (table.family == f).sum() for f in ("radial_force", "radial_moment")
    )
    # the model's axial lines have no place in s2e's jitter: in neither table
    assert (table.family == "axial_force").sum() == 2
    force = read_csv_double(root / "settings" / "wheel_s2e" / "radial_force_harmonics_coefficients.csv")
    assert [1.0, float(table[(table.family == "radial_force") & (table.line == "Omega")].C.item())] == force[0]


def test_the_section_has_exactly_the_keys_s2e_reads(exported):
    ini = inih_parse(exported[1][0])
    assert set(ini) == {f"{SECTION}={k}".lower() for k in S2E_KEYS}
    assert read_enable(ini, "jitter_calculation") and not read_enable(ini, "jitter_logging")
    assert read_int(ini, "fast_prescaler") == 1
    # every line fits inih's buffer whole (a longer one would be read in pieces, the rest a parse error)
    assert max(len(line) for line in exported[1][0].read_bytes().split(b"\n")) <= INI_MAX_LINE - 2


def test_the_structural_resonance_is_the_wheels_translation_mode(exported, translation_mode):
    ini = inih_parse(exported[1][0])
    frequency_hz, zeta = translation_mode
    assert 200.0 < frequency_hz < 260.0  # the paper wheel's radial translation mode (233 Hz at rest)
    assert read_enable(ini, "considers_structural_resonance")
    assert read_double(ini, "structural_resonance_frequency_Hz") == pytest.approx(frequency_hz, rel=1e-9)
    d, damping = read_double(ini, "bandwidth"), read_double(ini, "damping_factor")
    assert damping == 0.5 and d == pytest.approx(2 * zeta, rel=1e-9)
    # s2e's filter with these values (reaction_wheel_jitter.cpp CalcCoefficients, AddStructuralResonance):
    # a line at the resonance leaves it amplified 1 / d = 1 / (2 zeta), the mode's amplification
    dt = 1e-4
    w = 2 * math.pi * read_double(ini, "structural_resonance_frequency_Hz")
    wn = 2.0 / dt * math.tan(w * dt / 2.0)
    c = [
        4 + 4 * d * damping * dt * wn + (dt * wn) ** 2,
        -8 + 2 * (dt * wn) ** 2,
        4 - 4 * d * damping * dt * wn + (dt * wn) ** 2,
        4 + 4 * damping * dt * wn + (dt * wn) ** 2,
        -8 + 2 * (dt * wn) ** 2,
        4 - 4 * damping * dt * wn + (dt * wn) ** 2,
    ]
    t = np.arange(30000) * dt
    u = np.sin(w * t)
    y = np.zeros_like(u)
    for n in range(2, t.size):
        y[n] = (-c[1] * y[n - 1] - c[2] * y[n - 2] + c[3] * u[n] + c[4] * u[n - 1] + c[5] * u[n - 2]) / c[0]
    late = t > 2.0  # 2 s: e^(-zeta w t) of the start is below 1e-15 by then
    basis = np.column_stack([np.sin(w * t[late]), np.cos(w * t[late])])
    gain = np.hypot(*np.linalg.lstsq(basis, y[late], rcond=None)[0])
    assert gain == pytest.approx(1 / (2 * zeta), rel=1e-6)


def test_the_comments_state_provenance_units_and_the_resonance_warning(exported, export_source):
    text = exported[1][0].read_text(encoding="utf-8")
    comments = [line for line in text.splitlines() if line.startswith("//")]
    assert MARK in comments[0]
    joined = " ".join(line[2:].strip() for line in comments)
    for key in ("wheel", "speeds", "model_version", "git_commit", "parameters_sha256"):
        assert f"{key}: {export_source.provenance[key]}" in joined, key
    assert "speeds: 40 speeds, 500 to 5000 rpm" in joined and "model_version: mwa_kernels 0.0.test" in joined
    assert "warning: radial_force Omega+IF_2 (h = 2.2): amplified" in joined
    assert "C_i in kg m;" in joined and "C_i in kg m^2" in joined and "Omega in rad/s" in joined
    assert "h_i: line frequency / wheel speed frequency [1]" in joined
    assert "not exported: axial_force 2Omega" in joined and "axial_force BS_1" in joined
    assert "structural_resonance_frequency_Hz = " in text and "// [Hz]" in text
    assert "radial_force OF_8 (h = 3.2) at 4371 rpm" in joined  # where s2e amplifies a line: 233.1 Hz / 3.2


def test_no_fixed_frequency_mode_leaves_the_filter_disabled(export_source, tmp_path, monkeypatch):
    from mwa_kernels.export import _s2e

    # below the translation mode's 0.13 % over 500-5000 rpm: no mode qualifies
    monkeypatch.setattr(_s2e, "FIXED_FREQUENCY_SPREAD", 1e-4)
    ini = inih_parse(export(export_source, "s2e", tmp_path / "s2e")[0])
    assert not read_enable(ini, "considers_structural_resonance")
    # the lowest lateral mode: the backward rocking mode, 90 Hz at rest, pulled down by the gyroscopic split
    assert 30.0 < read_double(ini, "structural_resonance_frequency_Hz") < 60.0
    assert "no lateral mode keeps its frequency" in (tmp_path / "s2e" / "reaction_wheel_jitter.ini").read_text()


def test_a_mounting_structure_gives_the_modes_of_the_wheel_on_a_rigid_base(export_source, exported, tmp_path):
    free = {"kind": "mass", "mass": 40.0, "inertia": [2.0] * 3}
    params = export_source.params.with_overrides({"structure": free, "operation": {"gravity": 0.0}})
    ini_path = export(dataclasses.replace(export_source, params=params), "s2e", tmp_path / "s2e")[0]
    ini, rigid = inih_parse(ini_path), inih_parse(exported[1][0])
    key = f"{SECTION}=structural_resonance_frequency_Hz".lower()
    assert ini[key] == rigid[key]
    assert "on a rigid base (its mounting structure left to the spacecraft model)" in " ".join(
        line[2:].strip() for line in ini_path.read_text().splitlines()
    )


def test_a_foreign_file_is_refused_and_an_exports_own_replaced(export_source, tmp_path):
    folder = tmp_path / "s2e"
    folder.mkdir()
    foreign = folder / "radial_force_harmonics_coefficients.csv"
    foreign.write_text("1.0,1e-6\n")
    with pytest.raises(ValueError, match="exists and was not written by an export"):
        export(export_source, "s2e", folder)
    assert sorted(p.name for p in folder.iterdir()) == [foreign.name]  # nothing written
    foreign.unlink()
    first = [p.read_bytes() for p in export(export_source, "s2e", folder)]
    (folder / "reaction_wheel_jitter.ini").write_text("[REACTION_WHEEL_JITTER_1]\n", encoding="utf-8")
    with pytest.raises(ValueError, match="reaction_wheel_jitter.ini exists and was not written by an export"):
        export(export_source, "s2e", folder)
    export(export_source, "s2e", tmp_path / "again")  # a previous export's files are replaced
    files = export(export_source, "s2e", tmp_path / "again")
    assert [p.read_bytes() for p in files][1:] == first[1:]
    # a table edited by hand is no longer the export's (its digest in the ini does not match)
    files[2].write_text("1.0,2e-7\n")
    with pytest.raises(ValueError, match="radial_torque_harmonics_coefficients.csv exists and was not written"):
        export(export_source, "s2e", tmp_path / "again")


def test_sources_and_paths_it_cannot_write_are_refused(export_source, tmp_path):
    parameters = make_source(Parameters.paper(), speeds_rpm=[1000.0, 2000.0])
    with pytest.raises(ValueError, match="--to s2e writes the harmonic disturbance model: give a run-up result"):
        export(parameters, "s2e", tmp_path / "p")
    without_wheel = dataclasses.replace(export_source, params=None)
    with pytest.raises(ValueError, match="--to s2e needs the wheel's parameters.*--config WHEEL.toml"):
        export(without_wheel, "s2e", tmp_path / "w")
    with pytest.raises(ValueError, match=r"writes a directory .* not a \.ini file"):
        export(export_source, "s2e", tmp_path / "wheel.ini")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a file"):
        export(export_source, "s2e", tmp_path / "file")
    with pytest.raises(ValueError, match="a directory name ending in whitespace cuts s2e's path"):
        export(export_source, "s2e", tmp_path / "wheel ")
    with pytest.raises(ValueError, match="longer than the 198 bytes s2e's ini parser reads"):
        export(export_source, "s2e", tmp_path / ("w" * 100))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]

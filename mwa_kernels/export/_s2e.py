"""``mwa export --to s2e``: the wheel's harmonic disturbance model for the reaction-wheel jitter of s2e-core
(ut-issl/s2e-core), written into the directory named: the ini ``reaction_wheel_jitter.ini`` (its section
``[REACTION_WHEEL_JITTER_1]``, the provenance, units and warnings in ``//`` comments) and the two headerless
tables it names, ``radial_force_harmonics_coefficients.csv`` and ``radial_torque_harmonics_coefficients.csv``.

What reads them, in s2e-core (src/ at v9.0.0 and its main branch; the section and its keys are the same since
v7.0.0, when the jitter keys left ``[REACTION_WHEEL_n]``; the path placeholder is SETTINGS_DIR_FROM_EXE since
v8.0.0, INI_FILE_DIR_FROM_EXE in v7):

- ``components/real/aocs/reaction_wheel.cpp``, ``InitParams``: reads the section ``"REACTION_WHEEL_JITTER_" +
  actuator_id`` of the wheel's ini (the file that holds ``[REACTION_WHEEL_<id>]`` too): jitter_calculation,
  jitter_logging (ReadEnable: "ENABLE" or "1"), fast_prescaler (ReadInt; the jitter update interval is
  fast_prescaler x the component update period), the two file paths (ReadString), harmonics_degree
  (ReadInt), structural_resonance_frequency_Hz, damping_factor, bandwidth (ReadDouble) and
  considers_structural_resonance (ReadEnable); then ``IniAccess(path).ReadCsvDouble(rows, harmonics_degree)``
  for each table. These ten keys are the section (``KEYS``).
- ``setting_file_reader/initialize_file_access.cpp``: ``ReadCsvDouble`` reads every line of the file, splits
  it at commas and converts each field with ``std::stod``: no header and no comment line survive it (stod
  throws), and harmonics_degree only reserves memory, it does not limit the rows. ``ReadString`` drops an
  inline ``//`` comment and replaces ``SETTINGS_DIR_FROM_EXE`` by the compile-time path of that name
  (common.cmake; the examples' CMakeLists default ``../settings``); the file is then opened as given: a
  relative path is relative to the working directory of the s2e process, not to the ini.
- ``ExtLibraries/inih`` (ini.h, ini.c; cpp/INIReader.cpp), the ini parser on Linux and macOS: a line whose
  first non-blank character is ``/`` is a comment (INI_START_COMMENT_PREFIXES "//" is a set of characters:
  ``;`` and ``#`` are not comments here, and a line without ``=`` is a parse error, which IniAccess turns
  into an exception); an inline comment starts at a ``/`` after whitespace, so ``key = /abs/path`` reads
  an empty value; a line is read 200 bytes at a time (INI_MAX_LINE), so every line here is shorter.
- ``components/real/aocs/reaction_wheel_jitter.cpp``, ``CalcJitter(angular_velocity_rad)``: row i is
  ``[h_i, C_i]`` (column 0 then 1); with Omega in rad/s (the wheel's angular_velocity_rad_s_), each line's
  phase advances by h_i Omega dt and the component frame's force (torque) gets ``x += C_i Omega^2 sin(phase)``,
  ``y += C_i Omega^2 cos(phase)``, z nothing: A_i = C_i Omega^2 with Omega in rad/s, C_i in kg m for the
  force and kg m^2 for the torque, exactly the model's units (Masterson et al. 2002). s2e's specification
  (ut-issl/s2e-documents, Specifications/Component/AOCS/Spec_RWJitter.md) writes Omega in Hz: the code
  uses rad/s, which is what counts. ``AddStructuralResonance`` and ``CalcCoefficients`` filter the summed
  lines by G(s) = (s^2 + 2 zeta w s + w^2) / (s^2 + 2 d zeta w s + w^2), zeta = damping_factor,
  d = bandwidth, w = 2 pi structural_resonance_frequency_Hz (pre-warped, bilinear in the update interval):
  1 far from w, 1/d at w, the peak's poles damped d zeta.

The values: the CSVs hold the fitted (h_i, C_i) of the radial_force and radial_moment families (the
model's order: C descending); the axial_force lines are not written (s2e's jitter has no axial part) and
the ini names them. C_i of a radial line is the semi-major axis of its ellipse, and s2e turns every line as
a circle of that radius, turning from +y to +x (against a wheel spinning about +z for Omega > 0), with a
random phase: the peak load of each line is kept, its whirl sense and ellipse are not. The radial moments
are about the model's interface point on the spin axis (system.interface_reference_z), which is the point
to give as the wheel's position_b_m (s2e adds position_b_m x force).

The structural resonance (docs/model.md section 12, "The model in other tools' units"; the modes of section
6): s2e's filter is one fixed frequency, so it stands for the wheel's lateral mode
whose frequency the speed does not move: the lowest mode of the linearised wheel (linear.linearize,
linear.modal_analysis: the Campbell diagram at the source's lowest and highest speeds) with lateral share
>= 0.5 whose frequency varies by at most 5 % between them (on the paper's wheel the radial translation
mode, 233 Hz; its rocking modes split from 90 Hz into 41 and 196 Hz by 5000 rpm, which no fixed frequency
follows), at the highest speed, where its lines are strongest. The filter is made that mode's: its poles
are the mode's eigenvalue (d zeta = the mode's damping ratio zeta_m) and its peak 1/d is the mode's
amplification 1/(2 zeta_m), so damping_factor = 1/2 and bandwidth = 2 zeta_m (a damping_factor of zeta_m
would need d = 1 for those poles, and d = 1 is no filter). Without such a mode the filter is left disabled
with the lowest lateral mode as its values and a comment saying why. A wheel on a mounting structure
(structure.kind other than "rigid") gets the modes of the wheel on a rigid base: the filter is the wheel's
own resonance, the structure belongs to the spacecraft model, and the lines fitted across the structure's
modes carry their warning already.
"""

from __future__ import annotations

import dataclasses
import hashlib
import textwrap
from pathlib import Path

import numpy as np

from .._errors import InputError
from ._files import MARK, ExportFormat, check_companions, write_texts, written_by_export
from ._source import ExportSource

#: The files the export writes into the directory named, the ini first.
INI_NAME = "reaction_wheel_jitter.ini"
FORCE_CSV = "radial_force_harmonics_coefficients.csv"
TORQUE_CSV = "radial_torque_harmonics_coefficients.csv"
#: The model's family each table holds.
TABLES = {FORCE_CSV: "radial_force", TORQUE_CSV: "radial_moment"}
#: The jitter section of the wheel with actuator_id 1 (reaction_wheel.cpp, InitParams).
SECTION = "REACTION_WHEEL_JITTER_1"
#: The keys InitParams reads from the jitter section, in its order.
KEYS = (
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
)
#: Longest line [bytes, without its newline] inih reads whole: fgets into INI_MAX_LINE = 200 bytes.
MAX_LINE_BYTES = 198
#: A lateral mode has at least this share of its modal kinetic energy in lateral motion.
LATERAL_SHARE = 0.5
#: Most relative change (max - min) / max of a mode's frequency over the speeds that one fixed frequency
#: (s2e's filter) stands for.
FIXED_FREQUENCY_SPREAD = 0.05
_WRAP = 110


@dataclasses.dataclass(frozen=True)
class Resonance:
    """The wheel's mode that s2e's structural-resonance filter stands for.

    Attributes
    ----------
    frequency_hz : float
        damped natural frequency [Hz] at ``speed_rpm`` (the Campbell diagram's).
    damping_ratio : float
        modal damping ratio [1] there.
    speed_rpm : float
        the speed [rpm] it is taken at (the source's highest).
    mode : int
        the mode's index in the Campbell diagram.
    whirl : str
        forward, backward or none at ``speed_rpm``.
    spread : float
        (max - min) / max of its frequency over the speeds computed [1].
    fixed : bool
        spread <= FIXED_FREQUENCY_SPREAD: a fixed frequency stands for it (the filter is enabled).
    rigid_base : bool
        the wheel's mounting structure was replaced by a rigid base for it.
    """

    frequency_hz: float
    damping_ratio: float
    speed_rpm: float
    mode: int
    whirl: str
    spread: float
    fixed: bool
    rigid_base: bool

    @property
    def damping_factor(self) -> float:
        """s2e's damping_factor [1]: 1/2, so that the filter's poles are the mode's (see bandwidth)."""
        return 0.5

    @property
    def bandwidth(self) -> float:
        """s2e's bandwidth d [1] = 2 zeta_m: the filter's peak 1/d is the mode's amplification 1/(2 zeta_m)
        and its poles' damping d x damping_factor is zeta_m."""
        return 2.0 * self.damping_ratio


def structural_resonance(params, speeds_rpm) -> Resonance:
    """The lowest lateral mode of the wheel linearised at ``speeds_rpm`` whose frequency the speed does not
    move (module docstring), at the highest speed: the mode of s2e's structural-resonance filter.

    Parameters
    ----------
    params : Parameters
        the wheel (a mounting structure is replaced by a rigid base).
    speeds_rpm : sequence of float
        the speeds [rpm] of the Campbell diagram (the source's lowest and highest).

    Returns
    -------
    Resonance
        the mode, ``fixed`` False where no lateral mode keeps its frequency (then the lowest lateral one).

    Raises
    ------
    RuntimeError
        a bearing load distribution that does not converge, or a linear system without its modes.
    """
    from ..linear import linearize, modal_analysis

    rigid = params.structure.kind != "rigid"
    wheel = params.with_values("structure", kind="rigid") if rigid else params
    ds = modal_analysis(linearize(wheel, np.unique(np.asarray(speeds_rpm, float)))).dataset
    freq = ds["frequency_hz"].values
    spread = (freq.max(axis=0) - freq.min(axis=0)) / freq.max(axis=0)
    lateral = ds["lateral_share"].values[-1] >= LATERAL_SHARE
    fixed = lateral & (spread <= FIXED_FREQUENCY_SPREAD)
    pool = np.flatnonzero(fixed if fixed.any() else lateral)
    mode = int(pool[np.argmin(freq[-1, pool])])
    return Resonance(
        frequency_hz=float(freq[-1, mode]),
        damping_ratio=float(ds["damping_ratio"].values[-1, mode]),
        speed_rpm=float(ds["speed_rpm"].values[-1]),
        mode=mode,
        whirl=str(ds["whirl"].values[-1, mode]),
        spread=float(spread[mode]),
        fixed=bool(fixed.any()),
        rigid_base=rigid,
    )


def _files(path: Path) -> tuple[Path, ...]:
    path = Path(path)
    return path / INI_NAME, path / FORCE_CSV, path / TORQUE_CSV


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _digest_line(name: str, digest: str) -> str:
    return f"{name} sha256 {digest}"


def _ours(path: Path) -> bool:
    """Whether an export wrote the file at ``path`` as it is now: the ini by its mark, a table by the digest
    the ini beside it (an export's) recorded for it, since a headerless table has no room for the mark."""
    if path.name == INI_NAME:
        return written_by_export(path)
    ini = path.parent / INI_NAME
    if not written_by_export(ini):
        return False
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        return _digest_line(path.name, digest) in ini.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False


def _table_path(path: Path, name: str) -> str:
    """The path to the table ``name`` of the export into ``path`` as the ini gives it to s2e."""
    return f"SETTINGS_DIR_FROM_EXE/{path.name}/{name}"


def _check_directory(path: Path) -> None:
    """Refuse, before any work, a directory that is a file or that the ini could not name, and one that holds
    a file of the export's names that no export wrote."""
    if path.exists() and not path.is_dir():
        raise InputError(f"-o {path}: is a file: the s2e export writes a directory (its ini and two CSV tables)")
    if path.suffix.lower() in (".ini", ".csv"):
        raise InputError(
            f"-o {path}: the s2e export writes a directory ({INI_NAME} and its two CSV tables inside it), "
            f"not a {path.suffix} file: name a directory"
        )
    if path.name != path.name.rstrip():
        # inih reads a "/" after whitespace as the start of a comment: the path would end there
        raise InputError(f"-o {path!s}: a directory name ending in whitespace cuts s2e's path to the tables")
    longest = f"radial_torque_harmonics_coefficient_file = {_table_path(path, TORQUE_CSV)}"
    if len(longest.encode("utf-8")) > MAX_LINE_BYTES:
        raise InputError(
            f"-o {path}: the directory's name ({len(path.name)} characters) makes the ini's line {longest[:40]!r}... "
            f"longer than the {MAX_LINE_BYTES} bytes s2e's ini parser reads (inih INI_MAX_LINE): name a shorter "
            "directory"
        )
    check_companions(_files(path), named=path, ours=_ours)  # before the Campbell diagram is computed


def _comment(text: str) -> list[str]:
    """``text`` as ``//`` comment lines that inih reads whole."""
    if not text:
        return ["//"]
    return textwrap.wrap(
        text, _WRAP, initial_indent="// ", subsequent_indent="//   ", break_on_hyphens=False, break_long_words=True
    )


def _rows(source: ExportSource) -> tuple[dict[str, list[tuple[float, float, str]]], list[str]]:
    """The rows (h, C, line) of each table, and the model's lines s2e has no place for (axial)."""
    table = source.need_model("s2e").table()
    rows = {name: [] for name in TABLES}
    dropped = []
    family_table = {family: name for name, family in TABLES.items()}
    for row in table.itertuples(index=False):
        if row.family in family_table:
            rows[family_table[row.family]].append((float(row.h), float(row.C), str(row.line)))
        else:
            dropped.append(f"{row.family} {row.line} (h = {row.h:.6g}, C = {row.C:.6g} {row.unit})")
    return rows, dropped


def _csv(rows: list[tuple[float, float, str]]) -> str:
    # repr: the shortest text that std::stod reads back to the same double
    return "".join(f"{h!r},{c!r}\n" for h, c, _ in rows)


def _crossings(rows: dict, resonance: Resonance, speeds_rpm: np.ndarray) -> list[str]:
    """The exported lines whose frequency h_i speed / 60 reaches the resonance inside the speeds."""
    out = []
    for name, family in TABLES.items():
        for h, _, line in rows[name]:
            speed = 60.0 * resonance.frequency_hz / h
            if speeds_rpm[0] <= speed <= speeds_rpm[-1]:
                out.append(f"{family} {line} (h = {h:.6g}) at {speed:.0f} rpm")
    return out


def _ini(source: ExportSource, path: Path, rows: dict, dropped: list[str], digests: dict, res: Resonance) -> str:
    from ..system import interface_reference_z

    params = source.need_params("s2e")
    speeds = source.speeds_rpm
    counts = {name: len(rows[name]) for name in TABLES}
    h_max = max((h for name in TABLES for h, _, _ in rows[name]), default=1.0)
    f_max = h_max * source.max_speed_rpm / 60.0
    interval_ms = 1e3 / (2.0 * max(f_max, res.frequency_hz))
    crossings = _crossings(rows, res, speeds)
    mode_text = (
        f"mode {res.mode} of the Campbell diagram of the wheel"
        f"{' on a rigid base (its mounting structure left to the spacecraft model)' if res.rigid_base else ''}, "
        f"linearised at {', '.join(f'{s:g}' for s in np.unique(speeds[[0, -1]]))} rpm: {res.whirl} whirl, "
        f"{res.frequency_hz:.6g} Hz and damping ratio zeta_m = {res.damping_ratio:.6g} at {res.speed_rpm:g} rpm, "
        f"its frequency moving {100 * res.spread:.3g} % over the speeds"
    )
    if res.fixed:
        choice = (
            "the lowest lateral mode (lateral share >= 0.5) whose frequency moves at most "
            f"{100 * FIXED_FREQUENCY_SPREAD:g} % over the speeds (s2e's filter is one fixed frequency): " + mode_text
        )
    else:
        choice = (
            f"no lateral mode keeps its frequency within {100 * FIXED_FREQUENCY_SPREAD:g} % over the speeds, "
            "which s2e's one fixed frequency would need: considers_structural_resonance is DISABLE, the values "
            "are those of the lowest lateral mode, " + mode_text
        )
    comments = [
        f"s2e-core reaction wheel jitter of one wheel, {MARK} (mwa export --to s2e)",
        *(f"{key}: {text}" for key, text in source.header()),
        "",
        f"how s2e reads it: copy the [{SECTION}] section below into the wheel's ini file, beside its "
        "[REACTION_WHEEL_1] (reaction_wheel.cpp InitParams reads both from one file; the number is the wheel's "
        "actuator_id). The table paths are opened relative to the working directory of the s2e process after "
        "SETTINGS_DIR_FROM_EXE is replaced by the settings path s2e was compiled with (s2e-core v8 and later; "
        f"v7 names it INI_FILE_DIR_FROM_EXE): put this directory ({path.name}) in that settings folder, or edit "
        "the two paths (write key=/abs/path without a space after '=': inih reads ' /' as a comment).",
        "",
        "units and conventions:",
        f"tables: headerless CSV, one line per harmonic: h_i [1], C_i (s2e's IniAccess::ReadCsvDouble; column 0 "
        f"h, column 1 C); {FORCE_CSV}: {counts[FORCE_CSV]} lines of the radial_force family, C_i in kg m; "
        f"{TORQUE_CSV}: {counts[TORQUE_CSV]} lines of the radial_moment family, C_i in kg m^2",
        "h_i: line frequency / wheel speed frequency [1]: f_i = h_i speed_rpm / 60 [Hz]",
        "C_i: A_i = C_i Omega^2 with Omega in rad/s, as CalcJitter takes it (angular_velocity_rad): A_i in N for "
        "the force [kg m (rad/s)^2], N m for the torque [kg m^2 (rad/s)^2] (Masterson, Miller and Grogan, J. "
        "Sound Vib. 249(3), 2002); s2e's Spec_RWJitter.md writes Omega in Hz, its code uses rad/s: do not "
        "rescale C_i",
        "C_i of a radial line is the semi-major axis of its ellipse; s2e makes each line a circle of radius "
        "C_i Omega^2 in the component frame's x-y plane (x = sin, y = cos of its phase: turning from +y to +x, "
        "against the wheel for Omega > 0 about +z) with a random phase: the peak load is kept, the whirl sense "
        "and the ellipse are not",
        "frame: s2e's component frame, the wheel's spin axis +z (quaternion_b2c); the radial torque is about "
        f"the model's interface point on the axis, {interface_reference_z(params.wheel):.6g} m from the flywheel "
        "centre: give that point as position_b_m (s2e adds position_b_m x force to the torque)",
        f"not exported: {'; '.join(dropped)}: s2e's jitter has no axial load" if dropped else "",
        f"rotor: moment_of_inertia_kgm2 of [REACTION_WHEEL_1] is the flywheel's polar inertia, "
        f"{params.wheel.flywheel_polar_inertia!r} kg m^2",
        "",
        "structural resonance (s2e AddStructuralResonance: G(s) = (s^2 + 2 zeta w s + w^2) / (s^2 + 2 d zeta w s "
        "+ w^2), zeta = damping_factor, d = bandwidth, w = 2 pi structural_resonance_frequency_Hz; 1 far from w, "
        f"1/d at w): {choice}",
        f"damping_factor = 1/2 and bandwidth = 2 zeta_m = {res.bandwidth:.6g}: the filter's poles are the "
        f"mode's (d zeta = zeta_m) and its peak 1/d = {1 / res.bandwidth:.4g} is the mode's amplification "
        "1/(2 zeta_m), an estimate of what the fitted C_i Omega^2 leaves out where a line crosses it",
        "lines that cross it inside the speeds: " + ("; ".join(crossings) if crossings else "none"),
        "",
        f"update interval: T = fast_prescaler x component_update_period_s (the simulation base ini) must "
        f"resolve the highest line, h = {h_max:.6g} at {source.max_speed_rpm:g} rpm ({f_max:.4g} Hz), and the "
        f"resonance: T < {interval_ms:.4g} ms (s2e's specification suggests about 0.1 ms)",
        "table digests (a later export replaces a table only while it is as this export wrote it):",
    ]
    values = {
        "jitter_calculation": "ENABLE",
        "jitter_logging": "DISABLE // ENABLE logs the jitter force and torque (component frame)",
        "fast_prescaler": f"1 // T = fast_prescaler x component_update_period_s < {interval_ms:.4g} ms",
        "radial_force_harmonics_coefficient_file": _table_path(path, FORCE_CSV),
        "radial_torque_harmonics_coefficient_file": _table_path(path, TORQUE_CSV),
        "harmonics_degree": f"{max(counts.values())} // [1] the longer table's lines (s2e reads every line)",
        "structural_resonance_frequency_Hz": f"{res.frequency_hz!r} // [Hz]",
        "damping_factor": f"{res.damping_factor!r} // [1]",
        "bandwidth": f"{res.bandwidth!r} // [1]",
        "considers_structural_resonance": "ENABLE" if res.fixed else "DISABLE",
    }
    lines = [line for text in comments for line in _comment(text)]
    lines += [f"// {_digest_line(name, digest)}" for name, digest in digests.items()]  # one line each: _ours reads them
    lines += [f"[{SECTION}]", *(f"{key} = {values[key]}" for key in KEYS)]
    return "\n".join(lines) + "\n"


def _write(source: ExportSource, path: Path) -> Path:
    path = Path(path)
    rows, dropped = _rows(source)
    params = source.need_params("s2e")
    _check_directory(path)
    tables = {name: _csv(rows[name]) for name in TABLES}
    digests = {name: _digest(text) for name, text in tables.items()}
    resonance = structural_resonance(params, source.speeds_rpm[[0, -1]])
    ini_path, force_path, torque_path = _files(path)
    texts = {
        ini_path: _ini(source, path, rows, dropped, digests, resonance),
        force_path: tables[FORCE_CSV],
        torque_path: tables[TORQUE_CSV],
    }
    write_texts(texts, named=path, ours=_ours)
    return path


FORMAT = ExportFormat(
    "s2e",
    "s2e-core: the RW jitter's radial force and torque tables (h_i, C_i) and its [REACTION_WHEEL_JITTER_1] ini "
    "section, in a directory",
    _write,
    _files,
    directory=True,
)

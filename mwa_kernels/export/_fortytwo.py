"""42's wheel drag-and-jitter file (``Whl_*.txt``): the radial lines of the empirical disturbance model as
42's wheel harmonics, for 42 (NASA GSFC's spacecraft simulator, github.com/ericstoneking/42).

How 42 reads and applies it (ericstoneking/42 at 11e3cc39, 2025-03-27; the jitter model came with commit
1205f8c "Wheel Jitter", 2022-10-13):

- Source/42init.c, InitSpacecraft, the "Wheel Parameters" section of the SC file: per wheel, the initial
  momentum [N m s], the axis, Tmax [N m] and Hmax [N m s], the rotor inertia J [kg m^2], body, node, and the
  drag/jitter file's name (``%s`` into ``char DragJitterFileName[40]``, Include/42types.h, opened in the
  InOut folder). The jitter is applied only with "Wheel Jitter Active" TRUE and "Flex Active" TRUE, at the
  wheel's (flex) node (Source/42actuators.c, Actuators).
- Source/42init.c, InitWhlDragAndJitter: the file, line by line with fscanf. A text line is
  ``"%[^\\n] %[\\n]"`` into ``char junk[80]`` (so at most 79 characters: a longer one overflows it); a value
  line is ``"%lf  %[^\\n] %[\\n]"``, which needs text after the value (a bare number would take the next line
  as its text). The order: title; 3 text lines; drag: Coulomb friction [N m], stiction [N m], viscous
  coefficient [N m / (rad/s)], Stribeck zone [rad/s], LuGre time constant [s], LuGre damping zone
  [rad/s]; 3 text lines; jitter: gamma = 2 Jt / J, the phase of the static vs. the dynamic imbalance
  [deg], the lateral mode [Hz] and its damping ratio, the rocking mode [Hz] and its damping ratio; 1 text
  line; the number of harmonics (``%ld``); per harmonic a text line, then the harmonic number n, the static
  imbalance Ks [g cm], the dynamic imbalance Kd [g cm^2], the phase [deg]. 42 reads nothing after the last
  harmonic: the provenance, the units and the warnings are written there.
- Source/42jitter.c, WheelJitter: per harmonic, with OM the wheel speed [rad/s] and rho = n (Ang + phase)
  (+ ImbPhase for the force), the force in the wheel's transverse axes (U, V, U x V = the wheel axis:
  turning with the wheel) is (n OM)^2 Ks [-cos rho + ...] through the lateral mode's transmissibility, the
  torque (n OM)^2 Kd through the rocking mode's; a harmonic is dropped while n OM >= 0.1 2 pi / DTSIM.

The conversion (Masterson et al. 2002: A_i = C_i Omega^2, Omega in rad/s; docs/model.md section 12, "The model
in other tools' units"): 42's amplitude is Ks (n Omega)^2, so Ks = C_i / h_i^2 [kg m] = 1e5 C_i / h_i^2 [g cm]
and Kd = 1e7 C_i / h_i^2 [g cm^2] (C_i in kg m^2); for the Omega line (h = 1) they are the static imbalance
U_s and the dynamic imbalance U_d. One harmonic per line, the radial_force and radial_moment coefficients of
the line merged (0 where the family has none); the axial force is not in 42's wheel model and is left out
(listed in the notes). A radial amplitude is the semi-major axis of the line's ellipse: 42 turns it into a
circle of that radius turning with the wheel (conservative; the line's forward-whirl fraction is in the
notes). The phases are 0: the model fits none (Masterson's phases are random). The lateral and rocking modes
are put far above every line (the fitted C_i are the loads the wheel on its bearings puts into the spacecraft
already: 42's own modes would amplify them twice), so 42 applies C_i Omega^2 to 1e-6. The wheel: gamma = 2 I_d
/ I_p from the parameters; J (the flywheel's polar inertia), Hmax and the rest of the SC file's wheel block
are in the notes.
"""

from __future__ import annotations

import math
from pathlib import Path

from .._errors import InputError
from ._files import MARK, ExportFormat, write_texts
from ._source import ExportSource

#: The families 42's wheel jitter takes (42jitter.c WheelJitter: radial force and radial torque only).
RADIAL = ("radial_force", "radial_moment")
#: g cm per kg m, g cm^2 per kg m^2.
G_CM_PER_KG_M = 1e5
G_CM2_PER_KG_M2 = 1e7
#: The longest text 42 reads into ``char junk[80]`` (42init.c InitWhlDragAndJitter).
JUNK_MAX = 79
#: The longest file name 42 holds (``char DragJitterFileName[40]``, 42types.h).
NAME_MAX = 39
#: The modes sit this many times above the highest line's frequency: 42's transmissibility is then 1 + 1e-6.
MODE_MARGIN = 1000.0
#: 42's damping ratio of its sample wheel (InOut/Whl_Simple.txt); inert with the modes out of band.
MODE_DAMPING = 0.2
#: 42 applies a harmonic while n Omega < DTSIM_FRACTION 2 pi / DTSIM (42jitter.c WheelJitter).
DTSIM_FRACTION = 0.1
# 42's sample drag (InOut/Whl_Simple.txt) with the friction torques zeroed: mwa_kernels has no drag model;
# the zones and the time constant stay nonzero, as 42 divides by them
DRAG = (
    (0.0, "Coulomb Friction, Nm (placeholder: no drag model)"),
    (0.0, "Stiction, Nm (placeholder)"),
    (0.0, "Viscous Coefficient, Nm/(r/s) (placeholder)"),
    (6.28, "Stribeck Zone, rad/sec (placeholder)"),
    (10.0, "Lugre Time Constant, sec (placeholder)"),
    (31.4, "Lugre Damping Zone, rad/sec (placeholder)"),
)


def _files(path: Path) -> tuple[Path, ...]:
    return (Path(path),)


def _check_name(path: Path) -> None:
    name = path.name
    if len(name) > NAME_MAX or any(c.isspace() for c in name) or not name.isascii():
        raise InputError(
            f"-o {path}: 42 reads the wheel file's name from the SC file with %s into 40 characters "
            f"(42types.h DragJitterFileName): the name must be 1 to {NAME_MAX} ASCII characters without spaces "
            f"({len(name)} given)"
        )


def _harmonics(source: ExportSource) -> tuple[list[dict], list[str]]:
    """The 42 harmonics (one per radial line, ascending h: line, h, the two C_i and forward fractions, Ks
    [g cm], Kd [g cm^2], flagged) and the axial lines left out, in words."""
    model = source.need_model("42")
    table = model.table()
    flags = source.resonance_flags()
    forward = model.dataset["forward_fraction"]
    lines: dict[str, dict] = {}
    left_out = []
    for row in table.itertuples(index=False):
        if row.family not in RADIAL:
            left_out.append(f"{row.family} {row.line} (h = {row.h:.6g}): C = {row.C:.6g} {row.unit}")
            continue
        entry = lines.setdefault(
            row.line,
            {"line": row.line, "h": row.h, "radial_force": 0.0, "radial_moment": 0.0, "flagged": False},
        )
        entry[row.family] = row.C
        entry[f"{row.family}_forward"] = float(forward.sel(family=row.family, line=row.line))
        entry["flagged"] |= (row.family, row.line) in flags
    harmonics = sorted(
        (e for e in lines.values() if e["radial_force"] > 0 or e["radial_moment"] > 0), key=lambda e: e["h"]
    )
    if not harmonics:
        raise InputError(
            f"the model of {source.provenance['result']} has no radial line with C > 0 (families: "
            f"{list(model.families)}): 42's wheel jitter takes radial_force and radial_moment lines only"
        )
    for e in harmonics:
        e["Ks"] = e["radial_force"] * G_CM_PER_KG_M / e["h"] ** 2
        e["Kd"] = e["radial_moment"] * G_CM2_PER_KG_M2 / e["h"] ** 2
    return harmonics, left_out


def _value_line(values: str, text: str) -> str:
    """A value line as 42's samples have it: the values, then the text fscanf needs after them (cut to fit
    junk[80])."""
    line = f"{values:<24} ! {text}"
    return line if len(line) <= JUNK_MAX else line[: JUNK_MAX - 3] + "..."


def _text_line(text: str) -> str:
    return text if len(text) <= JUNK_MAX else text[: JUNK_MAX - 3] + "..."


def _mode_hz(harmonics: list[dict], max_speed_rpm: float) -> float:
    """The modes' frequency [Hz]: a power of ten >= MODE_MARGIN times the highest line at the highest speed."""
    top = max(e["h"] for e in harmonics) * max_speed_rpm / 60.0
    return 10.0 ** math.ceil(math.log10(MODE_MARGIN * top))


def _text(source: ExportSource, name: str) -> str:
    harmonics, left_out = _harmonics(source)
    params = source.need_params("42")
    wheel = params.wheel
    gamma = 2.0 * wheel.flywheel_diametral_inertia / wheel.flywheel_polar_inertia
    mode_hz = _mode_hz(harmonics, source.max_speed_rpm)
    omega_max = source.max_speed_rpm * 2.0 * math.pi / 60.0
    h_max = max(e["h"] for e in harmonics)
    dtsim_max = DTSIM_FRACTION / (h_max * source.max_speed_rpm / 60.0)
    rule = "*" * 49
    out = [
        _text_line(f"<<<<<  Wheel Drag and Jitter Inputs for 42, {MARK}  >>>>>"),
        rule,
        "***************  Drag Parameters  ***************",
        "****  placeholders: see the notes at the end  ****",
        *(_value_line(repr(v), text) for v, text in DRAG),
        rule,
        "**************  Jitter Parameters  **************",
        "**  Ks, Kd = C_i / h_i^2: see the notes at the end  **",
        _value_line(repr(gamma), "2*Jt/Jr Ratio (<1.0): 2 I_d / I_p of the wheel"),
        _value_line("0.0", "Phase of Static vs. Dyn Imbalance, deg (not fitted)"),
        _value_line(f"{mode_hz:.1E}  {MODE_DAMPING}", "Lateral Mode Freq, Hz, Damping Ratio (out of band)"),
        _value_line(f"{mode_hz:.1E}  {MODE_DAMPING}", "Rocking Mode Freq, Hz, Damping Ratio (out of band)"),
        "*******************  Harmonics *******************",
        _value_line(str(len(harmonics)), "Number of Harmonics"),
    ]
    for k, e in enumerate(harmonics):
        separator = (
            f"=====  Harmonic {k}: fitted across a resonance (see the notes)  ====="
            if e["flagged"]
            else f"===================  Harmonic {k}  ================="
        )
        out += [
            _text_line(separator),
            _value_line(repr(e["h"]), f"Harmonic Number (line {e['line']})"),
            _value_line(repr(e["Ks"]), "Static Imbalance, g-cm"),
            _value_line(repr(e["Kd"]), "Dynamic Imbalance, g-cm^2"),
            _value_line("0.0", "Harmonic Phase Angle, deg"),
        ]
    out += [
        "",
        "#" * 78,
        "# Notes: 42 reads nothing below the last harmonic (42init.c InitWhlDragAndJitter).",
        f"# {MARK}",
        *(f"# {key}: {value}" for key, value in source.header()),
        "#",
        "# units and conventions",
        "# Harmonic Number n = h_i [1]: the line's frequency over the wheel speed's; 42 turns harmonic n",
        "#   at n times the wheel angle (42jitter.c WheelJitter), forward (from U to V, U x V = the axis).",
        "# Static Imbalance Ks [g cm] = 1e5 C_i [kg m] / h_i^2 of radial_force; Dynamic Imbalance",
        "#   Kd [g cm^2] = 1e7 C_i [kg m^2] / h_i^2 of radial_moment: the model is A_i = C_i Omega^2",
        "#   (Omega in rad/s; Masterson et al., J. Sound Vib. 249(3), 2002), 42 applies Ks (n Omega)^2",
        "#   [N] and Kd (n Omega)^2 [N m]; 0 where the line has no coefficient in the family.",
        "# The amplitude is the semi-major axis of the line's ellipse: 42 applies it as a circle.",
        "# Phases [deg]: 0. The model fits no phase (Masterson's phases are random): draw them for a",
        "#   Monte Carlo; the Phase Angle turns harmonic n by n x phase, the force also by n x ImbPhase.",
        f"# Lateral and rocking modes [Hz]: {mode_hz:.1E}, >= {MODE_MARGIN:g} x the highest line at "
        f"{source.max_speed_rpm:g} rpm:",
        "#   the C_i are the loads of the wheel on its bearings already; 42's modes would amplify them",
        "#   again, so they are put out of band (42 applies C_i Omega^2 to 1e-6). Set the wheel's",
        "#   modes only with the rotor's own imbalances in place of these C_i.",
        f"# 2*Jt/Jr = 2 I_d / I_p = 2 x {wheel.flywheel_diametral_inertia:g} / {wheel.flywheel_polar_inertia:g} "
        "(kg m^2, the flywheel's diametral and polar inertia).",
        "# Drag [N m, N m/(rad/s), rad/s, s]: placeholders (mwa_kernels has no drag model): keep the SC",
        "#   file's Wheel Drag Active FALSE, or set them (42's WhlDrag divides by the Coulomb friction).",
        "# 42 applies the jitter only with the SC file's Flex Active and Wheel Jitter Active TRUE, at",
        f"#   the wheel's node, and harmonic n only while n Omega < 0.2 pi / DTSIM: up to {source.max_speed_rpm:g} rpm",
        f"#   every harmonic needs DTSIM < {dtsim_max:.4g} s (Inp_Sim.txt Step Size).",
        "# The model holds over the fitted speeds (harmonics below); 42 applies it at every speed.",
        "#",
        "# harmonics: line, h, C radial_force [kg m], C radial_moment [kg m^2], forward fraction",
        "#   (1 forward circle, 0 backward, 0.5 straight line; force / moment), fitted speeds [rpm]",
    ]
    table = source.model.table()
    for k, e in enumerate(harmonics):
        rows = table[(table.line == e["line"]) & table.family.isin(RADIAL)]
        span = f"{rows.speed_min_rpm.min():g}-{rows.speed_max_rpm.max():g}"
        fractions = " / ".join(f"{e[f + '_forward']:.3g}" if f + "_forward" in e else "-" for f in RADIAL)
        out.append(
            f"# {k}: {e['line']}, h = {e['h']:.6g}, C = {e['radial_force']:.6g} kg m, "
            f"{e['radial_moment']:.6g} kg m^2, forward {fractions}, {span} rpm"
            + ("  (fitted across a resonance)" if e["flagged"] else "")
        )
    if left_out:
        out.append("# left out: the axial force is not in 42's wheel jitter (radial force and torque only):")
        out += [f"#   {text}" for text in left_out]
    out += [
        "#",
        "# The SC file's wheel block (42init.c InitSpacecraft, Wheel Parameters), to copy into SC_*.txt:",
        "# J [kg m^2] = the flywheel's polar inertia I_p; Hmax [N m s] = I_p Omega at the highest speed,",
        f"# {source.max_speed_rpm:g} rpm (where the model ends); SET marks a placeholder (mwa_kernels has no",
        "# motor model, nor the wheel's place in the spacecraft).",
        "# ---- begin SC wheel block ----",
        "=============================  Wheel 0  ================================",
        _value_line("0.0", "Initial Momentum, N-m-sec (SET)"),
        _value_line("0.0   0.0   1.0", "Wheel Axis Components, [X, Y, Z] (SET)"),
        _value_line(
            f"0.0   {wheel.flywheel_polar_inertia * omega_max!r}",
            "Max Torque (N-m, SET), Momentum (N-m-sec)",
        ),
        _value_line(repr(wheel.flywheel_polar_inertia), "Wheel Rotor Inertia, kg-m^2"),
        _value_line("0", "Body (SET)"),
        _value_line("0", "Node (SET: a flex node)"),
        _value_line(name, "Drag/Jitter Input File Name"),
        "# ---- end SC wheel block ----",
    ]
    return "\n".join(out) + "\n"


def _write(source: ExportSource, path: Path) -> Path:
    path = Path(path)
    source.need_model("42")
    source.need_params("42")
    _check_name(path)
    return write_texts({path: _text(source, path.name)}, named=path)


FORMAT = ExportFormat(
    "42",
    "42's wheel drag and jitter file (Whl_*.txt): the radial lines as harmonics, Ks [g cm], Kd [g cm^2]",
    _write,
    _files,
)

__all__ = ["FORMAT"]

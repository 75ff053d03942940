"""``mwa export --to basilisk``: the wheel as a ``custom`` reaction wheel of Basilisk (AVSLab/basilisk), written
as X.json (the parameters, under the keywords Basilisk takes) and the script X.py beside it, which creates the
wheel with Basilisk's own factory and reads nothing from mwa_kernels.

What reads them, in Basilisk (src/ of AVSLab/basilisk; the same in bsk 2.12.1 on PyPI):

- ``utilities/simIncludeRW.py``, ``rwFactory.create(rwType, gsHat_B, **kwargs)`` with rwType ``"custom"``
  (``rwFactory.custom`` leaves every field at its default): the keywords of the JSON's ``rwFactory_create``.
  ``Omega`` and ``Omega_max`` are in RPM (create multiplies them by ``macros.RPM`` into rad/s); ``Js``
  [kg m^2] sets Js and Jt = Jg = Js / 2; ``RWModel`` is an int of the enum ``RWModels`` (BalancedWheels 0,
  JitterSimple 1, JitterFullyCoupled 2: simulation/dynamics/reactionWheels/reactionWheelSupport.h). Every
  float keyword must be a Python float (create checks ``isinstance(x, float)`` and exits otherwise), and
  ``rWB_B`` a list of 3. create takes no imbalance and no mass, and ignores keywords it does not know: U_s,
  U_d, mass, Jt and Jg are set on the ``RWConfigPayload`` it returns (the JSON's ``set_after_create``).
  ``useMaxTorque`` defaults to True, and create exits when u_max is not positive, which a custom wheel's
  default (-1) is: the model has no motor, so the export gives ``useMaxTorque=False``.
- ``simulation/dynamics/_GeneralModuleFiles/RWConfigPayload.h``: U_s [kg-m] static imbalance, U_d [kg-m^2]
  dynamic imbalance, mass [kg], Js, Jt, Jg [kg-m^2], Omega, Omega_max [rad/s]: SI throughout (no g-cm in any
  version since 2017).
- ``simulation/dynamics/reactionWheels/reactionWheelStateEffector.cpp``, ``updateContributions``: in the
  JitterSimple model the static imbalance force F_s = U_s Omega^2 w2Hat_B and the torque rWB_B x F_s +
  U_d Omega^2 w2Hat_B, with Omega in rad/s and w2Hat_B the wheel's radial axis turned by the wheel angle theta
  (w2Hat0_B at theta = 0: rwFactory.setGsHat's gsHat_B x [1, 0, 0] normalised, gsHat_B x [0, 1, 0] for a
  spin axis along x). JitterFullyCoupled (``Reset``) reads U_s / mass as a rigid rotor's centre-of-mass offset
  and U_d as its product of inertia J13 (the JSON's ``rotor_imbalance`` holds the wheel's own for it);
  ``ConfigureRWRequests`` stops the motor accelerating the wheel past Omega_max.

The values (docs/model.md section 12, "The model in other tools' units"): U_s is the fitted C of the
radial_force Omega line [kg m], U_d that of the radial_moment Omega line [kg m^2] (Masterson et al. 2002: A =
C Omega^2, Omega in rad/s; the radial amplitude is the semi-major axis of the line's ellipse, Basilisk's force
a circle that turns forward with the wheel), Js the flywheel's polar inertia, Jt = Jg its diametral inertia,
mass the flywheel's mass, Omega_max the source's highest speed [RPM]. The radial moments (and so U_d) are
taken about the model's interface point on the spin axis (system.interface_reference_z), which is where rWB_B
belongs. Basilisk's jitter models carry the 1x line only: every other fitted line is in the JSON's
``lines_not_in_basilisk`` table (h, C, units), which no Basilisk model reads.
"""

from __future__ import annotations

import json
from pathlib import Path

from .._errors import InputError
from ._files import MARK, ExportFormat, beside, write_texts
from ._source import ExportSource

#: The lines Basilisk's jitter models take, as (family, line): the RWConfigPayload attribute each sets.
IMBALANCE_LINES = {("radial_force", "Omega"): "U_s", ("radial_moment", "Omega"): "U_d"}

#: Basilisk's enum RWModels (simulation/dynamics/reactionWheels/reactionWheelSupport.h).
RW_MODELS = {"BalancedWheels": 0, "JitterSimple": 1, "JitterFullyCoupled": 2}

#: The keywords of rwFactory.create that depend on the spacecraft, not the wheel: the script's create_wheel
#: takes them; the JSON's rwFactory_create leaves them out.
SCENARIO_KEYWORDS = {
    "Omega": "initial wheel speed [RPM], a float (create's default 0.0)",
    "rWB_B": "the wheel's position in the body frame B [m], a list of 3: the point on the spin axis the radial "
    "moments (U_d) are taken about, moment_reference.z_m from the flywheel centre (for JitterFullyCoupled the "
    "flywheel centre; create's default [0, 0, 0])",
}

_UNITS = {
    "rwFactory_create.Omega_max": "RPM (create multiplies it by macros.RPM: Basilisk holds rad/s)",
    "rwFactory_create.Js": "kg m^2",
    "rwFactory_create.RWModel": "1: Basilisk's enum RWModels (BalancedWheels 0, JitterSimple 1, JitterFullyCoupled 2)",
    "rwFactory_create.useMaxTorque": "1: bool",
    "set_after_create.U_s": "kg m (static imbalance force U_s Omega^2 [N], Omega in rad/s)",
    "set_after_create.U_d": "kg m^2 (dynamic imbalance torque U_d Omega^2 [N m], Omega in rad/s)",
    "set_after_create.mass": "kg",
    "set_after_create.Jt": "kg m^2",
    "set_after_create.Jg": "kg m^2",
    "rotor_imbalance.U_s": "kg m",
    "rotor_imbalance.U_d": "kg m^2",
    "gsHat_B": "1: unit vector, the spin axis (the model's +z) in the body frame B",
    "Omega": "RPM",
    "rWB_B": "m",
    "moment_reference.z_m": "m, along the spin axis from the flywheel centre",
    "C": "kg m for the force families (radial_force, axial_force), kg m^2 for radial_moment (column unit): "
    "A = C Omega^2 with Omega in rad/s",
    "A": "N for the force families, N m for radial_moment (column amplitude_unit)",
    "h": "1: line frequency / wheel speed frequency (f = h Omega / (2 pi) Hz)",
    "speed_min_rpm": "rpm",
    "speed_max_rpm": "rpm",
    "fit_residual": "1: ||A - C Omega^2|| / ||A|| over the speeds fitted",
    "forward_fraction": "1: C+ / C, the forward whirl's part of the semi-major axis",
}


def _files(path: Path) -> tuple[Path, ...]:
    return path, beside(path, ".py")


def _line_rows(source: ExportSource) -> tuple[dict[str, dict], list[dict]]:
    """The model's lines: those Basilisk takes ({attribute: row}) and the others (the separate table), each
    row the model table's columns with the line's amplitude unit and, for a radial line, its forward fraction."""
    model = source.need_model("basilisk")
    ds = model.dataset
    table = model.table()
    found, others = {}, []
    for row in table.to_dict("records"):
        row["amplitude_unit"] = str(ds["amplitude_unit"].sel(family=row["family"]).values)
        fraction = float(ds["forward_fraction"].sel(family=row["family"], line=row["line"]).values)
        row["forward_fraction"] = fraction if fraction == fraction else None  # NaN for an axial line
        attribute = IMBALANCE_LINES.get((row["family"], row["line"]))
        if attribute:
            found[attribute] = row
        else:
            others.append(row)
    skipped = model.skipped()
    for (family, line), attribute in IMBALANCE_LINES.items():
        if attribute not in found:
            reason = skipped[(skipped["family"] == family) & (skipped["line"] == line)]["reason"]
            why = (
                f"not fitted: {reason.iloc[0]}"
                if len(reason)
                else f"not in the model (families {list(model.families)}, lines {list(ds['line'].values)})"
            )
            raise InputError(
                f"--to basilisk sets {attribute} from the {family} {line} line, which is {why}: export a model "
                f"that fits it (mwa disturbance with the {family} family, speeds where the line stands above its floor)"
            )
    return found, others


def _document(source: ExportSource) -> dict:
    """The JSON's content: provenance, units, warnings, the factory's keywords and the attributes set after it,
    the imbalance lines' fit, and the table of the lines Basilisk cannot take."""
    from ..system import interface_reference_z

    found, others = _line_rows(source)
    wheel = source.need_params("basilisk").wheel
    header = source.header()
    line_columns = (
        "family",
        "line",
        "h",
        "C",
        "unit",
        "amplitude_unit",
        "fit_residual",
        "forward_fraction",
        "speed_min_rpm",
        "speed_max_rpm",
        "n_speeds",
        "amplified_ranges",
        "attenuated_ranges",
        "structure_crossings",
    )
    return {
        "written_by": f"{MARK} (mwa export --to basilisk): a custom reaction wheel for Basilisk's "
        "simIncludeRW.rwFactory; the script beside this file (.py) creates it",
        "provenance": {key: text for key, text in header if key != "warning"},
        "warnings": [text for key, text in header if key == "warning"],
        "units": _UNITS,
        "basilisk": {
            "reads": "Basilisk.utilities.simIncludeRW.rwFactory().create(rwType, gsHat_B, **rwFactory_create), "
            "then each set_after_create item set on the RWConfigPayload it returns (AVSLab/basilisk "
            "src/utilities/simIncludeRW.py; the same in bsk 2.12.1)",
            "jitter": "JitterSimple: force U_s Omega^2 w2Hat_B and torque rWB_B x force + U_d Omega^2 w2Hat_B, "
            "Omega in rad/s, w2Hat_B turning with the wheel (reactionWheelStateEffector.cpp, updateContributions)",
            "only_the_1x_line": "Basilisk's jitter models (JitterSimple, JitterFullyCoupled) carry the 1x "
            "(Omega) line only, as U_s and U_d: the model's other lines are in lines_not_in_basilisk, which "
            "no Basilisk model reads",
        },
        "rwType": "custom",
        "rwFactory_create": {
            "Omega_max": float(source.max_speed_rpm),
            "Js": float(wheel.flywheel_polar_inertia),
            "RWModel": RW_MODELS["JitterSimple"],
            "useMaxTorque": False,
        },
        "scenario_keywords": SCENARIO_KEYWORDS,
        "set_after_create": {
            "U_s": float(found["U_s"]["C"]),
            "U_d": float(found["U_d"]["C"]),
            "mass": float(wheel.flywheel_mass),
            "Jt": float(wheel.flywheel_diametral_inertia),
            "Jg": float(wheel.flywheel_diametral_inertia),
        },
        "sources_of_values": {
            "Omega_max": f"the highest speed of the source ({source.max_speed_rpm:g} rpm): Basilisk's motor does "
            "not drive the wheel past it, so the wheel stays in the speeds the model was fitted over; below the "
            f"lowest ({source.speeds_rpm[0]:g} rpm) Basilisk still applies U_s Omega^2",
            "Js": "wheel.flywheel_polar_inertia",
            "useMaxTorque": "False: the model has no motor (create exits for a custom wheel without a positive "
            "u_max); give u_max [N m] and useMaxTorque=True for one",
            "U_s": "C of the radial_force Omega line (the static imbalance)",
            "U_d": "C of the radial_moment Omega line (the dynamic imbalance, about moment_reference)",
            "mass": "wheel.flywheel_mass (read by JitterFullyCoupled only)",
            "Jt": "wheel.flywheel_diametral_inertia (read by JitterFullyCoupled only; create would set Js / 2)",
            "Jg": "wheel.flywheel_diametral_inertia (read by JitterFullyCoupled only; create would set Js / 2)",
        },
        "moment_reference": {
            "z_m": float(interface_reference_z(wheel)),
            "text": "the radial moments, and so U_d, are taken about this point on the spin axis (the mounting "
            "plane plus wheel.interface_reference_height): give it as rWB_B, and Basilisk's rWB_B x F_s + "
            "U_d Omega^2 is the moment about B's origin",
        },
        "imbalance_lines": {attribute: {k: row[k] for k in line_columns} for attribute, row in found.items()},
        "lines_not_in_basilisk": {
            "note": "the model's other fitted lines, every family: Basilisk takes none of them (its jitter models "
            "carry the 1x line only); amplitude A = C Omega^2 at the frequency h Omega / (2 pi)",
            "columns": list(line_columns),
            "lines": [{k: row[k] for k in line_columns} for row in others],
        },
        "conventions": [
            "the model's C is a magnitude: its phase is not exported, and Basilisk puts F_s and the U_d torque "
            "along the same axis w2Hat_B (w2Hat0_B at theta = 0), which is Basilisk's convention, not the wheel's",
            "C of a radial line is the semi-major axis of its ellipse; Basilisk's force is a forward circle of "
            "radius U_s Omega^2 (forward_fraction: the forward whirl's part)",
            "JitterSimple applies U_s Omega^2 and U_d Omega^2 as loads, as the fitted C's are (loads at the "
            "interface, the bearings' and the mounting's response in them); JitterFullyCoupled reads U_s / mass "
            "as a rigid rotor's mass offset and U_d as its product of inertia, for which rotor_imbalance holds "
            "the wheel's own",
        ],
        "rotor_imbalance": {
            "U_s": float(wheel.static_imbalance),
            "U_d": float(wheel.dynamic_imbalance),
            "text": "the rotor's own imbalances (wheel.static_imbalance [kg m], wheel.dynamic_imbalance [kg m^2]), "
            "the inputs of the wheel model: for RWModel JitterFullyCoupled set these as U_s and U_d in place of "
            "set_after_create's fitted ones",
        },
    }


def _comment(text: str, prefix: str = "# ") -> str:
    return "\n".join(f"{prefix}{line}".rstrip() for line in text.splitlines())


def _script(doc: dict, json_name: str) -> str:
    """The companion script: the provenance, warnings and units as comments, then ``create_wheel``, which calls
    rwFactory.create with the JSON's keywords and sets its set_after_create attributes, all as literals."""
    create, after, rotor = doc["rwFactory_create"], doc["set_after_create"], doc["rotor_imbalance"]
    z_m = doc["moment_reference"]["z_m"]
    model_name = {v: k for k, v in RW_MODELS.items()}[create["RWModel"]]
    head = [f"{MARK} (mwa export --to basilisk), beside {json_name}: a custom reaction wheel for Basilisk"]
    head += [f"{key}: {text}" for key, text in doc["provenance"].items()]
    head += [f"warning: {text}" for text in doc["warnings"]]
    head += [
        "units: Omega, Omega_max [RPM] (rwFactory.create converts them to rad/s); Js, Jt, Jg [kg m^2]; mass [kg];",
        "  U_s [kg m] (static imbalance force U_s Omega^2 [N], Omega in rad/s); U_d [kg m^2] (torque U_d Omega^2",
        "  [N m]); gsHat_B [-] (the spin axis, the model's +z, in the body frame B); rWB_B [m]",
        "Basilisk's jitter models carry the 1x (Omega) line only: the model's other lines are in",
        f'  {json_name} ("lines_not_in_basilisk"), which no Basilisk model reads',
    ]
    r = repr
    return f'''{_comment(chr(10).join(head))}
"""Create the exported wheel with Basilisk's rwFactory: ``RW = create_wheel(rwFactory, gsHat_B)``, then
``rwFactory.addToSpacecraft(...)`` as for any wheel. Run as a script, it creates one and prints what Basilisk
holds."""

from Basilisk.architecture import messaging
from Basilisk.utilities import simIncludeRW

#: [m] the point on the spin axis, from the flywheel centre, that the radial moments (U_d) are taken about
MOMENT_REFERENCE_Z_M = {r(z_m)}


def create_wheel(rwFactory, gsHat_B, Omega=0.0, rWB_B=(0.0, 0.0, 0.0)):
    """Add the wheel to ``rwFactory`` (simIncludeRW.rwFactory) and return its RWConfigPayload.

    gsHat_B: the spin axis in the body frame [-]; Omega: the initial speed [RPM]; rWB_B: the position [m] in
    the body frame of the point the radial moments are taken about (MOMENT_REFERENCE_Z_M along the spin axis
    from the flywheel centre): Basilisk adds rWB_B x F_s to U_d Omega^2.
    """
    RW = rwFactory.create(
        "custom",
        gsHat_B,
        Omega=float(Omega),
        rWB_B=[float(x) for x in rWB_B],
        Omega_max={r(create["Omega_max"])},  # [RPM] the highest speed of the source
        Js={r(create["Js"])},  # [kg m^2] flywheel polar inertia
        RWModel=messaging.{model_name},
        useMaxTorque={r(create["useMaxTorque"])},  # the model has no motor: give u_max [N m] and True for one
    )
    RW.U_s = {r(after["U_s"])}  # [kg m] C of the radial_force Omega line
    RW.U_d = {r(after["U_d"])}  # [kg m^2] C of the radial_moment Omega line
    # with RWModel=messaging.JitterFullyCoupled (a rigid rotor) the rotor's own imbalances apply instead:
    # RW.U_s = {r(rotor["U_s"])}, RW.U_d = {r(rotor["U_d"])}
    RW.mass = {r(after["mass"])}  # [kg] flywheel mass (JitterFullyCoupled only)
    RW.Jt = {r(after["Jt"])}  # [kg m^2] flywheel diametral inertia (JitterFullyCoupled only)
    RW.Jg = {r(after["Jg"])}  # [kg m^2] flywheel diametral inertia (JitterFullyCoupled only)
    return RW


if __name__ == "__main__":
    RW = create_wheel(simIncludeRW.rwFactory(), [0.0, 0.0, 1.0])
    print(
        f"U_s = {{RW.U_s}} kg m, U_d = {{RW.U_d}} kg m^2, Js = {{RW.Js}} kg m^2, "
        f"Omega_max = {{RW.Omega_max}} rad/s, RWModel = {{RW.RWModel}}"
    )
'''


def _write(source: ExportSource, path: Path) -> Path:
    path = Path(path)
    companion = beside(path, ".py")
    doc = _document(source)
    text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
    return write_texts({path: text, companion: _script(doc, path.name)}, named=path)


FORMAT = ExportFormat(
    "basilisk",
    "Basilisk: a custom wheel for simIncludeRW.rwFactory (U_s, U_d, Js, Omega_max) as X.json and the script X.py",
    _write,
    _files,
)

"""The ``ross`` export: the wheel's bearing pair, linearised at each speed (linear.linearize, docs/model.md
section 6), as two ROSS ``BearingElement`` files, and the terms ROSS's bearing cannot take in a table beside
them.

- ``X.toml``, the lower bearing, and ``X.upper_bearing.toml``, the upper: each the one table that
  ``BearingElement.save`` writes (petrobras/ross, ross/bearing_seal_element.py, ``BearingElement.save``:
  ``[BearingElement_<tag>]`` with the sorted ``__init__`` arguments, every coefficient a list over
  ``frequency``), read by ``BearingElement.load`` (ross/element.py, ``Element.load``: ``load_data`` then the
  file's FIRST table to ``BearingElement.read_toml_data``, so one bearing per file; ross/utils.py,
  ``load_data``: TOML unless the name ends in .json, so the name must end in .toml). kzz and czz are
  ``BearingElement`` arguments from ROSS 2.0 on (1.x drops them).
- ``X.other_terms.csv``: the 20 other entries of each bearing's 5x5 stiffness (the axial couplings, the
  tilt stiffness, the translation-tilt cross terms), one row per bearing and speed, the unit in every
  column's name; ``#`` lines first (io.write_table's layout: pandas ``read_csv(f, comment="#")``).

Units: SI, as ROSS assumes: k N/m, c N s/m, m kg, ``frequency`` rad/s; the table's tilt terms N/rad, N m/m,
N m/rad. ``frequency`` is the wheel speed, 2 pi speed_rpm / 60: the coefficients depend on the speed through
the ball loads (centrifugal, gyroscopic, film), and ROSS evaluates a bearing's K(frequency) at the rotor
speed (ross/rotor_assembly.py, ``Rotor.run_modal(speed)`` -> ``Rotor.A``, whose frequency defaults to the
speed), between the speeds by its interpolation (``BearingElement._process_coefficient``: linear or
quadratic through 2 or 3 speeds, a smoothing spline through more).

Conventions: K_b = -df/du with f the bearing's force on the outer race (the flywheel: ROSS's rotor) and u
the outer race's displacement from the inner (the spindle: ground), ROSS's F = -K q. The frame is the
wheel's: x, y radial, z the spin axis, the wheel turning counterclockwise about +z (ROSS's positive speed:
its gyroscopic G[alpha, beta] = +I_p, ross/disk_element.py, as the wheel's G[3, 4]); each bearing's K_b is
turned from its own frame into it (the upper one's frame is half a turn about x, system.bearing_transforms:
its kxy, kyx and translation-tilt terms change sign). The model's bearings carry no damping (C1 = varsigma
K1 damps the spindle and bracket springs only) nor mass: c and m are 0. The nodes n (0 lower, 1 upper) are
placeholders the user sets to the rotor's nodes; without n_link each bearing ties its node to ground."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .._errors import InputError
from .._version import __version__
from ._files import MARK, ExportFormat, beside, write_texts

#: ROSS's names of a bearing's five degrees of freedom, in the order of K_b (u, v, w, theta_u, theta_v of the
#: load distribution): x, y, z and the rotations alpha about x, beta about y (ross/disk_element.py,
#: ``dof_mapping``).
DOFS = ("x", "y", "z", "alpha", "beta")
#: What each row of K_b is the derivative of (the force or moment on the rotor).
_LOADS = ("F_x", "F_y", "F_z", "M_x", "M_y")
#: The entries of K_b that ``ross.BearingElement`` takes (its 3x3 K of x, y, z), by argument: (row, column).
ROSS_STIFFNESS = {"kxx": (0, 0), "kxy": (0, 1), "kyx": (1, 0), "kyy": (1, 1), "kzz": (2, 2)}
#: The damping and mass arguments of ``ross.BearingElement``: 0 here (the model's bearings have neither).
ROSS_ZERO = ("cxx", "cxy", "cyx", "cyy", "czz", "mxx", "mxy", "myx", "myy", "mzz")
#: The bearings: tag, placeholder node, the suffix of their file (the lower is the file named).
BEARINGS = (("lower_bearing", 0, ".toml"), ("upper_bearing", 1, ".upper_bearing.toml"))
_TABLE_SUFFIX = ".other_terms.csv"
#: ``BearingElement.__init__``'s defaults for its drawing, which ``save`` writes too.
_COLOR, _SCALE_FACTOR = "#355d7a", 1


def _paths(path: Path) -> tuple[Path, ...]:
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise InputError(
            f"-o {path}: --to ross writes TOML, which ross.BearingElement.load reads only under a .toml name "
            "(a .json name it reads as JSON): name a .toml file"
        )
    return (path, beside(path, BEARINGS[1][2]), beside(path, _TABLE_SUFFIX))


def _stiffness(params, speeds_rpm):
    """K (2, n, 5, 5) of the lower and upper bearing in the wheel's frame [N/m, N/rad, N m/m, N m/rad], the
    speeds [rad/s] and the unit of each entry (5, 5)."""
    from ..linear import linearize
    from ..system import bearing_transforms

    lin = linearize(params, speeds_rpm)
    kb = lin.bearing["linear_stiffness"].values  # one bearing in its own frame: both carry the same preload
    # with no offsets the transforms are each bearing frame's turn from the wheel's (u_b = T u, f = T^T f_b)
    frames = bearing_transforms(0.0, 0.0)
    k = np.stack([t.T @ kb @ t for t in frames])
    force_units, dof_units = lin.bearing["force_unit"].values, lin.bearing["dof_unit"].values
    units = np.array([[f"{f}/{d}" for d in dof_units] for f in force_units])
    return k, lin.speeds_rad_s, units


def _floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _comments(lines) -> str:
    # a line break would end the comment and leave the rest as TOML (or CSV) text
    return "".join("# " + str(line).replace("\r", " ").replace("\n", " ") + "\n" for line in lines)


def _common_lines(source, params, speeds_rad_s, names) -> list[str]:
    w = params.wheel
    return [
        *(f"{key}: {value}" for key, value in source.header()),
        "speeds [rpm]: " + ", ".join(f"{s:g}" for s in source.speeds_rpm),
        f"coefficients: computed at export by mwa_kernels {__version__} (linear.linearize, docs/model.md section "
        f"6), formulation {params.model.formulation!r}: "
        + (
            "the full 5x5 K_b = -df/du of one bearing at its preloaded state"
            if params.model.formulation == "consistent"
            else "the finite-difference diagonal of K_b (the paper's: the cross terms 0)"
        ),
        f"bearing pair: both bearings the same bearing under the same preload ({params.operation.preload:g} N), "
        "so one K_b turned into each bearing's frame; gravity does not enter (the linearisation is about the "
        "preload state), so on the ground the real upper and lower bearings differ a little",
        "units (SI, as ROSS assumes): kxx, kxy, kyx, kyy, kzz N/m; cxx, cxy, cyx, cyy, czz N s/m; mxx .. mzz kg; "
        f"frequency rad/s; the other terms ({names['table']}) N/rad, N m/m, N m/rad as their columns say",
        "frequency: the wheel speed, 2 pi speed_rpm / 60 [rad/s], not Hz: the coefficients depend on the speed "
        "through the ball loads; ROSS evaluates K(frequency) at the rotor speed (Rotor.run_modal(speed)), "
        "between these speeds by its interpolation (2-3 speeds: linear / quadratic; more: a smoothing spline), "
        f"outside them by extrapolation ({speeds_rad_s[0]:.6g} to {speeds_rad_s[-1]:.6g} rad/s here)",
        "sign: K = -df/du, f the bearing's force on the outer race (the flywheel, ROSS's rotor), u the outer "
        "race's displacement from the inner (the spindle, ground): ROSS's F = -K q",
        "frame: the wheel's: x, y radial, z the spin axis, the wheel turning counterclockwise about +z (ROSS's "
        "positive speed); alpha, beta the rotations about x, y; the upper bearing's frame is half a turn "
        "about x from the lower's (face to face), its K_b turned into the wheel's frame (kxy, kyx change sign)",
        f"damping: none: the model's bearings carry no damping (C1 = varsigma K1, varsigma = "
        f"{w.damping_coefficient:g} s, damps the spindle and bracket springs only: docs/model.md section 5), "
        "so every c is 0 N s/m; nor mass: every m is 0 kg",
        "n: the ROSS rotor node of each bearing, 0 (lower) and 1 (upper) here, are placeholders: set each to "
        f"your rotor's node (the lower bearing sits {w.lower_bearing_offset:g} m below the flywheel centre, the "
        f"upper {w.upper_bearing_offset:g} m above); without n_link a bearing ties its node to ground (add "
        "n_link = N to tie it to a spindle node)",
    ]


def _bearing_toml(tag: str, node: int, k: np.ndarray, speeds_rad_s, head: list[str], names) -> str:
    n = len(speeds_rad_s)
    values = {name: _floats(k[:, i, j]) for name, (i, j) in ROSS_STIFFNESS.items()}
    values |= {name: _floats(np.zeros(n)) for name in ROSS_ZERO}
    values |= {
        "color": f'"{_COLOR}"',
        "frequency": _floats(speeds_rad_s),
        "n": str(node),
        "scale_factor": str(_SCALE_FACTOR),
        "tag": f'"{tag}"',
    }
    intro = [
        f"{MARK} (mwa export --to ross): the {tag.replace('_', ' ')} of the wheel's pair as a ross.BearingElement",
        f"read it with ross.BearingElement.load({names['self']!r}) (it reads a file's first table: one bearing "
        f"per file); the lower bearing: {names['lower']}, the upper: {names['upper']}, the terms ROSS's bearing "
        f"cannot take (tilt, axial couplings, translation-tilt): {names['table']}",
    ]
    # the table and its keys as BearingElement.save writes them: sorted, each coefficient a list over frequency
    body = "".join(f"{key} = {values[key]}\n" for key in sorted(values))
    return _comments(intro + head) + f"\n[BearingElement_{tag}]\n" + body


def _other_terms(k: np.ndarray, speeds_rad_s, speeds_rpm, units, head: list[str], names) -> str:
    taken = set(ROSS_STIFFNESS.values())
    entries = [(i, j) for i in range(5) for j in range(5) if (i, j) not in taken]
    columns = {f"k_{DOFS[i]}_{DOFS[j]} [{units[i, j]}]": (i, j) for i, j in entries}
    rows = {
        "bearing": np.repeat([tag for tag, _, _ in BEARINGS], len(speeds_rpm)),
        "speed [rpm]": np.tile(speeds_rpm, len(BEARINGS)),
        "frequency [rad/s]": np.tile(speeds_rad_s, len(BEARINGS)),
        **{name: k[:, :, i, j].ravel() for name, (i, j) in columns.items()},
    }
    intro = [
        f"{MARK} (mwa export --to ross): the bearing stiffness terms ross.BearingElement cannot take (its K is "
        f"x, y, z only), beside {names['lower']} and {names['upper']}",
        "each bearing's K = -d(load on the rotor)/d(displacement) is 5x5 over x, y, z, alpha, beta; "
        "kxx, kxy, kyx, kyy, kzz are in the TOML files, the other 20 entries here, k_<row>_<column>",
    ]
    legend = [
        "columns:",
        "  bearing: lower_bearing or upper_bearing (the TOML files' tags)",
        "  speed [rpm]: the wheel speed",
        "  frequency [rad/s]: the same speed as ROSS's frequency (2 pi speed_rpm / 60)",
        *(
            f"  {name}: -d{_LOADS[i]}/d{DOFS[j]} ({'moment' if i > 2 else 'force'} per "
            f"{'rotation' if j > 2 else 'displacement'})"
            for name, (i, j) in columns.items()
        ),
    ]
    table = pd.DataFrame(rows).to_csv(index=False, na_rep="NaN", lineterminator="\n")
    return _comments(intro + head + legend) + table


def _write(source, path: Path) -> Path:
    paths = _paths(path)
    params = source.need_params("ross")
    names = {"lower": paths[0].name, "upper": paths[1].name, "table": paths[2].name}
    k, speeds_rad_s, units = _stiffness(params, source.speeds_rpm)
    head = _common_lines(source, params, speeds_rad_s, names)
    texts = {}
    for b, ((tag, node, _), target) in enumerate(zip(BEARINGS, paths[:2])):
        texts[target] = _bearing_toml(tag, node, k[b], speeds_rad_s, head, {**names, "self": target.name})
    texts[paths[2]] = _other_terms(k, speeds_rad_s, source.speeds_rpm, units, head, names)
    return write_texts(texts, named=paths[0])


FORMAT = ExportFormat(
    "ross",
    "the bearing pair's speed-dependent stiffness and damping as ROSS BearingElement TOML (the lower bearing; "
    "the upper beside it) and the tilt and cross terms ROSS cannot take in a CSV table",
    _write,
    _paths,
)

"""The ``[structure]`` parameter section: what the wheel is mounted on (docs/model.md section 17).

``kind = "rigid"`` is the fixed base of the paper (the default); ``"mass"`` a free rigid body (the
spacecraft in orbit); ``"modal"`` the modes of the mounting structure at the interface point, grounded
through them, with an optional rigid-body part (a free-free modal model); ``"frf"`` the structure's
measured or computed receptance at the interface point, 5 x 5 per frequency, for the frequency-domain
analyses. Response points (a star tracker, a payload mount) move with the structure's coordinates. The objects are immutable and checked at
construction, like every section; the modes file a parameter file names is read by the file reader
(_config_io.py, io/_modes.py): the parameter objects read no files.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ._checks import as_number as _as_number
from ._checks import check_choice as _check_choice
from ._checks import check_range as _check_range
from ._checks import fmt as _fmt
from ._checks import unknown_key as _unknown_key
from ._checks import wrong_type as _wrong_type
from ._errors import InputError

__all__ = [
    "StructureMode",
    "ResponsePoint",
    "FrequencyResponse",
    "Structure",
    "STRUCTURE_KINDS",
    "INTERFACE_MOTIONS",
]

#: What the wheel can be mounted on (docs/model.md section 17).
STRUCTURE_KINDS = ("rigid", "mass", "modal", "frf")
#: Most frequencies of a receptance table: a measured FRF has a few thousand lines; each is 50 numbers.
MAX_FRF_FREQUENCIES = 20_000
#: The interface point's five motions, in the order of a mode shape and of the interface loads
#: [Fx, Fy, Fz, Mx, My]: translations along X, Y, Z [m] and rotations about X, Y [rad] (the model has
#: no torsion about the spin axis Z: the wheel applies no moment about it).
INTERFACE_MOTIONS = ("x", "y", "z", "rx", "ry")
_SHAPE_SIZE = len(INTERFACE_MOTIONS)
#: A response point's name becomes channel names (``<name>_ax``): a plain identifier.
_POINT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,39}$")


def _meta(unit: str, doc: str, kind: str) -> dict[str, Any]:
    return {"unit": unit, "doc": doc, "kind": kind}


def _number(label: str, value: Any, unit: str, **rules: float) -> float:
    value = _as_number(label, value, unit)
    _check_range(label, value, unit, rules)
    return value


def _vector(
    label: str, value: Any, size: int, unit: str, names: tuple[str, ...] = INTERFACE_MOTIONS
) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite floats (``names`` what they are), the error naming the label
    and the length."""
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
        raise _wrong_type(label, value, f"a list of {size} numbers [{unit}]")
    items = list(value)
    if len(items) != size:
        raise InputError(f"{label} has {len(items)} values: must have {size} ({', '.join(names[:size])})")
    return tuple(_as_number(f"{label}[{i}]", v, unit) for i, v in enumerate(items))


def table_items(
    label: str, value: Any, cls: type, list_text: str = "a list of tables", item_text: str = "a table"
) -> tuple:
    """A list of tables (or of ``cls``) as a tuple of ``cls``, each error naming its place in the list
    (``list_text``, ``item_text``: what the list and an item are, in the messages): the one reader of a
    parameter's list of tables (structure.mode and .point here, a waviness surface's harmonics in _params.py)."""
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
        raise _wrong_type(label, value, list_text)
    out = []
    keys = [f.name for f in dataclasses.fields(cls)]
    for i, item in enumerate(value):
        where = f"{label}[{i}]"
        if isinstance(item, cls):
            out.append(item)
            continue
        if not isinstance(item, Mapping):
            raise _wrong_type(where, item, item_text)
        for key in item:
            if key not in keys:
                raise _unknown_key(where, key, keys)
        missing = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING and f.name not in item]
        if missing:
            raise InputError(f"{where} is missing the key(s) {', '.join(missing)}")
        try:
            out.append(cls(**item))
        except ValueError as exc:  # the item names its field; add where it sits
            raise InputError(f"{where}.{exc}") from None
    return tuple(out)


@dataclass(frozen=True, slots=True)
class StructureMode:
    """One mode of the mounting structure seen at the interface point: m (eta'' + 2 zeta omega eta' +
    omega^2 eta) = shape . F_I, the interface motion shape * eta (docs/model.md section 17)."""

    frequency_hz: float = field(metadata=_meta("Hz", "natural frequency of the mode, the wheel removed", "float"))
    damping_ratio: float = field(default=0.0, metadata=_meta("-", "modal damping ratio zeta", "float"))
    modal_mass: float = field(
        default=1.0, metadata=_meta("kg", "modal mass (1: the shape is mass-normalised)", "float")
    )
    shape: tuple[float, ...] = field(
        default=(0.0,) * _SHAPE_SIZE,
        metadata=_meta(
            "m, rad per unit modal coordinate", "interface motion x, y, z [m], rx, ry [rad] per unit eta", "vector"
        ),
    )

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "frequency_hz", _number("frequency_hz", self.frequency_hz, "Hz", min_exclusive=0.0))
        set_(self, "damping_ratio", _number("damping_ratio", self.damping_ratio, "-", min=0.0, max_exclusive=1.0))
        set_(self, "modal_mass", _number("modal_mass", self.modal_mass, "kg", min_exclusive=0.0))
        set_(self, "shape", _vector("shape", self.shape, _SHAPE_SIZE, "m, rad"))
        if not any(self.shape):
            raise InputError("shape = [0, 0, 0, 0, 0] moves nothing: a mode must move the interface point")

    @property
    def angular_frequency(self) -> float:
        """omega = 2 pi f [rad/s]."""
        return 2.0 * math.pi * self.frequency_hz


@dataclass(frozen=True, slots=True)
class ResponsePoint:
    """A point of the structure whose acceleration is recorded (a star tracker, a payload mount):
    ``shapes`` its motion x, y, z [m], rx, ry [rad] per unit modal coordinate, one per mode;
    ``position`` [m] its offset from the interface point, which carries it with the rigid-body part
    (kind = "mass", or a modal model with mass and inertia)."""

    name: str = field(metadata=_meta("-", "the point's name, in its channels' names (<name>_ax ...)", "text"))
    shapes: tuple[tuple[float, ...], ...] = field(
        default=(), metadata=_meta("m, rad per unit modal coordinate", "motion per mode", "matrix")
    )
    position: tuple[float, ...] = field(
        default=(0.0, 0.0, 0.0),
        metadata=_meta("m", "offset from the interface point (X, Y, Z), for the rigid-body part", "vector"),
    )

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _POINT_NAME.match(self.name):
            raise InputError(
                f"name = {self.name!r} is not valid: must be an identifier (a letter, then letters, digits or _; "
                "at most 40): it names the point's channels"
            )
        if isinstance(self.shapes, (str, bytes, Mapping)) or not hasattr(self.shapes, "__iter__"):
            raise _wrong_type("shapes", self.shapes, "a list of 5-value lists, one per mode")
        shapes = tuple(_vector(f"shapes[{j}]", s, _SHAPE_SIZE, "m, rad") for j, s in enumerate(self.shapes))
        object.__setattr__(self, "shapes", shapes)
        object.__setattr__(self, "position", _vector("position", self.position, 3, "m", ("X", "Y", "Z")))


def _matrices(label: str, value: Any, count: int) -> tuple:
    """``value`` as ``count`` 5 x 5 matrices of finite floats (nested tuples), the error naming the label."""
    import numpy as np

    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _wrong_type(
            label, type(value).__name__, "an array of 5 x 5 matrices of numbers, one per frequency"
        ) from None
    if arr.shape != (count, _SHAPE_SIZE, _SHAPE_SIZE):
        raise InputError(f"{label} has shape {arr.shape}: must be ({count}, 5, 5), one 5 x 5 matrix per frequency")
    if not np.isfinite(arr).all():
        raise InputError(f"{label} has a value that is not finite")
    return tuple(tuple(tuple(float(x) for x in row) for row in m) for m in arr)


@dataclass(frozen=True, slots=True)
class FrequencyResponse:
    """The structure's receptance at the interface point (the wheel removed): the interface motion per unit
    interface load, u = H(f) F, H a 5 x 5 complex matrix (rows and columns x, y, z [m], rx, ry [rad]
    against Fx, Fy, Fz [N], Mx, My [N m]) at each of ``frequency_hz`` (ascending, > 0), as its real and
    imaginary parts (docs/model.md section 17). Between two frequencies it is interpolated linearly;
    outside them it is not known (``receptance`` refuses). A file of accelerance or apparent mass is turned
    into receptance by its reader (io/_frf.py)."""

    frequency_hz: tuple[float, ...] = field(metadata=_meta("Hz", "the table's frequencies, ascending", "floats"))
    receptance_real: tuple = field(metadata=_meta("m/N, rad/(N m)", "Re H, (frequency, 5, 5)", "matrix"))
    receptance_imag: tuple = field(metadata=_meta("m/N, rad/(N m)", "Im H, (frequency, 5, 5)", "matrix"))

    def __post_init__(self) -> None:
        freq = self.frequency_hz
        if isinstance(freq, (str, bytes, Mapping)) or not hasattr(freq, "__iter__"):
            raise _wrong_type("structure.frf.frequency_hz", freq, "a list of frequencies [Hz]")
        freq = tuple(_as_number(f"structure.frf.frequency_hz[{i}]", f, "Hz") for i, f in enumerate(freq))
        if not 2 <= len(freq) <= MAX_FRF_FREQUENCIES:
            raise InputError(
                f"structure.frf.frequency_hz has {len(freq)} frequencies: must have 2 to {MAX_FRF_FREQUENCIES}"
            )
        if freq[0] <= 0 or any(b <= a for a, b in zip(freq, freq[1:])):
            raise InputError("structure.frf.frequency_hz is not valid: must be > 0 and strictly ascending")
        object.__setattr__(self, "frequency_hz", freq)
        for name in ("receptance_real", "receptance_imag"):
            object.__setattr__(self, name, _matrices(f"structure.frf.{name}", getattr(self, name), len(freq)))

    def __hash__(self) -> int:
        # the table may hold 10^6 numbers, and a Parameters is hashed by its sections (smooth_key, the
        # batches' distinct structures): its size and ends say enough, equality compares the whole
        ends = (self.receptance_real[0][0], self.receptance_real[-1][-1], self.receptance_imag[-1][-1])
        return hash((len(self.frequency_hz), self.frequency_hz[0], self.frequency_hz[-1], ends))

    def receptance(self, frequency_hz):
        """H (..., 5, 5) complex at ``frequency_hz`` (...) [Hz], interpolated linearly; a negative frequency
        gives conj H(|f|) (a real structure). Raises ValueError for one outside the table's range."""
        import numpy as np

        f = np.abs(np.asarray(frequency_hz, float))
        grid = np.asarray(self.frequency_hz)
        outside = (f < grid[0] * (1 - 1e-12)) | (f > grid[-1] * (1 + 1e-12))
        if outside.any():
            bad = f[outside].ravel()
            raise InputError(
                f"structure.frf covers {grid[0]:g}-{grid[-1]:g} Hz: a line at {bad[0]:.6g} Hz is outside it "
                f"({bad.size} frequencies in all); give the receptance over every line the analysis computes"
            )
        table = np.asarray(self.receptance_real) + 1j * np.asarray(self.receptance_imag)  # (F, 5, 5)
        flat = table.reshape(len(grid), -1)
        values = np.stack([np.interp(f.ravel(), grid, flat[:, k].real) for k in range(25)], axis=-1) + 1j * np.stack(
            [np.interp(f.ravel(), grid, flat[:, k].imag) for k in range(25)], axis=-1
        )
        out = values.reshape(f.shape + (5, 5))
        negative = np.asarray(frequency_hz, float) < 0
        return np.where(negative[..., None, None], np.conj(out), out)


@dataclass(frozen=True, slots=True)
class Structure:
    """What the wheel is mounted on (docs/model.md section 17).

    ``kind``: "rigid" (the fixed base, the default: the other keys are kept but unused), "mass" (a free
    rigid body: ``mass`` and ``inertia`` about the interface point, its mass centre there; needs
    operation.gravity = 0), "modal" (``mode``, the structure's modes at the interface, grounded through
    them; with ``mass`` and ``inertia`` also a rigid-body part, a free-free model) or "frf" (``frf``, the
    interface's receptance per frequency: the frequency-domain analyses only). ``point``: response
    points. Every spring and damper that ties the wheel to the ground in the rigid model ties it to the
    interface point instead.
    """

    _SECTION: ClassVar[str] = "structure"
    #: Keys a parameter file may give that its reader turns into fields (_config_io.py): (unit, doc).
    FILE_KEYS: ClassVar[dict[str, tuple[str, str]]] = {
        "modes_file": (
            "-",
            "a CSV or NetCDF table of the modes (columns frequency_hz, damping_ratio, modal_mass, x, y, z, rx, ry), "
            "instead of structure.mode",
        ),
        "frf_file": (
            "-",
            "a NetCDF file of the interface's receptance, accelerance or apparent mass (frequency_hz, and "
            "<quantity>_real, <quantity>_imag over (frequency, 5, 5)), instead of structure.frf",
        ),
    }

    kind: str = field(
        default="rigid",
        metadata={**_meta("-", "rigid | mass | modal", "choice"), "choices": STRUCTURE_KINDS},
    )
    mass: float | None = field(
        default=None, metadata={**_meta("kg", "rigid-body mass of the structure", "optional"), "min_exclusive": 0.0}
    )
    inertia: tuple[float, ...] = field(
        default=(),
        metadata=_meta(
            "kg m^2", "rigid-body inertia about the interface point, axes X, Y, Z (Z unused: no torsion)", "floats"
        ),
    )
    mode: tuple[StructureMode, ...] = field(
        default=(),
        metadata=_meta("-", "modes {frequency_hz, damping_ratio, modal_mass, shape} (kind = modal)", "modes"),
    )
    point: tuple[ResponsePoint, ...] = field(
        default=(), metadata=_meta("-", "response points {name, shapes, position}", "points")
    )
    frf: FrequencyResponse | None = field(
        default=None,
        metadata=_meta(
            "m/N, rad/(N m)",
            "the receptance at the interface point {frequency_hz, receptance_real, receptance_imag} (kind = frf)",
            "frf",
        ),
    )

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _check_choice("structure.kind", self.kind, STRUCTURE_KINDS)
        if self.mass is not None:
            set_(self, "mass", _number("structure.mass", self.mass, "kg", min_exclusive=0.0))
        if isinstance(self.inertia, (list, tuple)) and len(self.inertia) == 0:
            set_(self, "inertia", ())  # a TOML file's [] is none given
        else:
            inertia = _vector("structure.inertia", self.inertia, 3, "kg m^2", ("about X", "about Y", "about Z"))
            for i, value in enumerate(inertia):
                _check_range(f"structure.inertia[{i}]", value, "kg m^2", {"min_exclusive": 0.0})
            set_(self, "inertia", inertia)
        set_(self, "mode", table_items("structure.mode", self.mode, StructureMode))
        set_(self, "point", table_items("structure.point", self.point, ResponsePoint))
        if self.frf is not None and not isinstance(self.frf, FrequencyResponse):
            if not isinstance(self.frf, Mapping):
                raise _wrong_type("structure.frf", self.frf, "a table {frequency_hz, receptance_real, receptance_imag}")
            keys = [f.name for f in dataclasses.fields(FrequencyResponse)]
            for key in self.frf:
                if key not in keys:
                    raise _unknown_key("structure.frf", key, keys)
            missing = [k for k in keys if k not in self.frf]
            if missing:
                raise InputError(f"structure.frf is missing the key(s) {', '.join(missing)}")
            set_(self, "frf", FrequencyResponse(**self.frf))
        if self.kind != "rigid":
            self._check_kind()

    def _check_kind(self) -> None:
        rigid_part = (self.mass is not None, self.inertia != ())
        if self.kind == "frf":
            if self.frf is None:
                raise InputError("structure.kind = 'frf' needs structure.frf (or a frf_file)")
            if self.mode or self.point or any(rigid_part):
                raise InputError(
                    "structure.kind = 'frf' takes the receptance alone: its modes, response points and rigid-body part "
                    "are in the FRF (structure.mode, point, mass and inertia are for kind = 'modal' and 'mass')"
                )
            return
        if self.kind == "mass":
            if not all(rigid_part):
                raise InputError(
                    "structure.kind = 'mass' needs structure.mass [kg] and structure.inertia [kg m^2] (3 values)"
                )
            if self.mode:
                raise InputError(
                    f"structure.mode has {len(self.mode)} modes with kind = 'mass': modes need kind = 'modal' "
                    "(with mass and inertia for a free-free model)"
                )
        else:
            if not self.mode:
                raise InputError("structure.kind = 'modal' needs at least one structure.mode (or a modes_file)")
            if any(rigid_part) and not all(rigid_part):
                raise InputError(
                    "structure.mass and structure.inertia go together: both give the rigid-body part of a free-free "
                    "modal model, neither a grounded one"
                )
        names = [p.name for p in self.point]
        for i, p in enumerate(self.point):
            if names.index(p.name) != i:
                raise InputError(f"structure.point[{i}].name = {p.name!r} repeats a name: each must be unique")
            if len(p.shapes) != len(self.modes_used):
                raise InputError(
                    f"structure.point[{i}].shapes has {len(p.shapes)} entries: must have one per mode "
                    f"({len(self.modes_used)})"
                )

    @property
    def modes_used(self) -> tuple[StructureMode, ...]:
        """The modes the model couples: ``mode`` for kind = "modal", none otherwise."""
        return self.mode if self.kind == "modal" else ()

    @property
    def is_free(self) -> bool:
        """True where the structure has a rigid-body part (kind "mass", or "modal" with mass and inertia):
        wheel and structure then float free, and gravity must be 0."""
        return self.kind == "mass" or (self.kind == "modal" and self.mass is not None)

    def check_gravity(self, gravity: float) -> None:
        """A free structure under gravity has no equilibrium: refused, naming both keys."""
        if self.is_free and gravity != 0.0:
            raise InputError(
                f"operation.gravity = {_fmt(gravity)} m/s^2 with a free structure (structure.kind = {self.kind!r} with a "
                "rigid-body part): must be 0 (a free body under gravity falls; in orbit there is none)"
            )

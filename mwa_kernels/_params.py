"""Typed, immutable, validated model parameters (docs/model.md section 1, paper Tables 1-2).

Every field is SI except where its metadata says otherwise (``deg``, ``rpm``); each field
carries ``metadata={"unit": ..., "doc": ...}`` and, where it has one, its valid range as
``min`` / ``min_exclusive`` / ``max`` / ``max_exclusive``. The range checks are driven from
that metadata by one small set of helpers, plus a few explicit cross-field checks.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ._checks import RULES as _RULES
from ._checks import as_number as _as_number
from ._checks import check_choice as _check_choice
from ._checks import check_range as _check_range
from ._checks import fmt as _fmt
from ._checks import unknown_key as _unknown_key
from ._checks import wrong_type as _wrong_type
from ._errors import InputError
from ._params_structure import ResponsePoint, Structure, StructureMode, table_items

__all__ = [
    "BearingGeometry",
    "Material",
    "Lubricant",
    "Harmonic",
    "Waviness",
    "Wheel",
    "Operation",
    "ModelOptions",
    "Structure",
    "StructureMode",
    "ResponsePoint",
    "Parameters",
]


# --------------------------------------------------------------------------- helpers


def _p(default: Any = dataclasses.MISSING, unit: str = "-", doc: str = "", *, kind: str = "float", **rules: Any) -> Any:
    """A dataclass field whose metadata holds unit, doc, kind and range rules."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind, **rules})


def _as_list(label: str, value: Any, expected: str) -> list[Any]:
    # A str or dict is iterable too, but never what a list-valued field means.
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
        raise _wrong_type(label, value, expected)
    return list(value)


@functools.lru_cache(maxsize=None)
def _field_names(cls: type) -> tuple[str, ...]:
    """The field names of the dataclass ``cls``, once (a study builds thousands of Parameters a second)."""
    return tuple(f.name for f in dataclasses.fields(cls))


@functools.lru_cache(maxsize=None)
def _field_checks(cls: type) -> tuple:
    """(name, kind, label, unit, metadata, bounds) of each checked field of the class ``cls``, once."""
    section = getattr(cls, "_SECTION", "")
    checks = []
    for f in dataclasses.fields(cls):
        meta, kind = f.metadata, f.metadata.get("kind")
        if kind not in ("float", "int", "optional", "choice"):
            continue  # composite fields are checked by their class
        bounds = tuple((_RULES[k][1], meta[k]) for k in _RULES if k in meta)
        checks.append((f.name, kind, f"{section}.{f.name}" if section else f.name, meta.get("unit", "-"), meta, bounds))
    return tuple(checks)


def _validate_fields(obj: Any) -> None:
    """Type-convert and range-check every float / int / choice field of ``obj`` in place."""
    for name, kind, label, unit, meta, bounds in _field_checks(type(obj)):
        value = getattr(obj, name)
        if kind == "choice":
            _check_choice(label, value, meta["choices"])
            continue
        if kind == "optional" and value is None:
            continue  # not given: the class decides what stands in for it
        # a study builds thousands of configurations a second: a value already of its type, finite and
        # in range needs no conversion (the messages come from the full check below)
        if type(value) is (int if kind == "int" else float) and math.isfinite(value):
            if all(test(value, b) for test, b in bounds):
                continue
        value = _as_number(label, value, unit, integer=kind == "int")
        _check_range(label, value, unit, meta, integer=kind == "int")
        object.__setattr__(obj, name, value)  # frozen: store the normalised value


def _check_keys(path: str, given: Any, allowed: Sequence[str]) -> None:
    """Reject keys not in ``allowed``, naming the full key path, the closest match and the valid keys."""
    for key in given:
        if key not in allowed:
            raise _unknown_key(path, key, allowed)


# --------------------------------------------------------------------------- sections

_POS = {"min_exclusive": 0.0}
_NONNEG = {"min": 0.0}
#: Highest waviness order. At 500 the inner race's wavelength (78.5 mm / 500 = 0.16 mm) is about twice
#: the Hertz contact's width along the rolling direction at the paper's preload (~0.07 mm): shorter waves
#: are roughness, averaged over by the contact, which the point-contact waviness model cannot do.
MAX_WAVINESS_ORDER = 500
#: The paper's nominal contact angle (Table 2) [deg], used when neither it nor a clearance is given.
DEFAULT_CONTACT_ANGLE_DEG = 15.0
#: Largest |ball diameter deviation| as a fraction of d_b (the interference model keeps K and m_b at d_b).
MAX_DIAMETER_DEVIATION = 0.01
#: Default traction coefficient mu of a lubricated contact, the friction it can carry per unit normal load:
#: the order of the limiting traction of bearing oils in EHL contacts, 0.05-0.1 (docs/model.md, Friction).
DEFAULT_TRACTION_COEFFICIENT = 0.1
#: Largest ball diameter [m] taken as a ball: the largest balls of standard ball bearings are a few tens of mm
#: (a moment wheel's 3-15 mm), so 0.1 m is beyond any, and a diameter typed in mm (1000 times too large) of
#: any ball above 0.1 mm lands above it.
MAX_BALL_DIAMETER = 0.1
#: Largest pitch diameter [m]: ten times a large moment wheel's bearing (d_e ~ 0.1 m); a pitch typed in mm of
#: any bearing above 1 mm lands above it.
MAX_PITCH_DIAMETER = 1.0
#: Largest groove curvature ratio r_g / d_b: bearings have 0.505-0.6 (a groove barely wider than the ball);
#: above 1 the groove is flatter than a plane twice the ball's size, and a radius typed in mm gives ~500.
MAX_GROOVE_CONFORMITY = 1.0
#: Largest imbalance as a fraction of what the flywheel's size allows: the static imbalance U_s = m_fw e at
#: most this fraction of m_fw r (the mass centre e off the axis by at most r / 1000), the dynamic one U_d at
#: most this fraction of m_fw r^2 (a correction mass at the rim, its lever at most r); r = sqrt(2 I_p / m_fw),
#: the radius of a disc of the flywheel's mass and polar inertia. For the paper's wheel (r = 0.164 m) the
#: bounds are 8.5e-4 kg m and 1.4e-4 kg m^2, 170 and 35 times its 5e-6 kg m and 4e-6 kg m^2; e = r / 1000 =
#: 0.16 mm is a balance far coarser than any moment wheel's (ISO 21940-11 G6.3, general machinery, is
#: e = 12 um at 5000 rpm), while a value typed in g mm or g cm (10^6 or 10^5 too large) lands far above it.
MAX_IMBALANCE_FRACTION = 1e-3
#: Highest wheel speed [rpm]: every speed the package takes (operation.speed_rpm, the bearing solve's
#: speeds, the command lines' speed lists, a tolerance's speeds) is in [0, MAX_SPEED_RPM]. A moment wheel runs
#: below ~10,000 rpm: the limit refuses a speed far beyond any wheel's (a unit slip), not a fast wheel.
MAX_SPEED_RPM = 100_000.0


def _too_large(label: str, value: float, unit: str, limit: float, why: str, slip: str) -> InputError:
    """The error of a value beyond its plausible size: the parameter, its value, the bound and why, and the
    likely slip (``slip``: a unit typed in place of ``unit``) where the value in that unit would be plausible."""
    return InputError(f"{label} = {_fmt(value)} {unit} is out of range: {why} (at most {_fmt(limit)} {unit}); {slip}")


def _mm_slip(value: float, limit: float) -> str:
    """The likely slip of a length [m] beyond ``limit``: given in mm, when the value read as mm is plausible."""
    return "did you give mm? the unit is m" if value / 1000.0 <= limit else "the unit is m"


@dataclass(frozen=True, slots=True)
class BearingGeometry:
    """Ball bearing geometry; defaults the B7004C angular contact ball bearing (paper Table 2). Lengths
    in m. The free contact angle is given (``contact_angle_deg``) or follows from a diametral clearance
    (``diametral_clearance``, a deep-groove bearing's catalogue figure); ``ball_diameter_deviations``
    gives each ball's size (the ball set's variation)."""

    _SECTION: ClassVar[str] = "bearing"

    n_balls: int = _p(12, "-", "number of balls N_b", kind="int", min=3)
    ball_diameter: float = _p(6e-3, "m", "ball diameter d_b", **_POS)
    pitch_diameter: float = _p(31e-3, "m", "pitch diameter d_e", **_POS)
    contact_angle_deg: float | None = _p(
        None,
        "deg",
        "nominal (free) contact angle beta0; 15 deg (Table 2) unless diametral_clearance is given",
        kind="optional",
        min=0.0,
        max_exclusive=45.0,
    )
    diametral_clearance: float | None = _p(
        None,
        "m",
        "diametral clearance P_d, instead of contact_angle_deg: "
        "cos beta_f = 1 - P_d / (2 A_0), A_0 = r_gi + r_go - d_b "
        "(docs/model.md, Clearance)",
        kind="optional",
        min=0.0,
    )
    inner_groove_radius: float = _p(3.1e-3, "m", "inner groove curvature radius r_gi", **_POS)
    outer_groove_radius: float = _p(3.1e-3, "m", "outer groove curvature radius r_go", **_POS)
    raceway_control_inner: float = _p(1.0, "-", "raceway-control coefficient lambda_i", **_NONNEG)
    raceway_control_outer: float = _p(1.0, "-", "raceway-control coefficient lambda_o", **_NONNEG)
    ball_diameter_deviations: tuple[float, ...] = field(
        default=(),
        metadata={
            "unit": "m",
            "kind": "floats",
            "doc": "per-ball diameter deviation from ball_diameter (the ball set's "
            "size variation, ISO 3290-1 ball grades); empty: every ball d_b (docs/model.md, Ball-size variation)",
        },
    )

    def __post_init__(self) -> None:
        _validate_fields(self)
        label = "bearing.ball_diameter_deviations"
        deviations = _as_list(label, self.ball_diameter_deviations, "a list of real numbers [m]")
        object.__setattr__(
            self,
            "ball_diameter_deviations",
            tuple(_as_number(f"{label}[{j}]", v, "m") for j, v in enumerate(deviations)),
        )
        d_b = self.ball_diameter
        self._check_sizes()
        for name in ("inner_groove_radius", "outer_groove_radius"):
            # r_g <= r_b would give a conformal or negative groove offset L0 = r_g - r_b.
            _check_range(
                f"bearing.{name}", getattr(self, name), "m", {"min_exclusive": d_b / 2}, bound_name="ball_diameter/2"
            )
            r_g = getattr(self, name)
            if r_g > MAX_GROOVE_CONFORMITY * d_b:
                raise InputError(
                    f"bearing.{name} = {_fmt(r_g)} m is out of range: must be <= ball_diameter = {_fmt(d_b)} m (a "
                    f"groove curvature r_g / d_b of {r_g / d_b:.4g}; bearings have 0.505-0.6, at most "
                    f"{_fmt(MAX_GROOVE_CONFORMITY)}); {_mm_slip(r_g, MAX_GROOVE_CONFORMITY * d_b)}"
                )
        self._check_clearance()
        n_dev = len(self.ball_diameter_deviations)
        if n_dev not in (0, self.n_balls):
            raise InputError(
                f"bearing.ball_diameter_deviations has {n_dev} entries: must be empty or one "
                f"per ball (bearing.n_balls = {self.n_balls})"
            )
        for j, dev in enumerate(self.ball_diameter_deviations):
            # the deviation acts as an interference at both contacts, with the Hertz constants and the
            # ball's mass kept at d_b: an error of |dev| / d_b relative, so the deviation stays small
            if abs(dev) > MAX_DIAMETER_DEVIATION * d_b:
                raise InputError(
                    f"bearing.ball_diameter_deviations[{j}] = {_fmt(dev)} m is out of range: "
                    f"must be in [-{_fmt(MAX_DIAMETER_DEVIATION * d_b)}, "
                    f"{_fmt(MAX_DIAMETER_DEVIATION * d_b)}] m (ball_diameter / 100)"
                )

    def _check_sizes(self) -> None:
        """The ball and the pitch circle of a ball bearing's size (MAX_BALL_DIAMETER, MAX_PITCH_DIAMETER), the
        ball smaller than the pitch circle, each message naming the likely slip (a length in mm)."""
        d_b, d_e = self.ball_diameter, self.pitch_diameter
        if d_b > MAX_BALL_DIAMETER:
            where = f"larger than the pitch diameter ({_fmt(d_e)} m) and than" if d_b >= d_e else "larger than"
            raise _too_large(
                "bearing.ball_diameter",
                d_b,
                "m",
                MAX_BALL_DIAMETER,
                f"{where} any ball bearing's ball",
                _mm_slip(d_b, MAX_BALL_DIAMETER),
            )
        if d_e > MAX_PITCH_DIAMETER:
            raise _too_large(
                "bearing.pitch_diameter",
                d_e,
                "m",
                MAX_PITCH_DIAMETER,
                "larger than the pitch circle of any moment wheel's bearing",
                _mm_slip(d_e, MAX_PITCH_DIAMETER),
            )
        if d_b >= d_e:  # the ball would not fit between the races: d_ri = d_e - d_b cos(beta0) <= 0
            raise InputError(
                f"bearing.pitch_diameter = {_fmt(d_e)} m is out of range: must be > ball_diameter = {_fmt(d_b)} m, "
                "the ball inside the races"
            )

    def _check_clearance(self) -> None:
        """The contact angle, or the free contact angle from the clearance (docs/model.md, Clearance)."""
        if self.diametral_clearance is None:
            if self.contact_angle_deg is None:
                object.__setattr__(self, "contact_angle_deg", DEFAULT_CONTACT_ANGLE_DEG)
            return
        if self.contact_angle_deg is not None:
            raise InputError(
                f"bearing.contact_angle_deg = {_fmt(self.contact_angle_deg)} deg and "
                f"bearing.diametral_clearance = {_fmt(self.diametral_clearance)} m are both given: "
                "give one of them (the free contact angle follows from the clearance and the "
                "groove radii)"
            )
        a0 = self.groove_centre_distance
        cos_f = 1.0 - self.diametral_clearance / (2.0 * a0)
        limit = 2.0 * a0 * (1.0 - math.cos(math.radians(45.0)))
        if not self.diametral_clearance < limit:
            angle = math.degrees(math.acos(max(cos_f, -1.0)))
            raise InputError(
                f"bearing.diametral_clearance = {_fmt(self.diametral_clearance)} m does not fit the "
                f"geometry: with A_0 = inner_groove_radius + outer_groove_radius - ball_diameter = "
                f"{a0:.6g} m it gives a free contact angle (bearing.contact_angle_deg) of "
                f"{angle:.4g} deg, which must be in [0, 45) deg: diametral_clearance must be "
                f"< {limit:.6g} m"
            )

    # Derived quantities, docs/model.md section 1 ("Derived") and section 4 (L_i0, L_o0).
    @property
    def ball_radius(self) -> float:
        """r_b = d_b/2 [m]."""
        return self.ball_diameter / 2

    @property
    def contact_angle(self) -> float:
        """beta0 [rad]: the contact angle given, or the free contact angle beta_f of the clearance,
        cos beta_f = 1 - P_d / (2 A_0) (docs/model.md, Clearance; the free contact angle of Harris and
        Kotzalas, Rolling Bearing Analysis, and of ISO/TS 16281:2008)."""
        if self.contact_angle_deg is not None:
            return math.radians(self.contact_angle_deg)
        return math.acos(1.0 - self.diametral_clearance / (2.0 * self.groove_centre_distance))

    @property
    def free_contact_angle_deg(self) -> float:
        """beta0 [deg], given or from the clearance."""
        return math.degrees(self.contact_angle)

    @property
    def groove_centre_distance(self) -> float:
        """A_0 = r_gi + r_go - d_b [m]: distance of the groove-curvature centres when the ball touches
        both grooves unloaded (= L_i0 + L_o0)."""
        return self.inner_groove_radius + self.outer_groove_radius - self.ball_diameter

    @property
    def clearance(self) -> float:
        """P_d [m]: the diametral clearance given, or the one of the contact angle given,
        P_d = 2 A_0 (1 - cos beta0) (the same relation; docs/model.md, Clearance)."""
        if self.diametral_clearance is not None:
            return self.diametral_clearance
        return 2.0 * self.groove_centre_distance * (1.0 - math.cos(self.contact_angle))

    @property
    def axial_play(self) -> float:
        """Total axial play P_e = 2 A_0 sin beta0 [m]: the axial travel of the outer ring between the
        free-contact positions on either flank of the grooves (docs/model.md, Clearance)."""
        return 2.0 * self.groove_centre_distance * math.sin(self.contact_angle)

    @property
    def centred_offset(self) -> float:
        """A_0 sin beta0 [m]: the axial displacement w of the free-contact position (u = 0 of the load
        distribution) from the centred position, the groove-curvature centres in one radial plane (rings
        concentric and coplanar for grooves centred in their rings: ISO/TS 16281, catalogues)."""
        return 0.5 * self.axial_play

    @property
    def ball_radius_deviations(self) -> tuple[float, ...]:
        """Per-ball radius deviations Delta d_j / 2 [m] (all zero when none are given)."""
        if not self.ball_diameter_deviations:
            return (0.0,) * self.n_balls
        return tuple(0.5 * d for d in self.ball_diameter_deviations)

    @property
    def gamma(self) -> float:
        """gamma = d_b cos(beta0) / d_e [-]."""
        return self.ball_diameter * math.cos(self.contact_angle) / self.pitch_diameter

    @property
    def inner_raceway_diameter(self) -> float:
        """d_ri = d_e - d_b cos(beta0) [m] (not Table 2's 20 mm bore, docs/model.md section 1)."""
        return self.pitch_diameter - self.ball_diameter * math.cos(self.contact_angle)

    @property
    def outer_raceway_diameter(self) -> float:
        """d_ro = d_e + d_b cos(beta0) [m] (not Table 2's 42 mm outside diameter)."""
        return self.pitch_diameter + self.ball_diameter * math.cos(self.contact_angle)

    @property
    def outer_groove_centre_radius(self) -> float:
        """R_o = d_e/2 - (r_go - r_b) cos(beta0) [m]: radius of the outer groove-centre locus."""
        return self.pitch_diameter / 2 - self.outer_groove_offset * math.cos(self.contact_angle)

    @property
    def inner_groove_offset(self) -> float:
        """L_i0 = r_gi - r_b [m]: inner groove centre to ball centre, unloaded."""
        return self.inner_groove_radius - self.ball_radius

    @property
    def outer_groove_offset(self) -> float:
        """L_o0 = r_go - r_b [m]: outer groove centre to ball centre, unloaded."""
        return self.outer_groove_radius - self.ball_radius


@dataclass(frozen=True, slots=True)
class Material:
    """Elastic properties of balls and races alike (paper Table 2)."""

    _SECTION: ClassVar[str] = "material"

    elastic_modulus: float = _p(2.075e11, "Pa", "elastic modulus E", **_POS)
    poisson_ratio: float = _p(0.3, "-", "Poisson's ratio nu", min_exclusive=-1.0, max_exclusive=0.5)
    density: float = _p(7800.0, "kg/m^3", "density rho", **_POS)

    def __post_init__(self) -> None:
        _validate_fields(self)

    @property
    def effective_modulus(self) -> float:
        """E' = E / (1 - nu^2) [Pa] (docs/model.md section 2)."""
        return self.elastic_modulus / (1.0 - self.poisson_ratio**2)


@dataclass(frozen=True, slots=True)
class Lubricant:
    """Lubricant for the Hamrock-Dowson film thickness (paper Table 2, Eq. 15)."""

    _SECTION: ClassVar[str] = "lubricant"

    viscosity: float = _p(1.2e-3, "Pa s", "viscosity at ambient pressure eta0", **_POS)
    pressure_viscosity: float = _p(2.2e-8, "1/Pa", "pressure-viscosity coefficient alpha_p", **_NONNEG)
    traction_coefficient: float = _p(
        DEFAULT_TRACTION_COEFFICIENT,
        "-",
        "traction coefficient mu: the "
        "raceway-control friction of a contact is limited to mu Q, smoothly "
        "(docs/model.md, Friction)",
        **_POS,
    )

    def __post_init__(self) -> None:
        _validate_fields(self)


@dataclass(frozen=True, slots=True)
class Harmonic:
    """One waviness harmonic: amplitude [m] * cos(order * ... + phase [rad]) (docs/model.md section 3)."""

    order: int = _p(unit="-", doc="harmonic order n", kind="int", min=1)
    amplitude: float = _p(unit="m", doc="amplitude", **_NONNEG)
    phase: float = _p(0.0, "rad", "phase")

    def __post_init__(self) -> None:
        _validate_fields(self)
        if self.order > MAX_WAVINESS_ORDER:
            raise InputError(
                f"order = {self.order} is out of range: must be <= {MAX_WAVINESS_ORDER} "
                "(MAX_WAVINESS_ORDER: higher orders are roughness, not waviness)"
            )


_SURFACES = ("inner_radial", "inner_axial", "outer_radial", "outer_axial", "ball")


def _surface(default_doc: str) -> Any:
    doc = f"{default_doc}, harmonics {{order, amplitude, phase}}"
    return field(default=(), metadata={"unit": "m", "kind": "harmonics", "doc": doc})


@dataclass(frozen=True, slots=True)
class Waviness:
    """Waviness of the race and ball surfaces (docs/model.md section 3, Eqs. 6-12).

    Each surface is a tuple of :class:`Harmonic` (amplitudes in m, phases in rad); lists and
    ``{order, amplitude, phase}`` dicts are accepted and converted. ``ball_phase_offsets``
    [rad] is empty or one extra phase per ball (ball-to-ball variation). ``balls`` is empty or one
    surface per ball, that ball's own waviness on top of ``ball``.

    A surface fitted to a measured profile carries the fit's harmonics in the surface's own angle and is
    listed in ``profile_surfaces``, so that the phases are turned into the configuration's convention
    where they are used (``surface_harmonics``; docs/model.md, Measured waviness). The parameter objects
    read no files: a parameter or study file's profile table, ``{profile = "file.csv", orders = [2, 60],
    threshold = 1e-9, ...}``, is fitted where the file is read (``load_parameters``, _config_io.py); from
    Python, fit the profile with :func:`mwa_kernels.bearing.fit_profile` and give its harmonics::

        fit = mk.bearing.fit_profile(mk.io.read_profile("inner_race.csv"), orders=(2, 60))
        waviness = mk.Waviness(inner_radial=fit.harmonics(), profile_surfaces=("inner_radial",))
    """

    _SECTION: ClassVar[str] = "waviness"
    SURFACES: ClassVar[tuple[str, ...]] = _SURFACES

    inner_radial: tuple[Harmonic, ...] = _surface("inner-race radial waviness p_i")
    inner_axial: tuple[Harmonic, ...] = _surface("inner-race axial waviness q_i")
    outer_radial: tuple[Harmonic, ...] = _surface("outer-race radial waviness p_o")
    outer_axial: tuple[Harmonic, ...] = _surface("outer-race axial waviness q_o")
    ball: tuple[Harmonic, ...] = _surface("ball waviness w")
    ball_phase_offsets: tuple[float, ...] = field(
        default=(), metadata={"unit": "rad", "kind": "floats", "doc": "per-ball phase offset of the ball waviness"}
    )
    balls: tuple[tuple[Harmonic, ...], ...] = field(
        default=(),
        metadata={
            "unit": "m",
            "kind": "ball_harmonics",
            "doc": "each ball's own waviness, added to `ball` (empty, or one "
            "list of harmonics {order, amplitude, phase} or one {profile = ...} per ball)",
        },
    )
    profile_surfaces: tuple[str, ...] = field(
        default=(),
        metadata={
            "unit": "-",
            "kind": "names",
            "doc": "surfaces fitted to a measured profile: their phases are the "
            "surface's own angle, turned into the configuration's phase convention when used (docs/model.md, "
            "Measured waviness)",
        },
    )

    def __post_init__(self) -> None:
        label = "waviness.profile_surfaces"
        measured = set(_as_list(label, self.profile_surfaces, "a list of surface names"))
        for name in _SURFACES:
            value = getattr(self, name)
            object.__setattr__(self, name, _to_harmonics(f"waviness.{name}", value))
        for name in measured:
            if name not in _SURFACES:
                raise InputError(f"{label} names {name!r}: must be one of {', '.join(_SURFACES)}")
        object.__setattr__(self, "profile_surfaces", tuple(n for n in _SURFACES if n in measured))
        label = "waviness.ball_phase_offsets"
        offsets = _as_list(label, self.ball_phase_offsets, "a list of real numbers [rad]")
        object.__setattr__(
            self, "ball_phase_offsets", tuple(_as_number(f"{label}[{j}]", v, "rad") for j, v in enumerate(offsets))
        )
        label = "waviness.balls"
        balls = _as_list(label, self.balls, "a list with one surface per ball")
        object.__setattr__(self, "balls", tuple(_to_harmonics(f"{label}[{j}]", v) for j, v in enumerate(balls)))

    @classmethod
    def smooth(cls) -> Waviness:
        """No waviness on any surface."""
        return cls()

    @classmethod
    def paper_case(cls, n_balls: int = 12, amplitude: float = 1e-7) -> Waviness:
        """The paper's case (section 4.1): radial waviness of orders 1..n_balls, ``amplitude``
        [m] (0.1 um), phase 0, on both races; axial and ball waviness zero (docs/model.md section 1)."""
        harmonics = tuple(Harmonic(n, amplitude, 0.0) for n in range(1, n_balls + 1))
        return cls(inner_radial=harmonics, outer_radial=harmonics)

    def max_harmonics(self) -> int:
        """The largest number of harmonics on any one surface (sizes the kernel arrays)."""
        return max([len(getattr(self, name)) for name in _SURFACES] + [len(b) for b in self.balls])

    @property
    def is_smooth(self) -> bool:
        """True when no surface carries a harmonic."""
        return self.max_harmonics() == 0

    def surface_harmonics(self, name: str, convention: str) -> tuple[Harmonic, ...]:
        """Surface ``name``'s harmonics as the kernels read them in the phase ``convention``
        (docs/model.md section 3): as given, except for a surface fitted to a measured profile. Its phases
        are the surface's own, the profile read at the contact, which the geometric convention takes as
        they are; the paper's printed outer-race phase n (Omega - omega_c) t runs against the race angle
        phi_j - Omega t of the contact, so there the phases change sign (then the reference ball, j = 0,
        reads the profile at its contact in both; docs/model.md, Measured waviness)."""
        harmonics = getattr(self, name)
        if convention == "paper" and name in self.profile_surfaces and name.startswith("outer"):
            return tuple(Harmonic(h.order, h.amplitude, -h.phase) for h in harmonics)
        return harmonics

    def with_surfaces(self, **surfaces: Any) -> Waviness:
        """A copy with the given surfaces replaced (harmonic lists); a surface given is no longer a
        measured one (``profile_surfaces``)."""
        _check_keys("waviness", surfaces, list(_SURFACES) + ["balls", "ball_phase_offsets"])
        kept = tuple(n for n in self.profile_surfaces if n not in surfaces)
        return dataclasses.replace(self, profile_surfaces=kept, **surfaces)


def _to_harmonics(label: str, value: Any) -> tuple[Harmonic, ...]:
    if isinstance(value, Mapping):  # a profile table, which only the file readers fit (they read its file)
        raise InputError(
            f"{label} is a table (a measured profile?): the parameter objects read no files; fit the profile with "
            "mwa_kernels.bearing.fit_profile and give its harmonics (and the surface in waviness.profile_surfaces), "
            "or name it in a parameter file (load_parameters)"
        )
    return table_items(
        label, value, Harmonic, "a list of {order, amplitude, phase}", "a table {order, amplitude, phase}"
    )


@dataclass(frozen=True, slots=True)
class Wheel:
    """The 13-DOF moment wheel: flywheel, spindle and bracket (paper Table 1, docs/model.md sections 1, 5)."""

    _SECTION: ClassVar[str] = "wheel"

    flywheel_mass: float = _p(5.2, "kg", "flywheel mass m_fw", **_POS)
    flywheel_diametral_inertia: float = _p(3.5e-2, "kg m^2", "flywheel diametral inertia I_d", **_POS)
    flywheel_polar_inertia: float = _p(7e-2, "kg m^2", "flywheel polar inertia I_p", **_POS)
    static_imbalance: float = _p(5e-6, "kg m", "static imbalance U_s", **_NONNEG)
    dynamic_imbalance: float = _p(4e-6, "kg m^2", "dynamic imbalance U_d", **_NONNEG)
    static_imbalance_phase: float = _p(0.0, "rad", "static imbalance phase phi_s")
    dynamic_imbalance_phase: float = _p(0.0, "rad", "dynamic imbalance phase phi_d")
    damping_coefficient: float = _p(2e-5, "s", "proportional damping, C1 = varsigma K1", **_NONNEG)
    lower_bearing_offset: float = _p(30e-3, "m", "lower bearing below flywheel centre l1", **_POS)
    upper_bearing_offset: float = _p(30e-3, "m", "upper bearing above flywheel centre l2", **_POS)
    spindle_mass: float = _p(1.5, "kg", "spindle mass m_s", **_POS)
    spindle_inertia: float = _p(2e-3, "kg m^2", "spindle moment of inertia I_sd", **_POS)
    spindle_stiffness_x1: float = _p(1e7, "N/m", "spindle stiffness k_x1 at z = -l1", **_POS)
    spindle_stiffness_y1: float = _p(1e7, "N/m", "spindle stiffness k_y1 at z = -l1", **_POS)
    spindle_stiffness_x2: float = _p(6e6, "N/m", "spindle stiffness k_x2 at z = +l2", **_POS)
    spindle_stiffness_y2: float = _p(6e6, "N/m", "spindle stiffness k_y2 at z = +l2", **_POS)
    spindle_coupling_xz: float = _p(1e6, "N/m", "spindle axial-transversal coupling k_sxz", **_NONNEG)
    spindle_coupling_yz: float = _p(1e6, "N/m", "spindle axial-transversal coupling k_syz", **_NONNEG)
    spindle_axial_stiffness: float = _p(1e8, "N/m", "spindle axial stiffness k_sz = k_z1", **_POS)
    bracket_mass: float = _p(1.5, "kg", "mounting bracket mass m_f", **_POS)
    bracket_stiffness_x: float = _p(1e8, "N/m", "bracket stiffness to ground k_fx", **_POS)
    bracket_stiffness_y: float = _p(1e8, "N/m", "bracket stiffness to ground k_fy", **_POS)
    bracket_stiffness_z: float = _p(1e9, "N/m", "bracket axial stiffness to ground k_fz", **_POS)
    interface_reference_height: float = _p(
        0.0,
        "m",
        "height of the interface-moment reference point on "
        "the axis above the mounting plane z = -l1 (docs/model.md, "
        "Interface loads)",
        min=-1.0,
        max=1.0,
    )

    def __post_init__(self) -> None:
        _validate_fields(self)
        self._check_imbalance()

    @property
    def flywheel_radius(self) -> float:
        """r = sqrt(2 I_p / m_fw) [m]: the radius of a disc of the flywheel's mass and polar inertia."""
        return math.sqrt(2.0 * self.flywheel_polar_inertia / self.flywheel_mass)

    def _check_imbalance(self) -> None:
        """Each imbalance small against the flywheel (MAX_IMBALANCE_FRACTION of m_fw r, m_fw r^2), the message
        naming the likely slip (a value in g mm, g cm^2)."""
        m, r = self.flywheel_mass, self.flywheel_radius
        for name, unit, size, slips in (
            ("static_imbalance", "kg m", m * r, "did you give g mm or g cm? the unit is kg m (1 g mm = 1e-6 kg m)"),
            (
                "dynamic_imbalance",
                "kg m^2",
                m * r * r,
                "did you give g cm^2 or g mm^2? the unit is kg m^2 (1 g cm^2 = 1e-7 kg m^2)",
            ),
        ):
            value, limit = getattr(self, name), MAX_IMBALANCE_FRACTION * size
            if value > limit:
                what = "m_fw r" if unit == "kg m" else "m_fw r^2"
                raise InputError(
                    f"wheel.{name} = {_fmt(value)} {unit} is out of range: must be <= {_fmt(MAX_IMBALANCE_FRACTION)} "
                    f"{what} = {limit:.3g} {unit} for this flywheel (m_fw = {_fmt(m)} kg, r = sqrt(2 I_p / m_fw) = "
                    f"{r:.3g} m: an imbalance far beyond any balanced rotor's); {slips}"
                )


@dataclass(frozen=True, slots=True)
class Operation:
    """Operating point: wheel speed [rpm], axial preload [N], gravity [m/s^2].

    ``preload``: the paper gives none (docs/model.md sections 1 and 8). 82.8 N is the value for which
    the linear model best reproduces the paper's Fig. 14 (consistent formulation;
    ``studies/calibrate_preload.py``, README "Calibration").
    """

    _SECTION: ClassVar[str] = "operation"

    speed_rpm: float = _p(5000.0, "rpm", "wheel speed Omega", min=0.0, max=MAX_SPEED_RPM)
    preload: float = _p(
        82.8, "N", "axial preload F_a of each bearing (not in the paper: calibrated against Fig. 14)", **_POS
    )
    gravity: float = _p(9.81, "m/s^2", "gravity along -Z (0 in orbit)", **_NONNEG)

    def __post_init__(self) -> None:
        _validate_fields(self)


@dataclass(frozen=True, slots=True)
class ModelOptions:
    """Modelling choices that docs/model.md leaves open (sections 2-6). The waviness phase convention is
    the physical one (``geometric``) unless asked for; the paper's printed phases are
    ``waviness_phase="paper"`` (:meth:`Parameters.paper`)."""

    _SECTION: ClassVar[str] = "model"

    formulation: str = _p(
        "consistent",
        "-",
        "'consistent' (docs/model.md) or 'paper' (literal Eqs. 13-14, 27, 41)",
        kind="choice",
        choices=("consistent", "paper"),
    )
    waviness_phase: str = _p(
        "geometric",
        "-",
        "waviness phase convention: 'geometric' (each surface's profile read where the ball touches it: "
        "the physical selection rules) or 'paper' (the phases as printed in the paper's Eqs. 6-11, "
        "Parameters.paper())",
        kind="choice",
        choices=("geometric", "paper"),
    )
    hertz: str = _p(
        "exact",
        "-",
        "Hertz ellipticity 'exact' or 'hamrock-brewe' approximation",
        kind="choice",
        choices=("exact", "hamrock-brewe"),
    )

    def __post_init__(self) -> None:
        _validate_fields(self)


def _section(cls: type, doc: str, factory: Any = None) -> Any:
    return field(default_factory=factory or cls, metadata={"unit": "-", "doc": doc, "kind": "section", "type": cls})


@dataclass(frozen=True, slots=True)
class Parameters:
    """All parameters of one run (docs/model.md section 1).

    ``Parameters()`` is the default wheel: the paper's geometry, materials, masses, stiffnesses and
    imbalance (Tables 1-2) with the calibrated preload, smooth races and balls (the waviness is what the
    user gives) and the geometric phase convention. :meth:`paper` is the paper's case: that wheel with
    its section 4.1 waviness and its printed phase convention.
    """

    bearing: BearingGeometry = _section(BearingGeometry, "bearing geometry")
    material: Material = _section(Material, "ball and race material")
    lubricant: Lubricant = _section(Lubricant, "lubricant")
    waviness: Waviness = _section(Waviness, "surface waviness")
    wheel: Wheel = _section(Wheel, "moment wheel")
    operation: Operation = _section(Operation, "operating point")
    model: ModelOptions = _section(ModelOptions, "model options")
    structure: Structure = _section(Structure, "mounting structure (docs/model.md section 17)")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value, cls = getattr(self, f.name), f.metadata["type"]
            if not isinstance(value, cls):
                raise _wrong_type(f.name, value, cls.__name__)
        n_balls = self.bearing.n_balls
        for name in ("ball_phase_offsets", "balls"):
            count = len(getattr(self.waviness, name))
            if count not in (0, n_balls):
                raise InputError(
                    f"waviness.{name} has {count} entries: must be empty or one per ball (bearing.n_balls = {n_balls})"
                )
        self.structure.check_gravity(self.operation.gravity)

    @classmethod
    def paper(cls) -> Parameters:
        """The paper's case (its section 4.1): the default wheel with 0.1 um of radial waviness on the
        orders 1-12 of both races (:meth:`Waviness.paper_case`) and the paper's printed phase convention
        (``model.waviness_phase = "paper"``, docs/model.md section 3), the calibrated preload (see
        :class:`Operation`).

        Returns
        -------
        Parameters
            the paper's case.
        """
        return cls(waviness=Waviness.paper_case(), model=ModelOptions(waviness_phase="paper"))

    #: The wheel's fields that describe its imbalance, a source like the waviness.
    IMBALANCE_FIELDS: ClassVar[tuple[str, ...]] = (
        "static_imbalance",
        "dynamic_imbalance",
        "static_imbalance_phase",
        "dynamic_imbalance_phase",
    )

    def smooth_key(self) -> tuple:
        """A hashable key of everything but the excitation sources (the waviness and the imbalance):
        configurations with the same key share the preload, the static equilibrium under gravity and the
        first-order gains (a Monte Carlo over waviness and imbalance has one), without building
        ``smooth_wheel`` for each."""
        wheel = tuple(
            getattr(self.wheel, f.name) for f in dataclasses.fields(self.wheel) if f.name not in self.IMBALANCE_FIELDS
        )
        return (self.bearing, self.material, self.lubricant, self.operation, self.model, self.structure, wheel)

    def smooth_wheel(self) -> Parameters:
        """These parameters without waviness and imbalance: the wheel that ``smooth_key`` stands for."""
        return self.replace(
            waviness=Waviness(),
            wheel=dataclasses.replace(self.wheel, **{f: 0.0 for f in self.IMBALANCE_FIELDS}),
        )

    def replace(self, **changes: Any) -> Parameters:
        """A copy with whole sections replaced, re-validated."""
        _check_keys("", changes, [f.name for f in dataclasses.fields(self)])
        return dataclasses.replace(self, **changes)

    def with_values(self, section: str, **values: Any) -> Parameters:
        """A copy with some fields of one section set, e.g. ``with_values("model", formulation="paper")``;
        values that are None are left as they are (so optional arguments pass straight through)."""
        given = {k: v for k, v in values.items() if v is not None}
        return self.with_overrides({section: given}) if given else self

    def with_overrides(self, mapping: Mapping[str, Any]) -> Parameters:
        """A copy with the keys of a nested mapping, e.g. ``{"bearing": {"n_balls": 10}}``,
        overridden and re-validated. A waviness surface given replaces that whole surface."""
        sections = _SECTION_TYPES
        changes: dict[str, Any] = {}
        for name, sub in mapping.items():
            if name not in sections:
                owner = [f"{s}.{name}" for s, c in sections.items() if name in _field_names(c)]
                if owner:  # a key given outside its table
                    raise _unknown_key("", name, list(sections), suggestion=owner[0])
                _check_keys("", [name], list(sections))
            current = getattr(self, name)
            if isinstance(sub, sections[name]):
                changes[name] = sub
                continue
            if not isinstance(sub, Mapping):
                raise _wrong_type(name, sub, "a table of keys")
            _check_keys(name, sub, _field_names(type(current)))
            sub = dict(sub)
            if name == "bearing":
                # the contact angle and the clearance are alternatives: the one given replaces the other
                given = [k for k in ("contact_angle_deg", "diametral_clearance") if sub.get(k) is not None]
                if len(given) == 1:
                    sub.setdefault(
                        "diametral_clearance" if given[0] == "contact_angle_deg" else "contact_angle_deg", None
                    )
            if name == "waviness" and "profile_surfaces" not in sub:
                # a surface given as harmonics is no longer a measured one
                sub["profile_surfaces"] = tuple(n for n in current.profile_surfaces if n not in sub)
            changes[name] = dataclasses.replace(current, **sub)
        return dataclasses.replace(self, **changes)


#: Section name -> its class, for with_overrides.
_SECTION_TYPES = {f.name: f.metadata["type"] for f in dataclasses.fields(Parameters)}

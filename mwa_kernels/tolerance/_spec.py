"""The ``[tolerance]`` table of a study file: a requirement on spectral lines, a probability and a
confidence, and the tolerances to design (see ``studies/tolerance_paper_wheel.toml``), read into the
ToleranceSpec every stage of a design reads (``_design``).

Validated like the rest of a study file (``mwa_kernels.study._spec``): an unknown key, a wrong type or
an impossible value is a ValueError naming its key path (``tolerance.requirement[0].limit``).

Layout::

    [tolerance]
    speeds_rpm = [3000.0, 5000.0]     # where the requirement applies [rpm]
    probability = 0.99                # p: a wheel meets the requirement with probability >= p ...
    confidence = 0.95                 # c: ... shown at confidence c (upper bound on P(exceed) <= 1 - p)
    interval = "wilson"               # or "clopper-pearson": the binomial interval on P(exceed)
    wheels = 2000                     # Monte Carlo wheels per evaluation (common random numbers)
    seed = 2017                       # default: study.seed
    ratio_points = 9                  # several tolerances: ratio grid points per tolerance (Pareto set)
    rtol = 1e-3                       # bisection stops when the bracket's relative width is below this
    verify_wheels = 8                 # wheels checked with the harmonic balance (0: none)
    verify_integrator = 2             # of those, wheels also run by the time integrator (0: none)
    requirement = [{driven_by = ["inner_race", "outer_race"], exclude = ["Omega"],
                    channel = "interface_radial", limit = 0.05}]
    # lines: names or shell-style patterns (IF_*, Omega-OF_*); driven_by: every line a source family
    # makes at first order (DRIVERS); exclude: patterns left out; frequency_hz = [low, high]: only the
    # lines in that band at each speed (default: every line, whatever its frequency)

    [[tolerance.surface]]             # one decision variable: the amplitude tolerance T of a surface
    surface = "inner_radial"          # (or a band of its orders; "static_imbalance" [kg m] too)
    orders = [1, 30]                  # inclusive order range of the harmonics a wheel gets
    count = 3                         # optional: that many distinct random orders per wheel (default all)
    draw = "uniform"                  # amplitude ~ U(0, T) ("fixed": = T); phases uniform on [0, 2 pi)
    tolerance_bounds = [1e-9, 1e-6]   # the search range of T [m]
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._errors import InputError
from .._params import MAX_SPEED_RPM, Waviness
from .._toml_checks import choice as _choice
from .._toml_checks import fail as _fail
from .._toml_checks import number as _number
from .._toml_checks import seed as _seed
from .._toml_checks import table_keys as _keys
from ..study import StudySpec, allowed_keys, parse_study, required_keys
from ._binomial import upper_bound
from ._channels import CHANNEL_NAMES

#: Decision variables besides the waviness surfaces: the static imbalance U_s [kg m] (its line is Omega).
OTHER_VARIABLES = {"static_imbalance": "kg m"}
VARIABLES = Waviness.SURFACES + tuple(OTHER_VARIABLES)
DRAWS = ("uniform", "fixed")
#: Source families a requirement can name (``driven_by``): every line that a harmonic of one of the
#: family's surfaces makes at first order (the gains' line_reachable), or for the imbalance its line.
DRIVERS = {
    "inner_race": ("inner_radial", "inner_axial"),
    "outer_race": ("outer_radial", "outer_axial"),
    "ball": ("ball",),
    "imbalance": ("static_imbalance",),
}
#: The line of the imbalance (docs/lines.md): the one line an imbalance makes at first order.
IMBALANCE_LINES = ("Omega",)
INTERVALS = ("wilson", "clopper-pearson")
_LINE = re.compile(r"[\w+\-*?\[\]]+")


def variable_unit(surface: str) -> str:
    """Unit of a decision variable's tolerance: m for waviness amplitudes, kg m for the imbalance."""
    return OTHER_VARIABLES.get(surface, "m")


@dataclass(frozen=True)
class Requirement:
    """One limit: every line matching a pattern of ``lines`` (shell-style, ``IF_*``) or made by a source
    family of ``driven_by`` (DRIVERS), but those matching ``exclude``, with a frequency in
    ``frequency_hz`` [Hz] (None: any), on ``channel`` stays at or below ``limit`` [N or N m] at each of
    ``speeds_rpm`` [rpm]."""

    lines: tuple[str, ...]
    channel: str
    limit: float
    speeds_rpm: tuple[float, ...]
    driven_by: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    frequency_hz: tuple[float, float] | None = None

    def describe(self) -> str:
        """The requirement's lines in words (patterns, families, exclusions, band)."""
        parts = [", ".join(self.lines)] if self.lines else []
        parts += [f"every line of the {d.replace('_', ' ')}" for d in self.driven_by]
        text = " and ".join(parts)
        if self.exclude:
            text += f" except {', '.join(self.exclude)}"
        if self.frequency_hz is not None:
            text += f" within {self.frequency_hz[0]:g}-{self.frequency_hz[1]:g} Hz"
        return text


@dataclass(frozen=True)
class ToleranceVariable:
    """One decision variable: the amplitude tolerance of ``surface`` on the orders ``orders``
    (inclusive), ``count`` random distinct orders per wheel (None: all of them), amplitudes drawn as
    ``draw`` says up to the tolerance, searched within ``bounds`` [m or kg m]."""

    name: str
    surface: str
    orders: tuple[int, int]
    count: int | None
    draw: str
    bounds: tuple[float, float]

    @property
    def unit(self) -> str:
        return variable_unit(self.surface)


@dataclass(frozen=True)
class ToleranceSpec:
    """A validated ``[tolerance]`` table (see the module docstring) and the study it belongs to."""

    requirements: tuple[Requirement, ...]
    variables: tuple[ToleranceVariable, ...]
    speeds_rpm: tuple[float, ...]
    probability: float
    confidence: float
    interval: str
    wheels: int
    seed: int
    ratio_points: int
    rtol: float
    verify_wheels: int
    study: StudySpec | None = None
    verify_integrator: int = 0

    def with_settings(
        self, *, wheels: int | None = None, seed: int | None = None, names: Mapping[str, str] | None = None
    ) -> "ToleranceSpec":
        """A copy with ``wheels`` and ``seed`` replaced, validated as the keys are; ``names`` gives the
        caller's name of each in the messages (the command line's ``{"wheels": "--wheels", ...}``; None:
        the argument names)."""
        name = {"wheels": "wheels", "seed": "seed"} | dict(names or {})
        changes: dict[str, Any] = {}
        if wheels is not None:
            changes["wheels"] = _wheels(name["wheels"], wheels, self.probability, self.confidence, self.interval)
        if seed is not None:
            changes["seed"] = _seed(name["seed"], seed)
        return dataclasses.replace(self, **changes)

    @property
    def all_speeds(self) -> tuple[float, ...]:
        """Every speed [rpm] some requirement applies at, sorted."""
        return tuple(sorted({s for r in self.requirements for s in r.speeds_rpm}))


# the keys each table takes are those of the study key table (study/_keys.py): the reference and the
# JSON Schema are generated from it
_TOP = allowed_keys("tolerance")


def _speeds(path: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise _fail(path, "must be a non-empty list of speeds [rpm]")
    return tuple(_number(f"{path}[{i}]", v, low=0.0, low_open=True, high=MAX_SPEED_RPM) for i, v in enumerate(value))


def _patterns(path: str, value: Any, what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise _fail(path, f"must be a non-empty list of {what}")
    for i, name in enumerate(value):
        if not isinstance(name, str) or not _LINE.fullmatch(name):
            raise _fail(f"{path}[{i}]", f"= {name!r} is not a line name or shell-style pattern")
    return tuple(value)


def _requirement(path: str, table: Any, speeds: tuple[float, ...] | None) -> Requirement:
    table = _keys(path, table, allowed_keys("tolerance.requirement[]"), required_keys("tolerance.requirement[]"))
    if "lines" not in table and "driven_by" not in table:
        raise _fail(
            path,
            "needs lines (names or patterns: IF_*, OF_3, Omega) or driven_by (source families: "
            f"{', '.join(DRIVERS)}), or both",
        )
    lines = (
        _patterns(f"{path}.lines", table["lines"], "line names or patterns (IF_*, OF_3, Omega)")
        if "lines" in table
        else ()
    )
    driven = table.get("driven_by", [])
    if isinstance(driven, str):
        driven = [driven]
    if "driven_by" in table and (not isinstance(driven, list) or not driven):
        raise _fail(f"{path}.driven_by", f"must be a non-empty list of source families ({', '.join(DRIVERS)})")
    driven = tuple(_choice(f"{path}.driven_by[{i}]", d, tuple(DRIVERS)) for i, d in enumerate(driven))
    exclude = _patterns(f"{path}.exclude", table["exclude"], "line names or patterns") if "exclude" in table else ()
    band = None
    if "frequency_hz" in table:
        value = table["frequency_hz"]
        if not (isinstance(value, list) and len(value) == 2):
            raise _fail(f"{path}.frequency_hz", "must be [low, high] [Hz]")
        low = _number(f"{path}.frequency_hz[0]", value[0], low=0.0)
        high = _number(f"{path}.frequency_hz[1]", value[1], low=low, low_open=True)
        band = (low, high)
    channel = _choice(f"{path}.channel", table["channel"], CHANNEL_NAMES)
    limit = _number(f"{path}.limit", table["limit"], low=0.0, low_open=True)
    if "speeds_rpm" in table:
        speeds = _speeds(f"{path}.speeds_rpm", table["speeds_rpm"])
    elif speeds is None:
        raise _fail(f"{path}.speeds_rpm", "is required when tolerance.speeds_rpm is not given")
    return Requirement(lines, channel, limit, speeds, driven, exclude, band)


def _variable(path: str, table: Any) -> ToleranceVariable:
    table = _keys(path, table, allowed_keys("tolerance.surface[]"), required_keys("tolerance.surface[]"))
    surface = _choice(f"{path}.surface", table["surface"], VARIABLES)
    if surface in OTHER_VARIABLES:
        orders = table.get("orders", [1, 1])
        if orders != [1, 1]:
            raise _fail(f"{path}.orders", f"= {orders!r}: {surface} has the one order [1, 1]")
    elif "orders" not in table:
        raise _fail(f"{path}.orders", "is required for a waviness surface ([lowest, highest] order)")
    orders = table.get("orders", [1, 1])
    if not (isinstance(orders, list) and len(orders) == 2):
        raise _fail(f"{path}.orders", "must be [lowest, highest] order")
    low = _number(f"{path}.orders[0]", orders[0], low=1, high=1000, integer=True)
    high = _number(f"{path}.orders[1]", orders[1], low=low, high=1000, integer=True)
    count = None
    if "count" in table:
        count = _number(f"{path}.count", table["count"], low=1, integer=True)
        if count > high - low + 1:
            raise _fail(f"{path}.count", f"= {count} distinct orders do not fit in [{low}, {high}]")
    draw = _choice(f"{path}.draw", table.get("draw", "uniform"), DRAWS)
    bounds = table["tolerance_bounds"]
    unit = variable_unit(surface)
    if not (isinstance(bounds, list) and len(bounds) == 2):
        raise _fail(f"{path}.tolerance_bounds", f"must be [lowest, highest] tolerance [{unit}]")
    lo = _number(f"{path}.tolerance_bounds[0]", bounds[0], low=0.0, low_open=True)
    hi = _number(f"{path}.tolerance_bounds[1]", bounds[1], low=0.0, low_open=True)
    if not lo < hi:
        raise _fail(f"{path}.tolerance_bounds", f"= {bounds!r} {unit} must have lowest < highest")
    default = surface if (low, high) == (1, 1) and surface in OTHER_VARIABLES else f"{surface}_{low}_{high}"
    name = table.get("name", default)
    if not isinstance(name, str) or not name.isidentifier():
        raise _fail(f"{path}.name", f"= {name!r} must be an identifier (a dataset coordinate value)")
    return ToleranceVariable(name, surface, (low, high), count, draw, (lo, hi))


def _wheels(path: str, value: Any, probability: float, confidence: float, interval: str) -> int:
    wheels = _number(path, value, low=10, high=10_000_000, integer=True)
    # with no wheel exceeding, the upper bound is about z^2 / (n + z^2): it must fit under 1 - p
    if upper_bound(0, wheels, confidence, interval) > 1 - probability:
        need = next(
            n for n in (2**k for k in range(4, 40)) if upper_bound(0, n, confidence, interval) <= 1 - probability
        )
        raise _fail(
            path,
            f"= {wheels} is too few: even with no wheel exceeding, the {interval} upper "
            f"{confidence:g} bound on P(exceed) is above 1 - p = {1 - probability:g} "
            f"(needs about {need} or more)",
        )
    return wheels


def parse_tolerance(
    table: Any, *, seed: int = 0, study: StudySpec | None = None, path: str = "tolerance"
) -> ToleranceSpec:
    """Validate a ``[tolerance]`` table (a mapping, as TOML gives it).

    Parameters
    ----------
    table : the table's contents.
    seed : the default of ``tolerance.seed`` (the study's seed).
    study : the study it belongs to (kept on the result: its base wheel is the one verified).
    path : the key path errors name.

    Returns
    -------
    ToleranceSpec
    """
    table = _keys(path, table, _TOP, required_keys("tolerance"))
    speeds = _speeds(f"{path}.speeds_rpm", table["speeds_rpm"]) if "speeds_rpm" in table else None
    raw = table["requirement"]
    if not isinstance(raw, list) or not raw:
        raise _fail(f"{path}.requirement", "must be a non-empty array of tables {lines, channel, limit}")
    requirements = tuple(_requirement(f"{path}.requirement[{i}]", t, speeds) for i, t in enumerate(raw))
    raw = table["surface"]
    if not isinstance(raw, list) or not raw:
        raise _fail(f"{path}.surface", "must be a non-empty array of tables ([[tolerance.surface]])")
    variables = tuple(_variable(f"{path}.surface[{i}]", t) for i, t in enumerate(raw))
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise _fail(f"{path}.surface", f"names must be unique, got {names} (give each band a name)")
    for i, a in enumerate(variables):  # two bands of one surface must not share an order
        for b in variables[:i]:
            if a.surface == b.surface and a.orders[0] <= b.orders[1] and b.orders[0] <= a.orders[1]:
                raise _fail(
                    f"{path}.surface[{i}].orders",
                    f"= {list(a.orders)} overlaps {b.name}'s {list(b.orders)} on {a.surface}",
                )
    probability = _number(f"{path}.probability", table.get("probability", 0.99), low=0.0, low_open=True)
    confidence = _number(f"{path}.confidence", table.get("confidence", 0.95), low=0.0, low_open=True)
    for key, value in (("probability", probability), ("confidence", confidence)):
        if value >= 1:
            raise _fail(f"{path}.{key}", f"= {value!r} is out of range: must be in (0, 1)")
    interval = _choice(f"{path}.interval", table.get("interval", "wilson"), INTERVALS)
    wheels = _wheels(f"{path}.wheels", table.get("wheels", 2000), probability, confidence, interval)
    return ToleranceSpec(
        requirements,
        variables,
        speeds or tuple(sorted({s for r in requirements for s in r.speeds_rpm})),
        probability,
        confidence,
        interval,
        wheels,
        _seed(f"{path}.seed", table.get("seed", seed)),
        _number(f"{path}.ratio_points", table.get("ratio_points", 9), low=2, high=101, integer=True),
        _number(f"{path}.rtol", table.get("rtol", 1e-3), low=1e-9, high=0.5),
        _number(f"{path}.verify_wheels", table.get("verify_wheels", 8), low=0, integer=True),
        study,
        _number(f"{path}.verify_integrator", table.get("verify_integrator", 2), low=0, integer=True),
    )


def parse_tolerance_study(text: str, source: str = "study") -> ToleranceSpec:
    """Validate a study file's text with its ``[tolerance]`` table; errors name ``source`` and the key path.

    Parameters
    ----------
    text : str
        the study file's TOML text.
    source : str
        the name of the file in the messages.

    Returns
    -------
    ToleranceSpec
        the validated ``[tolerance]`` table and its study.

    Raises
    ------
    ValueError
        an invalid study or ``[tolerance]`` table, or none (the message names ``source`` and the key).
    """
    import tomllib

    study = parse_study(text, source)
    data = tomllib.loads(text)
    if "tolerance" not in data:
        raise InputError(f"{source}: tolerance: is required (a tolerance study states its requirement in [tolerance])")
    try:
        return parse_tolerance(data["tolerance"], seed=study.seed, study=study)
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def load_tolerance_study(path: str) -> ToleranceSpec:
    """Read and validate the tolerance study file at ``path``.

    Parameters
    ----------
    path : str
        the study file (TOML, UTF-8).

    Returns
    -------
    ToleranceSpec
        the validated ``[tolerance]`` table and its study.

    Raises
    ------
    ValueError
        an invalid study (the message names the file and the key).
    """
    import os

    from ..io import profile_directory

    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    # the files the study names (measured profiles, a study.wheel parameter file) are beside it, as load_study's
    with profile_directory(os.path.dirname(os.path.abspath(path))):
        return parse_tolerance_study(text, path)


__all__ = [
    "DRIVERS",
    "Requirement",
    "ToleranceSpec",
    "ToleranceVariable",
    "load_tolerance_study",
    "parse_tolerance",
    "parse_tolerance_study",
]

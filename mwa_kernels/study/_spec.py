"""A study file (TOML): the base wheel, the analysis and its settings, and what varies and how.

Everything is validated when the file is read, before anything runs: an unknown key, a wrong type or
an impossible value is a ValueError naming its key path (``design.input[1].distribution``).
Which keys each table takes, their types, units, defaults and ranges are the table of ``_keys.py``;
the reference docs/studies.md and the JSON Schema docs/study.schema.json are generated from it;
``studies/*.toml`` are examples.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .._config_io import parameters_from_dict
from .._errors import InputError
from .._params import MAX_WAVINESS_ORDER, Parameters, Waviness
from .._toml_checks import boolean as _bool
from .._toml_checks import choice as _choice
from .._toml_checks import fail as _fail
from .._toml_checks import number as _number
from .._toml_checks import parse_toml
from .._toml_checks import seed as _seed
from .._toml_checks import table_keys as _keys
from ..dynamics import check_time_settings
from ..linear import MAX_SPEEDS
from . import _keys as K
from ._keys import ANALYSES, DESIGNS, DISTRIBUTIONS, SURFACES, WAVINESS_FIELDS, WHEELS

_NAME = re.compile(r"[\w.-]+")


@dataclass(frozen=True)
class Distribution:
    """A random distribution of one input: ``kind`` and its ``args`` (see DISTRIBUTIONS)."""

    kind: str
    args: tuple[tuple[str, Any], ...]

    def arg(self, name: str, default: Any = None) -> Any:
        return dict(self.args).get(name, default)


def _distribution(path: str, table: Any) -> Distribution:
    table = _keys(path, table, K.allowed("distribution"), K.required("distribution"))
    kind = _choice(f"{path}.kind", table["kind"], tuple(DISTRIBUTIONS))
    required, optional = DISTRIBUTIONS[kind]
    _keys(path, table, ("kind",) + required + optional, required)
    args: dict[str, Any] = {}
    for key, value in table.items():
        if key == "kind":
            continue
        if key == "values":
            if not isinstance(value, list) or not value:
                raise _fail(f"{path}.values", "must be a non-empty list")
            args[key] = tuple(_number(f"{path}.values[{i}]", v) for i, v in enumerate(value))
        else:
            rule = K.key("distribution", key)
            args[key] = _number(
                f"{path}.{key}",
                value,
                integer=kind == "integers",
                low=rule.minimum,
                low_open=rule.exclusive_minimum,
            )
    if "low" in args and "high" in args and not args["low"] < args["high"]:
        raise _fail(f"{path}.high", f"= {args['high']!r} must be > low = {args['low']!r}")
    return Distribution(kind, tuple(sorted(args.items())))


@dataclass(frozen=True)
class Input:
    """One varied input: its coordinate ``name``, parameter ``path`` (``section.key``, or
    ``waviness.<surface>.amplitude|order|phase``, or ``wheel.static_eccentricity`` [m], the mass
    centre's offset: U_s = m_fw e), and its ``values`` (grid, zip), ``distribution`` (random) or
    ``bounds`` (sobol, morris; ``integer`` rounds the sample)."""

    name: str
    path: str
    values: tuple[float | str, ...] = ()
    distribution: Distribution | None = None
    bounds: tuple[float, float] | None = None
    integer: bool = False


@dataclass(frozen=True)
class RandomWaviness:
    """Random harmonics on one ``surface`` per wheel: ``count`` distinct orders drawn from
    ``orders`` (inclusive [low, high]), amplitudes [m] and phases [rad] from their distributions."""

    surface: str
    count: int
    orders: tuple[int, int]
    amplitude: Distribution
    phase: Distribution


@dataclass(frozen=True)
class BallSize:
    """A random design's ball-set size variation (bearing/_variation.py): per wheel, one diameter deviation
    per ball, ``distribution`` "uniform" or "normal" within +-``spread``/2 [m]; ``grade`` the ball grade
    the spread comes from (None if given directly)."""

    grade: str | None
    spread: float
    distribution: str


@dataclass(frozen=True)
class WavinessSpectrum:
    """A random design's waviness spectrum on ``surface``: every order k of ``orders`` (inclusive) with
    amplitude A_ref (k / k_ref)^(-s) F_k [m] (``reference_amplitude``, ``reference_order``, ``exponent``),
    F_k drawn from ``factor``, the phase from ``phase`` [rad]."""

    surface: str
    orders: tuple[int, int]
    reference_amplitude: float
    reference_order: int
    exponent: float
    factor: Distribution
    phase: Distribution


@dataclass(frozen=True)
class StudySpec:
    """A validated study file (see the module docstring)."""

    name: str
    description: str
    analysis: str
    base: Parameters
    seed: int
    chunk_size: int
    design: str
    n: int
    inputs: tuple[Input, ...]
    waviness: tuple[RandomWaviness, ...]
    ball_phases: Distribution | None
    levels: int
    second_order: bool
    simulation: Mapping[str, Any]
    spectrum: Mapping[str, Any]
    campbell: Mapping[str, Any]
    configs: tuple[Mapping[str, Any], ...] = ()
    text: str = field(repr=False, default="")
    harmonic_balance: Mapping[str, Any] = field(default_factory=lambda: dict(_HARMONIC_BALANCE))
    ball_size: BallSize | None = None
    waviness_spectra: tuple[WavinessSpectrum, ...] = ()
    #: the measured-profile files the study's parameter tables name (absolute paths; study/_store.py puts
    #: their contents in the result's fingerprint)
    files: tuple[str, ...] = ()
    wheel: str = (
        "default"  # study.wheel, what [base] overrides: Parameters(), ("paper") Parameters.paper(), or a file's
    )

    def with_settings(
        self,
        *,
        n: int | None = None,
        seed: int | None = None,
        chunk_size: int | None = None,
        names: Mapping[str, str] | None = None,
    ) -> "StudySpec":
        """A copy with the sample size ``n``, the ``seed`` and the ``chunk_size`` replaced (those not None),
        validated as the study file's keys are; ``names`` gives the caller's name of each in the messages
        (the command line's ``{"n": "--n", ...}``; None: the argument names)."""
        name = {"n": "n", "seed": "seed", "chunk_size": "chunk_size"} | dict(names or {})
        changes: dict[str, Any] = {}
        if chunk_size is not None:
            changes["chunk_size"] = _number(name["chunk_size"], chunk_size, low=1, integer=True)
        if n is not None:
            if self.design not in ("random", "sobol", "morris"):
                raise InputError(
                    f"{name['n']} = {n}: only random, sobol and morris designs take a sample size "
                    f"(this study's design is {self.design!r})"
                )
            changes["n"] = _number(name["n"], n, low=1, integer=True)
            size = design_size(self.design, self.inputs, changes["n"], self.second_order, self.configs)
            if size > MAX_CONFIGS:
                raise InputError(
                    f"{name['n']} = {n}: the {self.design} design would have {size} configurations, more than "
                    f"the limit of {MAX_CONFIGS} (MAX_CONFIGS); split the study"
                )
        if seed is not None:
            changes["seed"] = _seed(name["seed"], seed)
        spec = dataclasses.replace(self, **changes)
        if n is not None:
            _check_design_memory(spec, f"{name['n']} = {n}")
        return spec


#: Most configurations of a study: each one's Parameters (~1 kB) and its row of the design table are
#: held in memory, and all are built and screened before anything runs (~2 ms each, measured): 1e6
#: configurations is ~1 GB and ~40 min before the first run, then ~1e6 config-s per simulated second
#: at ~11 config-s/s on 2 cores. Larger designs are several studies.
MAX_CONFIGS = 1_000_000


#: Bytes a configuration of a design holds until the study ends (its Parameters, its row of the design
#: table, what the screen keeps), besides its drawn harmonics: measured ~1.5 kB (tracemalloc, 2000 wheels).
DESIGN_CONFIG_BYTES = 2048
#: Bytes per drawn harmonic or ball value of a configuration (a Harmonic in its Parameters, its order,
#: amplitude and phase in the design table): measured 140-150 B.
DESIGN_HARMONIC_BYTES = 160


def design_memory(spec: StudySpec) -> int:
    """Estimated memory [bytes] that the study's configurations hold from the design's build to the end of
    the run (``DESIGN_CONFIG_BYTES`` each, ``DESIGN_HARMONIC_BYTES`` per harmonic or ball value drawn).

    Parameters
    ----------
    spec : StudySpec
        the study.

    Returns
    -------
    int
        bytes.
    """
    drawn = sum(w.count for w in spec.waviness) + sum(w.orders[1] - w.orders[0] + 1 for w in spec.waviness_spectra)
    drawn += spec.base.bearing.n_balls * ((spec.ball_size is not None) + (spec.ball_phases is not None))
    size = design_size(spec.design, spec.inputs, spec.n, spec.second_order, spec.configs)
    return size * (DESIGN_CONFIG_BYTES + DESIGN_HARMONIC_BYTES * drawn)


def _check_design_memory(spec: StudySpec, where: str) -> None:
    """A ValueError naming ``where`` (the setting that sets the size) when the design's memory
    (``design_memory``) exceeds MEMORY_BUDGET: refused before the configurations are built."""
    from ..dynamics import MEMORY_BUDGET

    need = design_memory(spec)
    if need > MEMORY_BUDGET:
        size = design_size(spec.design, spec.inputs, spec.n, spec.second_order, spec.configs)
        raise InputError(
            f"{where}: the {spec.design} design's {size} configurations would hold about {need / 2**30:.3g} GiB "
            f"({need / size / 1024:.3g} kB each, with their drawn harmonics) before anything runs: more than the "
            f"memory budget of {MEMORY_BUDGET / 2**30:g} GiB (MEMORY_BUDGET); lower it or split the study"
        )


def design_size(design: str, inputs: tuple[Input, ...], n: int, second_order: bool = False, configs: tuple = ()) -> int:
    """How many configurations a design makes, counted without building them."""
    if design == "single":
        return 1
    if design == "list":
        return len(configs)
    if design == "grid":
        return math.prod(len(i.values) for i in inputs)
    if design == "zip":
        return len(inputs[0].values) if inputs else 1
    if design == "random":
        return n
    if design == "sobol":  # Saltelli's scheme: n (2 D + 2) samples, or n (D + 2) without second order
        return n * (2 * len(inputs) + 2 if second_order else len(inputs) + 2)
    return n * (len(inputs) + 1)  # morris: n trajectories of D + 1 points


# The settings tables' defaults, types and ranges: the key table (_keys.py)
_SIMULATION = K.defaults("simulation")
_SPECTRUM = K.defaults("spectrum")
_CAMPBELL = K.defaults("campbell")
_HARMONIC_BALANCE = K.defaults("harmonic_balance")


def _settings(path: str, table: Any, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """A settings table ([simulation], [spectrum], [campbell]) checked against its keys' types and
    ranges in the key table, with the defaults filled in; composite values pass through (checked by
    the caller)."""
    table = _keys(path, table if table is not None else {}, tuple(defaults))
    out = dict(defaults)
    for name, value in table.items():
        spec, where = K.key(path, name), f"{path}.{name}"
        if spec.type == "boolean":
            out[name] = _bool(where, value)
        elif spec.type == "integer":
            out[name] = _number(where, value, low=spec.minimum, integer=True)
        elif spec.type == "number":
            out[name] = _number(where, value, low=spec.minimum, low_open=spec.exclusive_minimum)
        elif spec.type == "string" and spec.choices:
            out[name] = _choice(where, value, spec.choices)
        else:
            out[name] = value
    return out


def _input(path: str, table: Any, design: str, base: Parameters) -> Input:
    table = _keys(path, table, K.allowed("design.input[]"), K.required("design.input[]"))
    target = table["path"]
    if not isinstance(target, str):
        raise _fail(f"{path}.path", f"must be a string, got {target!r}")
    _check_target(f"{path}.path", target, base)
    name = table.get(
        "name", target.split(".")[-1] if not target.startswith("waviness.") else "_".join(target.split(".")[1:])
    )
    if not isinstance(name, str) or not name.isidentifier():
        raise _fail(f"{path}.name", f"= {name!r} must be an identifier (a dataset coordinate name)")
    values: tuple = ()
    distribution = bounds = None
    if design in ("grid", "zip", "single"):
        if ("values" in table) == ("linspace" in table):
            raise _fail(path, f"give exactly one of values or linspace for a {design} design")
        if "values" in table:
            raw = table["values"]
            if not isinstance(raw, list) or not raw:
                raise _fail(f"{path}.values", "must be a non-empty list")
            values = tuple(v if isinstance(v, str) else _number(f"{path}.values[{i}]", v) for i, v in enumerate(raw))
        else:
            raw = table["linspace"]
            if not (isinstance(raw, list) and len(raw) == 3):
                raise _fail(f"{path}.linspace", "must be [start, stop, count]")
            start, stop = _number(f"{path}.linspace[0]", raw[0]), _number(f"{path}.linspace[1]", raw[1])
            count = _number(f"{path}.linspace[2]", raw[2], low=1, high=MAX_CONFIGS, integer=True)
            values = tuple(start + (stop - start) * k / max(count - 1, 1) for k in range(count))
    elif design == "random":
        if "distribution" not in table:
            raise _fail(f"{path}.distribution", "is required for a random design")
        distribution = _distribution(f"{path}.distribution", table["distribution"])
    else:
        raw = table.get("bounds")
        if not (isinstance(raw, list) and len(raw) == 2):
            raise _fail(f"{path}.bounds", f"must be [low, high] for a {design} design")
        bounds = (_number(f"{path}.bounds[0]", raw[0]), _number(f"{path}.bounds[1]", raw[1]))
        if not bounds[0] < bounds[1]:
            raise _fail(f"{path}.bounds", f"= {list(bounds)} must have low < high")
    integer = _bool(f"{path}.integer", table.get("integer", target.endswith(".order")))
    for key in ("distribution", "bounds") if design in ("grid", "zip", "single") else ("values", "linspace"):
        if key in table:
            raise _fail(f"{path}.{key}", f"does not apply to a {design} design")
    return Input(name, target, values, distribution, bounds, integer)


def _check_target(path: str, target: str, base: Parameters) -> None:
    parts = target.split(".")
    if parts[0] == "waviness":
        if len(parts) != 3 or parts[1] not in SURFACES or parts[2] not in WAVINESS_FIELDS:
            raise _fail(
                path,
                f"= {target!r}: waviness inputs are waviness.<surface>.<field> with surface in "
                f"{', '.join(SURFACES)} and field in {', '.join(WAVINESS_FIELDS)}",
            )
        return
    if target == "wheel.static_eccentricity":
        return
    sections = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    if len(parts) != 2 or parts[0] not in sections:
        raise _fail(path, f"= {target!r}: must be section.key with section in {', '.join(sections)}")
    names = [f.name for f in dataclasses.fields(sections[parts[0]])]
    if parts[1] not in names:
        raise _fail(path, f"= {target!r}: unknown key (valid in [{parts[0]}]: {', '.join(names)})")


def _check_waviness_inputs(inputs: tuple[Input, ...], base: Parameters) -> None:
    """An amplitude or phase input sets that of the base surface's harmonics: on a surface without any
    (the default wheel is smooth) it would vary nothing, and every configuration be the same wheel."""
    varied: dict[str, list[tuple[int, str]]] = {}
    for k, spec in enumerate(inputs):
        parts = spec.path.split(".")
        if parts[0] == "waviness":
            varied.setdefault(parts[1], []).append((k, parts[2]))
    for surface, fields in varied.items():
        if getattr(base.waviness, surface) or any(name == "order" for _, name in fields):
            continue
        k, name = fields[0]
        raise _fail(
            f"design.input[{k}].path",
            f"= 'waviness.{surface}.{name}' sets the {name} of the base wheel's {surface} harmonics, and it has "
            f"none: give them in [base.waviness] ({surface} = [{{order = ..., amplitude = ...}}, ...]), vary "
            f'waviness.{surface}.order too, or start from the paper\'s case (study.wheel = "paper")',
        )


def _random_waviness(path: str, table: Any) -> RandomWaviness:
    table = _keys(path, table, K.allowed("design.waviness[]"), K.required("design.waviness[]"))
    surface = _choice(f"{path}.surface", table["surface"], SURFACES)
    count = _number(f"{path}.count", table["count"], low=1, integer=True)
    orders = table["orders"]
    if not (isinstance(orders, list) and len(orders) == 2):
        raise _fail(f"{path}.orders", "must be [lowest, highest] order")
    low = _number(f"{path}.orders[0]", orders[0], low=1, integer=True)
    high = _number(f"{path}.orders[1]", orders[1], low=low, high=MAX_WAVINESS_ORDER, integer=True)
    if high - low + 1 < count:
        raise _fail(f"{path}.count", f"= {count} distinct orders do not fit in [{low}, {high}]")
    phase = table.get("phase", K.key("design.waviness[]", "phase").default)
    return RandomWaviness(
        surface,
        count,
        (low, high),
        _distribution(f"{path}.amplitude", table["amplitude"]),
        _distribution(f"{path}.phase", phase),
    )


def parse_study(text: str, source: str = "study") -> StudySpec:
    """Validate a study file's text; errors name ``source`` and the key path.

    Parameters
    ----------
    text : str
        the study file's TOML text (docs/studies.md).
    source : str
        the name errors give for it.

    Returns
    -------
    StudySpec
        the validated study.

    Raises
    ------
    ValueError
        invalid TOML, an unknown key, a wrong type or an impossible value, naming ``source`` and the
        key path.
    """
    data = parse_toml(text, source)
    try:
        spec = _with_variation(_parse(data, text), data)
        _check_design_memory(spec, f"design.n = {spec.n}" if spec.design in ("random", "sobol", "morris") else "design")
        return spec
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def load_study(path: str) -> StudySpec:
    """Read and validate the study file at ``path`` (UTF-8, a byte-order mark accepted).

    Parameters
    ----------
    path : str
        the study file.

    Returns
    -------
    StudySpec
        the validated study.

    Raises
    ------
    ValueError
        an invalid file, naming it and the key path.
    FileNotFoundError
        no file at ``path``.
    """
    from .._config_io import read_toml_text
    from ..io import profile_directory

    text = read_toml_text(path)
    with profile_directory(os.path.dirname(os.path.abspath(path))):  # measured profiles: next to the file
        return parse_study(text, path)


def _absolute_profiles(value: Any) -> tuple[Any, list[str]]:
    """``value`` (a parameter table: [base], [[design.config]]) with every measured-profile path
    (``{profile = "file.csv", ...}``, bearing/_profile.py) and structure modes file (``structure.modes_file``)
    made absolute (relative ones are taken from the current profile_directory: the study file's folder), and
    those paths."""
    from ..io._profiles import resolve_profile_path

    found: list[str] = []

    def walk(item: Any) -> Any:
        if isinstance(item, Mapping):
            if isinstance(item.get("profile"), str) and item["profile"]:
                found.append(os.path.abspath(resolve_profile_path(item["profile"])))
                return {**item, "profile": found[-1]}
            if isinstance(item.get("modes_file"), str) and item["modes_file"]:  # a structure's modes table
                found.append(os.path.abspath(resolve_profile_path(item["modes_file"])))
                item = {**item, "modes_file": found[-1]}
            return {k: walk(v) for k, v in item.items()}
        if isinstance(item, list):
            return [walk(v) for v in item]
        return item

    return walk(value), found


def _wheel(value: Any) -> tuple[str, Parameters, str | None]:
    """(study.wheel as given, the Parameters that [base] overrides, the parameter file's absolute path or
    None): ``default``, ``paper``, or a parameter file (``*.toml``) relative to the study file."""
    if isinstance(value, str) and value.lower().endswith(".toml"):
        from .._config_io import load_parameters
        from ..io._profiles import resolve_profile_path

        path = os.path.abspath(resolve_profile_path(value))  # the study file's folder (load_study)
        try:
            return value, load_parameters(path), path
        except FileNotFoundError:
            raise _fail("study.wheel", f"= {value!r}: no parameter file at {path}") from None
        except ValueError as exc:
            raise _fail("study.wheel", str(exc)) from None
    if isinstance(value, str) and value not in WHEELS:
        raise _fail(
            "study.wheel", f"= {value!r} is not valid: must be one of {', '.join(WHEELS)} or a parameter file *.toml"
        )
    wheel = _choice("study.wheel", value, WHEELS)  # a value of another type: its type error
    return wheel, Parameters.paper() if wheel == "paper" else Parameters(), None


def _parse(data: Mapping[str, Any], text: str) -> StudySpec:
    _keys("", data, K.allowed(""), K.required(""))
    study = _keys("study", data["study"], K.allowed("study"), K.required("study"))
    name = study["name"]
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name.startswith("."):
        raise _fail(
            "study.name",
            f"= {name!r} must be a name (letters, digits, _ - .; not starting with a dot; "
            "no path separators): it names the default output datasets/<name>.nc",
        )
    study = {**{k.name: k.default for k in K.keys_of("study") if not k.required}, **study}  # the table's defaults
    analysis = _choice("study.analysis", study["analysis"], ANALYSES)
    seed = _seed("study.seed", study["seed"])
    chunk = _number("study.chunk_size", study["chunk_size"], low=1, integer=True)
    wheel, start, wheel_file = _wheel(study["wheel"])
    try:
        base = parameters_from_dict(data.get("base", {}), start)
    except (ValueError, TypeError) as exc:
        raise _fail("base", str(exc)) from None
    design_table = _keys("design", data.get("design", K.key("", "design").default), K.allowed("design"))
    design = _choice("design.kind", design_table.get("kind", K.key("design", "kind").default), DESIGNS)
    n = _number("design.n", design_table.get("n", K.key("design", "n").default), low=1, integer=True)
    raw_inputs = design_table.get("input", [])
    if not isinstance(raw_inputs, list):
        raise _fail("design.input", "must be an array of tables ([[design.input]])")
    inputs = tuple(_input(f"design.input[{i}]", t, design, base) for i, t in enumerate(raw_inputs))
    _check_waviness_inputs(inputs, base)
    names = [i.name for i in inputs]
    if len(set(names)) != len(names):
        raise _fail("design.input", f"input names must be unique, got {names}")
    if design == "zip" and len({len(i.values) for i in inputs}) > 1:
        raise _fail("design.input", "a zip design needs the same number of values for every input")
    configs = design_table.get("config", [])
    # relative profile paths of [[design.config]] are the study file's (its designs are built later, anywhere)
    configs, files = _absolute_profiles(configs) if isinstance(configs, list) else (configs, [])
    files += _absolute_profiles(data.get("base", {}))[1] + ([wheel_file] if wheel_file else [])
    if design == "list":
        if not isinstance(configs, list) or not configs or not all(isinstance(c, Mapping) for c in configs):
            raise _fail("design.config", "a list design needs [[design.config]] tables (overrides, like [base])")
        if inputs:
            raise _fail("design.input", "a list design states its configurations in [[design.config]]")
    elif configs:
        raise _fail("design.config", f"only a list design takes [[design.config]] (this one is {design!r})")
    if design == "single" and inputs:
        raise _fail("design.input", "a single design has no inputs (use grid or zip)")
    if design in ("sobol", "morris") and len(inputs) < 2:
        raise _fail("design.input", f"a {design} design needs at least 2 inputs")
    raw_wav = design_table.get("waviness", [])
    if raw_wav and design != "random":
        raise _fail("design.waviness", "random waviness sets need a random design")
    waviness = tuple(_random_waviness(f"design.waviness[{i}]", t) for i, t in enumerate(raw_wav))
    ball_phases = None
    if "ball_phases" in design_table:
        if design != "random":
            raise _fail("design.ball_phases", "random ball phases need a random design")
        ball_phases = _distribution("design.ball_phases", design_table["ball_phases"])
    levels = _number(
        "design.levels", design_table.get("levels", K.key("design", "levels").default), low=2, integer=True
    )
    second = _bool("design.second_order", design_table.get("second_order", K.key("design", "second_order").default))
    size = design_size(design, inputs, n, second, tuple(configs))
    if size > MAX_CONFIGS:
        raise _fail(
            "design",
            f"makes {size} configurations: more than the limit of {MAX_CONFIGS} (MAX_CONFIGS); split the study",
        )
    simulation = _settings("simulation", data.get("simulation"), _SIMULATION)
    window = simulation["window"]
    if window is not None:
        # t_end = settle + window: the record the spectra and the line fit see
        if "t_end" in (data.get("simulation") or {}):
            raise _fail("simulation.window", "give t_end or window, not both (t_end = settle + window)")
        if window != "separate":
            simulation["window"] = (
                _number("simulation.window", window, low=0.0, low_open=True)
                if not isinstance(window, str)
                else _choice("simulation.window", window, ("separate",))
            )
            simulation["t_end"] = simulation["settle"] + simulation["window"]
    # the one validation of a run's settings (dynamics/_settings.py: step range, sample rate, step count,
    # a chunk's memory); a separating window is known only later, so its length is checked when it runs
    t_end = simulation["t_end"] if window != "separate" else simulation["settle"] + 1.0 / simulation["sample_rate"]
    names = {k: f"simulation.{k}" for k in ("t_end", "dt", "sample_rate")}
    try:
        check_time_settings(t_end, simulation["dt"], simulation["sample_rate"], n_configs=chunk, names=names)
    except ValueError as exc:  # "simulation.dt = ..." as every key path here: "simulation.dt: = ..."
        key = next(k for k in names.values() if str(exc).startswith(f"{k} = "))
        raise _fail(key, str(exc)[len(key) + 1 :]) from None
    if window != "separate" and simulation["settle"] >= simulation["t_end"]:
        raise _fail("simulation.settle", f"= {simulation['settle']} s must be < t_end = {simulation['t_end']} s")
    spectrum = _settings("spectrum", data.get("spectrum"), _SPECTRUM)
    if spectrum["max_frequency"] > simulation["sample_rate"] / 2:
        raise _fail(
            "spectrum.max_frequency",
            f"= {spectrum['max_frequency']} Hz is above the Nyquist frequency "
            f"{simulation['sample_rate'] / 2} Hz of simulation.sample_rate",
        )
    campbell = _settings("campbell", data.get("campbell"), _CAMPBELL)
    speeds = campbell["speeds"]
    if not (isinstance(speeds, list) and len(speeds) == 3):
        raise _fail("campbell.speeds", "must be [start_rpm, stop_rpm, count]")
    _number("campbell.speeds[2]", speeds[2], low=2, high=MAX_SPEEDS, integer=True)
    if analysis == "campbell" and design != "single":
        raise _fail("design.kind", "a campbell analysis sweeps campbell.speeds itself: use design 'single'")
    harmonic_balance = _settings("harmonic_balance", data.get("harmonic_balance"), _HARMONIC_BALANCE)
    if data.get("harmonic_balance") and analysis != "lines":
        raise _fail("harmonic_balance", f"only a lines analysis takes [harmonic_balance] (this one is {analysis!r})")
    if (
        harmonic_balance["grid"]
        and harmonic_balance["harmonics"]
        and harmonic_balance["grid"] <= 2 * harmonic_balance["harmonics"]
    ):
        raise _fail(
            "harmonic_balance.grid",
            f"= {harmonic_balance['grid']} is out of range: must be > 2 harmonics "
            f"= {2 * harmonic_balance['harmonics']}",
        )
    _check_balance_settings(harmonic_balance, base)
    return StudySpec(
        name,
        str(study.get("description", "")),
        analysis,
        base,
        seed,
        chunk,
        design,
        n,
        inputs,
        waviness,
        ball_phases,
        levels,
        second,
        simulation,
        spectrum,
        campbell,
        tuple(configs),
        text,
        harmonic_balance,
        wheel=wheel,
        files=tuple(sorted(set(files))),
    )


def _check_balance_settings(settings: Mapping[str, Any], base: Parameters) -> None:
    """[harmonic_balance]'s upper bounds (the key table's maxima), and a given harmonics or grid against the
    memory that one configuration of the base wheel would take at them (steady ``balance_memory``; H not
    given counts as MIN_HARMONICS, N not given as 4 H + 2): refused here, before the design is built. The
    design's own configurations, whose H and N the default rule may make larger, are checked before they
    run (study/_lines.py ``check_lines_settings``)."""
    from ..dynamics import MEMORY_BUDGET
    from ..steady._balance import balance_memory
    from ..steady._lattice import MIN_HARMONICS, choose_grid

    for key in K.keys_of("harmonic_balance"):
        if key.maximum is not None:
            _number(f"harmonic_balance.{key.name}", settings[key.name], high=key.maximum)
    harmonics, grid = settings["harmonics"], settings["grid"]
    if settings["method"] != "harmonic_balance" or not (harmonics or grid):
        return
    h = harmonics or MIN_HARMONICS
    n = grid or choose_grid(h)
    need = balance_memory([base], 1, h, n)
    if need > MEMORY_BUDGET:
        name, value = ("harmonics", harmonics) if harmonics else ("grid", grid)
        other = f"grid = {n}" + ("" if grid else " (4 H + 2)") if harmonics else f"harmonics >= {h}"
        raise _fail(
            f"harmonic_balance.{name}",
            f"= {value} (with {other}) needs about {need / 2**30:.3g} GiB for one configuration of the base "
            f"wheel ({n * n} torus grid points, {(2 * h + 1) ** 2} harmonics): more than the memory budget of "
            f"{MEMORY_BUDGET / 2**30:g} GiB (MEMORY_BUDGET); lower it (0: the default rule)",
        )


def _ball_size(path: str, table: Any) -> BallSize:
    from ..bearing import BALL_GRADES

    table = _keys(path, table, K.allowed("design.ball_size"), K.required("design.ball_size"))
    grade = table.get("grade")
    if grade is not None:
        grade = _choice(f"{path}.grade", grade, tuple(BALL_GRADES))
    if "spread" in table:
        spread = _number(f"{path}.spread", table["spread"], low=0.0, low_open=True)
    elif grade is not None:
        spread = BALL_GRADES[grade]  # the grade's lot diameter variation (ISO 3290-1)
    else:
        raise _fail(path, "give grade (its lot diameter variation is the spread) or spread [m]")
    distribution = _choice(
        f"{path}.distribution",
        table.get("distribution", K.key("design.ball_size", "distribution").default),
        K.key("design.ball_size", "distribution").choices,
    )
    return BallSize(grade, spread, distribution)


def _waviness_spectrum(path: str, table: Any) -> WavinessSpectrum:
    where = "design.waviness_spectrum[]"
    table = _keys(path, table, K.allowed(where), K.required(where))
    surface = _choice(f"{path}.surface", table["surface"], SURFACES)
    orders = table["orders"]
    if not (isinstance(orders, list) and len(orders) == 2):
        raise _fail(f"{path}.orders", "must be [lowest, highest] order")
    low = _number(f"{path}.orders[0]", orders[0], low=1, integer=True)
    high = _number(f"{path}.orders[1]", orders[1], low=low, high=MAX_WAVINESS_ORDER, integer=True)
    amplitude = _number(f"{path}.reference_amplitude", table["reference_amplitude"], low=0.0, low_open=True)
    reference = _number(f"{path}.reference_order", table.get("reference_order", low), low=1, integer=True)
    exponent = _number(f"{path}.exponent", table["exponent"])
    factor = _distribution(f"{path}.factor", table.get("factor", K.key(where, "factor").default))
    phase = _distribution(f"{path}.phase", table.get("phase", K.key(where, "phase").default))
    return WavinessSpectrum(surface, (low, high), amplitude, reference, exponent, factor, phase)


def _with_variation(spec: StudySpec, data: Mapping[str, Any]) -> StudySpec:
    """``spec`` with the random design's ball-size variation and waviness spectra of ``data``'s [design]
    (validated like the rest: a random design only; a surface gets one random set)."""
    design_table = data.get("design") or {}
    changes: dict[str, Any] = {}
    if "ball_size" in design_table:
        if spec.design != "random":
            raise _fail("design.ball_size", "a random ball-size variation needs a random design")
        changes["ball_size"] = _ball_size("design.ball_size", design_table["ball_size"])
    raw = design_table.get("waviness_spectrum", [])
    if raw:
        if spec.design != "random":
            raise _fail("design.waviness_spectrum", "random waviness spectra need a random design")
        if not isinstance(raw, list):
            raise _fail("design.waviness_spectrum", "must be an array of tables ([[design.waviness_spectrum]])")
        spectra = tuple(_waviness_spectrum(f"design.waviness_spectrum[{i}]", t) for i, t in enumerate(raw))
        taken = [w.surface for w in spec.waviness]
        for i, sp in enumerate(spectra):
            if sp.surface in taken:
                raise _fail(
                    f"design.waviness_spectrum[{i}].surface",
                    f"= {sp.surface!r} already gets random harmonics (design.waviness or another spectrum)",
                )
            taken.append(sp.surface)
        changes["waviness_spectra"] = spectra
    return dataclasses.replace(spec, **changes) if changes else spec


def smooth_surface(waviness: Waviness, surface: str) -> bool:
    """True when ``surface`` of ``waviness`` carries no harmonic."""
    return not getattr(waviness, surface)

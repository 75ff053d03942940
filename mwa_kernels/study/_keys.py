"""The keys of a study file, as one declarative table.

The validator (``_spec.py``) takes from it which keys each table accepts and requires, and the
defaults, types and ranges of the settings tables ([simulation], [spectrum], [campbell]); the study
reference (docs/studies.md) and the JSON Schema (docs/study.schema.json) are generated from it
(``_reference.py``). A key is added here, once, and the validator, the reference and the schema all
see it. The parameter tables ([base], [[design.config]]) are the model's own (``mwa config --dump``):
their keys come from the Parameters dataclasses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .._errors import InputError
from .._params import Waviness
from .._toml_checks import SEED_LIMIT
from ..dynamics import MEMORY_BUDGET
from ..steady._balance import MAX_TOLERANCE


class _Required:
    """Marker: the key has no default and must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


class _Derived:
    """Marker: the key's default is derived from other keys (its description says how)."""

    def __repr__(self) -> str:
        return "DERIVED"


REQUIRED = _Required()
DERIVED = _Derived()

ANALYSES = ("response", "campbell", "lines")
#: study.wheel: the wheel that [base] overrides, Parameters() or Parameters.paper() (or a parameter file's)
WHEELS = ("default", "paper")
DESIGNS = ("single", "grid", "zip", "random", "sobol", "morris", "list")
#: The distributions of a random input: kind -> (its required keys, its optional keys); the distribution
#: table's keys (their ranges) are those of KEYS below.
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
    "lognormal": (("median", "sigma"), ()),
    "choice": (("values",), ()),
    "integers": (("low", "high"), ()),
}
DISTRIBUTION_KINDS = tuple(DISTRIBUTIONS)
SURFACES = Waviness.SURFACES
WAVINESS_FIELDS = ("amplitude", "order", "phase")
#: simulation.window = "separate": the window that separates the study's lines, at most this long [s]
MAX_SEPARATING_WINDOW = 20.0
#: Seeds are below 2**63 (stored as a NetCDF int64 attribute).


@dataclass(frozen=True)
class StudyKey:
    """One key of a study file.

    ``table`` the table it sits in ("" the top level; ``[]`` marks an array of tables, e.g.
    ``design.input[]``; "distribution" the distribution tables); ``type`` one of "string", "number",
    "integer", "boolean", "table", "array of tables", "array", "number or string"; ``default`` the
    value it takes when absent (REQUIRED: must be given; DERIVED: from other keys, see the
    description); ``unit`` ("" for none); ``choices`` the allowed strings; ``minimum`` and
    ``exclusive_minimum`` a number's lower bound; ``maximum`` its upper bound; ``allowed`` any further
    rule, in words; ``description`` what it does. An array's ``items`` ("number", "integer" or
    "number or string") and ``length`` (None: any, at least one); a table's (or an array of tables')
    ``contains``: the TABLES name of what it holds, or "parameters" (the model's parameter tables).
    """

    table: str
    name: str
    type: str
    default: Any
    description: str
    unit: str = ""
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    allowed: str = ""
    items: str = ""
    length: int | None = None
    contains: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def path(self) -> str:
        return f"{self.table}.{self.name}" if self.table else self.name


def _k(table, name, type_, default, description, **rules) -> StudyKey:
    return StudyKey(table, name, type_, default, description, **rules)


_ORDERS = "catalogued orders"

#: Every key of a study file, table by table, in the order the validator lists them.
KEYS: tuple[StudyKey, ...] = (
    # ------------------------------------------------------------------ top level
    _k("", "study", "table", REQUIRED, "the study's name and what kind of analysis it is", contains="study"),
    _k(
        "",
        "base",
        "table",
        {},
        "the base wheel: overrides of the wheel that `study.wheel` names (the default wheel, or the paper's "
        "case), the same tables and keys as `mwa config --dump` (see Parameters below); what is not given keeps "
        "that wheel's value",
        contains="parameters",
    ),
    _k("", "simulation", "table", {}, "the time integration of a response study", contains="simulation"),
    _k(
        "",
        "spectrum",
        "table",
        {},
        "the line catalogue, the line fit and the spectra of a response study",
        contains="spectrum",
    ),
    _k("", "campbell", "table", {}, "the speed grid of a campbell study, and the number of modes", contains="campbell"),
    _k(
        "",
        "harmonic_balance",
        "table",
        {},
        "the steady-state line solver of a lines study (mwa_kernels/steady)",
        contains="harmonic_balance",
    ),
    _k(
        "",
        "design",
        "table",
        {"kind": "single"},
        "what varies and how (default: the base wheel alone)",
        contains="design",
    ),
    _k(
        "",
        "tolerance",
        "table",
        DERIVED,
        "a tolerance design, read by `mwa tolerance` (the other commands ignore it). Default: none",
        contains="tolerance",
    ),
    # ------------------------------------------------------------------ [study]
    _k(
        "study",
        "name",
        "string",
        REQUIRED,
        "the study's name; the default output is datasets/<name>.nc",
        allowed="letters, digits, `_`, `-`, `.`; not starting with a dot; no path separators",
    ),
    _k("study", "description", "string", "", "free text, stored in the result's attributes"),
    _k(
        "study",
        "wheel",
        "string",
        "default",
        "the wheel that [base] overrides: `default`, the default wheel (the paper's Tables 1-2 with the "
        "calibrated preload, smooth races and balls, the geometric phase convention: `Parameters()`, "
        "`mwa config --dump`); `paper`, the paper's case (that wheel with its section 4.1 waviness, 0.1 um on "
        "the orders 1-12 of both races, and its printed phase convention: `Parameters.paper()`, "
        "`mwa config --dump --paper`); or a parameter file (`*.toml`, as `mwa config --dump` or `mwa identify` "
        "writes it; relative to the study file), e.g. the wheel identified from a test campaign",
        allowed="`default`, `paper` or a path ending in `.toml`",
    ),
    _k(
        "study",
        "analysis",
        "string",
        "response",
        "`response`: the nonlinear time response of every "
        "configuration, reduced to spectra and the line catalogue; `campbell`: the linear model over "
        "campbell.speeds (Campbell diagram, design `single` only)",
        choices=ANALYSES,
    ),
    _k(
        "study",
        "seed",
        "integer",
        0,
        "seed of every random draw (numpy PCG64 and SALib's samplers); `mwa run --seed` overrides it",
        minimum=0,
        maximum=SEED_LIMIT - 1,
        allowed="2**63 - 1 at most: stored as a NetCDF int64",
    ),
    _k(
        "study",
        "chunk_size",
        "integer",
        256,
        "configurations per batched kernel run and per checkpoint part; `mwa run --chunk-size` overrides it "
        "(a `first_order` lines study is array work per chunk: 1000 or more keeps its overhead small)",
        minimum=1,
    ),
    # ------------------------------------------------------------------ [simulation]
    _k(
        "simulation",
        "t_end",
        "number",
        1.0,
        "simulated time of each configuration, from the steady start; the spectra and the line fit see (settle, t_end]",
        unit="s",
        minimum=0.0,
        exclusive_minimum=True,
        allowed="> settle; not together with window",
    ),
    _k(
        "simulation",
        "settle",
        "number",
        0.5,
        "initial interval left out of the spectra and the line fit",
        unit="s",
        minimum=0.0,
        allowed="< t_end",
    ),
    _k(
        "simulation",
        "dt",
        "number",
        5e-5,
        "RK4 step",
        unit="s",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=1e-4,
        allowed="RK4 stability with the ~4 kHz highest mode",
    ),
    _k(
        "simulation",
        "sample_rate",
        "number",
        5000.0,
        "rate at which the channels are recorded",
        unit="Hz",
        minimum=0.0,
        exclusive_minimum=True,
        allowed="must divide 1/dt",
    ),
    _k(
        "simulation",
        "waviness",
        "boolean",
        True,
        "false: smooth races and balls (the configured waviness "
        "is ignored; only the imbalance lines remain in the catalogue)",
    ),
    _k(
        "simulation",
        "keep_time_series",
        "boolean",
        False,
        "also store the recorded channels (config, time, "
        "channel) in the result (large: sample_rate x t_end x 10 values per configuration)",
    ),
    _k(
        "simulation",
        "inner_solves",
        "string",
        "one-step",
        "`one-step`: each ball and film solve takes its "
        "first Newton step from the warm start unconfirmed when it is small (the fast default); `converged`: "
        "every one iterated to tolerance (about 5x slower; the reference for the default)",
        choices=("one-step", "converged"),
    ),
    _k(
        "simulation",
        "window",
        "number or string",
        DERIVED,
        "the analysis window after settle instead of "
        't_end: t_end = settle + window; `"separate"`: the longest record any configuration needs to '
        "separate every pair of its lines below spectrum.max_frequency (docs/lines.md, Separating lines). "
        "Default: t_end - settle",
        unit="s",
        allowed=f'> 0, or "separate" (at most {MAX_SEPARATING_WINDOW:g} s); not together with t_end',
    ),
    # ------------------------------------------------------------------ [spectrum]
    _k(
        "spectrum",
        "window",
        "string",
        "flattop",
        "window of the amplitude spectrum (`spectrum` variable, "
        "for plots and the floor): `flattop` reads a tone between bins within 0.12 % at a 4.6-bin resolution, "
        "`hann` 2.25 bins but up to 15 % low",
        choices=("flattop", "hann"),
    ),
    _k(
        "spectrum",
        "max_frequency",
        "number",
        1000.0,
        "top of the stored spectra; lines above it are not fitted",
        unit="Hz",
        minimum=0.0,
        exclusive_minimum=True,
        allowed="<= sample_rate / 2",
    ),
    _k(
        "spectrum",
        "inner_orders",
        "integer",
        12,
        "IF_1 .. IF_n (and Omega +- IF_n) in the catalogue; raised to the design's largest race order + 1 "
        "where that is higher (every first-order line of the sources, docs/lines.md)",
        minimum=1,
    ),
    _k(
        "spectrum",
        "outer_orders",
        "integer",
        12,
        "OF_1 .. OF_m (and Omega +- OF_m) in the catalogue; raised as inner_orders",
        minimum=1,
    ),
    _k(
        "spectrum",
        "spin_orders",
        "integer",
        2,
        "BS_1 .. BS_k, the ball-spin harmonics, in the catalogue; raised to the design's largest ball order",
        minimum=1,
    ),
    _k("spectrum", "combinations", "boolean", True, "also the combination lines Omega +- IF_n and Omega +- OF_m"),
    _k(
        "spectrum",
        "natural_frequencies",
        "boolean",
        True,
        "also the lines mode_1 .. mode_p at the linear "
        "model's natural frequencies at each configuration's speed (p = campbell.modes); they take up what is "
        "left of the start transient",
    ),
    _k(
        "spectrum",
        "fit_window",
        "string",
        "hann",
        "weight of the joint least-squares line fit",
        choices=("hann", "boxcar"),
    ),
    _k(
        "spectrum",
        "separation",
        "number",
        1.0,
        "lines closer than separation / T (T the analysis window) are fitted as one and flagged peak_separable = false",
        unit="1",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "spectrum",
        "psd",
        "boolean",
        False,
        "also store the Welch power spectral density (`psd`) and the "
        "cumulative RMS (`cumulative_rms`) of every channel",
    ),
    _k(
        "spectrum",
        "psd_segment",
        "number",
        0.0,
        "Welch segment length; 0: a quarter of the window, rounded to a power of two samples",
        unit="s",
        minimum=0.0,
    ),
    # ------------------------------------------------------------------ [harmonic_balance]
    _k(
        "harmonic_balance",
        "method",
        "string",
        "harmonic_balance",
        "`harmonic_balance`: the nonlinear steady "
        "state on the torus of the cage and outer-race angles (Newton with the mean bearing stiffness); "
        "`first_order`: the linearised wheel driven by the blocked waviness force (steady.first_order_gains)",
        choices=("harmonic_balance", "first_order"),
    ),
    _k(
        "harmonic_balance",
        "grid",
        "integer",
        0,
        "torus grid points per angle N; 0: 4 H + 1 rounded up to even "
        "(no aliasing of products of up to three kept harmonics)",
        minimum=0,
        allowed=f"> 2 H; a batch's memory within MEMORY_BUDGET ({MEMORY_BUDGET / 2**30:g} GiB), checked before the run",
    ),
    _k(
        "harmonic_balance",
        "harmonics",
        "integer",
        0,
        "largest kept torus order H (|a|, |b| <= H); 0: the largest "
        "lattice order of the catalogue lines and of the waviness's first-order lines, plus 8, and with race "
        "waviness at least 3 N_b + 1 and the largest order of its first- and second-order lines plus 2 N_b "
        "(docs/model.md section 14)",
        minimum=0,
        allowed="0, or >= the largest lattice order of the lines asked for and of the waviness's first-order "
        f"lines; a batch's memory within MEMORY_BUDGET ({MEMORY_BUDGET / 2**30:g} GiB); checked before the run",
    ),
    _k(
        "harmonic_balance",
        "tolerance",
        "number",
        1e-6,
        "Newton stops when max |dQ| <= tolerance max |Q| over the vibration harmonics",
        unit="1",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=MAX_TOLERANCE,
        allowed="the last change bounds the weak lines' error (MAX_TOLERANCE)",
    ),
    _k(
        "harmonic_balance",
        "max_iterations",
        "integer",
        30,
        "Newton iterations at most; a configuration not converged by then is flagged (status 8)",
        minimum=1,
    ),
    _k(
        "harmonic_balance",
        "verify",
        "integer",
        0,
        "re-run this many configurations (random with the study's "
        "seed, plus the worst converged) with the time integrator ([simulation], [spectrum]) and store the "
        "largest deviation per line (verify_* variables)",
        minimum=0,
    ),
    # ------------------------------------------------------------------ [campbell]
    _k(
        "campbell",
        "speeds",
        "array",
        [0.0, 5000.0, 51],
        "speed grid of a campbell study: count speeds from start to stop",
        unit="rpm",
        allowed="[start_rpm, stop_rpm, count], count an integer >= 2",
        items="number",
        length=3,
    ),
    _k(
        "campbell",
        "modes",
        "integer",
        8,
        "modes reported (campbell study) and natural-frequency lines catalogued (response study)",
        minimum=1,
    ),
    # ------------------------------------------------------------------ [design]
    _k(
        "design",
        "kind",
        "string",
        "single",
        "`single`: the base wheel; `grid`: every combination of the "
        "inputs' values; `zip`: the inputs' values side by side; `random`: Monte Carlo draws; `sobol`, `morris`: "
        "SALib's samples over the inputs' bounds; `list`: the configurations of [[design.config]]",
        choices=DESIGNS,
    ),
    _k(
        "design",
        "n",
        "integer",
        1,
        "sample size: configurations of a random design; base samples N of a "
        "sobol design (N (D + 2) configurations, N (2 D + 2) with second_order, D inputs); trajectories of a "
        "morris design (N (D + 1) configurations); `mwa run --n` overrides it",
        minimum=1,
        allowed=f"the configurations' memory (a few kB each, with their drawn harmonics) within MEMORY_BUDGET "
        f"({MEMORY_BUDGET / 2**30:g} GiB), checked before the design is built",
    ),
    _k("design", "levels", "integer", 4, "grid levels of a morris design", minimum=2),
    _k("design", "second_order", "boolean", False, "sobol design: sample for second-order indices too"),
    _k(
        "design",
        "input",
        "array of tables",
        [],
        "the varied inputs, one [[design.input]] each (grid, zip, random, sobol, morris)",
        contains="design.input[]",
    ),
    _k(
        "design",
        "waviness",
        "array of tables",
        [],
        "random design: random harmonics on a surface per wheel, one [[design.waviness]] each",
        contains="design.waviness[]",
    ),
    _k(
        "design",
        "ball_phases",
        "table",
        DERIVED,
        "random design: a distribution (a distribution table) of "
        "the per-ball phase offsets of the ball waviness [rad], one draw per ball (ball-to-ball variation). "
        "Default: none, every ball in phase",
        contains="distribution",
    ),
    _k(
        "design",
        "config",
        "array of tables",
        [],
        "list design: the configurations, each a table of parameter "
        "overrides of the base, like [base] (e.g. [design.config.operation] speed_rpm = 3000.0)",
        contains="parameters",
    ),
    _k(
        "design",
        "ball_size",
        "table",
        DERIVED,
        "random design: each wheel's ball-set size variation, one "
        "diameter deviation per ball (bearing.ball_diameter_deviations) drawn from a ball grade. Default: none, "
        "every ball d_b",
        contains="design.ball_size",
    ),
    _k(
        "design",
        "waviness_spectrum",
        "array of tables",
        [],
        "random design: a waviness spectrum on a surface per "
        "wheel, amplitudes from a power law by order with a random factor and a random phase per order, one "
        "[[design.waviness_spectrum]] each",
        contains="design.waviness_spectrum[]",
    ),
    # ------------------------------------------------------------------ [[design.input]]
    _k(
        "design.input[]",
        "name",
        "string",
        DERIVED,
        "the input's coordinate name in the result. Default: the "
        "path's key (`speed_rpm`), or surface_field for a waviness path (`inner_radial_amplitude`)",
        allowed="a Python identifier; unique among the inputs",
    ),
    _k(
        "design.input[]",
        "path",
        "string",
        REQUIRED,
        "what the input sets: a parameter `section.key` "
        "(`operation.preload`); `waviness.<surface>.amplitude` or `.phase` (every harmonic of that surface) or "
        "`.order` (the surface becomes one harmonic of that order, with the base's first amplitude and phase "
        "unless the amplitude is an input too); `wheel.static_eccentricity` [m], the mass centre's offset "
        "e (U_s = m_fw e)",
        allowed=f"surface in {', '.join(SURFACES)}",
    ),
    _k(
        "design.input[]",
        "values",
        "array",
        DERIVED,
        "grid, zip: the values (numbers, or strings for a string "
        "parameter such as model.formulation), in the path's unit",
        allowed="non-empty; exactly one of values and linspace",
        items="number or string",
    ),
    _k(
        "design.input[]",
        "linspace",
        "array",
        DERIVED,
        "grid, zip: count values evenly spaced from start to stop",
        allowed="[start, stop, count], count an integer >= 1",
        items="number",
        length=3,
    ),
    _k(
        "design.input[]",
        "distribution",
        "table",
        DERIVED,
        "random: the distribution the input is drawn from (a distribution table); required for a random design",
        contains="distribution",
    ),
    _k(
        "design.input[]",
        "bounds",
        "array",
        DERIVED,
        "sobol, morris: the input's range; required for these designs",
        allowed="[low, high], low < high",
        items="number",
        length=2,
    ),
    _k(
        "design.input[]",
        "integer",
        "boolean",
        DERIVED,
        "round every value to an integer. Default: true for a `.order` path, false otherwise",
    ),
    # ------------------------------------------------------------------ distributions
    _k(
        "distribution",
        "kind",
        "string",
        REQUIRED,
        "the distribution: `uniform` (low, high), `normal` (mean, "
        "std; optional low, high truncate it by redrawing), `lognormal` (median, sigma: median exp(sigma Z)), "
        "`choice` (values, equally likely), `integers` (low, high, both included)",
        choices=DISTRIBUTION_KINDS,
    ),
    _k(
        "distribution",
        "low",
        "number",
        DERIVED,
        "uniform, integers: lower end (required); normal: truncation below (optional)",
        allowed="< high",
    ),
    _k(
        "distribution",
        "high",
        "number",
        DERIVED,
        "uniform, integers: upper end (required); normal: truncation above (optional)",
        allowed="> low",
    ),
    _k("distribution", "mean", "number", DERIVED, "normal: mean (required)"),
    _k(
        "distribution",
        "std",
        "number",
        DERIVED,
        "normal: standard deviation (required)",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "distribution", "median", "number", DERIVED, "lognormal: median (required)", minimum=0.0, exclusive_minimum=True
    ),
    _k(
        "distribution",
        "sigma",
        "number",
        DERIVED,
        "lognormal: standard deviation of the logarithm (required)",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "distribution",
        "values",
        "array",
        DERIVED,
        "choice: the values (required)",
        allowed="a non-empty list of numbers",
        items="number",
    ),
    # ------------------------------------------------------------------ [[design.waviness]]
    _k(
        "design.waviness[]",
        "surface",
        "string",
        REQUIRED,
        "the surface that gets the random harmonics (replacing the base's harmonics there)",
        choices=SURFACES,
    ),
    _k(
        "design.waviness[]",
        "count",
        "integer",
        REQUIRED,
        "distinct orders per wheel",
        minimum=1,
        allowed="<= highest - lowest + 1",
    ),
    _k(
        "design.waviness[]",
        "orders",
        "array",
        REQUIRED,
        "the range the orders are drawn from, without repetition",
        allowed="[lowest, highest], integers >= 1",
        items="integer",
        length=2,
    ),
    _k(
        "design.waviness[]",
        "amplitude",
        "table",
        REQUIRED,
        "distribution of each harmonic's amplitude [m] (a distribution table)",
        contains="distribution",
    ),
    _k(
        "design.waviness[]",
        "phase",
        "table",
        {"kind": "uniform", "low": 0.0, "high": 2 * math.pi},
        "distribution of each harmonic's phase [rad] (a distribution table)",
        contains="distribution",
    ),
    # ------------------------------------------------------------------ [design.ball_size]
    _k(
        "design.ball_size",
        "grade",
        "string",
        DERIVED,
        "the ball grade (ISO 3290-1:2014, ABMA STD 10), whose lot "
        "diameter variation V_DwL is the default spread: G3 0.13 um, G5 0.25 um, G10 0.5 um, G16 0.8 um, G20 1 um, "
        "G24 1.2 um, G28 1.4 um, G40 2 um, G60 3 um, G100 5 um, G200 10 um. Default: none (then spread is "
        "required)",
        choices=("G3", "G5", "G10", "G16", "G20", "G24", "G28", "G40", "G60", "G100", "G200"),
    ),
    _k(
        "design.ball_size",
        "spread",
        "number",
        DERIVED,
        "largest minus smallest ball diameter of a wheel's set at most. Default: the grade's lot diameter variation",
        unit="m",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "design.ball_size",
        "distribution",
        "string",
        "uniform",
        "`uniform`: each deviation uniform in +-spread/2; `normal`: sigma = spread/4, truncated at +-spread/2",
        choices=("uniform", "normal"),
    ),
    # ------------------------------------------------------------------ [[design.waviness_spectrum]]
    _k(
        "design.waviness_spectrum[]",
        "surface",
        "string",
        REQUIRED,
        "the surface that gets the spectrum "
        "(replacing the base's harmonics there; not also a [[design.waviness]] surface)",
        choices=SURFACES,
    ),
    _k(
        "design.waviness_spectrum[]",
        "orders",
        "array",
        REQUIRED,
        "every order k of this range gets a harmonic",
        allowed="[lowest, highest], integers >= 1",
        items="integer",
        length=2,
    ),
    _k(
        "design.waviness_spectrum[]",
        "reference_amplitude",
        "number",
        REQUIRED,
        "A_ref of the law A_k = A_ref (k / k_ref)^(-s) F_k",
        unit="m",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "design.waviness_spectrum[]",
        "reference_order",
        "integer",
        DERIVED,
        "k_ref of the law. Default: the lowest order",
        minimum=1,
    ),
    _k(
        "design.waviness_spectrum[]",
        "exponent",
        "number",
        REQUIRED,
        "s of the law (the spectrum's log-log slope is -s)",
        unit="1",
    ),
    _k(
        "design.waviness_spectrum[]",
        "factor",
        "table",
        {"kind": "lognormal", "median": math.exp(-0.125), "sigma": 0.5},
        "distribution of the random factor F_k per order (a distribution table); the law holds for the mean "
        "amplitude when F_k has mean 1, as the default (lognormal, sigma 0.5, median exp(-sigma^2/2)) has",
        contains="distribution",
    ),
    _k(
        "design.waviness_spectrum[]",
        "phase",
        "table",
        {"kind": "uniform", "low": 0.0, "high": 2 * math.pi},
        "distribution of each order's phase [rad] (a distribution table)",
        contains="distribution",
    ),
    # ------------------------------------------------------------------ [tolerance] (mwa tolerance)
    _k(
        "tolerance",
        "requirement",
        "array of tables",
        REQUIRED,
        "the limits a wheel must meet: every line "
        "matching one of `lines` on `channel` at or below `limit` at each speed",
        contains="tolerance.requirement[]",
    ),
    _k(
        "tolerance",
        "surface",
        "array of tables",
        REQUIRED,
        "the decision variables: one amplitude tolerance "
        "per surface (or band of its orders), one [[tolerance.surface]] each",
        contains="tolerance.surface[]",
    ),
    _k(
        "tolerance",
        "speeds_rpm",
        "array",
        DERIVED,
        "speeds the requirements apply at (a requirement's own "
        "speeds_rpm replaces them). Default: the requirements' speeds",
        unit="rpm",
        items="number",
    ),
    _k(
        "tolerance",
        "probability",
        "number",
        0.99,
        "p: a wheel meets the requirement with probability >= p",
        unit="1",
        minimum=0.0,
        exclusive_minimum=True,
        allowed="< 1",
    ),
    _k(
        "tolerance",
        "confidence",
        "number",
        0.95,
        "c: shown at confidence c (upper end of the interval on P(exceed) <= 1 - p)",
        unit="1",
        minimum=0.0,
        exclusive_minimum=True,
        allowed="< 1",
    ),
    _k(
        "tolerance",
        "interval",
        "string",
        "wilson",
        "the binomial interval on P(exceed)",
        choices=("wilson", "clopper-pearson"),
    ),
    _k(
        "tolerance",
        "wheels",
        "integer",
        2000,
        "Monte Carlo wheels (common random numbers for every tolerance)",
        minimum=10,
        maximum=10_000_000,
        allowed="enough that no exceedance can meet 1 - p",
    ),
    _k(
        "tolerance",
        "seed",
        "integer",
        DERIVED,
        "seed of the wheels' draws. Default: study.seed",
        minimum=0,
        maximum=SEED_LIMIT - 1,
    ),
    _k(
        "tolerance",
        "ratio_points",
        "integer",
        9,
        "several tolerances: grid points per tolerance of the ratio grid (the Pareto set)",
        minimum=2,
        maximum=101,
    ),
    _k(
        "tolerance",
        "rtol",
        "number",
        1e-3,
        "the bisection stops when its bracket is this narrow (relative)",
        unit="1",
        minimum=1e-9,
        maximum=0.5,
    ),
    _k("tolerance", "verify_wheels", "integer", 8, "wheels verified with the harmonic balance (0: none)", minimum=0),
    _k(
        "tolerance",
        "verify_integrator",
        "integer",
        2,
        "of the wheels the harmonic balance verified at the reported answer, how many the time integrator "
        "runs too (the study's simulation settings; the lines compared one by one; 0: none)",
        minimum=0,
    ),
    _k(
        "tolerance.requirement[]",
        "lines",
        "array",
        DERIVED,
        "line names or shell-style patterns of the line catalogue (`IF_*`, `OF_3`, `Omega-OF_*`, `Omega`). "
        "Default: none (then `driven_by` names the lines); a name the toleranced and base sources do not "
        "make at first order is an error",
        items="string",
    ),
    _k(
        "tolerance.requirement[]",
        "driven_by",
        "array",
        DERIVED,
        "source families whose every first-order line the requirement covers, at any frequency: "
        "`inner_race`, `outer_race` (both surfaces, radial and axial), `ball`, `imbalance` (its line Omega). "
        "Default: none (then `lines` names them); `mwa tolerance` prints the lines covered",
        items="string",
    ),
    _k(
        "tolerance.requirement[]",
        "exclude",
        "array",
        DERIVED,
        "line names or patterns left out of `lines` and `driven_by` (e.g. `Omega`, the imbalance's line). Default: none",
        items="string",
    ),
    _k(
        "tolerance.requirement[]",
        "frequency_hz",
        "array",
        DERIVED,
        "[low, high]: only the lines in this band at each speed. Default: every line, whatever its frequency",
        unit="Hz",
        items="number",
        length=2,
    ),
    _k(
        "tolerance.requirement[]",
        "channel",
        "string",
        REQUIRED,
        "a channel, or a combined one: "
        "`interface_radial` (Fx, Fy), `interface_tilt` (Mx, My), `bearing_radial`, `bearing_tilt`: the "
        "semi-major axis |a+| + |a-| of the ellipse, a± = (X ± iY) / 2",
    ),
    _k(
        "tolerance.requirement[]",
        "limit",
        "number",
        REQUIRED,
        "largest line amplitude allowed",
        unit="N or N m",
        minimum=0.0,
        exclusive_minimum=True,
    ),
    _k(
        "tolerance.requirement[]",
        "speeds_rpm",
        "array",
        DERIVED,
        "speeds of this requirement. Default: tolerance.speeds_rpm",
        unit="rpm",
        items="number",
    ),
    _k(
        "tolerance.surface[]",
        "name",
        "string",
        DERIVED,
        "the variable's name. Default: surface_low_high",
        allowed="a Python identifier; unique",
    ),
    _k(
        "tolerance.surface[]",
        "surface",
        "string",
        REQUIRED,
        "the surface whose amplitude tolerance is designed (`static_imbalance` [kg m]: the imbalance)",
        choices=(*SURFACES, "static_imbalance"),
    ),
    _k(
        "tolerance.surface[]",
        "orders",
        "array",
        DERIVED,
        "the orders a wheel's harmonics take (required for a surface; [1, 1] for static_imbalance)",
        allowed="[lowest, highest]; bands of a surface do not overlap",
        items="integer",
        length=2,
    ),
    _k(
        "tolerance.surface[]",
        "count",
        "integer",
        DERIVED,
        "distinct random orders per wheel. Default: every order of the range",
        minimum=1,
    ),
    _k(
        "tolerance.surface[]",
        "draw",
        "string",
        "uniform",
        "each amplitude: `uniform` on [0, T] or `fixed` = T; phases uniform on [0, 2 pi)",
        choices=("uniform", "fixed"),
    ),
    _k(
        "tolerance.surface[]",
        "tolerance_bounds",
        "array",
        REQUIRED,
        "the range T is searched in",
        unit="m (kg m)",
        allowed="[lowest, highest], 0 < lowest < highest",
        items="number",
        length=2,
    ),
)

#: The tables of a study file and what each is, in the reference's order.
TABLES: dict[str, str] = {
    "": "top level",
    "study": "[study]",
    "simulation": "[simulation]",
    "spectrum": "[spectrum]",
    "campbell": "[campbell]",
    "harmonic_balance": "[harmonic_balance] (a lines study)",
    "design": "[design]",
    "design.input[]": "[[design.input]]",
    "distribution": "distribution tables (design.input[].distribution, design.ball_phases, "
    "design.waviness[].amplitude and .phase, design.waviness_spectrum[].factor and .phase)",
    "design.waviness[]": "[[design.waviness]]",
    "design.ball_size": "[design.ball_size] (a random design's ball-size variation)",
    "design.waviness_spectrum[]": "[[design.waviness_spectrum]] (a random design's waviness spectra)",
    "tolerance": "[tolerance] (mwa tolerance: a tolerance design)",
    "tolerance.requirement[]": "tolerance.requirement (array of tables)",
    "tolerance.surface[]": "[[tolerance.surface]]",
}


def keys_of(table: str) -> tuple[StudyKey, ...]:
    """The keys of ``table`` (a TABLES name), in order."""
    if table not in TABLES:
        raise InputError(f"table = {table!r} is not a study table: must be one of {list(TABLES)}")
    return tuple(k for k in KEYS if k.table == table)


def allowed(table: str) -> tuple[str, ...]:
    """Names of the keys ``table`` accepts, in order.

    Parameters
    ----------
    table : str
        the table's path in the key table (``simulation``, ``design.input[]``, ``tolerance.surface[]``).

    Returns
    -------
    tuple of str
        the key names.
    """
    return tuple(k.name for k in keys_of(table))


def required(table: str) -> tuple[str, ...]:
    """Names of the keys ``table`` requires.

    Parameters
    ----------
    table : str
        the table's path in the key table (``simulation``, ``design.input[]``, ``tolerance.surface[]``).

    Returns
    -------
    tuple of str
        the required key names.
    """
    return tuple(k.name for k in keys_of(table) if k.required)


def defaults(table: str) -> dict[str, Any]:
    """key -> default of a settings table ([simulation], [spectrum], [campbell]); DERIVED is None."""
    return {k.name: (None if k.default is DERIVED else k.default) for k in keys_of(table)}


def key(table: str, name: str) -> StudyKey:
    """The StudyKey ``name`` of ``table``."""
    for k in keys_of(table):
        if k.name == name:
            return k
    raise KeyError(f"{table}.{name}")

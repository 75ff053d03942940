"""The analyses a study can run, one entry each: ``study.analysis`` names it and, where an analysis has
several methods, the setting ``method_key`` (``harmonic_balance.method`` for a lines study) picks one.
An entry says what the analysis needs and checks before any work starts, whether it runs in chunks, how
it runs (``solve``) and reduces (``reduce``) a chunk or computes the whole study at once (``whole``),
which settings size a chunk's memory, the variables it writes and the verification it offers. The study
runner (study/_run.py) asks ``analysis_of(spec)`` and names no analysis itself.

Adding an analysis (the identification from measured data, the coupled structure, ...):

1. write its work in a module of its own under study/: ``solve(spec, params, indices)`` (anything that
   pickles) and ``reduce(solved, spec, params, indices)`` -> the chunk's Dataset along ``config``,
   with ``status``, ``status_message``, ``ball_failures`` and ``balls_lost_contact`` (the runner flags
   invalid configurations in them); or, for one computation over the whole study, ``whole(spec, design)``
   -> the Dataset;
2. ``register(Analysis(name=..., ...))`` at the end of this module, with the flags it needs (``screen``,
   ``integrates``, ``windowed``), its ``check`` and ``chunk_settings``, its ``variables`` and, if it
   offers one, its ``verify`` and ``verify_key``;
3. add its name (or its method) to the choices of study/_keys.py (``ANALYSES``, the method key's
   ``choices``) with the settings it takes, which the study file's checks, docs/study.schema.json and
   docs/studies.md follow; tests/test_study_analyses.py checks that every choice there has its entry here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from ._design import Design
from ._spec import StudySpec

#: The variables every chunked analysis writes per configuration: the runner flags and masks invalid
#: configurations in them (study/_run.py ``_with_invalid``).
STATUS_VARIABLES = ("status", "status_message", "ball_failures", "balls_lost_contact")

#: The line analysis's variables (spectra.analyse_lines' layout), the response's and the lines' alike.
LINE_VARIABLES = (
    "spectrum",
    "rms",
    "line_frequency",
    "line_possible",
    "peak_amplitude",
    "peak_phase",
    "peak_frequency",
    "peak_floor",
    "peak_above_floor",
    "peak_found",
    "peak_separable",
    "peak_resolved",
    "peak_unresolved_with",
    "peak_coincident_with",
    "peak_window_needed",
    "peak_variance_inflation",
)


def _none(spec: StudySpec) -> list[str]:
    return []


@dataclasses.dataclass(frozen=True)
class Analysis:
    """One analysis a study can run (module docstring: how to add one).

    Attributes
    ----------
    name : str
        the ``study.analysis`` value it answers.
    description : str
        what it computes, in a line.
    method : str, optional
        its method, where several analyses share ``name``: the value of ``method_key`` that picks it.
    method_key : str, optional
        the setting ("table.key") that picks the method.
    screen : bool
        its configurations pass the physical screen (study/_screen.py) before anything runs.
    integrates : bool
        its chunks run the time integrator (the integrator's kernels are compiled before the run).
    windowed : bool
        it analyses a settled time window: ``simulation.window = "separate"`` and the separating-window
        check (study/_window.py) apply to it.
    check : callable, optional
        ``check(spec, design)``: a ValueError for settings the key table cannot judge alone (those that
        depend on the configurations), before anything runs.
    solve : callable, optional
        ``solve(spec, params, indices)``: a chunk's work (with ``reduce``: a chunked analysis).
    reduce : callable, optional
        ``reduce(solved, spec, params, indices)``: that work reduced to the chunk's Dataset along ``config``.
    whole : callable, optional
        ``whole(spec, design)``: the result of an analysis that is one computation, not chunks.
    chunk_settings : callable
        ``chunk_settings(spec)``: the settings besides study.chunk_size that size a chunk's memory, as
        "key = value" texts (the message of a chunk that ran out of memory).
    verify : callable, optional
        ``verify(ds, spec, design)``: the finished result with its verification added.
    verify_key : str, optional
        the setting ("table.key") that asks ``verify`` for a number of configurations (0: none).
    variables : tuple of str
        the data variables every result of the analysis has.
    optional_variables : tuple of str
        those that settings add (psd, kept time series, the natural-frequency lines' check, verify, ...).
    """

    name: str
    description: str
    method: str | None = None
    method_key: str | None = None
    screen: bool = False
    integrates: bool = False
    windowed: bool = False
    check: Callable[[StudySpec, Design], None] | None = None
    solve: Callable[[StudySpec, list[Parameters], Sequence[int]], Any] | None = None
    reduce: Callable[[Any, StudySpec, list[Parameters], Sequence[int]], xr.Dataset] | None = None
    whole: Callable[[StudySpec, Design], xr.Dataset] | None = None
    chunk_settings: Callable[[StudySpec], list[str]] = _none
    verify: Callable[[xr.Dataset, StudySpec, Design], xr.Dataset] | None = None
    verify_key: str | None = None
    variables: tuple[str, ...] = ()
    optional_variables: tuple[str, ...] = ()

    def __post_init__(self):
        if (self.solve is None) != (self.reduce is None) or (self.solve is None) == (self.whole is None):
            raise TypeError(f"analysis {self.name!r}: give solve and reduce (in chunks) or whole, not both")
        if (self.method is None) != (self.method_key is None):
            raise TypeError(f"analysis {self.name!r}: a method needs its method_key, and a method_key a method")
        if (self.verify is None) != (self.verify_key is None):
            raise TypeError(f"analysis {self.name!r}: verify needs its verify_key, and a verify_key verify")

    @property
    def label(self) -> str:
        """The analysis as a study file names it: ``name`` or ``name (method_key = method)``."""
        return self.name if self.method is None else f"{self.name} ({self.method_key} = {self.method!r})"

    @property
    def chunked(self) -> bool:
        """Whether it runs in chunks of configurations (False: one computation, ``whole``)."""
        return self.solve is not None

    def run_chunk(self, spec: StudySpec, params: list[Parameters], indices: Sequence[int]) -> xr.Dataset:
        """One chunk: the configurations ``params`` (study indices ``indices``) solved and reduced.

        Parameters
        ----------
        spec : StudySpec
            the study.
        params : list of Parameters
            the chunk's configurations.
        indices : sequence of int
            their study indices.

        Returns
        -------
        xarray.Dataset
            the chunk's result along ``config``.
        """
        return self.reduce(self.solve(spec, params, indices), spec, params, indices)

    def verifies(self, spec: StudySpec) -> bool:
        """Whether ``spec`` asks for the verification (``verify_key`` above 0).

        Parameters
        ----------
        spec : StudySpec
            the study.

        Returns
        -------
        bool
            whether its result is verified.
        """
        return self.verify is not None and bool(setting(spec, self.verify_key))

    def kernel_sets(self, spec: StudySpec) -> tuple[str, ...]:
        """The kernel sets (_progress.KERNEL_SETS) a run of ``spec`` launches: the load distribution (the
        screen, the preload, the harmonic balance, the linear model) and, where it integrates in time (its
        chunks or its verification), the integrator of simulation.inner_solves.

        Parameters
        ----------
        spec : StudySpec
            the study.

        Returns
        -------
        tuple of str
            the kernel sets to compile.
        """
        if self.integrates or self.verifies(spec):
            return ("load_distribution", f"integrator {spec.simulation['inner_solves']}")
        return ("load_distribution",)


_REGISTRY: dict[str, list[Analysis]] = {}


def register(entry: Analysis) -> Analysis:
    """Add ``entry`` to the analyses a study can run.

    Parameters
    ----------
    entry : Analysis
        the analysis.

    Returns
    -------
    Analysis
        ``entry``.

    Raises
    ------
    ValueError
        an analysis of that name (and method) is registered already, or one of that name without a method.
    """
    same = _REGISTRY.setdefault(entry.name, [])
    if any(a.method == entry.method or a.method is None or entry.method is None for a in same):
        raise InputError(f"analysis {entry.label} is registered already")
    same.append(entry)
    return entry


def analyses() -> tuple[Analysis, ...]:
    """Every registered analysis, in the order of registration.

    Returns
    -------
    tuple of Analysis
        the registry's entries.
    """
    return tuple(a for same in _REGISTRY.values() for a in same)


def setting(spec: StudySpec, key: str) -> Any:
    """The value of the study setting ``key`` ("table.key", e.g. "harmonic_balance.method") in ``spec``.

    Parameters
    ----------
    spec : StudySpec
        the study.
    key : str
        "table.key" of one of its settings tables.

    Returns
    -------
    Any
        the setting's value.
    """
    table, name = key.split(".", 1)
    return getattr(spec, table)[name]


def analysis(name: str, method: str | None = None) -> Analysis:
    """The registered analysis ``name`` (and ``method``, where it has several).

    Parameters
    ----------
    name : str
        a ``study.analysis`` value.
    method : str, optional
        its method (the value of its method key); None: the only one, or the first registered.

    Returns
    -------
    Analysis
        the entry.

    Raises
    ------
    ValueError
        no such analysis or method, naming the registered ones.
    """
    same = _REGISTRY.get(name, [])
    for entry in same:
        if method is None or entry.method == method:
            return entry
    if not same:
        raise InputError(f"study.analysis = {name!r} is not an analysis: must be one of {sorted(_REGISTRY)}")
    raise InputError(
        f"{same[0].method_key} = {method!r} is not a method of the {name} analysis: "
        f"must be one of {[a.method for a in same]}"
    )


def analysis_of(spec: StudySpec) -> Analysis:
    """The analysis ``spec`` runs: its ``study.analysis`` and, where that has several methods, the one
    its method key picks.

    Parameters
    ----------
    spec : StudySpec
        the study.

    Returns
    -------
    Analysis
        the registered entry.

    Raises
    ------
    ValueError
        an analysis or method with no entry.
    """
    same = _REGISTRY.get(spec.analysis, [])
    key = same[0].method_key if same else None
    return analysis(spec.analysis, None if key is None else setting(spec, key))


# ---------------------------------------------------------------------------------------------- response


def _simulate(spec: StudySpec, params: list[Parameters], indices: Sequence[int]) -> xr.Dataset:
    """The time responses of the chunk in one batched integration (dynamics.simulate), labelled by the
    study indices."""
    from ..dynamics import simulate

    sim = spec.simulation
    response = simulate(
        params,
        t_end=sim["t_end"],
        dt=sim["dt"],
        sample_rate=sim["sample_rate"],
        waviness=sim["waviness"],
        inner_solves=sim["inner_solves"],
    )
    return response.assign_coords(config=np.asarray(indices))


def _settled(response: xr.Dataset, spec: StudySpec, params: list[Parameters], indices) -> xr.Dataset:
    """The line analysis of the settled window (study/_window.py ``settled_lines``, the study's catalogue:
    study/_run.py ``resolve_catalogue``), the RMS, if asked the power spectral densities up to
    spectrum.max_frequency and the time series."""
    from ._window import settled_lines

    sim, sp = spec.simulation, spec.spectrum
    out = settled_lines(
        response,
        params,
        sp,
        settle=sim["settle"],
        modes=int(spec.campbell["modes"]),
        waviness=sim["waviness"],
        psd_max_frequency_hz=sp["max_frequency"],
    )
    if sim["keep_time_series"]:
        out["channels"] = response.channels
    return out


def _response_settings(spec: StudySpec) -> list[str]:
    sim = spec.simulation
    settings = [f"simulation.t_end = {sim['t_end']:g} s", f"simulation.sample_rate = {sim['sample_rate']:g} Hz"]
    return settings + [
        f"{k} = true"
        for k, on in (("simulation.keep_time_series", sim["keep_time_series"]), ("spectrum.psd", spec.spectrum["psd"]))
        if on
    ]


# ----------------------------------------------------------------------------------------------- lines


def _check_balance(spec: StudySpec, design: Design) -> None:
    """Every chunk's [harmonic_balance] settings, against the study's one catalogue."""
    from ._lines import check_lines_settings
    from ._run import resolve_catalogue

    check_lines_settings(resolve_catalogue(spec, design), design)


def _balance_settings(spec: StudySpec) -> list[str]:
    hb = spec.harmonic_balance
    return [
        f"harmonic_balance.{k} = {hb[k]}" + (" (the default rule)" if not hb[k] else "") for k in ("harmonics", "grid")
    ]


def _verify_lines(ds: xr.Dataset, spec: StudySpec, design: Design) -> xr.Dataset:
    from ._lines import verify_lines

    return verify_lines(ds, spec, design)


def _solve_balance(spec, params, indices):
    from ._lines import harmonic_balance_chunk

    return harmonic_balance_chunk(spec, params, indices)


def _solve_first_order(spec, params, indices):
    from ._lines import first_order_chunk

    return first_order_chunk(spec, params, indices)


def _reduce_lines(solved, spec, params, indices):
    from ._lines import reduce_lines_chunk

    return reduce_lines_chunk(solved, spec, params, indices)


_VERIFY_VARIABLES = ("verify_config", "verify_deviation", "verify_max_deviation")


# -------------------------------------------------------------------------------------------- campbell


def _campbell(spec: StudySpec, design: Design) -> xr.Dataset:
    """The linear model of the base wheel over campbell.speeds: its first campbell.modes modes."""
    from ..linear import linearize, modal_analysis

    start, stop, count = spec.campbell["speeds"]
    speeds = np.linspace(float(start), float(stop), int(count))
    campbell = modal_analysis(linearize(design.params[0], speeds))
    ds = campbell.dataset.isel(mode=slice(0, int(spec.campbell["modes"])))
    ds.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))}
    return ds


register(
    Analysis(
        "response",
        "the nonlinear time response of every configuration, reduced to spectra and the line catalogue",
        screen=True,
        integrates=True,
        windowed=True,
        solve=_simulate,
        reduce=_settled,
        chunk_settings=_response_settings,
        variables=(*LINE_VARIABLES, *STATUS_VARIABLES, "fit_condition_number"),
        optional_variables=("psd", "cumulative_rms", "channels", "peak_settle_needed", "peak_settled"),
    )
)
_LINES = {
    "screen": True,
    "reduce": _reduce_lines,
    "verify": _verify_lines,
    "verify_key": "harmonic_balance.verify",
    "method_key": "harmonic_balance.method",
}
register(
    Analysis(
        "lines",
        "the catalogue lines of every configuration's steady state by the harmonic balance",
        method="harmonic_balance",
        check=_check_balance,
        solve=_solve_balance,
        chunk_settings=_balance_settings,
        variables=(*LINE_VARIABLES, *STATUS_VARIABLES, "hb_iterations", "hb_change"),
        optional_variables=_VERIFY_VARIABLES,
        **_LINES,
    )
)
register(
    Analysis(
        "lines",
        "the catalogue lines of every configuration by the first-order gains (the linearised wheel "
        "driven by the blocked waviness force)",
        method="first_order",
        solve=_solve_first_order,
        variables=(*LINE_VARIABLES, *STATUS_VARIABLES),
        optional_variables=_VERIFY_VARIABLES,
        **_LINES,
    )
)
register(
    Analysis(
        "campbell",
        "the linear model over campbell.speeds (Campbell diagram, design single only)",
        whole=_campbell,
        variables=(
            "frequency_hz",
            "eigenvalue_real",
            "eigenvalue_imag",
            "damping_ratio",
            "whirl",
            "circularity",
            "lateral_share",
            "mode_shape_real",
            "mode_shape_imag",
        ),
    )
)

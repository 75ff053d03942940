"""The configurations of a study: its design turned into one Parameters per wheel and a table of
the inputs that vary (the dataset's coordinates along ``config``).

Designs: ``single`` (the base), ``grid`` (every combination of the inputs' values), ``zip`` (the
inputs' values side by side), ``random`` (Monte Carlo: inputs from their distributions, random
waviness harmonics per surface, random ball phases; numpy's PCG64 seeded by the study's seed),
``sobol`` and ``morris`` (SALib's samples over the inputs' bounds, in SALib's order, so that its
analysis applies to the outputs as they come).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from dataclasses import dataclass

import numpy as np

from .._config_io import parameters_from_dict
from .._errors import InputError
from .._params import Harmonic, Parameters
from ._spec import Distribution, Input, StudySpec


@dataclass(frozen=True)
class Design:
    """``params`` one per configuration; ``inputs`` name -> values along config (with ``units``);
    ``harmonics`` per random surface: (orders, amplitudes [m], phases [rad]) each (config, count);
    ``ball_phases`` (config, ball) [rad] or None; ``attrs`` for the dataset (design, SALib problem);
    ``invalid`` config -> why it cannot run (only with ``skip_invalid``; its ``params`` entry is the base)."""

    params: list[Parameters]
    inputs: dict[str, np.ndarray]
    units: dict[str, str]
    harmonics: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    ball_phases: np.ndarray | None
    attrs: dict[str, str | int]
    invalid: dict[int, str] = dataclasses.field(default_factory=dict)
    ball_sizes: np.ndarray | None = None  # (config, ball) drawn ball diameter deviations [m] (design.ball_size)


def _draw(dist: Distribution, rng: np.random.Generator, size) -> np.ndarray:
    a = dist.arg
    if dist.kind == "uniform":
        return rng.uniform(a("low"), a("high"), size)
    if dist.kind == "normal":
        values = rng.normal(a("mean"), a("std"), size)
        low, high = a("low", -np.inf), a("high", np.inf)
        bad = (values < low) | (values > high)
        while bad.any():  # truncated normal by rejection: the draws stay a function of the seed alone
            values[bad] = rng.normal(a("mean"), a("std"), int(bad.sum()))
            bad = (values < low) | (values > high)
        return values
    if dist.kind == "lognormal":
        return a("median") * np.exp(rng.normal(0.0, a("sigma"), size))
    if dist.kind == "choice":
        return rng.choice(np.array(a("values")), size)
    return rng.integers(a("low"), a("high"), size, endpoint=True).astype(float)


def _unit(base: Parameters, path: str) -> str:
    parts = path.split(".")
    if parts[0] == "waviness":
        return {"amplitude": "m", "order": "1", "phase": "rad"}[parts[2]]
    if path == "wheel.static_eccentricity":
        return "m"
    section = getattr(base, parts[0])
    meta = {f.name: f.metadata for f in dataclasses.fields(section)}[parts[1]]
    return meta.get("unit", "-")


def apply_inputs(base: Parameters, values: dict[str, float | str], inputs: tuple[Input, ...]) -> Parameters:
    """``base`` with each input set to its value (validated by the Parameters themselves).

    Parameters
    ----------
    base : Parameters
        the base wheel.
    values : dict
        input name -> value.
    inputs : tuple of Input
        the study's inputs (StudySpec.inputs).

    Returns
    -------
    Parameters
        the configuration.

    Raises
    ------
    ValueError
        a value the parameters refuse (naming the key path).
    """
    overrides: dict[str, dict] = {}
    surfaces: dict[str, dict[str, float]] = {}
    for spec in inputs:
        value = values[spec.name]
        parts = spec.path.split(".")
        if parts[0] == "waviness":
            surfaces.setdefault(parts[1], {})[parts[2]] = value
        elif spec.path == "wheel.static_eccentricity":
            overrides.setdefault("wheel", {})["static_imbalance"] = base.wheel.flywheel_mass * float(value)
        else:
            overrides.setdefault(parts[0], {})[parts[1]] = int(value) if parts[1] == "n_balls" else value
    params = base.with_overrides(overrides) if overrides else base
    if surfaces:
        changes = {}
        for surface, fields in surfaces.items():
            current = getattr(params.waviness, surface)
            if "order" in fields:  # one harmonic of that order
                template = current[0] if current else None
                amplitude = fields.get("amplitude", template.amplitude if template else None)
                if amplitude is None:
                    raise InputError(
                        f"waviness.{surface}.order is varied but the base surface has no harmonic "
                        f"and no waviness.{surface}.amplitude input gives its amplitude"
                    )
                phase = fields.get("phase", template.phase if template else 0.0)
                harmonics = [(int(round(fields["order"])), amplitude, phase)]
            else:
                harmonics = [
                    (h.order, fields.get("amplitude", h.amplitude), fields.get("phase", h.phase)) for h in current
                ]
            try:  # a Harmonic's own message names only its field: add the surface
                changes[surface] = tuple(Harmonic(o, float(a), float(f)) for o, a, f in harmonics)
            except ValueError as exc:
                raise InputError(f"waviness.{surface}.{exc}") from None
        params = params.replace(waviness=dataclasses.replace(params.waviness, **changes))
    return params


def build_design(spec: StudySpec, *, skip_invalid: bool = False) -> Design:
    """The configurations of ``spec`` (deterministic for a given study and seed; a random design has
    ``spec.n`` of them, also when only its waviness sets or ball phases are random), each validated,
    random draws included (a normal amplitude below zero makes an invalid configuration). An invalid
    one is an error listing every invalid configuration, before anything runs; with ``skip_invalid``
    they are recorded in ``Design.invalid`` instead.

    Parameters
    ----------
    spec : StudySpec
        a validated study (parse_study, load_study).
    skip_invalid : bool
        record invalid configurations instead of raising.

    Returns
    -------
    Design
        one Parameters per configuration and the table of the varied inputs.

    Raises
    ------
    ValueError
        invalid configurations (all of them listed), unless ``skip_invalid``.
    """
    base, inputs = spec.base, spec.inputs
    attrs: dict[str, str | int] = {"design": spec.design, "seed": spec.seed}
    rng = np.random.Generator(np.random.PCG64(spec.seed))
    if spec.design in ("single", "list"):
        table = {}
    elif spec.design == "grid":
        combos = list(itertools.product(*(i.values for i in inputs)))
        table = {i.name: np.array([c[k] for c in combos]) for k, i in enumerate(inputs)}
    elif spec.design == "zip":
        table = {i.name: np.array(i.values) for i in inputs}
    elif spec.design == "random":
        table = {i.name: _draw(i.distribution, rng, spec.n) for i in inputs}
    else:
        from SALib.sample import morris, sobol

        problem = {
            "num_vars": len(inputs),
            "names": [i.name for i in inputs],
            "bounds": [list(i.bounds) for i in inputs],
        }
        attrs["salib_problem"] = json.dumps(problem)  # before sampling: SALib's samplers add keys to it
        if spec.design == "sobol":
            x = sobol.sample(problem, spec.n, calc_second_order=spec.second_order, seed=spec.seed)
            attrs["salib_second_order"] = int(spec.second_order)
        else:
            x = morris.sample(problem, spec.n, num_levels=spec.levels, seed=spec.seed)
            attrs["morris_levels"] = spec.levels
        table = {i.name: x[:, k] for k, i in enumerate(inputs)}
    for i in inputs:
        if i.integer and table[i.name].dtype.kind == "f":
            table[i.name] = np.round(table[i.name])
    if spec.design == "random":  # the table may be empty: only waviness sets or ball phases drawn
        n = spec.n
    else:
        n = len(next(iter(table.values()))) if table else max(1, len(spec.configs))
    params, invalid = [], {}
    for c in range(n):
        try:
            if spec.design == "list":
                params.append(parameters_from_dict(spec.configs[c], base))
            else:
                params.append(
                    apply_inputs(
                        base, {k: (v[c].item() if hasattr(v[c], "item") else v[c]) for k, v in table.items()}, inputs
                    )
                )
        except (ValueError, TypeError) as exc:
            invalid[c] = str(exc)
            params.append(base)
    # every draw before any is applied, in a fixed order: the stream is a function of the seed alone
    harmonics: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for wav in spec.waviness:  # random harmonics: `count` distinct orders per wheel
        span = np.arange(wav.orders[0], wav.orders[1] + 1)
        orders = np.array([np.sort(rng.choice(span, wav.count, replace=False)) for _ in range(n)])
        harmonics[wav.surface] = (
            orders,
            _draw(wav.amplitude, rng, (n, wav.count)),
            _draw(wav.phase, rng, (n, wav.count)),
        )
    ball_phases = None
    if spec.ball_phases is not None:
        ball_phases = _draw(spec.ball_phases, rng, (n, max(p.bearing.n_balls for p in params)))
    # after the draws above, so that adding these to a study leaves the others' streams as they were
    for sp in spec.waviness_spectra:  # every order of the range, amplitude by the law times a random factor
        from ..bearing import spectrum_law

        orders = np.broadcast_to(np.arange(sp.orders[0], sp.orders[1] + 1), (n, sp.orders[1] - sp.orders[0] + 1))
        law = spectrum_law(orders, sp.reference_amplitude, sp.reference_order, sp.exponent)
        factor = _draw(sp.factor, rng, orders.shape)
        harmonics[sp.surface] = (orders.copy(), law * factor, _draw(sp.phase, rng, orders.shape))
    ball_sizes = None
    if spec.ball_size is not None:
        from ..bearing import draw_ball_diameter_deviations

        ball_sizes = draw_ball_diameter_deviations(
            rng, (n, max(p.bearing.n_balls for p in params)), spec.ball_size.spread, spec.ball_size.distribution
        )
    if harmonics or ball_phases is not None or ball_sizes is not None:
        for c in range(n):
            if c not in invalid:
                try:  # a drawn value can be invalid (a normal amplitude below zero): an invalid configuration
                    params[c] = _with_drawn(params[c], spec, harmonics, ball_phases, c, ball_sizes)
                except ValueError as exc:
                    invalid[c] = str(exc)
                    params[c] = base
    _check_one_layout(params)
    units = {i.name: _unit(base, i.path) for i in inputs}
    design = Design(params, table, units, harmonics, ball_phases, attrs, invalid, ball_sizes)
    if invalid and not skip_invalid:
        raise InputError(invalid_report(design, nothing_ran=True))
    return design


def _check_one_layout(params: list[Parameters]) -> None:
    """Every configuration of a study on one state layout (docs/model.md section 17): the kernels and arrays
    of a batch are those of one layout, so a design that varies the structure's kind, its number of modes
    or its response points is refused before any work (such designs run as separate studies)."""
    from ..system import SystemModel, common_layout

    distinct = {p.structure: p for p in params}
    try:
        common_layout([SystemModel.from_parameters(p) for p in distinct.values()])
    except InputError as exc:
        raise InputError(f"design: {exc}") from None


def _with_drawn(
    p: Parameters,
    spec: StudySpec,
    harmonics: dict,
    ball_phases: np.ndarray | None,
    c: int,
    ball_sizes: np.ndarray | None = None,
) -> Parameters:
    """``p`` with configuration ``c``'s random harmonics, waviness spectra, ball phases and ball-size
    variation; an invalid draw is a ValueError naming its study key, surface, order and value
    (``design.waviness[0] (inner_radial order 3): drawn amplitude = -1e-08 m is out of range``)."""
    changes = {}
    drawn = [(f"design.waviness[{k}]", wav.surface) for k, wav in enumerate(spec.waviness)]
    drawn += [(f"design.waviness_spectrum[{k}]", sp.surface) for k, sp in enumerate(spec.waviness_spectra)]
    for key, name in drawn:
        orders, amplitudes, phases = (a[c] for a in harmonics[name])
        surface = []
        for o, a, f in zip(orders, amplitudes, phases):
            try:
                surface.append(Harmonic(int(o), float(a), float(f)))
            except ValueError as exc:
                raise InputError(f"{key} ({name} order {int(o)}): drawn {exc}") from None
        changes[name] = tuple(surface)
    if ball_phases is not None:
        changes["ball_phase_offsets"] = tuple(float(x) for x in ball_phases[c, : p.bearing.n_balls])
    if ball_sizes is not None:
        try:
            p = p.with_overrides(
                {"bearing": {"ball_diameter_deviations": tuple(float(x) for x in ball_sizes[c, : p.bearing.n_balls])}}
            )
        except ValueError as exc:
            raise InputError(f"design.ball_size: drawn {exc}") from None
    if not changes:
        return p
    try:  # drawn surfaces replace the base's, measured ones included
        return p.replace(waviness=p.waviness.with_surfaces(**changes))
    except ValueError as exc:
        raise InputError(f"design.{'ball_phases' if ball_phases is not None else 'waviness'}: drawn {exc}") from None


def invalid_report(design: Design, *, nothing_ran: bool = False, most: int = 20) -> str:
    """One line on how many configurations are invalid, then one line per configuration (up to ``most``).

    Parameters
    ----------
    design : Design
        a design with ``invalid`` configurations.
    nothing_ran : bool
        say that nothing was run.
    most : int
        configurations listed at most.

    Returns
    -------
    str
        the report.
    """
    n, bad = len(design.params), design.invalid
    head = f"{len(bad)} of {n} configurations are invalid" + (
        " (nothing was run; --skip-invalid runs the others and flags these)" if nothing_ran else ", skipped"
    )
    lines = [head] + [f"  config {c}: {reason}" for c, reason in sorted(bad.items())[:most]]
    if len(bad) > most:
        lines.append(f"  ... and {len(bad) - most} more")
    return "\n".join(lines)

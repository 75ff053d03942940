"""Stage 2 of a tolerance design, the wheels: the unit draws of ``spec.wheels`` random wheels (orders,
amplitudes per unit tolerance, phases), the common random numbers every tolerance of the search scales,
and one wheel of them built to a tolerance vector (its harmonics, its Parameters)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .._params import Harmonic
from ._spec import ToleranceSpec


@dataclass(frozen=True)
class UnitDraws:
    """Per decision variable: ``orders`` (wheel, harmonic) [1], ``unit`` amplitudes (wheel, harmonic)
    [1] (the amplitude is the tolerance times this), ``phases`` (wheel, harmonic) [rad]."""

    orders: tuple[np.ndarray, ...]
    unit: tuple[np.ndarray, ...]
    phases: tuple[np.ndarray, ...]


def draw_units(spec: ToleranceSpec) -> UnitDraws:
    """The unit draws of ``spec.wheels`` wheels (numpy PCG64 seeded by ``spec.seed``; variables in
    their order, for each: orders, unit amplitudes, phases), the common random numbers of the search.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance study (its wheels, seed and variables).

    Returns
    -------
    UnitDraws
        per variable: orders [1], unit amplitudes [1] and phases [rad], each (wheel, harmonic).
    """
    rng = np.random.Generator(np.random.PCG64(spec.seed))
    n, orders, unit, phases = spec.wheels, [], [], []
    for v in spec.variables:
        span = np.arange(v.orders[0], v.orders[1] + 1)
        if v.count is None:
            o = np.broadcast_to(span, (n, span.size)).copy()
        else:
            o = np.sort(np.argsort(rng.random((n, span.size)), axis=1)[:, : v.count], axis=1) + v.orders[0]
        orders.append(o)
        unit.append(rng.uniform(0.0, 1.0, o.shape) if v.draw == "uniform" else np.ones(o.shape))
        phases.append(rng.uniform(0.0, 2 * np.pi, o.shape))
    return UnitDraws(tuple(orders), tuple(unit), tuple(phases))


def wheel_harmonics(spec: ToleranceSpec, draws: UnitDraws, tolerance, wheel: int) -> dict[str, list]:
    """The harmonics (order, amplitude [m or kg m], phase [rad]) of ``wheel`` built to the tolerance
    vector ``tolerance``, per surface (bands of one surface joined)."""
    out: dict[str, list] = {}
    for k, v in enumerate(spec.variables):
        out.setdefault(v.surface, []).extend(
            (int(o), float(tolerance[k] * u), float(f))
            for o, u, f in zip(draws.orders[k][wheel], draws.unit[k][wheel], draws.phases[k][wheel])
        )
    return out


def wheel_parameters(base, spec: ToleranceSpec, draws: UnitDraws, tolerance, wheel: int):
    """The Parameters of ``wheel`` built to the tolerance vector ``tolerance``: the ``base`` wheel with
    the drawn harmonics on the toleranced surfaces (and the drawn static imbalance [kg m])."""
    harmonics = wheel_harmonics(spec, draws, tolerance, wheel)
    out = base
    changes = {s: tuple(Harmonic(*h) for h in hs) for s, hs in harmonics.items() if s != "static_imbalance"}
    if changes:
        out = out.replace(waviness=dataclasses.replace(out.waviness, **changes))
    if "static_imbalance" in harmonics:
        ((_, amount, phase),) = harmonics["static_imbalance"]
        out = out.with_values("wheel", static_imbalance=amount, static_imbalance_phase=phase)
    return out

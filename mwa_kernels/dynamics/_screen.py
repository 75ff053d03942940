"""The physical screen: what valid parameters can still make a run meaningless, found before it from
the quasi-static preload, the waviness frozen over a cage revolution and the static equilibrium
under gravity (cheap, batched). One screen for every entry point: a study (study/_screen.py),
``simulate()``, and the commands ``bearing``, ``simulate`` and ``campbell``."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._params import Parameters
from .._status import Status
from ..bearing import contact_opened

#: Instants per cage revolution at which the waviness is frozen for the quasi-static check.
SCREEN_INSTANTS = 8


@dataclass
class ScreenResult:
    """What the screen found for a batch: ``reasons`` index -> why that configuration fails (one line);
    ``contact_lost`` the indices whose reason is a lost contact (balls unloaded at the static
    equilibrium, contacts opened by the waviness: a run can still go on, if the caller allows it);
    and what it computed on the way, for a run to start from: ``preload`` (the load distribution
    Dataset) and ``static`` (dynamics/_start.py StaticEquilibrium, None without ``gravity``)."""

    reasons: dict[int, str]
    contact_lost: set[int]
    preload: xr.Dataset
    static: object | None

    def failures(self, allow_contact_loss: bool = False) -> dict[int, str]:
        """The reasons that stop a run: all of them, or with ``allow_contact_loss`` those that are
        not a lost contact."""
        return {i: r for i, r in self.reasons.items() if not (allow_contact_loss and i in self.contact_lost)}


def _instants(p: Parameters, speed_rpm: float) -> np.ndarray:
    from ..bearing import ball_kinematics

    cage = ball_kinematics(p.bearing, p.material, speed_rpm).cage_speed_rad_s
    if cage <= 0.0:
        return np.zeros(1)
    # over one cage revolution, offset so that the instants do not fall on the ball slots
    return (np.arange(SCREEN_INSTANTS) + 0.37) * (2 * np.pi / cage) / SCREEN_INSTANTS


def _distinct_smooth_wheels(plist: list[Parameters], speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse): the index of the first configuration of each distinct wheel once its waviness
    and imbalance are set aside (Parameters.smooth_key, at its speed), and each configuration's position
    in ``first``."""
    position: dict = {}
    first, inverse = [], np.zeros(len(plist), np.int64)
    for k, (p, speed) in enumerate(zip(plist, speeds)):
        key = (p.smooth_key(), float(speed))
        if key not in position:
            position[key] = len(first)
            first.append(k)
        inverse[k] = position[key]
    return np.array(first, np.int64), inverse


def _largest_amplitude(p: Parameters) -> float:
    return max((h.amplitude for s in p.waviness.SURFACES for h in getattr(p.waviness, s)), default=0.0)


def physical_screen(
    params: Parameters | Sequence[Parameters],
    speeds_rpm: Sequence[float] | np.ndarray | None = None,
    *,
    waviness: bool = True,
    gravity: bool = True,
) -> ScreenResult:
    """Screen a batch of configurations (``speeds_rpm`` default: each one's operation.speed_rpm). A
    configuration fails where its preload solve fails; with ``waviness``, where its waviness opens
    contacts under the preload or the balls cannot be solved with it (every ball solved with the races
    held at the preload's displacement, a stiffly held wheel, and the waviness frozen at
    SCREEN_INSTANTS instants of a cage revolution: a sampled check); with ``gravity``, where the
    static equilibrium under gravity fails or balls lose contact there (preload too low for the
    weight). The first reason found is reported.

    Parameters
    ----------
    params : Parameters or sequence of Parameters
        the configurations.
    speeds_rpm : sequence of float, numpy.ndarray or None
        the wheel speed of each configuration [rpm]; None: each one's operation.speed_rpm.
    waviness : bool
        check the waviness under the preload (opened contacts, ball solves).
    gravity : bool
        check the static equilibrium under gravity (its solve, lost contacts).

    Returns
    -------
    ScreenResult
        why each failing configuration fails (by index), which of those are a lost contact, and the
        preload load distribution and static equilibrium computed on the way.
    """
    from ..bearing import bearing_force, solve_load_distribution
    from ..system import SystemModel
    from ._start import solve_static

    plist = [params] if isinstance(params, Parameters) else list(params)
    speeds = np.array([p.operation.speed_rpm for p in plist] if speeds_rpm is None else speeds_rpm, float)
    # the preload and the static equilibrium are solved with smooth races and without the imbalance, and
    # each configuration's solve is independent of the batch: one solve per distinct wheel (a Monte Carlo
    # over waviness and imbalance has one), the same result for each configuration
    first, inverse = _distinct_smooth_wheels(plist, speeds)
    pre = solve_load_distribution([plist[k] for k in first], speed_rpm=speeds[first]).isel(config=inverse)
    if "config" in pre.coords:
        pre = pre.assign_coords(config=np.arange(len(plist)))
    found: dict[int, str] = {}
    contact: set[int] = set()
    for k in np.nonzero(pre.status.values != Status.CONVERGED)[0]:
        found[int(k)] = f"the preload solve fails: {pre.status_message.values[k]}"
    wavy = [k for k in range(len(plist)) if k not in found and waviness and not plist[k].waviness.is_smooth]
    if wavy:
        rows = [(k, t) for k in wavy for t in _instants(plist[k], float(speeds[k]))]
        index = [k for k, _ in rows]
        frozen = bearing_force(
            pre.displacement.values[index],
            [plist[k] for k in index],
            speed_rpm=speeds[index],
            waviness_time=np.array([t for _, t in rows]),
        )
        # an opened contact carries no load, its friction limited by the traction it can carry
        # (docs/model.md, Friction): the criterion is the kernel's own (bearing.contact_opened)
        nominal = np.nanmean(np.minimum(pre.Q_inner.values, pre.Q_outer.values), axis=1)
        least = np.nanmin(np.minimum(frozen.Q_inner.values, frozen.Q_outer.values), axis=1)
        scale = np.asarray(frozen.load_scale.values, float)
        failed, opened = frozen.status.values != Status.CONVERGED, contact_opened(least, scale)
        # the first failing instant of each configuration gives its reason (a solve failure first)
        for r in np.flatnonzero(failed | opened):
            k, t = rows[r]
            if k in found:
                continue
            p = plist[k]
            if failed[r]:
                found[k] = (
                    f"the waviness is too large for the contacts: with the races held at the preload and the "
                    f"waviness frozen at t = {t:.4g} s the ball equilibria fail "
                    f"({str(frozen.status_message.values[r]).split(':')[0]}); "
                    f"its largest amplitude is {_largest_amplitude(p):.3g} m; lower the waviness or raise "
                    f"operation.preload (= {p.operation.preload:g} N)"
                )
            else:
                found[k] = (
                    f"the waviness opens contacts under the preload: with the races held at the preload "
                    f"and the waviness frozen at t = {t:.4g} s the least contact load is {least[r]:.3g} N "
                    f"(smooth: {nominal[k]:.3g} N); lower the waviness or raise operation.preload "
                    f"(= {p.operation.preload:g} N)"
                )
                contact.add(k)
    static = None
    if gravity:
        systems = [SystemModel.from_parameters(plist[k]) for k in first]
        distinct = solve_static(systems, pre.displacement.values[first], speeds[first])
        static = dataclasses.replace(
            distinct,
            **{
                f: getattr(distinct, f)[inverse]
                for f in ("q", "k_lower", "k_upper", "converged", "unloaded", "residual")
            },
            reason=[distinct.reason[i] for i in inverse],
        )
        for k, p in enumerate(plist):
            if k in found:
                continue
            if not static.converged[k]:
                found[k] = f"the static equilibrium under gravity fails: {static.reason[k]}"
            elif static.unloaded[k] > 0:
                found[k] = (
                    f"{int(static.unloaded[k])} balls lose contact at the static equilibrium under gravity: "
                    f"operation.preload = {p.operation.preload:g} N is too low for the weight; raise it"
                )
                contact.add(k)
    return ScreenResult(found, contact, pre, static)

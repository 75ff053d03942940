"""Physical screening of a study's configurations before the time integration (hostile inputs):
what valid parameters can still make a run meaningless is found here, from the quasi-static
preload and the static equilibrium (cheap, batched), and reported like an invalid input."""

from __future__ import annotations

import numpy as np

from .._params import Parameters
from ._design import Design


#: Instants per cage revolution at which the waviness is frozen for the quasi-static check.
SCREEN_INSTANTS = 8
#: A contact load below this fraction of the smooth preload's counts as an opened contact.
UNLOAD_FRACTION = 0.01


def _instants(p: Parameters, speed_rpm: float) -> np.ndarray:
    from ..bearing import ball_kinematics

    cage = ball_kinematics(p.bearing, p.material, speed_rpm).cage_speed
    if cage <= 0.0:
        return np.zeros(1)
    # over one cage revolution, offset so that the instants do not fall on the ball slots
    return (np.arange(SCREEN_INSTANTS) + 0.37) * (2 * np.pi / cage) / SCREEN_INSTANTS


def screen(design: Design, *, block: int = 512) -> dict[int, str]:
    """config -> reason for every configuration that fails the screen (see ``_screen_block``), in
    blocks of ``block`` configurations so that memory stays bounded for any study size."""
    index = [c for c in range(len(design.params)) if c not in design.invalid]
    found: dict[int, str] = {}
    for first in range(0, len(index), block):
        found.update(_screen_block(design, index[first:first + block]))
    return found


def _screen_block(design: Design, index: list[int]) -> dict[int, str]:
    """config -> reason, for the configurations (not already invalid) whose preload solve or static
    equilibrium fails, whose balls lose contact at the static equilibrium under gravity (preload too
    low for the weight), or whose waviness opens contacts under the preload (the balls solved with the
    races held at the preload's displacement and the waviness frozen at SCREEN_INSTANTS instants of
    a cage revolution: a sampled check)."""
    from ..bearing import bearing_force, solve_load_distribution
    from ..dynamics import static_equilibrium
    from ..system import SystemModel

    if not index:
        return {}
    plist = [design.params[c] for c in index]
    speeds = np.array([p.operation.speed_rpm for p in plist])
    pre = solve_load_distribution(plist, speed_rpm=speeds)
    found: dict[int, str] = {}
    for k, c in enumerate(index):
        if pre.status.values[k] != 0:
            found[c] = f"the preload solve fails: {pre.status_message.values[k]}"
    # waviness that opens contacts: every ball solved with the races held at the preload's
    # displacement (a stiffly held wheel: a free race would just follow a low-order pattern) and the
    # waviness frozen at instants over a cage revolution, one batched evaluation
    wavy = [k for k, c in enumerate(index) if c not in found and not plist[k].waviness.is_smooth]
    if wavy:
        rows = [(k, t) for k in wavy for t in _instants(plist[k], float(speeds[k]))]
        held = pre.displacement.values[[k for k, _ in rows]]
        frozen = bearing_force(held, [plist[k] for k, _ in rows], speed_rpm=speeds[[k for k, _ in rows]],
                               waviness_time=np.array([t for _, t in rows]))
        # the least contact load against the smooth preload's: at speed an opened inner contact
        # keeps a small load (the raceway-control friction of Eqs. 20-21 acts on it too), so a
        # contact counts as opened once its load falls below UNLOAD_FRACTION of the smooth one
        nominal = np.nanmean(np.minimum(pre.Q_inner.values, pre.Q_outer.values), axis=1)
        least = np.nanmin(np.minimum(frozen.Q_inner.values, frozen.Q_outer.values), axis=1)
        for (k, t), status, q_min in zip(rows, frozen.status.values, least):
            c = index[k]
            if c not in found and (status != 0 or not q_min >= UNLOAD_FRACTION * nominal[k]):
                found[c] = (f"the waviness opens contacts under the preload: with the races held at the preload "
                            f"and the waviness frozen at t = {t:.4g} s the least contact load is {q_min:.3g} N "
                            f"(smooth: {nominal[k]:.3g} N); lower the waviness or raise operation.preload "
                            f"(= {plist[k].operation.preload:g} N)")
    ok = [k for k, c in enumerate(index) if c not in found]
    if ok:
        systems = [SystemModel.from_parameters(plist[k]) for k in ok]
        _, _, _, converged, unloaded = static_equilibrium(systems, pre.displacement.values[ok], speeds[ok])
        for j, k in enumerate(ok):
            c = index[k]
            if not converged[j]:
                found[c] = "the static equilibrium under gravity fails (the bearings cannot carry the weight)"
            elif unloaded[j] > 0:
                found[c] = (f"{int(unloaded[j])} balls lose contact at the static equilibrium under gravity: "
                            f"operation.preload = {plist[k].operation.preload:g} N is too low for the weight; raise it")
    return found

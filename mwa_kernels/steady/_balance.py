"""Steady quasi-periodic response of the wheel by harmonic balance on the torus (theta_c, theta_o), and
(theta_c, theta_o, theta_s) with ball waviness.

The unknowns are the torus harmonics q = sum Q_abs e^{i (a theta_c + b theta_o + s theta_s)},
|a|, |b| <= H, |s| <= S (_lattice.py; S = 0 without ball waviness: the 2-torus), real q:
Q_{-a,-b,-s} = conj(Q_abs); d/dt = i w_abs with w_abs = a omega_c + b omega_o + s omega_s
(omega_o = Omega - omega_c, omega_s the ball spin of the kinematics, docs/model.md sections 1 and 14).
Per harmonic the equations of motion (paper Eq. 32) read
R_abs = [-w^2 M + i w (C1 + Omega G) + K1] Q_abs - F_abs = 0, with F = F_b + F_e + F_g: the bearing load
F_b (Eqs. 28-31: T_L^T f(u_L) + T_U^T f(u_U) on the flywheel, the opposite on the spindle) sampled on
the N x N (x N_s) torus grid (_torus.py, one kernel evaluation per grid point and bearing) and FFT'd,
the imbalance F_e (Eqs. 2-3, 36) at (1, 1, 0) and (-1, -1, 0), the weight F_g at (0, 0, 0).

Newton with the mean stiffness: the Jacobian is block diagonal per harmonic, J_abs = D_abs + K_B with
K_B = bearing_stiffness_blocks(mean K_L, mean K_U) (Eqs. 43-45, the means over the grid of each
bearing's 5x5 stiffness), and dQ_abs = -J_abs^{-1} R_abs; by default refined to the exact Newton step
(_krylov.py). The start is the static equilibrium under gravity plus the linear imbalance response
(dynamics.static_equilibrium, steady_start); the first step adds the linear response to the blocked
waviness force. A configuration stops iterating when max |dQ| <= tolerance * max |Q_abs|, both over the
kept harmonics and DOFs except the static (0, 0, 0) one (the mean deflection is 100-1000 times the
vibration and would hide its error), or when max |dQ| <= ABSOLUTE_FLOOR (a nearly smooth wheel, whose
vibration is at the round-off).

A batch is solved in two groups: the configurations without ball waviness on the 2-torus (S = 0, the
computation of a batch without ball waviness, unchanged), those with it on the 3-torus (their own H, from
the lines their sources can make, and S); each result is stored in the batch's common harmonic layout
(the largest H, S), with the harmonics a configuration did not keep at zero (``SteadyState.config_harmonics``
says which it kept). A configuration without ball waviness has no s != 0 harmonic: nothing in it depends
on theta_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import InputError
from .._params import Parameters
from .._runtime import ensure_runtime
from .._status import Status
from ..bearing import rpm_to_rad_s, solve_load_distribution
from ..dynamics import MEMORY_BUDGET, static_equilibrium
from ..kernels import _layout as L
from ..system import FLYWHEEL, SPINDLE, WHEEL_LAYOUT, SystemModel, common_layout
from ._krylov import KRYLOV_RESTART, newton_step
from ._lattice import (
    choose_grid,
    choose_harmonics,
    choose_spin_grid,
    choose_spin_harmonics,
    has_ball_waviness,
    reachable_part,
    required_harmonics,
    torus_harmonics,
)
from ._torus import TorusBearings

#: Default ``tolerance`` of the harmonic balance: the last Newton change relative to the largest vibration
#: harmonic (see MAX_TOLERANCE).
DEFAULT_BALANCE_TOLERANCE = 1e-6
#: Largest ``tolerance``: the iteration stops when the last change is at most tolerance x the largest
#: vibration harmonic, and that change bounds what is still wrong in every line, the weak ones included.
#: Lines are read down to 60 dB below the largest (1e-3 of it, the verification's threshold): at 1e-4
#: such a line is known to ~10 % at worst when the iteration stops, and Newton's contraction makes it
#: far better; at 1e-2 a line 40 dB down may be all error, and from 1 up a first step is taken as the
#: solution whatever it is (tolerance = 10 stops after one Newton step, lines 43 x off).
MAX_TOLERANCE = 1e-4
DEFAULT_MAX_ITERATIONS = 30
#: Kernel rows (configurations x grid points) per batch: bounds the replicated tables' memory.
MAX_ROWS = 65536
#: Largest 3-torus grid N^2 N_s of one configuration: each grid point is a kernel row of both bearings
#: (~5 kB of tables, warm starts and stiffnesses with 12 balls), so 2^18 points take ~1.5 GB.
MAX_SPIN_POINTS = 2**18
#: Largest harmonic count (2H + 1)^2 (2S + 1) of one configuration on the 3-torus: the Newton blocks
#: D_abs and their inverses are (K, 13, 13) complex each (2^15 harmonics: 90 MB each).
MAX_SPIN_HARMONICS = 2**15
#: Bytes per torus grid point and configuration beyond the kernel tables (``balance_memory``): the bearing
#: loads, stiffnesses and relative motions on the grid and their FFTs in the iteration and in the Krylov
#: step (_krylov.py), ~2 kB counted from the arrays they allocate.
POINT_WORK_BYTES = 2048
#: Bytes per kept harmonic and configuration: D_abs, its inverse and their sum with K_B (13 x 13 complex,
#: 2.7 kB each), the harmonics of the DOFs, loads and residuals (~1.8 kB).
HARMONIC_BYTES = 3 * WHEEL_LAYOUT.n_dof**2 * 16 + 1840
#: Bytes per kept harmonic of the one configuration in its Krylov step: GMRES's basis of KRYLOV_RESTART
#: vectors of 13 K complex unknowns and its work vectors.
KRYLOV_BYTES = (KRYLOV_RESTART + 5) * WHEEL_LAYOUT.n_dof * 16
#: max |dQ| [m, rad] below which a configuration counts as converged whatever its vibration: the ball
#: solves' round-off (1e-12 of the load scale over a bearing stiffness ~1e8 N/m is ~1e-18 m).
ABSOLUTE_FLOOR = 1e-15


@dataclass
class SteadyState:
    """Harmonic-balance result of a batch (two-sided torus harmonics,
    signal = sum X e^{i(a theta_c + b theta_o + s theta_s)}).

    ``cage_harmonic`` a, ``race_harmonic`` b, ``spin_harmonic`` s (K,): the harmonics of the batch's
    layout, the orders in the cage angle theta_c, the outer race's angle relative to the cage theta_o
    and the ball spin angle theta_s; |a|, |b| <= ``harmonics`` H, |s| <= ``spin_harmonics`` S (0 without
    ball waviness), ascending a, b, s; ``frequency`` (n, K)
    w_abs / 2 pi [Hz] (signed); ``dofs`` (n, K, 13) Q_abs [m, rad]; ``bearing`` (n, K, 5) the harmonics of
    f_L + f_U on the flywheel [N, N m]; ``interface`` (n, K, 5) those of the interface loads [N, N m];
    ``floor`` (n, 10) the convergence floor per channel (bearing then interface: the largest change of any
    harmonic in the last iteration, plus 1e-12 of the largest harmonic); ``status`` (n,) ``Status`` codes;
    ``iterations`` (n,); ``change`` (n,) the last max |dQ| / max |Q|; ``grid`` N and ``spin_grid`` N_s
    (1: the 2-torus), the largest of the batch; per configuration the H, N, S and N_s it was solved with
    (``config_harmonics``, ``config_grid``, ``config_spin_harmonics``, ``config_spin_grid``, (n,) each:
    its harmonics beyond them are zero, not solved for).
    """

    cage_harmonic: np.ndarray
    race_harmonic: np.ndarray
    frequency: np.ndarray
    dofs: np.ndarray
    bearing: np.ndarray
    interface: np.ndarray
    floor: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    change: np.ndarray
    balls_lost_contact: np.ndarray
    harmonics: int
    grid: int
    spin_harmonic: np.ndarray
    spin_harmonics: int
    spin_grid: int
    config_harmonics: np.ndarray
    config_grid: np.ndarray
    config_spin_harmonics: np.ndarray
    config_spin_grid: np.ndarray

    def index(self, a: int, b: int, s: int = 0) -> int:
        """Position of harmonic (a, b, s) in the K axis (ValueError when it is not kept)."""
        h, k = self.harmonics, self.spin_harmonics
        if abs(a) > h or abs(b) > h or abs(s) > k:
            raise InputError(
                f"harmonic ({a}, {b}, {s}) is not kept: |a|, |b| must be <= harmonics = {h}, "
                f"|s| <= spin_harmonics = {k}"
            )
        return ((a + h) * (2 * h + 1) + (b + h)) * (2 * k + 1) + (s + k)

    def kept(self, a: int, b: int, s: int = 0) -> np.ndarray:
        """(n,) True where the configuration solved for harmonic (a, b, s) (within its own H and S)."""
        return (
            (abs(a) <= self.config_harmonics)
            & (abs(b) <= self.config_harmonics)
            & (abs(s) <= self.config_spin_harmonics)
        )


def _check(name, value, low, kind=int):
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(value)
        or value < low
        or (kind is int and float(value) != int(value))
    ):
        raise InputError(
            f"{name} = {value!r} is out of range: must be {'an integer' if kind is int else 'a number'} >= {low}"
        )
    return kind(value)


def harmonic_balance(
    params: Parameters | list[Parameters],
    *,
    speed_rpm=None,
    harmonics: int | None = None,
    grid: int | None = None,
    spin_harmonics: int | None = None,
    spin_grid: int | None = None,
    lattice: np.ndarray | None = None,
    tolerance: float = DEFAULT_BALANCE_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    jacobian: str = "krylov",
    start: SteadyState | None = None,
) -> SteadyState:
    """Steady quasi-periodic response of each configuration (module docstring).

    Parameters
    ----------
    params : Parameters or list of Parameters
        The configurations (formulation, waviness phase convention and waviness as configured).
    speed_rpm : float or array (n,), optional
        Wheel speeds [rpm]; default each configuration's operation.speed_rpm.
    harmonics : int, optional
        H, the largest |a|, |b| kept; default ``choose_harmonics`` of the configurations and ``lattice``
        (per group: with and without ball waviness, module docstring).
    grid : int, optional
        N, torus grid points per race angle (> 2H); default ``choose_grid(H)`` = 4H + 1 rounded up to even.
    spin_harmonics : int, optional
        S, the largest |s| kept where a configuration has ball waviness (>= 1); default
        ``choose_spin_harmonics``. Without ball waviness S = 0 (nothing depends on the spin angle).
    spin_grid : int, optional
        N_s, grid points along the spin angle (> 2S); default ``choose_spin_grid(S)``.
    lattice : array (m, 2 or 3), optional
        Lattice points (p, q[, s]) of the lines asked for (they set the default H and S).
    tolerance : float
        Stop when max |dQ| <= tolerance * max |Q| over the vibration harmonics (module docstring).
    max_iterations : int
        Newton iterations at most; a configuration not converged by then gets Status.HB_NOT_CONVERGED.
    jacobian : {"krylov", "mean"}
        ``krylov`` (default): the exact Newton step by preconditioned GMRES (_krylov.py); ``mean``: the
        mean-stiffness step alone (cheaper per iteration, slower or no convergence where the waviness
        modulates the stiffness strongly or near a lightly damped mode).
    start : SteadyState, optional
        A solution of as many configurations in the same harmonic layout (a balance of nearby
        configurations with the same settings and lattice): each configuration's Newton iteration starts
        from its harmonics instead of the static equilibrium and the linear imbalance response (one where
        they are not finite starts as without). For a change of the waviness or the imbalance at the same
        preload: from such a neighbour's solution the first exact Newton step is the linearised response to
        the change, and the solve takes about half the iterations (2 against 4 on the identification's
        wheel). Not shown to help where the preload changes too: in one trial (the identification's 11
        speeds, the preload 0.2 % and some amplitudes 12 % from the start's) it took 100 s against 60 s
        cold (the mean deflection, the (0, 0) harmonic, moves with the preload by more than the vibration:
        a likely reason, not measured).

    Returns
    -------
    SteadyState
        Harmonics of the DOFs and the channels, the status per configuration (``Status`` codes).

    Raises
    ------
    ValueError
        a setting out of range, or a 3-torus grid (ball waviness) larger than MAX_SPIN_POINTS or
        harmonics more than MAX_SPIN_HARMONICS per configuration (checked before any work).
    """
    plist = [params] if isinstance(params, Parameters) else list(params)
    if jacobian not in ("krylov", "mean"):
        raise InputError(f"jacobian = {jacobian!r} is not valid: must be 'krylov' or 'mean'")
    if not plist:
        raise InputError("params is empty: must be one or more Parameters")
    speeds = np.broadcast_to(
        np.asarray([p.operation.speed_rpm for p in plist] if speed_rpm is None else speed_rpm, float), (len(plist),)
    ).copy()
    plist = [p.with_values("operation", speed_rpm=float(s)) for p, s in zip(plist, speeds)]
    distinct = [SystemModel.from_parameters(p) for p in {p.structure: p for p in plist}.values()]
    for system in distinct:
        system.check_time_domain("the harmonic balance")
    common_layout(distinct)
    _check("tolerance", tolerance, 0.0, float)
    if tolerance > MAX_TOLERANCE:
        raise InputError(
            f"tolerance = {tolerance!r} is out of range: must be <= {MAX_TOLERANCE:g} (MAX_TOLERANCE: the last "
            "change, relative to the largest harmonic, bounds the error of the weak lines)"
        )
    max_iterations = _check("max_iterations", max_iterations, 1)
    groups = balance_plan(
        plist, harmonics=harmonics, grid=grid, spin_harmonics=spin_harmonics, spin_grid=spin_grid, lattice=lattice
    )
    _check_start(start, len(plist), groups)
    parts = []
    for members, h, n_grid, k, n_spin in groups:
        per_batch = max(1, MAX_ROWS // (n_grid * n_grid * n_spin))
        for first in range(0, members.size, per_batch):
            chunk = members[first : first + per_batch]
            solved = _solve(
                [plist[i] for i in chunk],
                speeds[chunk],
                h,
                n_grid,
                k,
                n_spin,
                tolerance,
                max_iterations,
                jacobian,
                None if start is None else start.dofs[chunk],
            )
            parts.append((chunk, solved))
    fields = ("frequency", "dofs", "bearing", "interface", "floor", "status", "iterations", "change")
    fields += ("balls_lost_contact", "config_harmonics", "config_grid", "config_spin_harmonics", "config_spin_grid")
    if len(groups) == 1:  # one layout: the parts are in the batch's order
        joined = {f: np.concatenate([getattr(p, f) for _, p in parts]) for f in fields}
        first = parts[0][1]
        return SteadyState(
            cage_harmonic=first.cage_harmonic,
            race_harmonic=first.race_harmonic,
            spin_harmonic=first.spin_harmonic,
            harmonics=first.harmonics,
            grid=first.grid,
            spin_harmonics=first.spin_harmonics,
            spin_grid=first.spin_grid,
            **joined,
        )
    return _joined(parts, plist, speeds, max(g[1] for g in groups), max(g[3] for g in groups), fields)


def balance_plan(
    params: list[Parameters],
    *,
    harmonics: int | None = None,
    grid: int | None = None,
    spin_harmonics: int | None = None,
    spin_grid: int | None = None,
    lattice: np.ndarray | None = None,
) -> list[tuple[np.ndarray, int, int, int, int]]:
    """How ``harmonic_balance`` solves the configurations ``params`` (its arguments as there), every
    setting checked before any work: the groups (members, H, N, S, N_s), one without ball waviness
    (2-torus) and one with it (3-torus, module docstring).

    Parameters
    ----------
    params : list of Parameters
        the configurations, each at its speed.
    harmonics, grid, spin_harmonics, spin_grid : int, optional
        H, N, S, N_s as given to ``harmonic_balance`` (None: the default rule).
    lattice : numpy.ndarray, optional
        (m, 2 or 3) lattice points of the lines asked for.

    Returns
    -------
    list of tuple
        (members (indices into ``params``), H, N, S, N_s) per group.

    Raises
    ------
    ValueError
        a setting out of range; a given H below the extent of the lines asked for and of the sources'
        first-order lines (``required_harmonics``: those would not be solved for, or their force left
        out); a 3-torus beyond MAX_SPIN_POINTS or MAX_SPIN_HARMONICS; a batch whose memory
        (``balance_memory``) exceeds MEMORY_BUDGET. Each message names the settings and their values.
    """
    h_given = _check("harmonics", harmonics, 1)
    s_given = _check("spin_harmonics", spin_harmonics, 1)
    ball = np.array([has_ball_waviness(p) for p in params])
    groups = []  # (members, H, N, S, N_s)
    for members in (np.flatnonzero(~ball), np.flatnonzero(ball)):
        if not members.size:
            continue
        group = [params[i] for i in members]
        spin = bool(ball[members[0]])
        asked = reachable_part(lattice, group) if spin else lattice
        if h_given is not None and lattice is not None:
            need = required_harmonics(group, asked)
            if h_given < need:
                raise InputError(
                    f"harmonics = {h_given} is out of range: must be >= {need}, the largest torus order |a|, |b| "
                    "of the lines asked for and of the configurations' first-order source lines (below it those "
                    "lines are not solved for and the sources' force is left out); the default rule (harmonics "
                    f"not given) takes {choose_harmonics(group, asked)}"
                )
        h = h_given or choose_harmonics(group, asked)
        n_grid = _check("grid", grid, 2 * h + 1) or choose_grid(h)
        k, n_spin = 0, 1
        if spin:
            k = s_given or choose_spin_harmonics(group, asked)
            n_spin = _check("spin_grid", spin_grid, 2 * k + 1) or choose_spin_grid(k)
            _check_spin_size(h, n_grid, k, n_spin, h_given, grid, s_given, spin_grid)
        batch = min(members.size, max(1, MAX_ROWS // (n_grid * n_grid * n_spin)))
        need = balance_memory(group, batch, h, n_grid, k, n_spin)
        if need > MEMORY_BUDGET:
            told = _told(
                (("harmonics", h, h_given), ("grid", n_grid, grid))
                + ((("spin_harmonics", k, s_given), ("spin_grid", n_spin, spin_grid)) if spin else ())
            )
            raise InputError(
                f"harmonic balance: {told} need about {need / 2**30:.3g} GiB for a batch of {batch} "
                f"configuration{'s' if batch > 1 else ''} ({n_grid * n_grid * n_spin} torus grid points and "
                f"{(2 * h + 1) ** 2 * (2 * k + 1)} harmonics each): more than the memory budget of "
                f"{MEMORY_BUDGET / 2**30:g} GiB (MEMORY_BUDGET); lower harmonics or grid"
            )
        groups.append((members, h, n_grid, k, n_spin))
    return groups


def _told(settings) -> str:
    """'harmonics = 40, grid = 162 (the default rule)': each setting, and which were given."""
    return ", ".join(
        f"{name} = {value}" + ("" if given is not None else " (the default rule)") for name, value, given in settings
    )


def balance_memory(
    params: list[Parameters], batch: int, harmonics: int, grid: int, spin_harmonics: int = 0, spin_grid: int = 1
) -> int:
    """Estimated peak memory [bytes] of one batch of ``batch`` configurations like ``params`` in the harmonic
    balance at H, N, S, N_s: the kernel tables of both bearings at every grid point (TorusBearings: one
    row per configuration and point, sized by the balls and the most harmonics on a surface) and the work
    on the grid (POINT_WORK_BYTES), the Newton blocks per kept harmonic (HARMONIC_BYTES) and one
    configuration's Krylov step (KRYLOV_BYTES).

    Parameters
    ----------
    params : list of Parameters
        configurations of the batch (their largest ball count and harmonic count size the tables).
    batch : int
        configurations solved together.
    harmonics, grid, spin_harmonics, spin_grid : int
        H, N, S, N_s.

    Returns
    -------
    int
        bytes.
    """
    n_balls = max(p.bearing.n_balls for p in params)
    n_harm = max(1, max(p.waviness.max_harmonics() for p in params))
    own = n_balls if any(any(p.waviness.balls) for p in params) else 0
    # TorusBearings (_torus.py): the table row, the harmonic table, the ball phases, two bearings' warm
    # starts and the ball outputs, 8 bytes each
    row = 8 * (L.N_SLOTS + (L.BALL_OWN + own) * n_harm * 3 + n_balls * (L.N_PER_BALL + 2 * L.N_WARM + L.N_BALL_OUTPUTS))
    points = grid * grid * spin_grid
    count = (2 * harmonics + 1) ** 2 * (2 * spin_harmonics + 1)
    # the Newton blocks grow with the square of the coordinates, the Krylov basis with their number: a
    # mounting structure's coordinates (docs/model.md section 17) scale the wheel's 13
    scale = max(_n_dof(p) for p in {p.structure: p for p in params}.values()) / WHEEL_LAYOUT.n_dof
    blocks, krylov = HARMONIC_BYTES * scale**2, KRYLOV_BYTES * scale
    return int(batch * points * (row + POINT_WORK_BYTES) + batch * count * blocks + count * krylov)


def _n_dof(p: Parameters) -> int:
    """The coordinates of ``p``'s model: 13, plus its structure's."""
    return SystemModel.from_parameters(p).n_dof if p.structure.kind != "rigid" else WHEEL_LAYOUT.n_dof


def _check_spin_size(h, n_grid, k, n_spin, h_given, grid, s_given, spin_grid):
    """InputError before any work where one configuration's 3-torus would not fit (MAX_SPIN_POINTS,
    MAX_SPIN_HARMONICS), naming the settings that set it."""
    points, count = n_grid * n_grid * n_spin, (2 * h + 1) ** 2 * (2 * k + 1)
    if points <= MAX_SPIN_POINTS and count <= MAX_SPIN_HARMONICS:
        return
    told = ", ".join(
        f"{name} = {value}"
        for name, value, given in (
            ("harmonics", h, h_given),
            ("grid", n_grid, grid),
            ("spin_harmonics", k, s_given),
            ("spin_grid", n_spin, spin_grid),
        )
        if given is not None
    )
    raise InputError(
        f"harmonic balance with ball waviness: harmonics = {h}, grid = {n_grid}, spin_harmonics = {k}, "
        f"spin_grid = {n_spin} ({'given: ' + told if told else 'the defaults'}) make a 3-torus of {points} grid "
        f"points and {count} harmonics per configuration: must be <= {MAX_SPIN_POINTS} points and "
        f"<= {MAX_SPIN_HARMONICS} harmonics. With race waviness as well H follows the race orders "
        f"(3 N_b + 1 and more): lower [harmonic_balance] harmonics (and grid), or spin_harmonics and "
        f'spin_grid, or use analysis = "response" for these configurations'
    )


def _frequency(plist, speeds, a, b, s):
    """w_abs / 2 pi (n, K) [Hz] of harmonics (a, b, s) (module docstring)."""
    from ..bearing import ball_kinematics

    kin = [ball_kinematics(p.bearing, p.material, v) for p, v in zip(plist, speeds)]
    omega_c = np.array([k.cage_speed_rad_s for k in kin])
    omega = np.array([rpm_to_rad_s(v) for v in speeds])
    w = a[None, :] * omega_c[:, None] + b[None, :] * (omega - omega_c)[:, None]
    if np.any(s != 0):
        w = w + s[None, :] * np.array([k.spin_speed_rad_s for k in kin])[:, None]
    return w


def _joined(parts, plist, speeds, h, k, fields) -> SteadyState:
    """The parts' results in the common layout |a|, |b| <= h, |s| <= k (module docstring)."""
    n = len(plist)
    a, b, s = torus_harmonics(h, 2 * h + 1, k, 2 * k + 1)
    out = {"frequency": _frequency(plist, speeds, a, b, s) / (2 * math.pi)}
    n_dof = parts[0][1].dofs.shape[2]  # the batch's one state layout (the wheel's, or on its structure)
    for name, shape in (("dofs", n_dof), ("bearing", 5), ("interface", 5)):
        out[name] = np.zeros((n, a.size, shape), complex)
    for chunk, part in parts:
        where = ((part.cage_harmonic + h) * (2 * h + 1) + (part.race_harmonic + h)) * (2 * k + 1) + (
            part.spin_harmonic + k
        )
        for name in ("dofs", "bearing", "interface"):
            out[name][np.ix_(chunk, where)] = getattr(part, name)
            out[name][chunk[part.status != Status.CONVERGED]] = np.nan
    for name in fields:
        if name not in out:
            first = getattr(parts[0][1], name)
            out[name] = np.zeros((n,) + first.shape[1:], first.dtype)
            for chunk, part in parts:
                out[name][chunk] = getattr(part, name)
    grid = max(int(p.grid) for _, p in parts)
    spin_grid = max(int(p.spin_grid) for _, p in parts)
    return SteadyState(
        cage_harmonic=a,
        race_harmonic=b,
        spin_harmonic=s,
        harmonics=h,
        grid=grid,
        spin_harmonics=k,
        spin_grid=spin_grid,
        **out,
    )


def _check_start(start, n: int, groups) -> None:
    """``start`` (harmonic_balance's) checked against the batch: as many configurations, one layout, the
    batch's (before any work)."""
    if start is None:
        return
    if not isinstance(start, SteadyState):
        raise InputError(f"start = {type(start).__name__} is not valid: must be a SteadyState (harmonic_balance's)")
    if start.dofs.shape[0] != n:
        raise InputError(f"start has {start.dofs.shape[0]} configurations: must have the batch's {n}")
    layouts = {(h, n_grid, k, n_spin) for _, h, n_grid, k, n_spin in groups}
    own = (start.harmonics, start.grid, start.spin_harmonics, start.spin_grid)
    if len(layouts) != 1 or own not in layouts:
        raise InputError(
            f"start's layout (H, N, S, N_s) = {own} is not valid: must be the batch's {sorted(layouts)} "
            "(one layout: the same settings and lattice as the balance it came from)"
        )


def _solve(plist, speeds, h, n_grid, k, n_spin, tolerance, max_iterations, jacobian, start=None) -> SteadyState:
    runtime = ensure_runtime()
    a, b, s_spin = torus_harmonics(h, n_grid, k, n_spin)
    n, k_count = len(plist), a.size
    shape = (n_grid, n_grid) if n_spin == 1 else (n_grid, n_grid, n_spin)  # the torus grid's axes
    points = n_grid * n_grid * n_spin
    axes = tuple(range(1, len(shape) + 1))
    systems = [SystemModel.from_parameters(p) for p in plist]
    n_dof = common_layout(systems).n_dof  # the wheel's 13, or with its structure's coordinates
    pre = solve_load_distribution(plist, speed_rpm=speeds)
    status = pre.status.values.astype(np.int32)
    u_o = pre.displacement.values
    q_static, k_l, k_u, static_ok, _ = static_equilibrium(systems, u_o, speeds)
    status[(status == Status.CONVERGED) & ~static_ok] = Status.STATIC_FAILED
    w = _frequency(plist, speeds, a, b, s_spin)  # (n, K) [rad/s]
    omega = np.array([rpm_to_rad_s(s) for s in speeds])
    mass = np.array([s.mass for s in systems])
    damping = np.array([s.damping + om * s.gyroscopic for s, om in zip(systems, omega)])
    k1 = np.array([s.stiffness for s in systems])
    dynamic = (
        -(w[..., None, None] ** 2) * mass[:, None] + 1j * w[..., None, None] * damping[:, None] + k1[:, None]
    )  # D_abs (n, K, n_dof, n_dof)
    external = np.zeros((n, k_count, n_dof), complex)
    zero, one, minus = (int(np.flatnonzero((a == x) & (b == x) & (s_spin == 0))[0]) for x in (0, 1, -1))
    # a free structure floats: its mean (0, 0, 0) harmonic is held in the 5 rigid motions, which nothing
    # loads there (SystemModel.rigid_anchor)
    dynamic[:, zero] += np.array([s.rigid_anchor() for s in systems])
    external[:, zero] = [s.gravity_load() for s in systems]
    for i, (s, om) in enumerate(zip(systems, omega)):
        fe = s.imbalance_amplitude(om)  # F_e = Re(F e^{i Omega t}) = F/2 e^{i..} + conj(F)/2 e^{-i..}
        external[i, one] += fe / 2
        external[i, minus] += np.conj(fe) / 2
    # start: static equilibrium plus the linear imbalance response (dynamics.steady_start)
    q = np.zeros((n, k_count, n_dof), complex)
    q[:, zero] = q_static
    for i, s in enumerate(systems):
        jac = dynamic[i, one] + s.bearing_stiffness_blocks(k_l[i], k_u[i])
        if status[i] == Status.CONVERGED:
            x = np.linalg.solve(jac, 2 * external[i, one])
            q[i, one], q[i, minus] = x / 2, np.conj(x) / 2
    if start is not None:  # a neighbour's solution (harmonic_balance's start)
        warm = np.isfinite(start).all(axis=(1, 2))
        q[warm] = start[warm]
    t_l, t_u = np.array([s.lower for s in systems]), np.array([s.upper for s in systems])
    torus = TorusBearings(plist, speeds, n_grid, runtime.dtype, runtime.precision, spin_grid=n_spin)
    bins = ((a % n_grid) * n_grid + (b % n_grid)) * n_spin + (s_spin % n_spin)
    vib = np.ones(k_count, bool)
    vib[zero] = False
    active = status == Status.CONVERGED
    iterations = np.zeros(n, np.int32)
    change = np.full(n, np.nan)
    lost = np.zeros(n, np.int64)
    bearing_h = np.zeros((n, k_count, 5), complex)
    last_dq = np.zeros((n, k_count, n_dof), complex)
    last_df = np.zeros((n, k_count, 5), complex)
    for it in range(max_iterations):
        if not active.any():
            break
        spectrum = np.zeros((n, points, 5), complex)
        spectrum[:, bins] = q[..., FLYWHEEL] - q[..., SPINDLE]  # the bearings see the relative motion only
        rel = (np.fft.ifftn(spectrum.reshape(n, *shape, 5), axes=axes).real * points).reshape(n, -1, 5)
        # matmul rather than einsum throughout: einsum does not use BLAS for these batched products
        u_lower = rel @ t_l.transpose(0, 2, 1) + u_o[:, None]  # Eqs. 25-26
        u_upper = rel @ t_u.transpose(0, 2, 1) + u_o[:, None]
        (f_l, f_u), (kl, ku), bad, lost_now = torus.evaluate(u_lower, u_upper)
        lost = np.maximum(lost, lost_now)
        fb = f_l @ t_l + f_u @ t_u  # Eqs. 28-29
        fb_hat = np.fft.fftn(fb.reshape(n, *shape, 5), axes=axes).reshape(n, -1, 5)[:, bins] / points
        force = external.copy()
        force[..., FLYWHEEL] += fb_hat
        force[..., SPINDLE] -= fb_hat
        residual = (dynamic @ q[..., None])[..., 0] - force
        k_b = np.array([s.bearing_stiffness_blocks(x, y) for s, x, y in zip(systems, kl.mean(axis=1), ku.mean(axis=1))])
        inverse = np.linalg.inv(dynamic + k_b[:, None])  # the mean-stiffness step, and GMRES's preconditioner
        dq = -(inverse @ residual[..., None])[..., 0]
        if jacobian == "krylov":  # the exact Newton step, from the mean-stiffness one (_krylov.py)
            for i in np.flatnonzero(active & np.isfinite(dq).all(axis=(1, 2))):
                dq[i], _ = newton_step(
                    dynamic[i], inverse[i], kl[i], ku[i], t_l[i], t_u[i], residual[i], bins, n_grid, dq[i], n_spin
                )
        finite = np.isfinite(dq).all(axis=(1, 2)) & np.isfinite(fb_hat).all(axis=(1, 2))
        failed = active & (bad != Status.CONVERGED)
        status[failed] = bad[failed]
        status[active & ~finite] = Status.HB_NOT_CONVERGED
        step = active & (status == Status.CONVERGED)
        q[step] += dq[step]
        last_dq[step] = dq[step]
        # the bearing load at the updated Q, to first order: f_L + f_U - K_fw (dq_fw - dq_s) (Eqs. 43-45)
        k_fw = k_b[:, FLYWHEEL, FLYWHEEL]
        d_force = -np.einsum("cij,ckj->cki", k_fw, dq[..., FLYWHEEL] - dq[..., SPINDLE])
        bearing_h[step] = fb_hat[step] + d_force[step]
        last_df[step] = d_force[step]
        size = np.abs(q[:, vib]).max(axis=(1, 2))
        change[step] = (np.abs(dq[:, vib]).max(axis=(1, 2)) / np.where(size > 0, size, 1.0))[step]
        iterations[step] = it + 1
        # converged: relative to the vibration, or at the round-off of the ball solves (ABSOLUTE_FLOOR)
        small = np.abs(dq[:, vib]).max(axis=(1, 2)) <= ABSOLUTE_FLOOR
        active = step & ~((change <= tolerance) | small)
    status[active] = Status.HB_NOT_CONVERGED
    all_balls = 2 * np.array([p.bearing.n_balls for p in plist])
    status[(status == Status.CONVERGED) & (lost >= all_balls)] = Status.CONTACT_LOST
    a_k = np.array([s.interface_matrices()[0] for s in systems])
    a_c = np.array([s.interface_matrices()[1] for s in systems])
    interface = np.einsum("cij,ckj->cki", a_k, q) + 1j * w[..., None] * np.einsum("cij,ckj->cki", a_c, q)
    # convergence floor per channel: the largest change of any harmonic in the last iteration
    d_interface = np.einsum("cij,ckj->cki", a_k, last_dq) + 1j * w[..., None] * np.einsum("cij,ckj->cki", a_c, last_dq)
    floor = np.concatenate([np.abs(last_df).max(axis=1), np.abs(d_interface).max(axis=1)], axis=1)
    floor += 1e-12 * np.abs(np.concatenate([bearing_h[:, vib], interface[:, vib]], axis=2)).max(axis=1)
    bad = status != Status.CONVERGED
    for arr in (q, bearing_h, interface):
        arr[bad] = np.nan
    floor[bad] = np.nan
    return SteadyState(
        cage_harmonic=a,
        race_harmonic=b,
        spin_harmonic=s_spin,
        frequency=w / (2 * math.pi),
        dofs=q,
        bearing=bearing_h,
        interface=interface,
        floor=floor,
        status=status,
        iterations=iterations,
        change=change,
        balls_lost_contact=lost,
        harmonics=h,
        grid=n_grid,
        spin_harmonics=k,
        spin_grid=n_spin,
        config_harmonics=np.full(n, h),
        config_grid=np.full(n, n_grid),
        config_spin_harmonics=np.full(n, k),
        config_spin_grid=np.full(n, n_spin),
    )

"""First-order line gains of the waviness: the linearised wheel driven by the blocked waviness force.

About the static equilibrium under gravity q_s (dynamics.static_equilibrium), one harmonic
A cos(n x + psi) (docs/model.md section 3, paper Eqs. 6-11; x the surface's angle in the configuration's
phase convention) perturbs the bearing force, at first order in A, by the blocked force F_blk: the
force with the races held at q_s and the waviness running, minus the smooth force. A race harmonic's
lives on the torus (theta_c, theta_o), a ball harmonic's (the shared ``ball`` surface, every ball alike)
on (theta_c, theta_s): with the races held, nothing in it turns with the outer race (_torus.py). It is
found there by a central difference in A. The selection rules (bearing/_selection.py) say which torus
frequencies that difference holds (on the paper's wheel one pair +-k per harmonic), so it is sampled on
the fewest points that resolve them, M points on a closed line through the torus (``line_sampling``: the
M-point DFT gives each predicted frequency a bin of its own), with spare bins as a check: a harmonic whose
spare bins hold more than SAMPLING_TOLERANCE of the largest predicted coefficient (the selection rules do
not hold for it: balls of different sizes) is computed again on an N x N (N x N_s) grid and FFT'd.
The wheel linearised at q_s answers each torus harmonic with
Q_abs = (D_abs + K_B)^{-1} [F_blk,abs; -F_blk,abs; 0] (paper Eq. 32 with Eqs. 43-45, K_B the static
bearing stiffness, D_abs as in _balance.py); the channels are f_L + f_U = F_blk - K_fw (Q_fw - Q_s) and
the interface loads (A_K + i w A_C) Q.

A line (positive frequency) then carries G A e^{i s psi}: G the complex gain per unit amplitude
[N/m, N m/m], s = +1 or -1 the line's phase sign (whether the line comes from e^{+i psi} or e^{-i psi}
of the harmonic). Both are measured: G from psi = 0, s from psi = pi / 2 (G e^{i s pi/2} = i s G).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._errors import InputError
from .._params import Harmonic, Parameters, Waviness
from .._runtime import ensure_runtime
from .._status import Status
from ..bearing import ball_kinematics, rpm_to_rad_s, solve_load_distribution
from ..dynamics import static_equilibrium
from ..system import FLYWHEEL, SPINDLE, SystemModel
from ._torus import TorusBearings

RACE_SURFACES = tuple(s for s in Waviness.SURFACES if s != "ball")
#: The surfaces with gains: the races and the shared ball surface (every ball the same harmonic).
GAIN_SURFACES = (*RACE_SURFACES, "ball")
#: Amplitude of the central difference [m]: the blocked force's cubic term is (A / delta)^2 ~ 1e-6 of
#: its linear one at a contact deflection delta ~ 1 um, the kernels' round-off ~1e-12 of the preload.
DIFFERENCE_AMPLITUDE = 1e-9
#: Kernel rows (harmonic evaluations x grid points) per batch.
MAX_ROWS = 65536


def gain_grid(orders) -> int:
    """Torus grid N for waviness orders up to max(orders): a one-harmonic blocked force has its
    first-order lines at |a|, |b| <= n + 1 (bearing/_selection.py), which N >= 2 (n + 1) + 2 holds."""
    n = 2 * (int(max(orders)) + 1) + 2
    return n + (n % 2)


#: Guard of the sampled torus (``line_sampling``): every torus frequency this many cage orders or fewer
#: from a predicted one, or a ball pass (N_b cage orders) from one, and not predicted itself, falls in a
#: bin of its own, where the check sees it. Ball-to-ball differences (ball sizes) and a load that is not
#: axisymmetric are what add frequencies to a harmonic's force, and both shift its cage order: the sum over
#: the balls of a per-ball pattern modulated in azimuth.
SAMPLING_GUARD = 2
#: Bins of a sampled torus that no predicted frequency occupies, at least (the check's).
SPARE_BINS = 4
#: A sampled harmonic is kept where no free bin holds more than this of the largest predicted coefficient
#: (the mean (0, 0) included) of any harmonic at that speed; else the full grid computes it. Measured (orders
#: 1-30, 1000 and 4000 rpm): the paper's wheel's race harmonics <= 9e-12 in both conventions, its ball
#: harmonics (geometric) <= 5e-10; 0.5 um of ball-size spread 1e-4 to 2e-3 (1e-8 m: 1e-12 to 1.4e-7).
SAMPLING_TOLERANCE = 1e-9
#: The largest sampled torus tried (points); beyond it the full grid costs little more.
MAX_SAMPLES = 512


def single_harmonic(smooth: Parameters, surface: str, order: int) -> Parameters:
    """``smooth`` (no sources) with one harmonic of ``order`` on ``surface`` (the shared ball surface
    for "ball"), for the selection rules of bearing.source_patterns."""
    return smooth.replace(waviness=Waviness(**{surface: (Harmonic(int(order), DIFFERENCE_AMPLITUDE, 0.0),)}))


def _harmonic_patterns(smooth: Parameters, surface: str, order: int) -> tuple[np.ndarray, int]:
    """The per-ball patterns (rows, 4) of one harmonic (bearing.source_patterns, both signs) and the
    symmetry order. A pattern of ball sizes (a = 0, nu = 0, all zero) is the smooth wheel's, not the
    harmonic's, and its own lines are no waviness line."""
    from ..bearing import source_patterns

    patterns, symmetry = source_patterns(single_harmonic(smooth, surface, order))
    return patterns[np.any(patterns != 0, axis=1)], symmetry


def harmonic_points(smooth: Parameters, surface: str, order: int) -> np.ndarray:
    """The canonical lattice points (m, 3) (p, q, s) of the lines that one harmonic of ``order`` on ``surface``
    makes at first order about ``smooth`` (no sources): the selection rules of docs/model.md section 10
    (bearing.source_patterns and pattern_lines, the one definition)."""
    from ..bearing import pattern_lines

    return pattern_lines(*_harmonic_patterns(smooth, surface, order))


def torus_frequencies(smooth: Parameters, surface: str, order: int) -> np.ndarray:
    """The torus frequencies (k, 2) int that the harmonic's central difference can hold by the selection
    rules, both signs and the mean (0, 0), on its torus: (cage, outer race) orders for a race surface,
    (cage, spin) orders for the ball surface (module docstring). Those of its first-order lines
    (``harmonic_points``) and those of the tripled pattern: the difference's remainder, (A / delta)^2 of
    the linear term (DIFFERENCE_AMPLITUDE), is the cube of the harmonic, at e^{+-3 i (a phi_j + nu t)} as well
    as on the first-order lines."""
    from ..bearing import pattern_lines

    patterns, symmetry = _harmonic_patterns(smooth, surface, order)
    points = pattern_lines(np.concatenate([patterns, 3 * patterns]), symmetry)
    axes = [0, 2] if surface == "ball" else [0, 1]
    flat = points[:, axes]
    return np.unique(np.concatenate([[[0, 0]], flat, -flat]), axis=0)


def line_sampling(frequencies: np.ndarray, n_balls: int) -> tuple[int, int] | None:
    """The fewest torus points that resolve the torus frequencies ``frequencies`` (k, 2) and let a check
    see their neighbours: M points on the closed line theta_j = 2 pi j (1, D) / M, j = 0 .. M - 1, where a
    frequency (a, b) falls in the bin (a + D b) mod M of the M-point DFT. Every given frequency has a bin of
    its own (the DFT restricted to them is orthogonal: their coefficients are the bins exactly, where no
    other frequency is present); every frequency within SAMPLING_GUARD cage orders, or ``n_balls`` cage
    orders, of one of them falls outside their bins; and SPARE_BINS bins at least hold none of them.
    Returns (M, D), or None where no M up to MAX_SAMPLES does."""
    return _line_sampling(tuple(map(tuple, np.asarray(frequencies, int).tolist())), int(n_balls))


@functools.lru_cache(maxsize=4096)
def _line_sampling(frequencies: tuple, n_balls: int) -> tuple[int, int] | None:
    given = np.array(frequencies, int).reshape(-1, 2)
    shifts = sorted({s * e for e in (*range(1, SAMPLING_GUARD + 1), n_balls) for s in (-1, 1)})
    near = np.unique((given[:, None] + np.array([(e, 0) for e in shifts])[None]).reshape(-1, 2), axis=0)
    near = near[~(near[:, None] == given[None]).all(axis=2).any(axis=1)]
    for m in range(len(given) + SPARE_BINS, MAX_SAMPLES + 1):
        d = np.arange(m)  # every slope D at once: (frequency, D) bins
        bins = (given[:, :1] + given[:, 1:] * d) % m
        occupied = np.zeros((m, m), bool)  # (D, bin)
        occupied[np.broadcast_to(d, bins.shape), bins] = True
        distinct = occupied.sum(axis=1) == len(given)
        seen = occupied[np.broadcast_to(d, (near.shape[0], m)), (near[:, :1] + near[:, 1:] * d) % m].any(axis=0)
        good = np.flatnonzero(distinct & ~seen)
        if good.size:
            return m, int(good[0])
    return None


def _selection_sampled(smooth, speeds_rpm, cases, u_lower, u_upper, systems, points, runtime):
    """The unit-amplitude blocked force (V, H, m, 5) of each harmonic (the cases' pairs +-A) at the lattice
    points ``points`` (V, m, 3), from the fewest torus points that its selection-rule frequencies allow
    (``torus_frequencies``, ``line_sampling``), and (V, H) bool: True where the harmonic passed its check
    (no free bin above SAMPLING_TOLERANCE of the largest predicted coefficient, the mean included, of any
    harmonic at that speed; False: the caller computes it on the full grid). A lattice point outside the
    harmonic's frequencies is 0."""
    n_speeds, n_harm = speeds_rpm.size, len(cases) // 2
    wheel = smooth[0].smooth_wheel()
    out = np.zeros((n_speeds, n_harm, points.shape[1], 5), complex)
    residual, largest = np.full((n_speeds, n_harm), np.inf), np.zeros((n_speeds, n_harm))
    designs: dict = {}
    for h in range(n_harm):
        surface, order = cases[2 * h][:2]
        frequencies = torus_frequencies(wheel, surface, order)
        design = line_sampling(frequencies, wheel.bearing.n_balls)
        if design is not None:
            designs.setdefault((surface == "ball", design), []).append((h, frequencies))
    for (ball, (m, slope)), members in designs.items():
        j = np.arange(m)
        u, w = 2 * math.pi * j / m, 2 * math.pi * ((j * slope) % m) / m
        angles = (u, 0.0, w) if ball else (u, w, 0.0)
        jobs = [(v, i) for v in range(n_speeds) for h, _ in members for i in (2 * h, 2 * h + 1)]
        column = {i: k for k, i in enumerate(i for h, _ in members for i in (2 * h, 2 * h + 1))}
        samples = np.zeros((n_speeds, len(column), m, 5))
        for part, fb in _sampled(smooth, speeds_rpm, cases, jobs, u_lower, u_upper, systems, angles, runtime):
            for (v, i), f in zip(part, fb):
                samples[v, column[i]] = f
        axes = [0, 2] if ball else [0, 1]
        # the lattice points on this torus: a race harmonic has no spin order, a ball harmonic no outer one
        on_torus = points[..., 3 - axes[1]] == 0  # (V, m_l)
        lattice_bins = (points[..., axes[0]] + slope * points[..., axes[1]]) % m
        for h, frequencies in members:
            # central difference: -A is the harmonic with psi + pi; the smooth force cancels
            difference = samples[:, column[2 * h]] - samples[:, column[2 * h + 1]]
            spectrum = np.fft.fft(difference, axis=1) / (m * 2 * DIFFERENCE_AMPLITUDE)
            bins = (frequencies[:, 0] + slope * frequencies[:, 1]) % m
            free = np.setdiff1d(j, bins)
            residual[:, h] = np.abs(spectrum[:, free]).max(axis=(1, 2))
            largest[:, h] = np.abs(spectrum[:, bins]).max(axis=(1, 2))
            predicted = (points[..., axes][:, :, None] == frequencies[None, None]).all(axis=3).any(axis=2)
            value = np.take_along_axis(spectrum, lattice_bins[..., None], axis=1)  # (V, m_l, 5)
            out[:, h] = np.where((predicted & on_torus)[..., None], value, 0.0)
    passed = residual <= SAMPLING_TOLERANCE * largest.max(axis=1, keepdims=True)
    return out, passed


def _sampled(smooth, speeds_rpm, cases, jobs, u_lower, u_upper, systems, angles, runtime):
    """The blocked force F_b (Eqs. 28-29) at the torus points ``angles`` ((theta_c, theta_o, theta_s), each
    (P,) or a scalar) for each job (speed index, case index: surface, order, phase, sign of the central
    difference), in batches: yields (the batch's jobs, F_b (jobs, P, 5) [N, N m]). The speeds share the
    kernel launches (MAX_ROWS rows each); every ball starts from its smooth-wheel equilibrium at that torus
    point and speed, a waviness of DIFFERENCE_AMPLITUDE away (a Newton step or two instead of a cold start)."""
    points = int(np.size(angles[0])) if np.ndim(angles[0]) else 1
    used = sorted({v for v, _ in jobs})
    slot = {v: k for k, v in enumerate(used)}
    # the smooth wheels' ball states at every torus point, the warm start of every case at that speed
    base = TorusBearings(
        [smooth[v] for v in used], speeds_rpm[used], 1, runtime.dtype, runtime.precision, angles=angles
    )
    *_, status, _ = base.evaluate(
        np.repeat(u_lower[used][:, None], points, 1), np.repeat(u_upper[used][:, None], points, 1)
    )
    if (status != Status.CONVERGED).any():
        failed = speeds_rpm[used][status != Status.CONVERGED]
        raise RuntimeError(f"first_order_gains: a smooth ball equilibrium failed at {failed} rpm")
    warm = [b.reshape(len(used), points, *b.shape[1:]) for b in base.ball_states]
    per_batch = max(1, MAX_ROWS // points)
    for first in range(0, len(jobs), per_batch):
        part = jobs[first : first + per_batch]
        speed = np.array([v for v, _ in part])
        plist = []
        for v, i in part:
            s, n, ph, sg = cases[i]
            harmonic = Harmonic(n, DIFFERENCE_AMPLITUDE, ph + (0 if sg > 0 else math.pi))
            plist.append(smooth[v].replace(waviness=Waviness(**{s: (harmonic,)})))
        torus = TorusBearings(plist, speeds_rpm[speed], 1, runtime.dtype, runtime.precision, angles=angles)
        torus.start_from([w[[slot[v] for v in speed]].reshape(-1, *w.shape[2:]) for w in warm])
        (f_l, f_u), _, status, _ = torus.evaluate(
            np.repeat(u_lower[speed][:, None], points, 1), np.repeat(u_upper[speed][:, None], points, 1)
        )
        if (status != Status.CONVERGED).any():
            failed = sorted({float(speeds_rpm[v]) for v in speed[status != Status.CONVERGED]})
            raise RuntimeError(f"first_order_gains: a ball equilibrium failed at {failed} rpm")
        lower = np.stack([systems[v].lower for v in speed])
        upper = np.stack([systems[v].upper for v in speed])
        yield part, f_l @ lower + f_u @ upper


def _blocked(smooth, speeds_rpm, cases, jobs, u_lower, u_upper, systems, angles, shape, bins, runtime):
    """The blocked force's harmonics (jobs, m, 5) at ``bins`` (per speed: (cage bins, second angle's bins)
    of the ``shape`` grid of torus points ``angles``), one evaluation per job (``_sampled``), 2-D FFT'd."""
    points = int(np.prod(shape))
    out = np.zeros((len(jobs), bins[0][0].size, 5), complex)
    done = 0
    for part, fb in _sampled(smooth, speeds_rpm, cases, jobs, u_lower, u_upper, systems, angles, runtime):
        spectrum = np.fft.fft2(fb.reshape(len(part), *shape, 5), axes=(1, 2)) / points
        for k, (v, _) in enumerate(part):
            out[done + k] = spectrum[k, bins[v][0], bins[v][1]]
        done += len(part)
    return out


def harmonic_responses(
    params: Parameters,
    speed_rpm: float,
    harmonics: list[tuple[str, int, float]],
    lattice: np.ndarray,
    grid: int,
    *,
    per_order_grids: bool = True,
    sampling: str = "selection",
):
    """``speed_responses`` at one speed: the channel amplitudes (H, m, 10), line frequencies (m,) [Hz] and
    the harmonics computed on the full grid (H,) bool."""
    lines, frequency, full_grid = speed_responses(
        params, [speed_rpm], harmonics, lattice, grid, per_order_grids=per_order_grids, sampling=sampling
    )
    return lines[0], frequency[0], full_grid[0]


def _smooth_equilibria(params: Parameters, speeds: np.ndarray):
    """(smooth wheels, systems, u_lower (V, 5), u_upper (V, 5), K_B (V, 13, 13)) of ``params`` without its
    waviness at each speed: its static equilibrium under gravity, one batched preload and static solve for
    all the speeds (each speed's solve is independent of the others)."""
    base = params.replace(waviness=Waviness())
    smooth = [base.with_values("operation", speed_rpm=float(v)) for v in speeds]
    systems = [SystemModel.from_parameters(p) for p in smooth]
    pre = solve_load_distribution(smooth, speed_rpm=speeds)
    for v in np.flatnonzero(pre.status.values != Status.CONVERGED):
        raise RuntimeError(
            f"first_order_gains: the preload solve failed at {speeds[v]} rpm: {pre.status_message.values[v]}"
        )
    u_o = pre.displacement.values
    q_s, k_l, k_u, ok, _ = static_equilibrium(systems, u_o, speeds)
    if not ok.all():
        raise RuntimeError(f"first_order_gains: the static equilibrium failed at {speeds[~ok].tolist()} rpm")
    displaced = [s.bearing_displacements(q_s[v], u_o[v]) for v, s in enumerate(systems)]
    k_b = np.stack([s.bearing_stiffness_blocks(k_l[v], k_u[v]) for v, s in enumerate(systems)])
    return smooth, systems, np.array([d[0] for d in displaced]), np.array([d[1] for d in displaced]), k_b


def speed_responses(
    params: Parameters,
    speeds_rpm,
    harmonics: list[tuple[str, int, float]],
    lattice: np.ndarray,
    grid: int,
    *,
    per_order_grids: bool = True,
    sampling: str = "selection",
):
    """Complex channel amplitudes (V, H, m, 10) of the positive-frequency lines at the ``lattice`` points
    (m, 2 or 3: (p, q[, s])) for each harmonic (surface, order, phase [rad]) of unit amplitude [per m], at
    first order about the static equilibrium of ``params`` (without its waviness) at each of the V
    ``speeds_rpm``; and the line frequencies (V, m) [Hz] (>= 0). All speeds are evaluated together (they
    share the kernel launches; each speed's answer is the one it has alone). A race harmonic reaches the
    lines without a spin order, a ball harmonic those with b = 0 (module docstring). ``grid`` N per race
    angle and cage angle, which must tell the lattice's points apart; where the balls are alike a race
    order n is sampled on its own smaller grid (gain_grid([n]), the lines beyond its reach set to 0),
    unless ``per_order_grids`` is False; the spin angle's grid holds the ball orders and the lattice's spin
    orders (``gain_grid``). ``sampling = "selection"`` (the default) first samples each harmonic on the few
    torus points its selection-rule frequencies need (``_selection_sampled``) and computes on the grid only
    the (speed, harmonic) pairs that fail the check; "grid" computes every harmonic on the grid. The third
    output (V, H) bool: True where a sampled harmonic fell back to the grid (all False for "grid")."""
    if sampling not in ("selection", "grid"):
        raise InputError(f"sampling = {sampling!r} is not valid: must be 'selection' or 'grid'")
    runtime = ensure_runtime()
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    smooth, systems, u_lower, u_upper, k_b = _smooth_equilibria(params, speeds)
    lattice = np.asarray(lattice, int)
    lattice = np.concatenate([lattice, np.zeros((lattice.shape[0], 3 - lattice.shape[1]), int)], axis=1)
    kin = [ball_kinematics(p.bearing, p.material, float(v)) for p, v in zip(smooth, speeds)]
    omega = np.array([rpm_to_rad_s(float(v)) for v in speeds])  # (V,) [rad/s]
    cage = np.array([k.cage_speed_rad_s for k in kin])
    spin = np.array([k.spin_speed_rad_s for k in kin])
    # w = a omega_c + b omega_o + s omega_s (docs/model.md section 14) [rad/s], (V, m)
    w = (
        lattice[None, :, 0] * cage[:, None]
        + lattice[None, :, 1] * (omega - cage)[:, None]
        + lattice[None, :, 2] * spin[:, None]
    )
    # the positive-frequency line of a lattice point with w < 0 is the harmonic at (-p, -q, -s)
    points = np.where((w < 0)[..., None], -lattice[None], lattice[None])  # (V, m, 3)
    w = np.abs(w)
    cases = [(surface, order, phase, sign) for surface, order, phase in harmonics for sign in (1.0, -1.0)]
    # unit-amplitude blocked force (V, H, m, 5) at the lattice points, and the (speed, harmonic) pairs that
    # the full grid computes (sampling "grid", or a sampled harmonic that failed its check)
    blocked = np.zeros((speeds.size, len(harmonics), lattice.shape[0], 5), complex)
    on_grid = np.ones((speeds.size, len(harmonics)), bool)
    if sampling == "selection":
        blocked, sampled = _selection_sampled(smooth, speeds, cases, u_lower, u_upper, systems, points, runtime)
        on_grid = ~sampled
    jobs = [(v, i) for v in range(speeds.size) for i in range(len(cases)) if on_grid[v, i // 2]]
    race = [(v, i) for v, i in jobs if cases[i][0] != "ball"]
    ball = [(v, i) for v, i in jobs if cases[i][0] == "ball"]
    grid_part = np.zeros((len(jobs), lattice.shape[0], 5), complex)
    row = {job: k for k, job in enumerate(jobs)}
    # With every ball alike the held races' load distribution is axisymmetric (gravity is axial) and a
    # race harmonic of order n reaches only |p|, |q| <= n + 1: each order is sampled on its own grid
    # (gain_grid([n]); on the paper's wheel the lines beyond are 1e-11 of the largest on the full grid),
    # ~3x fewer points for orders 1-24. Balls of different sizes break the symmetry: one grid for all.
    alike = per_order_grids and len(set(smooth[0].bearing.ball_diameter_deviations)) <= 1
    groups = {}
    for v, i in race:
        groups.setdefault(min(grid, gain_grid([cases[i][1]])) if alike else grid, []).append((v, i))
    for n_grid, members in groups.items():
        theta = 2 * math.pi * np.arange(n_grid) / n_grid
        tc, to = np.meshgrid(theta, theta, indexing="ij")
        part = _blocked(
            smooth,
            speeds,
            cases,
            members,
            u_lower,
            u_upper,
            systems,
            (tc.ravel(), to.ravel(), 0.0),
            (n_grid, n_grid),
            [(pt[:, 0] % n_grid, pt[:, 1] % n_grid) for pt in points],
            runtime,
        )
        if n_grid < grid:  # the lattice points this grid cannot tell apart are beyond the order's reach
            reach = np.array([cases[i][1] + 1 for _, i in members])[:, None]
            part = np.where((np.abs(lattice[None, :, :2]).max(axis=2) <= reach)[..., None], part, 0.0)
        grid_part[[row[job] for job in members]] = np.where((lattice[:, 2] == 0)[None, :, None], part, 0.0)
    if ball:
        theta = 2 * math.pi * np.arange(grid) / grid
        n_spin = gain_grid(np.r_[[cases[i][1] for _, i in ball], np.abs(lattice[:, 2])])
        tc, ts = np.meshgrid(theta, 2 * math.pi * np.arange(n_spin) / n_spin, indexing="ij")
        part = _blocked(
            smooth,
            speeds,
            cases,
            ball,
            u_lower,
            u_upper,
            systems,
            (tc.ravel(), 0.0, ts.ravel()),
            (grid, n_spin),
            [(pt[:, 0] % grid, pt[:, 2] % n_spin) for pt in points],
            runtime,
        )
        grid_part[[row[job] for job in ball]] = np.where((lattice[:, 1] == 0)[None, :, None], part, 0.0)
    # central difference: -A is the harmonic with psi + pi; the smooth force cancels
    for k in range(0, len(jobs), 2):
        v, i = jobs[k]
        blocked[v, i // 2] = (grid_part[k] - grid_part[k + 1]) / (2 * DIFFERENCE_AMPLITUDE)
    full_grid = on_grid & (sampling == "selection")

    def stacked(name):  # (V, n_dof, n_dof): each speed's system matrix
        return np.stack([getattr(s, name) for s in systems])[:, None]

    mass, damping, gyroscopic, stiffness = map(stacked, ("mass", "damping", "gyroscopic", "stiffness"))
    dynamic = (
        -(w[..., None, None] ** 2) * mass
        + 1j * w[..., None, None] * (damping + omega[:, None, None, None] * gyroscopic)
        + stiffness
        + k_b[:, None]
    ) + np.stack([s.base_correction(w[v]) for v, s in enumerate(systems)])  # (V, m, n_dof, n_dof)
    force = np.zeros(blocked.shape[:3] + (systems[0].n_dof,), complex)  # 13, or with a structure's coordinates
    force[..., FLYWHEEL], force[..., SPINDLE] = blocked, -blocked
    # one factorisation per (speed, line), every harmonic a right-hand side: (V, H, m, 13)
    q = np.linalg.solve(dynamic, force.transpose(0, 2, 3, 1)).transpose(0, 3, 1, 2)
    k_fw = k_b[:, FLYWHEEL][:, :, FLYWHEEL]  # (V, 5, 5)
    operator = np.stack([s.interface_operator(w[v]) for v, s in enumerate(systems)])  # (V, m, 5, n_dof)
    bearing = blocked - np.einsum("vij,vhmj->vhmi", k_fw, q[..., FLYWHEEL] - q[..., SPINDLE])
    interface = np.einsum("vmij,vhmj->vhmi", operator, q)
    lines = 2 * np.concatenate([bearing, interface], axis=3)
    return lines, w / (2 * math.pi), full_grid

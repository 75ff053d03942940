"""First-order gains as a labelled Dataset, their sum over many wheels, and a lines study from them.

``first_order_gains`` tabulates G and s of _first_order.py over speeds, surfaces and orders for every
line the harmonics make at first order (``first_order_lattice``, the selection rules of docs/model.md
section 10); ``first_order_lines`` sums sum_{surface, order} G A e^{i s psi} for many wheels at once
(one complex matrix product); ``first_order_study_lines`` is the ``method = "first_order"`` lines
study (plus the imbalance line, the linear response at Omega as in dynamics.steady_start).

Ball waviness: the ``ball`` surface's gains are those of the shared surface (every ball the harmonic,
same phase). At first order a ball harmonic of order n makes lines at s = +-n only, and of them the
catalogue names the spin lines BS_n = (0, 0, n), where every ball contributes alike (the cage-order
pattern a = 0: ball j is ball 0 turned by 2 pi j / N_b in theta_c, which leaves an a = 0 harmonic as it is).
So ball j's harmonic A_j e^{i psi_j} of order n (its share of the shared surface with its phase offset
theta_j, A e^{i (psi + theta_j)}, plus its own ``waviness.balls`` harmonic) gives BS_n the gain of the
shared surface times the mean over the balls of A_j e^{i s psi_j} (``_ball_amplitudes``; exact for balls
of equal size, the gains' smooth wheel).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters, Waviness
from .._status import Status
from ..system import CHANNEL_UNITS, CHANNELS
from ._first_order import GAIN_SURFACES, RACE_SURFACES, gain_grid, harmonic_points, speed_responses

#: Gains tables (wheel, surfaces, top order) and imbalance operators (wheel) kept per process for the chunks
#: of a first-order lines study.
_GAINS_CACHE: dict = {}
_GAINS_CACHE_SIZE = 8
#: Gains tables hold the orders 1 .. a multiple of this (first_order_study_lines).
ORDER_BLOCK = 8
#: Relative size (of the largest line of any harmonic at that speed) below which a gain is round-off: 0.
GAIN_FLOOR = 1e-6
#: |s| must be within this of 1 (a line from both e^{+i psi} and e^{-i psi} is not a single-sign line).
SIGN_TOLERANCE = 1e-3


def first_order_lattice(params: Parameters, surfaces: Sequence[str], orders) -> tuple[np.ndarray, np.ndarray]:
    """The lattice points (p, q, s) of every line that one harmonic of any of ``orders`` on any of
    ``surfaces`` makes at first order about the smooth wheel (the selection rules of docs/model.md
    section 10, bearing.source_patterns and pattern_lines: the one definition), and which harmonic
    reaches which.

    Parameters
    ----------
    params : Parameters
        the wheel (its ball sizes and phase convention; its sources are ignored).
    surfaces : sequence of str
        among GAIN_SURFACES.
    orders : iterable of int
        waviness orders >= 1.

    Returns
    -------
    tuple of numpy.ndarray
        (lattice (m, 3) int, canonical points, first non-zero entry positive, in the catalogue's order of
        their names; reach (surface, order, m) bool: the harmonic makes the line at first order).
    """
    smooth, orders = params.smooth_wheel(), [int(n) for n in orders]
    found: dict[tuple[int, int, int], None] = {}
    per_harmonic = []
    for surface in surfaces:
        for n in orders:
            points = {tuple(int(x) for x in pt) for pt in harmonic_points(smooth, surface, n)}
            per_harmonic.append(points)
            found.update(dict.fromkeys(sorted(points)))
    lattice = _in_catalogue_order(list(found))
    index = {pt: k for k, pt in enumerate(map(tuple, lattice.tolist()))}
    reach = np.zeros((len(surfaces) * len(orders), lattice.shape[0]), bool)
    for h, points in enumerate(per_harmonic):
        reach[h, [index[pt] for pt in points]] = True
    return lattice, reach.reshape(len(surfaces), len(orders), -1)


def _in_catalogue_order(points: list) -> np.ndarray:
    """Canonical lattice points (m, 3) sorted as the line catalogue lists their names (lines_named)."""
    names = lines_named(np.array(points, int).reshape(-1, 3))
    from ..bearing import kinematic_lines

    top = max((abs(x) for pt in points for x in pt), default=0) + 1
    rank = {n: k for k, n in enumerate(kinematic_lines(top, top, top))}
    order = sorted(range(len(points)), key=lambda k: (rank.get(names[k], len(rank)), points[k]))
    return np.array([points[k] for k in order], int).reshape(-1, 3)


def lines_named(lattice: np.ndarray) -> list[str]:
    """The catalogue's name of each canonical lattice point (m, 3) (bearing.point_names: Omega, IF_n, OF_m,
    BS_k, Omega+-IF_n, Omega+-OF_m ...); a point no family names is called ``[p,q,s]`` after its
    multiples of f_c, f_o and f_s.

    Parameters
    ----------
    lattice : numpy.ndarray
        (m, 3) int canonical points (first non-zero entry positive).

    Returns
    -------
    list of str
        one name per point.
    """
    from ..bearing import point_names

    lattice = np.asarray(lattice, int).reshape(-1, 3)
    named = point_names(int(np.abs(lattice).max(initial=0)) + 1)
    return [named.get(tuple(int(x) for x in pt), "[{},{},{}]".format(*pt)) for pt in lattice]


def named_points(names: Sequence[str]) -> list[tuple[int, int, int]]:
    """The canonical lattice points (p, q, s) of catalogue line names (bearing.kinematic_lines).

    Parameters
    ----------
    names : sequence of str
        line names (Omega, 2Omega, IF_n, OF_m, BS_k, Omega+-IF_n, Omega+-OF_m).

    Returns
    -------
    list of tuple
        one point per name, first non-zero entry positive.

    Raises
    ------
    ValueError
        a name that is not a catalogue line.
    """
    import re

    from ..bearing import canonical_points, kinematic_lines

    names = [str(n) for n in names]
    top = max([int(x) for n in names for x in re.findall(r"\d+", n)] + [2])
    known = kinematic_lines(top, top, top)
    out = []
    for n in names:
        if n not in known:
            raise InputError(
                f"line {n!r} is not a catalogue line name (Omega, 2Omega, IF_n, OF_m, BS_k, Omega+-IF_n ...)"
            )
        out.append(tuple(int(x) for x in canonical_points(known[n].point)))
    return out


def _peak_coords(lattice: np.ndarray, names: list[str]) -> dict:
    """The line catalogue's peak coordinates (peak_kind, peak_order and the lattice point) of named
    lattice points (spectra.line_catalogue's layout)."""
    from ..bearing import kinematic_lines

    top = int(np.abs(lattice).max(initial=0)) + 1
    known = kinematic_lines(top, top, top)
    kinds = [known[n].kind if n in known else "combination" for n in names]
    orders = [known[n].order if n in known else 0 for n in names]
    return {
        "peak_kind": ("peak", np.array(kinds)),
        "peak_order": ("peak", np.array(orders, np.int64)),
        **{
            f"peak_{k}_order": ("peak", lattice[:, i].astype(np.int64)) for i, k in enumerate(("cage", "outer", "spin"))
        },
    }


def _gain_and_sign(lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G, s) of one speed from the responses (surface, order, phase 0 and pi / 2, peak, channel): the
    gain at psi = 0 and the phase sign from G e^{i s pi / 2} = i s G, both 0 below GAIN_FLOOR."""
    g, g_quarter = lines[:, :, 0], lines[:, :, 1]
    # s from the largest channel of each line
    big = np.argmax(np.abs(g), axis=-1)[..., None]
    ratio = (
        np.take_along_axis(g_quarter, big, -1)
        / (1j * np.where(np.take_along_axis(g, big, -1) != 0, np.take_along_axis(g, big, -1), 1))
    )[..., 0]
    s = np.where(
        np.abs(ratio.real - 1) < SIGN_TOLERANCE,
        1.0,
        np.where(np.abs(ratio.real + 1) < SIGN_TOLERANCE, -1.0, np.nan),
    )
    # a line below GAIN_FLOOR of the harmonic's largest is the central difference's round-off: no line
    scale = np.abs(g).max(axis=-1)
    largest = scale.max()
    keep = scale > GAIN_FLOOR * (largest if largest > 0 else np.inf)
    return np.where(keep[..., None], g, 0.0), np.where(keep, s, 0.0)


def first_order_gains(
    params: Parameters,
    speeds_rpm,
    *,
    surfaces: Sequence[str] = RACE_SURFACES,
    orders=range(1, 31),
    channels: Sequence[str] | None = None,
    lines: Sequence[str] = (),
    sampling: str = "selection",
) -> xr.Dataset:
    """First-order gains per unit amplitude of each race or ball harmonic, on every line that any of
    the harmonics makes at first order (``first_order_lattice``: all of them, at any frequency; a line
    that no harmonic of ``orders`` reaches is not in the table, whatever its name).

    Parameters
    ----------
    params : Parameters
        The wheel (its waviness is ignored: the gains are about the smooth wheel's static equilibrium
        under gravity; formulation and phase convention as configured).
    speeds_rpm : float or sequence of float
        Wheel speeds [rpm].
    surfaces : sequence of str
        Surfaces among inner_radial, inner_axial, outer_radial, outer_axial and ball (the shared ball
        surface: every ball the harmonic; its lines are the spin lines BS_n, which the catalogue then
        holds up to the largest order; module docstring).
    orders : iterable of int
        Waviness orders n >= 1.
    channels : sequence of str, optional
        Channel names (default all: bearing_* and interface_*).
    lines : sequence of str
        Catalogue names of lines to hold besides the reachable ones (e.g. "Omega", the imbalance's
        line, for a wheel's own lines: ``wheel_first_order_lines``); their gains are computed alike
        (0 where no harmonic reaches them).
    sampling : str
        How each harmonic's torus is sampled (docs/model.md section 14, *First order: the blocked force on
        the torus*): "selection" (default) on the few points its selection-rule frequencies need, checked,
        and a harmonic that fails the check on the full grid; "grid": every harmonic on the full grid (the
        reference; slower).

    Returns
    -------
    xr.Dataset
        Dims (speed_rpm, surface, order, peak, channel): ``gain_real``, ``gain_imag`` [N/m, N m/m] and
        ``phase_sign`` [1] (+1 or -1; 0 where the gain vanishes (below GAIN_FLOOR of the largest gain
        at that speed, then G = 0 too), NaN where the line mixes both signs):
        a harmonic A cos(... + psi) gives the line (single-sided peak, phase at t = 0, the convention of
        spectra.analyse_lines) G A e^{i s psi}, G = gain_real + i gain_imag. ``line_frequency``
        (speed_rpm, peak) [Hz]; ``line_reachable`` (surface, order, peak) [1]: 1 where the harmonic makes
        the line by the selection rules; the catalogue's peak coordinates (peak_kind, peak_cage_order, ...).
        Attribute ``harmonics_on_full_grid``: the (speed, harmonic) pairs that ``sampling = "selection"``
        sent to the full grid (a harmonic counts once per phase, 0 and pi / 2).
    """
    if sampling not in ("selection", "grid"):
        raise InputError(f"sampling = {sampling!r} is not valid: must be 'selection' or 'grid'")
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    if speeds.ndim != 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise InputError(f"speeds_rpm = {speeds_rpm!r} is out of range: must be finite speeds > 0 rpm")
    surfaces = tuple(surfaces)
    for s in surfaces:
        if s not in GAIN_SURFACES:
            raise InputError(f"surface = {s!r} is not valid: must be one of {', '.join(GAIN_SURFACES)}")
    orders = np.array(list(orders), int)
    if orders.size == 0 or orders.min() < 1:
        raise InputError(f"orders = {orders.tolist()} is out of range: must be integers >= 1")
    channels = list(CHANNELS) if channels is None else list(channels)
    bad = [c for c in channels if c not in CHANNELS]
    if bad:
        raise InputError(f"channels {bad} are not valid: must be among {', '.join(CHANNELS)}")
    pick = [CHANNELS.index(c) for c in channels]
    lattice, reach = first_order_lattice(params, surfaces, orders)
    extra = [pt for pt in named_points(lines) if not (lattice == pt).all(axis=1).any()]
    if extra:
        lattice = np.concatenate([lattice, np.array(extra, int)])
        reach = np.concatenate([reach, np.zeros(reach.shape[:2] + (len(extra),), bool)], axis=2)
    names = lines_named(lattice)
    shape = (speeds.size, len(surfaces), orders.size, lattice.shape[0], len(pick))
    gain, sign = np.zeros(shape, complex), np.zeros(shape[:-1])
    frequency = np.zeros((speeds.size, lattice.shape[0]))
    harmonics = [(s, int(n), ph) for s in surfaces for n in orders for ph in (0.0, np.pi / 2)]
    on_grid = 0
    grid = gain_grid(np.r_[orders, np.abs(lattice[:, :2]).max(initial=0)])
    # no harmonic makes a line (none can: a smooth wheel's symmetry): nothing to compute
    if lattice.shape[0]:
        # every speed in one batched evaluation (speed_responses): each speed's table is the one it has alone
        responses, frequency, full_grid = speed_responses(params, speeds, harmonics, lattice, grid, sampling=sampling)
        on_grid = int(full_grid.sum())
        responses = responses.reshape(speeds.size, len(surfaces), orders.size, 2, lattice.shape[0], len(CHANNELS))
        for i in range(speeds.size):
            gain[i], sign[i] = _gain_and_sign(responses[i][..., pick])
    dims = ("speed_rpm", "surface", "order", "peak", "channel")
    units = {"units_by_channel": "gain_unit"}  # N/m or N m/m by channel: no one valid unit (io/_cf.py)
    return xr.Dataset(
        {
            "gain_real": (dims, gain.real, {**units, "long_name": "first-order line gain, real part"}),
            "gain_imag": (dims, gain.imag, {**units, "long_name": "first-order line gain, imaginary part"}),
            "phase_sign": (dims[:-1], sign, {"units": "1", "long_name": "line = G A e^{i s psi}: s"}),
            "line_frequency": (("speed_rpm", "peak"), frequency, {"units": "Hz"}),
            "line_reachable": (
                ("surface", "order", "peak"),
                reach.astype(np.int8),
                {
                    "units": "1",
                    "long_name": "1: the harmonic makes the line at first order (docs/model.md section 10); "
                    "0: it cannot, its gain is 0 by the selection rules",
                },
            ),
        },
        coords={
            "speed_rpm": ("speed_rpm", speeds, {"units": "rpm"}),
            "surface": list(surfaces),
            "order": orders,
            "peak": ("peak", np.array(names), {"long_name": "line name"}),
            "channel": channels,
            "channel_unit": ("channel", [CHANNEL_UNITS[k] for k in pick]),
            "gain_unit": ("channel", [f"{CHANNEL_UNITS[k]}/m" for k in pick], {"long_name": "unit of each gain"}),
            **_peak_coords(lattice, names),
        },
        attrs={
            "model": "mwa_kernels/steady/_first_order.py: linearised wheel at the static equilibrium under "
            "gravity, driven by the blocked waviness force",
            "formulation": params.model.formulation,
            "waviness_phase": params.model.waviness_phase,
            "harmonics_on_full_grid": on_grid,
        },
    )


def first_order_lines(gains: xr.Dataset, amplitudes, phases) -> xr.DataArray:
    """Complex line amplitudes of many wheels: sum over (surface, order) of G A e^{i s psi}.

    Parameters
    ----------
    gains : xr.Dataset
        ``first_order_gains``.
    amplitudes, phases : array (wheel, surface, order) [m], [rad]
        Each wheel's harmonic amplitudes and phases on the gains' surface and order axes (zero amplitude
        where a wheel has no harmonic); xarray inputs are aligned by name (dims wheel, surface, order).

    Returns
    -------
    xr.DataArray
        (wheel, speed_rpm, peak, channel) complex: A_line e^{i phase_line} (single-sided peak, the line
        is |.| cos(2 pi f t + arg)). Vectorised: one complex matrix product per phase sign.
    """

    def arr(x, name):
        if isinstance(x, xr.DataArray):
            x = x.transpose("wheel", "surface", "order").sel(surface=gains.surface, order=gains.order).values
        x = np.asarray(x, float)
        want = (gains.sizes["surface"], gains.sizes["order"])
        if x.ndim != 3 or x.shape[1:] != want or not np.all(np.isfinite(x)):
            raise InputError(f"{name} shape = {x.shape} is not valid: must be finite (wheel, {want[0]}, {want[1]})")
        return x

    amp, ph = arr(amplitudes, "amplitudes"), arr(phases, "phases")
    if amp.shape != ph.shape:
        raise InputError(f"amplitudes {amp.shape} and phases {ph.shape} must have the same shape")
    out = _sum_lines(_sign_operators(gains), amp, ph)
    return xr.DataArray(
        out,
        dims=("wheel", "speed_rpm", "peak", "channel"),
        coords={k: gains[k] for k in ("speed_rpm", "peak", "channel")},
        attrs={"long_name": "first-order line amplitudes (complex, single-sided peak)"},
    )


def _sign_operators(gains: xr.Dataset) -> tuple[tuple[int, int, int, int, int], dict]:
    """The gains' shape (v, s, o, k, c) and, per phase sign +-1, the (s * o, v * k * c) complex matrix of
    the gains of the lines with that sign (zero elsewhere): ``_sum_lines`` is then one product each."""
    g = gains.gain_real.values + 1j * gains.gain_imag.values  # (v, s, o, k, c)
    s = np.nan_to_num(gains.phase_sign.values)[..., None]
    n_v, n_s, n_o = g.shape[:3]
    columns = int(np.prod(g.shape)) // max(n_s * n_o, 1)  # explicit: a table without lines has none
    parts = {
        sign: np.where(s == sign, g, 0).transpose(1, 2, 0, 3, 4).reshape(n_s * n_o, columns) for sign in (1.0, -1.0)
    }
    return g.shape, parts


def _sum_lines(operators, amp: np.ndarray, ph: np.ndarray) -> np.ndarray:
    """(wheel, v, k, c) complex: sum over (surface, order) of G A e^{i s psi} (``first_order_lines``)."""
    (n_v, _, _, n_k, n_c), parts = operators
    n_w = amp.shape[0]
    out = np.zeros((n_w, n_v, n_k, n_c), complex)
    for sign, part in parts.items():
        out += ((amp * np.exp(1j * sign * ph)).reshape(n_w, -1) @ part).reshape(n_w, n_v, n_k, n_c)
    return out


def _cached(key, make):
    """``make()`` kept in _GAINS_CACHE under ``key`` (the oldest entry dropped beyond _GAINS_CACHE_SIZE)."""
    if key not in _GAINS_CACHE:
        if len(_GAINS_CACHE) >= _GAINS_CACHE_SIZE:
            _GAINS_CACHE.pop(next(iter(_GAINS_CACHE)))
        _GAINS_CACHE[key] = make()
    return _GAINS_CACHE[key]


def _with_operators(gains: xr.Dataset) -> tuple[xr.Dataset, tuple]:
    return gains, _sign_operators(gains)


def _imbalance_operator(p: Parameters) -> np.ndarray:
    """(10, n_dof) complex: the Omega line (lattice (1, 1)) of every channel per unit imbalance load amplitude
    F_e (system.imbalance_load), for the wheel linearised at its static equilibrium
    (dynamics.steady_start): X = (D(Omega) + K_B)^{-1} F_e (Eqs. 2-3, 32, 43-45; docs/model.md sections 5-6);
    the line is Re(X e^{i Omega t}). Kept per wheel without its sources and speed (_GAINS_CACHE)."""
    return _cached(("imbalance", p.smooth_key()), lambda: _imbalance_operator_uncached(p))


def _imbalance_operator_uncached(p: Parameters) -> np.ndarray:
    """``_imbalance_operator`` computed."""
    from ..bearing import rpm_to_rad_s, solve_load_distribution
    from ..dynamics import static_equilibrium
    from ..system import FLYWHEEL, SPINDLE, SystemModel

    s = SystemModel.from_parameters(p)
    speed = p.operation.speed_rpm
    u_o = solve_load_distribution([p], speed_rpm=[speed], waviness_time=None).displacement.values
    _, k_l, k_u, ok, _ = static_equilibrium([s], u_o, np.array([speed]))
    omega = rpm_to_rad_s(speed)
    k_b = s.bearing_stiffness_blocks(k_l[0], k_u[0])
    response = np.linalg.inv(
        -(omega**2) * s.mass
        + 1j * omega * (s.damping + omega * s.gyroscopic)
        + s.stiffness
        + k_b
        + s.base_correction(omega)  # a structure known by its receptance (docs/model.md section 17)
    )
    bearing = -k_b[FLYWHEEL, FLYWHEEL] @ (response[FLYWHEEL] - response[SPINDLE])
    return np.concatenate([bearing, s.interface_operator(omega) @ response])


def _ball_amplitudes(p: Parameters) -> dict[int, complex]:
    """Order -> the mean over the balls of each ball's complex harmonic A_j e^{i psi_j} (the shared
    surface's A e^{i (psi + theta_j)} with the phase offsets theta_j, plus the ball's own harmonic): the
    equivalent shared-surface harmonic on the spin lines (module docstring)."""
    w, n_balls = p.waviness, p.bearing.n_balls
    offsets = np.asarray(w.ball_phase_offsets if w.ball_phase_offsets else np.zeros(n_balls), float)
    shift = np.mean(np.exp(1j * offsets))
    out: dict[int, complex] = {}
    for h in w.ball:
        out[h.order] = out.get(h.order, 0.0) + h.amplitude * np.exp(1j * h.phase) * shift
    for own in w.balls:
        for h in own:
            out[h.order] = out.get(h.order, 0.0) + h.amplitude * np.exp(1j * h.phase) / n_balls
    return out


def _source_arrays(params: Sequence[Parameters], gains: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(amplitudes, phases) (wheel, surface, order) [m], [rad] of each wheel's waviness on the gains'
    surfaces and orders (the ball surface: the equivalent shared harmonic, ``_ball_amplitudes``);
    zero where a wheel has none. ValueError for a harmonic outside the gains' orders."""
    from ._lattice import has_ball_waviness

    surfaces = [str(x) for x in gains.surface.values]
    position = {int(o): k for k, o in enumerate(gains.order.values)}
    a = np.zeros((len(params), len(surfaces), len(position)))
    ph = np.zeros_like(a)
    for w, p in enumerate(params):
        for i, surface in enumerate(surfaces):
            if surface == "ball":
                harmonics = (
                    [(o, abs(v), np.angle(v)) for o, v in _ball_amplitudes(p).items()] if has_ball_waviness(p) else []
                )
            else:
                harmonics = [(h.order, h.amplitude, h.phase) for h in getattr(p.waviness, surface)]
            for order, amplitude, phase in harmonics:
                if order not in position:
                    raise InputError(
                        f"waviness.{surface} order {order} is not in the gains' orders (they hold {min(position)}-{max(position)})"
                    )
                a[w, i, position[order]], ph[w, i, position[order]] = amplitude, phase
    return a, ph


def _computed(gains: xr.Dataset, amplitudes: np.ndarray) -> np.ndarray:
    """(wheel, peak) True where one of the wheel's harmonics (``amplitudes`` (wheel, surface, order) > 0)
    makes the line at first order (``line_reachable``): the lines the first order computes."""
    reach = gains.line_reachable.transpose("surface", "order", "peak").values.astype(bool)
    rows = reach.shape[0] * reach.shape[1]
    present = amplitudes.reshape(amplitudes.shape[0], rows) > 0
    return (present.astype(np.int64) @ reach.reshape(rows, reach.shape[2]).astype(np.int64)) > 0


def _imbalance_lines(p: Parameters, speeds_rpm) -> np.ndarray:
    """(speed, 10) complex: the Omega line of every channel from the imbalance of ``p``'s wheel at each
    speed (``_imbalance_operator``: linear in the imbalance load, system.imbalance_load)."""
    from ..bearing import rpm_to_rad_s
    from ..system import imbalance_load

    out = []
    for speed in np.atleast_1d(speeds_rpm):
        key = p.smooth_wheel().with_values("operation", speed_rpm=float(speed))
        operator = _imbalance_operator(key)  # (10, n_dof): 13, or with a structure's coordinates
        out.append(operator @ imbalance_load(p.wheel, rpm_to_rad_s(float(speed)), operator.shape[1]))
    return np.array(out)


def wheel_first_order_lines(params: Parameters, gains: xr.Dataset, *, exclude: Sequence[str] = ()) -> xr.DataArray:
    """A wheel's own lines at first order: its waviness on the gains' surfaces (but those in
    ``exclude``) through the gains, and its imbalance on the Omega line (where the gains hold it), at the
    gains' speeds (docs/model.md sections 5 and 15).

    Parameters
    ----------
    params : Parameters
        the wheel (its waviness and imbalance; the rest must be the gains' wheel).
    gains : xarray.Dataset
        ``first_order_gains`` of that wheel on (at least) the surfaces and orders it carries.
    exclude : sequence of str
        surfaces whose harmonics are left out (the ones a tolerance design replaces); "static_imbalance"
        leaves out the static imbalance.

    Returns
    -------
    xarray.DataArray
        (speed_rpm, peak, channel) complex line amplitudes A e^{i phase} [N or N m] on the gains' lines
        and channels; NaN on a line none of the wheel's sources makes at first order (not computed).

    Raises
    ------
    ValueError
        a harmonic on a surface or order the gains lack, or an imbalance without an Omega line in the gains.
    """
    exclude = set(exclude)
    carried = [s for s in Waviness.SURFACES if s not in exclude and s in GAIN_SURFACES]
    lacking = [s for s in carried if s not in gains.surface.values and getattr(params.waviness, s)]
    if lacking or ("ball" not in exclude and "ball" not in gains.surface.values and params.waviness.balls):
        raise InputError(f"the wheel has waviness on {lacking or ['balls']}, which the gains lack: compute them on it")
    kept = [s for s in gains.surface.values if s not in exclude and s in GAIN_SURFACES]
    sub = gains.sel(surface=kept)
    a, ph = _source_arrays([params], sub)
    shape = (sub.sizes["speed_rpm"], sub.sizes["peak"], sub.sizes["channel"])
    lines, computed = np.zeros(shape, complex), np.zeros(shape, bool)
    if kept:
        lines = _sum_lines(_sign_operators(sub), a, ph)[0]  # (speed, peak, channel)
        computed[:] = _computed(sub, a)[0][None, :, None]
    wheel = params.wheel
    if "static_imbalance" in exclude:
        wheel = dataclasses.replace(wheel, static_imbalance=0.0)
    if wheel.static_imbalance > 0 or wheel.dynamic_imbalance > 0:
        names = list(gains.peak.values)
        if "Omega" not in names:
            raise InputError(
                "the wheel has an imbalance, whose line Omega the gains lack: compute them with lines=['Omega']"
            )
        pick = [CHANNELS.index(str(c)) for c in gains.channel.values]
        k = names.index("Omega")
        lines[:, k] += _imbalance_lines(params.replace(wheel=wheel), gains.speed_rpm.values)[:, pick]
        computed[:, k] = True
    return xr.DataArray(
        np.where(computed, lines, np.nan),
        dims=("speed_rpm", "peak", "channel"),
        coords={k: gains[k] for k in ("speed_rpm", "peak", "channel")},
        attrs={
            "long_name": "the wheel's own first-order lines (complex, single-sided peak); NaN: not a first-order line of its sources"
        },
    )


def first_order_study_lines(params: list[Parameters], lines: xr.Dataset, *, max_frequency_hz: float | None = None):
    """(lines Dataset in steady_lines' layout, status (n,), extra) of a lines study with ``method =
    "first_order"``: the configurations grouped by what the gains depend on (wheel without waviness and
    imbalance, speed), one ``first_order_gains`` per group over the surfaces and orders its wheels carry,
    ``first_order_lines`` for its wheels, plus the imbalance line. Ball waviness (shared, with per-ball
    phase offsets, or per ball) through the shared ball surface's gains on the spin lines BS_n (module
    docstring). A catalogue line that none of a wheel's sources makes at first order (a second-order
    product, or a spin line with a cage or outer order) is not computed: NaN, ``peak_found`` False.

    Parameters
    ----------
    params : list of Parameters
        the chunk's configurations.
    lines : xarray.Dataset
        their line catalogue (config, peak), the study's (study_catalogue).
    max_frequency_hz : float, optional
        lines above it [Hz] are left out.

    Returns
    -------
    tuple
        (Dataset of the lines in steady_lines' layout, status (n,) int, extra variables dict).
    """
    from ..bearing import rpm_to_rad_s
    from ..system import imbalance_load
    from ._lattice import has_ball_waviness
    from ._lines import lines_dataset

    n, m = len(params), lines.sizes["peak"]
    amp = np.full((n, m, len(CHANNELS)), np.nan, complex)
    computed = np.zeros((n, m), bool)
    status = np.full(n, Status.CONVERGED, np.int32)
    groups: dict = {}
    for c, p in enumerate(params):
        groups.setdefault(p.smooth_key(), []).append(c)
    names = list(lines.peak.values)
    omega_index = names.index("Omega") if "Omega" in names else None
    for members in groups.values():
        key = params[members[0]].smooth_wheel()
        surfaces = [s for s in RACE_SURFACES if any(getattr(params[c].waviness, s) for c in members)]
        surfaces += ["ball"] if any(has_ball_waviness(params[c]) for c in members) else []
        # every order up to the largest, rounded up to a multiple of ORDER_BLOCK: the chunks of a study,
        # whose largest orders differ by chance, then share one table (_GAINS_CACHE)
        top = max(
            [h.order for c in members for s in surfaces if s != "ball" for h in getattr(params[c].waviness, s)]
            + [order for c in members if "ball" in surfaces for order in _ball_amplitudes(params[c])],
            default=0,
        )
        top = ORDER_BLOCK * -(-top // ORDER_BLOCK)
        orders = list(range(1, top + 1))
        out = np.zeros((len(members), m, len(CHANNELS)), complex)
        if surfaces:
            gains, operators = _cached(
                ("gains", key, tuple(surfaces), top),
                lambda: _with_operators(
                    first_order_gains(key, key.operation.speed_rpm, surfaces=surfaces, orders=orders)
                ),
            )
            a, ph = _source_arrays([params[c] for c in members], gains)
            found = _sum_lines(operators, a, ph)[:, 0]  # (wheel, gain peak, channel)
            reached = _computed(gains, a)
            position = {k: i for i, k in enumerate(names)}
            pairs = [(position[k], g) for g, k in enumerate(gains.peak.values) if k in position]
            if pairs:
                where, taken = map(list, zip(*pairs))
                out[:, where] = found[:, taken]
                computed[np.ix_(members, where)] = reached[:, taken]
        if omega_index is not None:
            # the imbalance is linear in F_e: one operator per group
            operator = _imbalance_operator(key)
            omega = rpm_to_rad_s(key.operation.speed_rpm)
            loads = np.array([imbalance_load(params[c].wheel, omega, operator.shape[1]) for c in members])
            out[:, omega_index] += loads @ operator.T
            computed[members, omega_index] |= np.abs(loads).max(axis=1) > 0
        amp[members] = out
    kept = (
        computed
        & np.isin(lines["peak_kind"].values, ("natural", "extra"), invert=True)[None, :]
        & np.isfinite(lines["line_frequency"].transpose("config", "peak").values)
        & (status == Status.CONVERGED)[:, None]
    )
    floor = np.zeros((n, len(CHANNELS)))
    out = lines_dataset(amp, kept, floor, lines, max_frequency_hz=max_frequency_hz)
    out["peak_floor"].attrs["long_name"] = "0: the first-order lines have no numerical floor"
    out["peak_above_floor"] = out["peak_above_floor"].where(~kept[..., None], np.inf).where(kept[..., None])
    out["peak_found"].attrs["long_name"] = (
        "a first-order line of the configuration's sources (False: not computed, e.g. a second-order "
        "product of two sources: NaN amplitude)"
    )
    return out, status, {}

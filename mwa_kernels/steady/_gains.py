"""First-order gains as a labelled Dataset, their sum over many wheels, and a lines study from them.

``first_order_gains`` tabulates G and s of _first_order.py over speeds, surfaces and orders for the
catalogue lines; ``first_order_lines`` sums sum_{surface, order} G A e^{i s psi} for many wheels at once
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

from collections.abc import Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from ..system import CHANNEL_UNITS, CHANNELS
from ._first_order import GAIN_SURFACES, RACE_SURFACES, gain_grid, harmonic_responses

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


def _catalogue(params: Parameters, speed_rpm: float, spin_orders: int = 0):
    """The catalogue's lattice lines at ``speed_rpm``: those without a spin order, and with ``spin_orders``
    the spin lines BS_1 .. BS_spin_orders (the first-order lines of the ball surface)."""
    from ..bearing import ball_kinematics
    from ..spectra import line_catalogue

    kin = ball_kinematics(params.bearing, params.material, speed_rpm)
    hz = 1 / (2 * np.pi)
    lines = line_catalogue(kin.speed * hz, kin.cage_speed * hz, kin.spin_speed * hz, spin_orders=max(spin_orders, 2))
    spin = lines["peak_spin_order"].values
    keep = np.isin(lines["peak_kind"].values, ("natural", "extra"), invert=True) & (
        (spin == 0) | ((spin <= spin_orders) & (lines["peak_kind"].values == "spin"))
    )
    return lines.isel(peak=np.flatnonzero(keep), config=0)


def first_order_gains(
    params: Parameters,
    speeds_rpm,
    *,
    surfaces: Sequence[str] = RACE_SURFACES,
    orders=range(1, 31),
    channels: Sequence[str] | None = None,
) -> xr.Dataset:
    """First-order gains of every catalogue line per unit amplitude of each race or ball harmonic.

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

    Returns
    -------
    xr.Dataset
        Dims (speed_rpm, surface, order, peak, channel): ``gain_real``, ``gain_imag`` [N/m, N m/m] and
        ``phase_sign`` [1] (+1 or -1; 0 where the gain vanishes (below GAIN_FLOOR of the largest gain
        at that speed, then G = 0 too), NaN where the line mixes both signs):
        a harmonic A cos(... + psi) gives the line (single-sided peak, phase at t = 0, the convention of
        spectra.analyse_lines) G A e^{i s psi}, G = gain_real + i gain_imag. ``line_frequency``
        (speed_rpm, peak) [Hz]; the catalogue's peak coordinates (peak_kind, peak_cage_order, ...).
    """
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
    catalogue = _catalogue(params, float(speeds[0]), int(orders.max()) if "ball" in surfaces else 0)
    axes = ("peak_cage_order", "peak_outer_order") + (("peak_spin_order",) if "ball" in surfaces else ())
    lattice = np.stack([catalogue[k].values for k in axes], axis=1).astype(int)
    shape = (speeds.size, len(surfaces), orders.size, lattice.shape[0], len(pick))
    gain, sign = np.zeros(shape, complex), np.zeros(shape[:-1])
    frequency = np.zeros((speeds.size, lattice.shape[0]))
    harmonics = [(s, int(n), ph) for s in surfaces for n in orders for ph in (0.0, np.pi / 2)]
    grid = gain_grid(np.r_[orders, np.abs(lattice[:, :2]).max()])
    for i, speed in enumerate(speeds):
        lines, frequency[i] = harmonic_responses(params, float(speed), harmonics, lattice, grid)
        lines = lines.reshape(len(surfaces), orders.size, 2, lattice.shape[0], len(CHANNELS))[..., pick]
        g, g_quarter = lines[:, :, 0], lines[:, :, 1]
        gain[i] = g
        # G e^{i s pi / 2} = i s G: s from the largest channel of each line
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
        sign[i] = np.where(keep, s, 0.0)
        gain[i] = np.where(keep[..., None], g, 0.0)
    dims = ("speed_rpm", "surface", "order", "peak", "channel")
    units = {"units_by_channel": "gain_unit"}  # N/m or N m/m by channel: no one valid unit (io/_cf.py)
    return xr.Dataset(
        {
            "gain_real": (dims, gain.real, {**units, "long_name": "first-order line gain, real part"}),
            "gain_imag": (dims, gain.imag, {**units, "long_name": "first-order line gain, imaginary part"}),
            "phase_sign": (dims[:-1], sign, {"units": "1", "long_name": "line = G A e^{i s psi}: s"}),
            "line_frequency": (("speed_rpm", "peak"), frequency, {"units": "Hz"}),
        },
        coords={
            "speed_rpm": ("speed_rpm", speeds, {"units": "rpm"}),
            "surface": list(surfaces),
            "order": orders,
            "peak": catalogue.peak.values,
            "channel": channels,
            "channel_unit": ("channel", [CHANNEL_UNITS[k] for k in pick]),
            "gain_unit": ("channel", [f"{CHANNEL_UNITS[k]}/m" for k in pick], {"long_name": "unit of each gain"}),
            **{
                k: ("peak", catalogue[k].values)
                for k in ("peak_kind", "peak_order", "peak_cage_order", "peak_outer_order", "peak_spin_order")
            },
        },
        attrs={
            "model": "mwa_kernels/steady/_first_order.py: linearised wheel at the static equilibrium under "
            "gravity, driven by the blocked waviness force",
            "formulation": params.model.formulation,
            "waviness_phase": params.model.waviness_phase,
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
    parts = {sign: np.where(s == sign, g, 0).transpose(1, 2, 0, 3, 4).reshape(n_s * n_o, -1) for sign in (1.0, -1.0)}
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
    """(10, 13) complex: the Omega line (lattice (1, 1)) of every channel per unit imbalance load amplitude
    F_e (system.imbalance_load), for the wheel linearised at its static equilibrium
    (dynamics.steady_start): X = (D(Omega) + K_B)^{-1} F_e (Eqs. 2-3, 32, 43-45); the line is Re(X e^{i Omega t})."""
    from ..bearing import rpm_to_rad_s, solve_load_distribution
    from ..dynamics import static_equilibrium
    from ..system import FLYWHEEL, SPINDLE, SystemModel

    s = SystemModel.from_parameters(p)
    speed = p.operation.speed_rpm
    u_o = solve_load_distribution([p], speed_rpm=[speed], waviness_time=None).displacement.values
    _, k_l, k_u, ok, _ = static_equilibrium([s], u_o, np.array([speed]))
    omega = rpm_to_rad_s(speed)
    k_b = s.bearing_stiffness_blocks(k_l[0], k_u[0])
    response = np.linalg.inv(-(omega**2) * s.mass + 1j * omega * (s.damping + omega * s.gyroscopic) + s.stiffness + k_b)
    a_k, a_c = s.interface_matrices()
    bearing = -k_b[FLYWHEEL, FLYWHEEL] @ (response[FLYWHEEL] - response[SPINDLE])
    return np.concatenate([bearing, (a_k + 1j * omega * a_c) @ response])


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


def first_order_study_lines(params: list[Parameters], lines: xr.Dataset, *, max_frequency: float | None = None):
    """(lines Dataset in steady_lines' layout, status (n,), extra) of a lines study with ``method =
    "first_order"``: the configurations grouped by what the gains depend on (wheel without waviness and
    imbalance, speed), one ``first_order_gains`` per group over the surfaces and orders its wheels carry,
    ``first_order_lines`` for its wheels, plus the imbalance line. Ball waviness (shared, with per-ball
    phase offsets, or per ball) through the shared ball surface's gains on the spin lines BS_n (module
    docstring); the spin lines other than BS_n (cage or outer order != 0) are not first-order lines of any
    source, and are not reported.

    Parameters
    ----------
    params : list of Parameters
        the chunk's configurations.
    lines : xarray.Dataset
        their line catalogue (config, peak), the study's (study_catalogue).
    max_frequency : float, optional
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
    status = np.zeros(n, np.int32)
    groups: dict = {}
    for c, p in enumerate(params):
        groups.setdefault(p.smooth_key(), []).append(c)
    names = list(lines.peak.values)
    omega_index = names.index("Omega") if "Omega" in names else None
    for members in groups.values():
        key = params[members[0]].smooth_wheel()
        surfaces = [s for s in RACE_SURFACES if any(getattr(params[c].waviness, s) for c in members)]
        balls = {c: _ball_amplitudes(params[c]) for c in members if has_ball_waviness(params[c])}
        surfaces += ["ball"] if balls else []
        # every order up to the largest, rounded up to a multiple of ORDER_BLOCK: the chunks of a study,
        # whose largest orders differ by chance, then share one table (_GAINS_CACHE)
        top = max(
            [h.order for c in members for s in surfaces if s != "ball" for h in getattr(params[c].waviness, s)]
            + [order for values in balls.values() for order in values],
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
            a = np.zeros((len(members), len(surfaces), len(orders)))
            ph = np.zeros_like(a)
            for w, c in enumerate(members):
                for i, s in enumerate(surfaces):
                    if s == "ball":
                        for order, value in balls.get(c, {}).items():
                            a[w, i, order - 1], ph[w, i, order - 1] = abs(value), np.angle(value)
                        continue
                    for h in getattr(params[c].waviness, s):  # orders are 1 .. top
                        a[w, i, h.order - 1] = h.amplitude
                        ph[w, i, h.order - 1] = h.phase
            found = _sum_lines(operators, a, ph)[:, 0]  # (wheel, gain peak, channel)
            position = {k: i for i, k in enumerate(names)}
            pairs = [(position[k], g) for g, k in enumerate(gains.peak.values) if k in position]
            if pairs:
                where, taken = map(list, zip(*pairs))
                out[:, where] = found[:, taken]
        if omega_index is not None:
            # the imbalance is linear in F_e: one operator per group
            operator = _cached(("imbalance", key), lambda: _imbalance_operator(key))
            omega = rpm_to_rad_s(key.operation.speed_rpm)
            loads = np.array([imbalance_load(params[c].wheel, omega) for c in members])
            out[:, omega_index] += loads @ operator.T
        amp[members] = out
    kinds = lines["peak_kind"].values
    race_orders = np.abs(lines["peak_cage_order"].values) + np.abs(lines["peak_outer_order"].values)
    on = np.isin(kinds, ("natural", "extra"), invert=True) & (
        (lines["peak_spin_order"].values == 0) | (race_orders == 0)
    )
    kept = (
        on[None, :] & np.isfinite(lines["line_frequency"].transpose("config", "peak").values) & (status == 0)[:, None]
    )
    floor = np.zeros((n, len(CHANNELS)))
    out = lines_dataset(amp, kept, floor, lines, max_frequency=max_frequency)
    out["peak_floor"].attrs["long_name"] = "0: the first-order lines have no numerical floor"
    out["peak_above_floor"] = out["peak_above_floor"].where(~kept[..., None], np.inf).where(kept[..., None])
    return out, status, {}

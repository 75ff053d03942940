"""First-order gains as a labelled Dataset, their sum over many wheels, and a lines study from them.

``first_order_gains`` tabulates G and s of _first_order.py over speeds, surfaces and orders for the
catalogue lines; ``first_order_lines`` sums sum_{surface, order} G A e^{i s psi} for many wheels at once
(one complex matrix product); ``first_order_study_lines`` is the ``method = "first_order"`` lines
study (plus the imbalance line, the linear response at Omega as in dynamics.steady_start).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from ..system import CHANNEL_UNITS, CHANNELS
from ._first_order import RACE_SURFACES, gain_grid, harmonic_responses

#: Gains tables kept per process for the chunks of a first-order lines study (wheel, surfaces, top order).
_GAINS_CACHE: dict = {}
_GAINS_CACHE_SIZE = 8
#: Relative size (of the largest line of any harmonic at that speed) below which a gain is round-off: 0.
GAIN_FLOOR = 1e-6
#: |s| must be within this of 1 (a line from both e^{+i psi} and e^{-i psi} is not a single-sign line).
SIGN_TOLERANCE = 1e-3


def _catalogue(params: Parameters, speed_rpm: float):
    from ..bearing import ball_kinematics
    from ..spectra import line_catalogue

    kin = ball_kinematics(params.bearing, params.material, speed_rpm)
    hz = 1 / (2 * np.pi)
    lines = line_catalogue(kin.speed * hz, kin.cage_speed * hz, kin.spin_speed * hz)
    keep = np.isin(lines["peak_kind"].values, ("natural", "extra"), invert=True) & (
        lines["peak_spin_order"].values == 0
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
    """First-order gains of every catalogue line per unit amplitude of each race harmonic.

    Parameters
    ----------
    params : Parameters
        The wheel (its waviness is ignored: the gains are about the smooth wheel's static equilibrium
        under gravity; formulation and phase convention as configured).
    speeds_rpm : float or sequence of float
        Wheel speeds [rpm].
    surfaces : sequence of str
        Race surfaces among inner_radial, inner_axial, outer_radial, outer_axial (ball waviness is not
        supported: ValueError).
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
        if s not in RACE_SURFACES:
            raise InputError(
                f"surface = {s!r} is not valid: must be one of {', '.join(RACE_SURFACES)} "
                f"(ball waviness needs a third torus angle, not supported)"
            )
    orders = np.array(list(orders), int)
    if orders.size == 0 or orders.min() < 1:
        raise InputError(f"orders = {orders.tolist()} is out of range: must be integers >= 1")
    channels = list(CHANNELS) if channels is None else list(channels)
    bad = [c for c in channels if c not in CHANNELS]
    if bad:
        raise InputError(f"channels {bad} are not valid: must be among {', '.join(CHANNELS)}")
    pick = [CHANNELS.index(c) for c in channels]
    catalogue = _catalogue(params, float(speeds[0]))
    lattice = np.stack([catalogue[k].values for k in ("peak_cage_order", "peak_outer_order")], axis=1).astype(int)
    shape = (speeds.size, len(surfaces), orders.size, lattice.shape[0], len(pick))
    gain, sign = np.zeros(shape, complex), np.zeros(shape[:-1])
    frequency = np.zeros((speeds.size, lattice.shape[0]))
    harmonics = [(s, int(n), ph) for s in surfaces for n in orders for ph in (0.0, np.pi / 2)]
    grid = gain_grid(np.r_[orders, np.abs(lattice).max()])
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
    units = "N/m, N m/m (see channel_unit)"
    return xr.Dataset(
        {
            "gain_real": (dims, gain.real, {"units": units, "long_name": "first-order line gain, real part"}),
            "gain_imag": (dims, gain.imag, {"units": units, "long_name": "first-order line gain, imaginary part"}),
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
    g = gains.gain_real.values + 1j * gains.gain_imag.values  # (v, s, o, k, c)
    s = np.nan_to_num(gains.phase_sign.values)[..., None]
    n_w, (n_v, n_s, n_o, n_k, n_c) = amp.shape[0], g.shape
    out = np.zeros((n_w, n_v, n_k, n_c), complex)
    for sign in (1.0, -1.0):
        part = np.where(s == sign, g, 0).transpose(1, 2, 0, 3, 4).reshape(n_s * n_o, -1)
        c = (amp * np.exp(1j * sign * ph)).reshape(n_w, -1)
        out += (c @ part).reshape(n_w, n_v, n_k, n_c)
    return xr.DataArray(
        out,
        dims=("wheel", "speed_rpm", "peak", "channel"),
        coords={k: gains[k] for k in ("speed_rpm", "peak", "channel")},
        attrs={"long_name": "first-order line amplitudes (complex, single-sided peak)"},
    )


def _wheel_key(p: Parameters):
    """What the gains depend on: the wheel without its waviness and imbalance."""
    import dataclasses

    from .._params import Waviness

    return p.replace(
        waviness=Waviness(), wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0)
    )


def _imbalance_operator(p: Parameters) -> np.ndarray:
    """(10, 13) complex: the Omega line (lattice (1, 1)) of every channel per unit imbalance load amplitude
    F_e (SystemModel.imbalance_amplitude), for the wheel linearised at its static equilibrium
    (dynamics.steady_start): X = (D(Omega) + K_B)^{-1} F_e (Eqs. 2-3, 32, 43-45); the line is Re(X e^{i Omega t})."""
    from ..bearing import rpm_to_rad_s, solve_load_distribution
    from ..dynamics import static_equilibrium
    from ..system import SystemModel
    from ..system._model import FLYWHEEL, SPINDLE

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


def first_order_study_lines(params: list[Parameters], lines: xr.Dataset, *, max_frequency: float | None = None):
    """(lines Dataset in steady_lines' layout, status (n,), extra) of a lines study with ``method =
    "first_order"``: the configurations grouped by what the gains depend on (wheel without waviness and
    imbalance, speed), one ``first_order_gains`` per group over the surfaces and orders its wheels carry,
    ``first_order_lines`` for its wheels, plus the imbalance line. Ball waviness: STATUS_HB_UNSUPPORTED."""
    from ..bearing import rpm_to_rad_s
    from ..kernels import _layout as L
    from ..system import SystemModel
    from ._lines import lines_dataset

    n, m = len(params), lines.sizes["peak"]
    amp = np.full((n, m, len(CHANNELS)), np.nan, complex)
    status = np.zeros(n, np.int32)
    groups: dict = {}
    for c, p in enumerate(params):
        if p.waviness.ball:
            status[c] = L.STATUS_HB_UNSUPPORTED
        else:
            groups.setdefault(_wheel_key(p), []).append(c)
    names = list(lines.peak.values)
    omega_index = names.index("Omega") if "Omega" in names else None
    for key, members in groups.items():
        surfaces = [s for s in RACE_SURFACES if any(getattr(params[c].waviness, s) for c in members)]
        # every order up to the largest: the chunks of a study then share one table (_GAINS_CACHE)
        top = max([h.order for c in members for s in surfaces for h in getattr(params[c].waviness, s)], default=0)
        orders = list(range(1, top + 1))
        out = np.zeros((len(members), m, len(CHANNELS)), complex)
        if surfaces:
            cache_key = (key, tuple(surfaces), top)
            if cache_key not in _GAINS_CACHE:
                if len(_GAINS_CACHE) >= _GAINS_CACHE_SIZE:
                    _GAINS_CACHE.pop(next(iter(_GAINS_CACHE)))
                _GAINS_CACHE[cache_key] = first_order_gains(
                    key, key.operation.speed_rpm, surfaces=surfaces, orders=orders
                )
            gains = _GAINS_CACHE[cache_key]
            a = np.zeros((len(members), len(surfaces), len(orders)))
            ph = np.zeros_like(a)
            for w, c in enumerate(members):
                for i, s in enumerate(surfaces):
                    for h in getattr(params[c].waviness, s):
                        a[w, i, orders.index(h.order)] = h.amplitude
                        ph[w, i, orders.index(h.order)] = h.phase
            found = first_order_lines(gains, a, ph).values[:, 0]  # (wheel, gain peak, channel)
            where = [names.index(k) for k in gains.peak.values if k in names]
            out[:, where] = found[:, [list(gains.peak.values).index(names[k]) for k in where]]
        if omega_index is not None:
            operator = _imbalance_operator(key)  # the imbalance is linear in F_e: one operator per group
            for w, c in enumerate(members):
                system = SystemModel.from_parameters(params[c])
                out[w, omega_index] += operator @ system.imbalance_amplitude(rpm_to_rad_s(key.operation.speed_rpm))
        amp[members] = out
    kinds = lines["peak_kind"].values
    on = np.isin(kinds, ("natural", "extra"), invert=True) & (lines["peak_spin_order"].values == 0)
    kept = (
        on[None, :] & np.isfinite(lines["line_frequency"].transpose("config", "peak").values) & (status == 0)[:, None]
    )
    floor = np.zeros((n, len(CHANNELS)))
    out = lines_dataset(amp, kept, floor, lines, max_frequency=max_frequency)
    out["peak_floor"].attrs["long_name"] = "0: the first-order lines have no numerical floor"
    out["peak_above_floor"] = out["peak_above_floor"].where(~kept[..., None], np.inf).where(kept[..., None])
    return out, status, {}

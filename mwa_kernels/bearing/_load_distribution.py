"""Batched quasi-static load distribution and bearing stiffness (docs/model.md sections 4 and 6), as a
labelled xarray Dataset. The solve itself is the Taichi kernel of kernels/_load_distribution.py.

Any external load is solved, none axial included, for bearings with or without clearance: each
configuration starts from the start that suits its load and, where that fails, from the other one
(bearing/_batch.py, load_starts; docs/model.md, Load distribution). Displacements are reported from the
free-contact position (u = 0, every ball just touching at beta0) and from the centred position (rings
concentric and coplanar, as ISO/TS 16281 and the catalogues report them; docs/model.md, Clearance)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._checks import bounds, check_range
from .._errors import InputError
from .._params import MAX_SPEED_RPM, Parameters
from .._runtime import ensure_runtime
from .._status import Status, status_attrs
from ..kernels import _layout as L
from ._batch import RACE_RESIDUAL_TOLERANCE, pack_batch

DOFS = ("u", "v", "w", "theta_u", "theta_v")
FORCE_COMPONENTS = ("f_u", "f_v", "f_w", "m_u", "m_v")
_DOF_UNITS = ("m", "m", "m", "rad", "rad")
_FORCE_UNITS = ("N", "N", "N", "N m", "N m")
_BALL_ATTRS = {
    "Q_inner": ("N", "inner contact load Q_i"),
    "Q_outer": ("N", "outer contact load Q_o"),
    "beta_inner": ("rad", "inner contact angle beta_i"),
    "beta_outer": ("rad", "outer contact angle beta_o"),
    "delta_inner": ("m", "inner contact deflection delta_i"),
    "delta_outer": ("m", "outer contact deflection delta_o"),
    "film_inner": ("m", "inner central film thickness h_ci"),
    "film_outer": ("m", "outer central film thickness h_co"),
    "friction_inner": ("N", "inner raceway-control friction, lambda_i M_g / d_b limited by the traction mu Q_i"),
    "friction_outer": ("N", "outer raceway-control friction, lambda_o M_g / d_b limited by the traction mu Q_o"),
}


def _per_config(name: str, value, n: int, shape: tuple[int, ...] = ()) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == shape:
        arr = np.broadcast_to(arr, (n, *shape))
    if arr.shape != (n, *shape):
        raise InputError(
            f"{name} has shape {arr.shape}: must be {shape or 'a scalar'} or ({n}, {', '.join(map(str, shape))})".replace(
                ", )", ")"
            )
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        index = np.argwhere(bad)[0]
        raise InputError(f"{name}[{', '.join(map(str, index))}] = {arr[tuple(index)]} is not finite")
    return np.array(arr)


@dataclass
class _Prepared:
    params: list
    loads: np.ndarray
    speeds: np.ndarray
    times: np.ndarray
    smooth: np.ndarray
    batch: object
    dtype: type


def _prepare(
    params,
    load,
    speed_rpm,
    waviness_time,
    formulation,
    waviness_phase,
    hertz,
    n_configs,
    tolerance,
    extra_sizes=(),
    starts=True,
) -> _Prepared:
    """Validate and broadcast the inputs of a batch, then pack the kernel tables (with race starts
    unless ``starts`` is False: races held)."""
    if params is None:
        params = Parameters()
    plist = [params] if isinstance(params, Parameters) else list(params)
    for i, p in enumerate(plist):
        if not isinstance(p, Parameters):
            raise InputError(f"params[{i}] is a {type(p).__name__}: must be mwa_kernels.Parameters")
    sizes = {len(plist), *extra_sizes}
    for value, ndim in ((load, 2), (speed_rpm, 1), (waviness_time, 1)):
        if value is not None and np.ndim(value) == ndim:
            sizes.add(len(value))
    if n_configs is not None:
        sizes.add(int(n_configs))
    n = max(sizes)
    if len(plist) == 1:
        plist = plist * n
    if len(plist) != n or any(s not in (1, n) for s in sizes):
        raise InputError(f"batch sizes disagree: {sorted(sizes)} (params, load, speed_rpm, waviness_time, n_configs)")
    plist = [p.with_values("model", formulation=formulation, waviness_phase=waviness_phase, hertz=hertz) for p in plist]
    if load is None:
        loads = np.array([[0.0, 0.0, p.operation.preload, 0.0, 0.0] for p in plist])
    else:
        loads = _per_config("load", load, n, (5,))
    speeds = (
        np.array([p.operation.speed_rpm for p in plist])
        if speed_rpm is None
        else _per_config("speed_rpm", speed_rpm, n)
    )
    out_of_range = (speeds < 0) | (speeds > MAX_SPEED_RPM)
    if out_of_range.any():
        i = int(np.argmax(out_of_range))
        check_range(f"speed_rpm[{i}]", float(speeds[i]), "rpm", bounds(0.0, MAX_SPEED_RPM))
    smooth = np.full(n, waviness_time is None)
    times = np.zeros(n) if waviness_time is None else _per_config("waviness_time", waviness_time, n)
    if tolerance is not None and not (0.0 < float(tolerance) < 1e-2):
        raise InputError(f"tolerance = {tolerance} is out of range: must be in (0, 0.01)")
    runtime = ensure_runtime()
    tol = RACE_RESIDUAL_TOLERANCE[runtime.precision] if tolerance is None else float(tolerance)
    batch = pack_batch(plist, loads, speeds, times, smooth, tol, runtime.dtype, runtime.precision, starts=starts)
    return _Prepared(plist, loads, speeds, times, smooth, batch, runtime.dtype)


def solve_load_distribution(
    params: Parameters | Sequence[Parameters] | None = None,
    *,
    load: Sequence[float] | np.ndarray | None = None,
    speed_rpm: float | Sequence[float] | np.ndarray | None = None,
    waviness_time: float | Sequence[float] | np.ndarray | None = None,
    formulation: str | None = None,
    waviness_phase: str | None = None,
    hertz: str | None = None,
    n_configs: int | None = None,
    initial_displacement: np.ndarray | None = None,
    tolerance: float | None = None,
) -> xr.Dataset:
    """Solve the load distribution (Eq. 24) of a batch of single bearings in one kernel launch.

    ``params``: one Parameters (default: ``Parameters()``, the paper's wheel without waviness) or one
    per configuration. ``load``: the external load [F_u, F_v, F_w, M_u, M_v] on the outer race
    [N, N m], shape (5,) or (n, 5); default the preload [0, 0, F_a, 0, 0]. ``speed_rpm``: scalar or (n,), default each configuration's
    operation.speed_rpm. ``waviness_time`` [s]: None for smooth races and balls, else the time at
    which the configured waviness (and the ball azimuths) are frozen. ``formulation``,
    ``waviness_phase``, ``hertz`` override the configurations' model options. ``n_configs`` sets the
    batch size when everything else is scalar. ``initial_displacement`` (n, 5) replaces the built-in
    start. ``tolerance``: race residual relative to the load scale F_s (default 1e-10 in f64; balls 1/100 of it).
    Returns a Dataset with dims (config, ball), (config, dof) and (config, force_component, dof)
    and a per-configuration ``status`` (0 = converged; see ``status_message``).

    Parameters
    ----------
    params : Parameters or sequence of Parameters, optional
        one configuration for all, or one per configuration (default: ``Parameters()``, the paper's
        wheel without waviness).
    load : array_like, optional
        external load [F_u, F_v, F_w, M_u, M_v] on the outer race [N, N m], (5,) or (n, 5); default
        the preload [0, 0, F_a, 0, 0].
    speed_rpm : float or array_like, optional
        wheel speed [rpm], scalar or (n,); default each configuration's operation.speed_rpm.
    waviness_time : float or array_like, optional
        time [s] at which the waviness and the ball azimuths are frozen; None: smooth races and
        balls.
    formulation : str, optional
        'consistent' or 'paper', overriding the configurations' model option.
    waviness_phase : str, optional
        'paper' or 'geometric', likewise.
    hertz : str, optional
        'exact' or 'hamrock-brewe', likewise.
    n_configs : int, optional
        the batch size when everything else is scalar.
    initial_displacement : ndarray, optional
        (n, 5) start of the race displacement [m, rad].
    tolerance : float, optional
        race residual relative to the load scale F_s, in (0, 0.01).

    Returns
    -------
    xarray.Dataset
        per-ball loads, angles, deflections and films (config, ball), the pre-deflection
        `displacement` (config, dof), `restoring_force`, `stiffness`, `stiffness_fd_diagonal`,
        `linear_stiffness`, `status` and `status_message` per configuration, units in attrs.

    Raises
    ------
    ValueError
        inputs of disagreeing batch sizes, non-finite values, speeds outside [0, MAX_SPEED_RPM = 100000] rpm, an
        invalid option or tolerance. A configuration that does not converge is not an error: its
        status says why.
    """
    prep = _prepare(params, load, speed_rpm, waviness_time, formulation, waviness_phase, hertz, n_configs, tolerance)
    n = len(prep.params)
    start = (
        prep.batch.start
        if initial_displacement is None
        else _per_config("initial_displacement", initial_displacement, n, (5,))
    )
    result = _run_kernel(prep.batch, np.ascontiguousarray(start, dtype=prep.dtype), prep.dtype)
    failed = np.flatnonzero(result["status"] != Status.CONVERGED)
    if initial_displacement is None and failed.size:
        # the other start (bearing/_batch.py, load_starts) for those that failed: a preloaded bearing's
        # start can miss a clearance bearing's solution and the other way round
        retry = _run_kernel(
            _rows(prep.batch, failed), np.ascontiguousarray(prep.batch.fallback_start[failed]), prep.dtype
        )
        better = retry["status"] == Status.CONVERGED
        for name, values in retry.items():
            result[name][failed[better]] = values[better]
    return _to_dataset(prep, result)


def _rows(batch, rows: np.ndarray):
    """The batch restricted to ``rows`` (the kernel tables only)."""
    from dataclasses import replace

    return replace(
        batch,
        table=np.ascontiguousarray(batch.table[rows]),
        harmonics=np.ascontiguousarray(batch.harmonics[rows]),
        ball_phase=np.ascontiguousarray(batch.ball_phase[rows]),
        start=batch.start[rows],
        constants=[batch.constants[r] for r in rows],
        fallback_start=None if batch.fallback_start is None else batch.fallback_start[rows],
    )


def bearing_force(
    displacement: Sequence[float] | np.ndarray,
    params: Parameters | Sequence[Parameters] | None = None,
    *,
    speed_rpm: float | Sequence[float] | np.ndarray | None = None,
    waviness_time: float | Sequence[float] | np.ndarray | None = None,
    formulation: str | None = None,
    waviness_phase: str | None = None,
    hertz: str | None = None,
    tolerance: float | None = None,
) -> xr.Dataset:
    """Restoring force f(u) (Eq. 23) and stiffness -df/du at prescribed race displacements
    ``displacement`` (5,) or (n, 5) [m, rad], every ball in equilibrium (Eqs. 20-21), the race not.
    Same per-ball outputs and labels as solve_load_distribution.

    Parameters
    ----------
    displacement : array_like
        outer-race displacement [u, v, w, theta_u, theta_v] relative to the inner race [m, rad],
        (5,) or (n, 5).
    params : Parameters or sequence of Parameters, optional
        default ``Parameters()``, the paper's wheel without waviness.
    speed_rpm : float or array_like, optional
        wheel speed [rpm]; default operation.speed_rpm.
    waviness_time : float or array_like, optional
        time [s] the waviness is frozen at; None: smooth.
    formulation : str, optional
        overrides model.formulation.
    waviness_phase : str, optional
        overrides model.waviness_phase.
    hertz : str, optional
        overrides model.hertz.
    tolerance : float, optional
        ball residual scale, as in solve_load_distribution.

    Returns
    -------
    xarray.Dataset
        `restoring_force` f(u), `stiffness` -df/du and the per-ball outputs, labelled as by
        solve_load_distribution.

    Raises
    ------
    ValueError
        inputs of disagreeing batch sizes or non-finite values.
    """
    disp = np.asarray(displacement, dtype=float)
    extra = (len(disp),) if disp.ndim == 2 else ()
    prep = _prepare(
        params, None, speed_rpm, waviness_time, formulation, waviness_phase, hertz, None, tolerance, extra, starts=False
    )
    n = len(prep.params)
    disp = _per_config("displacement", disp, n, (5,))
    from ..kernels import load_distribution_kernels

    nb = prep.batch.n_balls_max
    out = _outputs(n, nb, prep.dtype, disp)
    residual = np.zeros(n, prep.dtype)
    load_distribution_kernels().evaluate(
        prep.batch.table,
        prep.batch.harmonics,
        prep.batch.ball_phase,
        out["balls"],
        out["ball_out"],
        out["displacement"],
        0,
        out["force"],
        out["stiffness"],
        out["status"],
        out["unloaded"],
        residual,
    )
    out["residual"][:, 1] = residual
    out["residual"][:, 0] = np.nan
    prep.loads = np.zeros((n, 5))
    return _to_dataset(prep, out)


def _outputs(n: int, nb: int, dtype, displacement: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "balls": np.zeros((n, nb, L.N_WARM), dtype),
        "ball_out": np.full((n, nb, L.N_BALL_OUTPUTS), np.nan, dtype),
        "displacement": np.ascontiguousarray(displacement, dtype=dtype).copy(),
        "force": np.full((n, 5), np.nan, dtype),
        "stiffness": np.full((n, 5, 5), np.nan, dtype),
        "stiffness_fd": np.full((n, 5), np.nan, dtype),
        "status": np.full(n, Status.CONVERGED, np.int32),
        "iterations": np.zeros(n, np.int32),
        "unloaded": np.zeros(n, np.int32),
        "residual": np.zeros((n, 2), dtype),
    }


def _run_kernel(batch, start: np.ndarray, dtype) -> dict[str, np.ndarray]:
    from ..kernels import load_distribution_kernels

    out = _outputs(batch.table.shape[0], batch.n_balls_max, dtype, start)
    load_distribution_kernels().solve(
        batch.table,
        batch.harmonics,
        batch.ball_phase,
        out["balls"],
        out["ball_out"],
        out["displacement"],
        0,
        out["force"],
        out["stiffness"],
        out["stiffness_fd"],
        out["status"],
        out["iterations"],
        out["unloaded"],
        out["residual"],
    )
    return out


#: Largest magnitude of a loaded contact's angle at a solution [rad]: beyond 90 deg the contact normal points
#: away from the groove, the ball would be out of it (a geometry out of scale, e.g. in mm, solves to such
#: angles, -176 deg). The sign is the flank: a reversed axial load puts the balls on the other one (beta < 0),
#: a radial load on a deep-groove bearing at its bottom (beta = 0), both solutions of a real bearing.
MAX_CONTACT_ANGLE = 0.5 * math.pi


def _flag_implausible_angles(r: dict[str, np.ndarray], ball_valid: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Set the status of every converged configuration with a loaded contact at an angle of at least
    MAX_CONTACT_ANGLE (or not finite) to Status.ANGLE_IMPLAUSIBLE; returns each configuration's message,
    the worst angle named there."""
    messages = np.array(Status.messages(r["status"]), dtype=object)
    out = r["ball_out"].astype(float)
    worst = np.zeros(r["status"].shape, float)
    where = np.full(r["status"].shape, "", dtype=object)
    for side in ("inner", "outer"):
        load, beta = (L.BALL_OUTPUTS.index(f"{q}_{side}") for q in ("Q", "beta"))
        loaded = ball_valid & (out[:, :, load] > threshold)
        angle = np.where(loaded, out[:, :, beta], 0.0)
        size = np.where(np.isfinite(angle), np.abs(angle), np.inf)
        for c in np.flatnonzero(size.max(axis=1) > worst):
            j = int(np.argmax(size[c]))
            worst[c], where[c] = size[c, j], f"ball {j}: beta_{side[0]} = {math.degrees(angle[c, j]):.4g} deg"
    bad = (r["status"] == Status.CONVERGED) & (worst >= MAX_CONTACT_ANGLE)
    r["status"][bad] = Status.ANGLE_IMPLAUSIBLE
    for c in np.flatnonzero(bad):
        messages[c] = f"{Status.ANGLE_IMPLAUSIBLE.message} ({where[c]})"
    return messages


def _to_dataset(prep: _Prepared, r: dict[str, np.ndarray]) -> xr.Dataset:
    plist, batch, loads, speeds, times, smooth = (
        prep.params,
        prep.batch,
        prep.loads,
        prep.speeds,
        prep.times,
        prep.smooth,
    )
    n, nb = batch.table.shape[0], batch.n_balls_max
    n_balls = np.array([p.bearing.n_balls for p in plist])
    ball_valid = np.arange(nb)[None, :] < n_balls[:, None]
    scale = np.array([c.load_scale for c in batch.constants])
    threshold = (L.CONTACT_LOSS_FRACTION * scale)[:, None]
    messages = _flag_implausible_angles(r, ball_valid, threshold)  # a result only where a bearing can have it
    ok = r["status"] == Status.CONVERGED
    data = {}
    for k, name in enumerate(L.BALL_OUTPUTS):
        values = np.where(ball_valid, r["ball_out"][:, :, k], np.nan).astype(float)
        unit, long_name = _BALL_ATTRS[name]
        data[name] = (("config", "ball"), values, {"units": unit, "long_name": long_name})
    for k, name in enumerate(("ball_v_y", "ball_v_z")):
        data[name] = (
            ("config", "ball"),
            np.where(ball_valid, r["balls"][:, :, k], np.nan).astype(float),
            {"units": "m", "long_name": f"ball-centre displacement {name[-3:]} (docs/model.md section 4)"},
        )
    for side in ("inner", "outer"):
        lost = ball_valid & ~(r["ball_out"][:, :, 0 if side == "inner" else 1] > threshold)
        data[f"contact_lost_{side}"] = (
            ("config", "ball"),
            lost,
            {"long_name": f"{side} contact carries less than {L.CONTACT_LOSS_FRACTION:g} F_s"},
        )
    data["displacement"] = (
        ("config", "dof"),
        r["displacement"].astype(float),
        {
            "units": "m (u, v, w), rad (theta_u, theta_v)",
            "long_name": "outer-race displacement relative to the inner race from the free-contact "
            "position (pre-deflection)",
        },
    )
    # the same from the centred position, rings concentric and coplanar (ISO/TS 16281, catalogues)
    centred = r["displacement"].astype(float).copy()
    centred[:, 2] += np.array([p.bearing.centred_offset for p in plist])
    data["displacement_centred"] = (
        ("config", "dof"),
        centred,
        {
            "units": "m (u, v, w), rad (theta_u, theta_v)",
            "long_name": "outer-race displacement from the centred position (groove-curvature "
            "centres in one radial plane; docs/model.md, Clearance)",
        },
    )
    carrying = ball_valid & (r["ball_out"][:, :, 0] > threshold[:, :1]) & (r["ball_out"][:, :, 1] > threshold[:, :1])
    data["ball_loaded"] = (
        ("config", "ball"),
        carrying,
        {"long_name": f"both contacts carry at least {L.CONTACT_LOSS_FRACTION:g} F_s"},
    )
    data["balls_loaded"] = (("config",), carrying.sum(axis=1), {"long_name": "balls that carry load"})
    data["restoring_force"] = (
        ("config", "force_component"),
        r["force"].astype(float),
        {
            "units": "N (f_u, f_v, f_w), N m (m_u, m_v)",
            "long_name": "bearing restoring force on the outer race f(u) (Eq. 23)",
        },
    )
    data["external_load"] = (
        ("config", "force_component"),
        loads,
        {"units": "N, N m", "long_name": "external load on the outer race"},
    )
    data["stiffness"] = (
        ("config", "force_component", "dof"),
        r["stiffness"].astype(float),
        {"units": "N/m, N/rad, N m/m, N m/rad", "long_name": "bearing stiffness K_b = -df/du (full, analytic)"},
    )
    fd = r["stiffness_fd"].astype(float)
    data["stiffness_fd_diagonal"] = (
        ("config", "dof"),
        fd,
        {"units": "N/m, N m/rad", "long_name": "paper's stiffness: central difference of each f_k along u_k"},
    )
    paper = np.array([p.model.formulation == "paper" for p in plist])
    linear = np.where(paper[:, None, None], fd[:, :, None] * np.eye(5)[None], r["stiffness"].astype(float))
    data["linear_stiffness"] = (
        ("config", "force_component", "dof"),
        linear,
        {
            "units": "N/m, N/rad, N m/m, N m/rad",
            "long_name": "stiffness the formulation uses (full matrix; diagonal FD under 'paper')",
        },
    )
    data["status"] = (("config",), r["status"], status_attrs())
    data["status_message"] = (("config",), messages)
    data["iterations"] = (("config",), r["iterations"], {"long_name": "Newton iterations of the race equilibrium"})
    data["balls_unloaded"] = (("config",), r["unloaded"], {"long_name": "balls with a lost contact"})
    data["residual_race"] = (
        ("config",),
        r["residual"][:, 0].astype(float),
        {"units": "1", "long_name": "max |F_ext + f| / scale"},
    )
    data["residual_ball"] = (
        ("config",),
        r["residual"][:, 1].astype(float),
        {"units": "1", "long_name": "max ball |R| / F_s"},
    )
    consts = batch.constants
    coords = {
        "config": np.arange(n),
        "ball": np.arange(nb),
        "dof": list(DOFS),
        "force_component": list(FORCE_COMPONENTS),
        "dof_unit": ("dof", list(_DOF_UNITS)),
        "force_unit": ("force_component", list(_FORCE_UNITS)),
        "speed_rpm": ("config", speeds, {"units": "rpm", "long_name": "wheel speed"}),
        "waviness_time": (
            "config",
            np.where(smooth, np.nan, times),
            {"units": "s", "long_name": "time the waviness is frozen at (NaN: smooth)"},
        ),
        "formulation": ("config", [p.model.formulation for p in plist]),
        "waviness_phase": ("config", [p.model.waviness_phase for p in plist]),
        "n_balls": ("config", n_balls),
        "contact_angle_deg": (
            "config",
            [p.bearing.free_contact_angle_deg for p in plist],
            {"units": "deg", "long_name": "nominal (free) contact angle beta0, given or from the clearance"},
        ),
        "diametral_clearance": (
            "config",
            [p.bearing.clearance for p in plist],
            {"units": "m", "long_name": "diametral clearance P_d (given, or 2 A_0 (1 - cos beta0))"},
        ),
        "axial_play": (
            "config",
            [p.bearing.axial_play for p in plist],
            {"units": "m", "long_name": "total axial play 2 A_0 sin beta0 (docs/model.md, Clearance)"},
        ),
        "K_inner": (
            "config",
            [c.inner.stiffness for c in consts],
            {"units": "N/m^1.5", "long_name": "Hertz stiffness K_i"},
        ),
        "K_outer": (
            "config",
            [c.outer.stiffness for c in consts],
            {"units": "N/m^1.5", "long_name": "Hertz stiffness K_o"},
        ),
        "centrifugal_force": ("config", [c.kinematics.centrifugal_force for c in consts], {"units": "N"}),
        "gyroscopic_moment": ("config", [c.kinematics.gyroscopic_moment for c in consts], {"units": "N m"}),
        "cage_frequency": ("config", [c.kinematics.cage_speed_rad_s / (2 * math.pi) for c in consts], {"units": "Hz"}),
        "load_scale": ("config", scale, {"units": "N", "long_name": "load scale F_s of the tolerances"}),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        title="mwa_kernels bearing load distribution",
        model="docs/model.md sections 2-4, 6",
        converged=int(ok.sum()),
        failed=int((~ok).sum()),
    )
    return ds

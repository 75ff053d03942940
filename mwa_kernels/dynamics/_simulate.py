"""Batched nonlinear time response of the wheel (docs/model.md section 7): host side of the Taichi
integrator (kernels/_integrator.py), returning a labelled Dataset (config, time, channel)."""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._progress import compile_phase, kernels_ready, progress_bar, report_progress
from .._runtime import ensure_runtime
from .._status import Status, status_attrs
from ..bearing import RACE_RESIDUAL_TOLERANCE, pack_batch
from ..kernels import _layout as L
from ..system import WHEEL_LAYOUT, SystemModel, common_layout, structure_attrs
from ._screen import physical_screen
from ._settings import check_structure_step, check_time_settings
from ._start import steady_start

#: Default step [s]. RK4 is stable for omega dt < 2.8; the highest mode is ~4 kHz (omega_max ~ 2.5e4
#: rad/s, limit 1.1e-4 s): 5e-5 s leaves a margin of 2.2. RK4's amplitude error per step,
#: (omega dt)^6 / 144, is a numerical damping below the physical one (zeta = varsigma omega / 2) for
#: every mode (4 kHz: 0.02 against 0.25; 1 kHz: 2e-5 against 0.06). Measured: the paper case's line
#: amplitudes agree with a 2e-5 s run to 3e-4 up to 350 Hz and 1e-3 at 544 Hz
#: (the paper's 5000 rpm case, studies/paper_5000rpm.toml with simulation.dt = 2e-5); the error falls
#: 16-fold per halving (tests/test_dynamics.py).
DEFAULT_DT = 5e-5
INNER_SOLVES = ("one-step", "converged")


def _per_config(name, value, n, default):
    arr = np.asarray(default if value is None else value, float)
    arr = np.broadcast_to(arr, (n,)) if arr.ndim == 0 else arr
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite scalar or one value per configuration ({n})")
    return np.array(arr)


def _initial_state(initial_state, n: int, n_dof: int):
    """(q0, q0') (n, n_dof) each from ``initial_state``, checked."""
    try:
        q0, v0 = (np.broadcast_to(np.asarray(x, float), (n, n_dof)).copy() for x in initial_state)
    except (TypeError, ValueError):
        raise InputError(
            f"initial_state must be (q0, q0'), each of shape ({n_dof},) or ({n}, {n_dof}) [m, rad, m/s, rad/s]"
        ) from None
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(v0))):
        raise InputError("initial_state must be finite")
    return q0, v0


@dataclass
class _Request:
    """A checked request: one Parameters and speed [rpm] per configuration, steps per sample, samples,
    the caller's start state (None: computed) and the state layout they share (the wheel's, or the wheel
    on its structure: docs/model.md section 17)."""

    plist: list
    speeds_rpm: np.ndarray
    every: int
    n_samples: int
    start_state: tuple | None
    layout: object

    @property
    def n(self) -> int:
        return len(self.plist)


@dataclass
class _Start:
    """What comes before the integration: the systems, the screen, each configuration's status and
    message so far, the preload's pre-deflection, the static equilibrium and the start state."""

    systems: list
    screened: object
    status: np.ndarray
    messages: list
    pre_deflection: np.ndarray
    q_static: np.ndarray
    q0: np.ndarray
    v0: np.ndarray


@dataclass
class _KernelInputs:
    """The integrator's arrays, in the runtime's precision: the bearing tables (``batch``), the model
    matrices (``arrays``), the drive table, the state and the ball warm starts."""

    batch: object
    arrays: dict
    drive: np.ndarray
    q_state: np.ndarray
    v_state: np.ndarray
    balls: np.ndarray
    ball_out: np.ndarray


@dataclass
class _Recorded:
    """What the integration recorded: the channels, q, q', q'' (the state layout's record; one dummy
    sample without record_dofs) and the counters of failed ball solves and lost contacts."""

    channels: np.ndarray
    dofs: np.ndarray
    failures: np.ndarray
    lost: np.ndarray


def simulate(
    params: Parameters | Sequence[Parameters] | None = None,
    *,
    speed_rpm: float | Sequence[float] | None = None,
    t_end: float = 0.5,
    dt: float = DEFAULT_DT,
    sample_rate: float = 10_000.0,
    waviness: bool = True,
    formulation: str | None = None,
    waviness_phase: str | None = None,
    record_dofs: bool = False,
    steady_start_state: bool = True,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    chunk_samples: int = 500,
    progress: bool = False,
    inner_solves: str = "one-step",
    allow_contact_loss: bool = False,
) -> xr.Dataset:
    """Integrate a batch of wheel configurations from their start state to ``t_end`` [s].

    Each configuration has its own speed (``speed_rpm``, default operation.speed_rpm), imbalance,
    preload, waviness and formulation (its Parameters). ``dt`` [s] is the RK4 step; the channels are
    recorded at ``sample_rate`` [Hz] (a divisor of 1/dt), ``chunk_samples`` samples per kernel call.
    The settings are checked first (dynamics/_settings.py: step range, step count and memory limits).
    ``waviness=False`` runs smooth bearings.
    Every configuration first goes through the physical screen (dynamics/_screen.py, the one a study
    uses): one that fails it is flagged (status 10, the reason in ``status_message`` and ``screen``)
    and not run; with ``allow_contact_loss`` one whose only fault is a lost contact (balls unloaded at
    the static equilibrium, contacts opened by the waviness) runs, and says so (``contact_lost``).
    The start is the static equilibrium under gravity plus, with ``steady_start_state``, the linear
    steady imbalance response; ``initial_state`` (q0, q0') [m, rad, m/s, rad/s], each (n, n_dof) or (n_dof,) (n_dof 13, or with the structure's coordinates),
    replaces it. ``record_dofs`` also records q, q' and q'' (variables ``dofs``, ``velocities``,
    ``accelerations``). The channels are the bearing-pair load on the flywheel (``bearing_*``) and the
    interface loads the wheel applies to the fixed base (``interface_*``, docs/model.md, Interface loads).
    ``inner_solves``: ``"one-step"`` (default) lets each ball and film solve take its first Newton
    step from the warm start unconfirmed when the step is small (kernels/_ball.py, _contact.py);
    ``"converged"`` iterates every one to tolerance (slower; the reference for that choice).
    Returns a Dataset with dims (config, time, channel) and a status per configuration; a
    configuration that fails is flagged and frozen, its channels NaN, and the others go on.
    ``balls_lost_contact`` counts the balls that lost a contact during the run (the run can be
    trusted: status 0) and ``contact_lost`` marks every configuration that lost one (run or screen).

    Parameters
    ----------
    params : Parameters or sequence of Parameters, optional
        one wheel for all, or one per configuration (default: ``Parameters()``, the paper's wheel
        without waviness; :meth:`Parameters.paper` is the paper's case).
    speed_rpm : float or sequence of float, optional
        wheel speed(s) [rpm]; a list runs as one batch; default each configuration's
        operation.speed_rpm.
    t_end : float
        simulated time [s] from the start state.
    dt : float
        RK4 step [s] (default 5e-5).
    sample_rate : float
        rate the channels are recorded at [Hz], a divisor of 1/dt.
    waviness : bool
        False: smooth races and balls.
    formulation : str, optional
        overrides model.formulation.
    waviness_phase : str, optional
        overrides model.waviness_phase.
    record_dofs : bool
        also record q, q' and q''.
    steady_start_state : bool
        start from the static equilibrium plus the steady imbalance response (False: the static
        equilibrium at rest).
    initial_state : tuple of ndarray, optional
        (q0, q0'), each (n, n_dof) or (n_dof,), instead.
    chunk_samples : int
        samples per kernel call.
    progress : bool
        a progress bar (simulated time, rate, ETA) on stderr, after the compile phase: the kernels' first
        launch in this process, named on stderr (_progress.compile_phase).
    inner_solves : str
        'one-step' (default) or 'converged'.
    allow_contact_loss : bool
        run a configuration whose only fault in the screen is a lost contact.

    Returns
    -------
    xarray.Dataset
        ``channels`` (config, time, channel) with ``channel_unit``, ``status`` and
        ``status_message`` per configuration, the counters of failed ball solves and lost contacts,
        ``q_static``, the configuration's parameters as coordinates.

    Raises
    ------
    ValueError
        invalid settings (a step above 1e-4 s, a sample rate that does not divide 1/dt, a run
        shorter than one sample, an unknown inner_solves, ...); a configuration that fails is not an
        error: it is flagged and the others go on.
    """
    request = _check_request(
        params,
        speed_rpm,
        formulation=formulation,
        waviness_phase=waviness_phase,
        inner_solves=inner_solves,
        times=(t_end, dt, sample_rate),
        record_dofs=record_dofs,
        chunk_samples=chunk_samples,
        initial_state=initial_state,
    )
    runtime = ensure_runtime()
    kernel_sets = ("load_distribution", f"integrator {inner_solves}")
    compile_phase(kernel_sets, progress)  # Taichi's compilation named, before the bar that measures the work
    wall_start = _time.perf_counter()
    start = _screen_and_start(request, waviness, allow_contact_loss, steady_start_state)
    inputs = _kernel_inputs(request, start, waviness, runtime)
    started = _time.perf_counter()
    recorded = _integrate(inputs, start.status, request, dt, chunk_samples, record_dofs, inner_solves, progress)
    kernels_ready(kernel_sets)
    wall_integration = _time.perf_counter() - started
    messages = _final_status(start.status, start.messages, recorded, inputs.batch)
    return _dataset(
        request,
        start,
        recorded,
        messages,
        record_dofs=record_dofs,
        dt=dt,
        waviness=waviness,
        inner_solves=inner_solves,
        allow_contact_loss=allow_contact_loss,
        wall=(started - wall_start, wall_integration),
    )


def _check_request(
    params, speed_rpm, *, formulation, waviness_phase, inner_solves, times, record_dofs, chunk_samples, initial_state
) -> _Request:
    """Step 1: every input checked, before any work; one Parameters and speed per configuration."""
    plist = [params or Parameters()] if not isinstance(params, (list, tuple)) else list(params)
    for i, p in enumerate(plist):
        if not isinstance(p, Parameters):
            raise InputError(f"params[{i}] is a {type(p).__name__}: must be mwa_kernels.Parameters")
    plist = [p.with_values("model", formulation=formulation, waviness_phase=waviness_phase) for p in plist]
    speeds = None if speed_rpm is None else np.atleast_1d(np.asarray(speed_rpm, float))
    n = max(len(plist), 1 if speeds is None else len(speeds))
    plist = plist * n if len(plist) == 1 else plist
    speeds = _per_config("speed_rpm", speeds, n, [p.operation.speed_rpm for p in plist])
    plist = [p.with_values("operation", speed_rpm=float(s)) for p, s in zip(plist, speeds)]
    if inner_solves not in INNER_SOLVES:
        raise InputError(f"inner_solves = {inner_solves!r} is not valid: must be one of {', '.join(INNER_SOLVES)}")
    structures = _distinct_structures(plist)
    distinct = [SystemModel.from_parameters(p) for p in structures]
    for system in distinct:
        system.check_time_domain("the time response")
    layout = common_layout(distinct)
    t_end, dt, sample_rate = times
    every, n_samples = check_time_settings(
        t_end, dt, sample_rate, n_configs=n, record_dofs=record_dofs, chunk_samples=chunk_samples, layout=layout
    )
    for p in structures:
        check_structure_step(p, dt)
    start_state = None if initial_state is None else _initial_state(initial_state, n, layout.n_dof)
    return _Request(plist, speeds, every, n_samples, start_state, layout)


def _distinct_structures(plist) -> list:
    """One Parameters per distinct (wheel, structure) of ``plist``: what sets a state layout and its modes."""
    seen = {}
    for p in plist:
        seen.setdefault((p.wheel, p.structure), p)
    return list(seen.values())


def _screen_and_start(request: _Request, waviness, allow_contact_loss, steady_start_state) -> _Start:
    """Step 2: the physical screen (the quasi-static preload of one bearing at each configuration's speed,
    docs/model.md section 4; the waviness check; the static equilibrium under gravity), each
    configuration's status and message from it, and the start state (docs/model.md section 7)."""
    plist, speeds = request.plist, request.speeds_rpm
    screened = physical_screen(plist, speeds, waviness=waviness)
    pre, static = screened.preload, screened.static
    status = pre.status.values.astype(np.int32)
    messages = Status.messages(status)
    systems = [SystemModel.from_parameters(p) for p in plist]
    for i in np.nonzero((status == Status.CONVERGED) & ~static.converged)[0]:
        status[i] = Status.STATIC_FAILED
        messages[i] = f"static equilibrium under gravity did not converge: {static.reason[i]}"
    for i, reason in screened.failures(allow_contact_loss).items():
        if status[i] == Status.CONVERGED:
            status[i] = Status.SCREENED
            messages[i] = f"fails the physical screen: {reason}" + (
                " (allow_contact_loss runs it)" if i in screened.contact_lost else ""
            )
    if request.start_state is not None:
        q0, v0 = request.start_state
    elif steady_start_state:
        q0, v0 = steady_start(systems, static.q, static.k_lower, static.k_upper, speeds, status == Status.CONVERGED)
    else:
        q0, v0 = static.q.copy(), np.zeros_like(static.q)
    return _Start(systems, screened, status, messages, pre.displacement.values, static.q, q0, v0)


def _kernel_inputs(request: _Request, start: _Start, waviness, runtime) -> _KernelInputs:
    """Step 3: the integrator's arrays: the bearing tables, the drive table, the model matrices, the
    start state and the balls' warm starts there."""
    plist, speeds, n, dtype = request.plist, request.speeds_rpm, request.n, runtime.dtype
    # the preload sets each bearing's load scale (the tolerances), as in the load distribution
    preloads = np.array([[0.0, 0.0, p.operation.preload, 0.0, 0.0] for p in plist])
    batch = pack_batch(
        plist,
        preloads,
        speeds,
        np.zeros(n),
        np.full(n, not waviness),
        RACE_RESIDUAL_TOLERANCE[runtime.precision],
        dtype,
        runtime.precision,
        starts=False,  # the races move with the integrated state
    )
    systems = start.systems
    arrays = dict(
        # M is diagonal, on a structure too (its rigid-body mass about the interface point, its modal masses)
        minv=np.array([1.0 / np.diag(s.mass) for s in systems]),
        k1=np.array([s.stiffness for s in systems]),
        # C1 + Omega G: the gyroscopic coupling enters the kernel through the damping matrix
        c1=np.array([s.damping + 2 * math.pi * sp / 60 * s.gyroscopic for s, sp in zip(systems, speeds)]),
        tl=np.array([s.lower for s in systems]),
        tu=np.array([s.upper for s in systems]),
        interface=np.array([s.output_matrices() for s in systems]),
    )
    from ..kernels import _integrator as K

    drive, q0, v0 = _drive_table(systems, speeds, start.pre_deflection), start.q0, start.v0
    n_kernel, channels_kernel = K.kernel_size(request.layout)
    if n_kernel != request.layout.n_dof or channels_kernel != request.layout.n_channels:
        arrays, drive, q0, v0 = _padded(arrays, drive, q0, v0, request.layout.n_dof, n_kernel, channels_kernel)
    return _KernelInputs(
        batch=batch,
        arrays={k: np.ascontiguousarray(v, dtype) for k, v in arrays.items()},
        drive=np.ascontiguousarray(drive, dtype),
        q_state=np.ascontiguousarray(q0, dtype),
        v_state=np.ascontiguousarray(v0, dtype),
        balls=_warm_balls(batch, systems, start.q0, start.pre_deflection, dtype),
        ball_out=np.zeros((n, 2 * batch.n_balls_max, L.N_BALL_OUTPUTS), dtype),
    )


def _padded(arrays: dict, drive, q0, v0, n: int, n_kernel: int, channels_kernel: int):
    """The integrator's arrays for ``n`` coordinates padded to the kernels' size class (kernels/_integrator.py,
    ``kernel_size``): inert coordinates (unit mass, no stiffness or damping, no load, at rest: they stay at
    zero and touch nothing) and zero output rows, so the real coordinates and channels are as unpadded."""
    count = len(q0)
    out = dict(arrays)
    out["minv"] = np.ones((count, n_kernel))
    out["minv"][:, :n] = arrays["minv"]
    for name in ("k1", "c1"):
        out[name] = np.zeros((count, n_kernel, n_kernel))
        out[name][:, :n, :n] = arrays[name]
    outputs = arrays["interface"]  # (count, rows, 3 n): [q, q', q''] columns
    first_output = WHEEL_LAYOUT.channel_group("interface").start  # the output matrices' first channel
    out["interface"] = np.zeros((count, channels_kernel - first_output, 3 * n_kernel))
    for part in range(3):
        out["interface"][:, : outputs.shape[1], part * n_kernel : part * n_kernel + n] = outputs[
            :, :, part * n : (part + 1) * n
        ]
    from ..kernels import _integrator as K

    padded_drive = np.zeros((count, K.drive_columns(n_kernel)))
    padded_drive[:, : drive.shape[1]] = drive
    pad = np.zeros((count, n_kernel - n))
    return out, padded_drive, np.hstack([q0, pad]), np.hstack([v0, pad])


def _drive_table(systems, speeds_rpm, pre_deflection) -> np.ndarray:
    """The integrator's per-configuration drive table (kernels/_integrator.py): Omega, the imbalances,
    the pre-deflection and the gravity load."""
    from ..kernels import _integrator as K

    n_dof = systems[0].n_dof if systems else 0
    drive = np.zeros((len(systems), K.drive_columns(n_dof)))
    for i, s in enumerate(systems):
        unbalance = s.imbalance_amplitude(1.0)  # U e^{i phi} per unit Omega^2 (Eqs. 2-3)
        drive[i, K.OMEGA] = 2 * math.pi * speeds_rpm[i] / 60
        drive[i, K.STATIC_C], drive[i, K.STATIC_S] = unbalance[0].real, unbalance[0].imag
        drive[i, K.DYNAMIC_C], drive[i, K.DYNAMIC_S] = unbalance[3].real, unbalance[3].imag
        drive[i, K.PRE_DEFLECTION : K.PRE_DEFLECTION + 5] = pre_deflection[i]
        drive[i, K.GRAVITY : K.GRAVITY + n_dof] = s.gravity_load()
    return drive


def _integrate(
    inputs: _KernelInputs, status, request: _Request, dt, chunk_samples, record_dofs, inner_solves, progress
) -> _Recorded:
    """Step 4: the integration in blocks of ``chunk_samples`` samples, one kernel call each (the kernel
    updates ``status``, the state and the warm starts in place)."""
    from ..kernels import _integrator as K

    n, n_samples, every = request.n, request.n_samples, request.every
    dtype = inputs.q_state.dtype
    layout = request.layout
    n_channels, n_record = layout.n_channels, layout.n_record
    # the kernels' size class (kernel_size: a structure's arrays padded, _padded): what they write is cut
    # back to the layout's channels and coordinates
    n_kernel, channels_kernel = K.kernel_size(layout)
    keep = np.concatenate([np.arange(layout.n_dof) + part * n_kernel for part in range(3)])
    failures = np.zeros(n, np.int64)
    lost = np.zeros(n, np.int32)
    kernels = K.integrator_kernels(layout)
    channels = np.full((n, n_samples, n_channels), np.nan)
    dofs = np.full((n, n_samples if record_dofs else 1, n_record), np.nan)
    done = 0
    bar = progress_bar(n_samples * every * dt, "simulate", " s simulated", progress, decimals=4)
    while done < n_samples:
        m = min(chunk_samples, n_samples - done)
        ch = np.zeros((n, m, channels_kernel), dtype)
        dq = np.zeros((n, m if record_dofs else 1, 3 * n_kernel), dtype)
        kernels.advance(
            inputs.batch.table,
            inputs.batch.harmonics,
            inputs.batch.ball_phase,
            inputs.balls,
            inputs.ball_out,
            inputs.arrays["minv"],
            inputs.arrays["k1"],
            inputs.arrays["c1"],
            inputs.arrays["tl"],
            inputs.arrays["tu"],
            inputs.drive,
            inputs.arrays["interface"],
            inputs.q_state,
            inputs.v_state,
            float(dt),
            done * every,
            m * every,
            every,
            ch,
            dq,
            int(record_dofs),
            status,
            failures,
            lost,
            inner_solves == "one-step",
        )
        channels[:, done : done + m] = ch[..., :n_channels]
        if record_dofs:
            dofs[:, done : done + m] = dq[..., keep]
        done += m
        bar.update(m * every * dt)
        report_progress(m / n_samples)  # a study's chunk, counted configuration by configuration (_progress.Bar)
    bar.close()
    return _Recorded(channels, dofs, failures, lost)


def _final_status(status, messages, recorded: _Recorded, batch) -> list:
    """Step 5: the reason codes of the configurations that ran to the end but cannot be trusted (ball
    failures, every contact lost; the kernel set non-finite), set in ``status``, their messages, and the
    records of every failed configuration NaN. Returns the messages."""
    ran = status == Status.CONVERGED
    status[ran & (recorded.failures > 0)] = Status.BALL_FAILED
    all_balls = 2 * batch.table[:, L.N_BALLS].astype(int)
    status[ran & (recorded.lost >= all_balls)] = Status.CONTACT_LOST
    messages = [
        Status(int(c)).message if c != Status.CONVERGED and m == Status.CONVERGED.message else m
        for c, m in zip(status, messages)
    ]
    # nothing a failed configuration computed can be trusted (one frozen mid-way, or never run, left
    # zeros behind): NaN, as in every result of it
    frozen = status != Status.CONVERGED
    recorded.channels[frozen] = np.nan
    recorded.dofs[frozen] = np.nan
    return messages


def _warm_balls(batch, systems, q0, pre_deflection, dtype):
    """Ball warm starts (v_y, v_z, delta_i, delta_o) of both bearings at the start state."""
    from ..kernels import load_distribution_kernels

    n, nb = batch.table.shape[0], batch.n_balls_max
    u = np.array([np.concatenate(s.bearing_displacements(q, po)) for s, q, po in zip(systems, q0, pre_deflection)])
    balls = np.zeros((n, 2 * nb, L.N_WARM), dtype)
    for b in range(2):
        part = np.zeros((n, nb, L.N_WARM), dtype)
        kernels = load_distribution_kernels()
        kernels.evaluate(
            batch.table,
            batch.harmonics,
            batch.ball_phase,
            part,
            np.zeros((n, nb, L.N_BALL_OUTPUTS), dtype),
            np.ascontiguousarray(u[:, 5 * b : 5 * b + 5], dtype),
            0,
            np.zeros((n, 5), dtype),
            np.zeros((n, 5, 5), dtype),
            np.zeros(n, np.int32),
            np.zeros(n, np.int32),
            np.zeros(n, dtype),
        )
        balls[:, b * nb : (b + 1) * nb] = part
    return balls


def _dataset(
    request: _Request,
    start: _Start,
    recorded: _Recorded,
    messages,
    *,
    record_dofs,
    dt,
    waviness,
    inner_solves,
    allow_contact_loss,
    wall,
) -> xr.Dataset:
    """Step 6: the labelled Dataset (config, time, channel) of a run."""
    plist, speeds, systems, status = request.plist, request.speeds_rpm, start.systems, start.status
    layout = request.layout
    channels, failures, lost = recorded.channels, recorded.failures, recorded.lost
    dofs = recorded.dofs if record_dofs else None
    n, n_samples = channels.shape[:2]
    sample_dt = request.every * dt
    screened = start.screened
    contact = (lost > 0) | np.isin(np.arange(n), list(screened.contact_lost))
    screen = np.array([screened.reasons.get(i, "") for i in range(n)], dtype=object)
    data = {
        "channels": (
            ("config", "time", "channel"),
            channels,
            {
                "long_name": "bearing-pair load on the flywheel (f_L + f_U) and interface load on the "
                "fixed base (moments about interface_reference_z)",
                "units_by_channel": "channel_unit",  # N or N m by channel: no one valid unit (io/_cf.py)
            },
        ),
        "status": (("config",), status, status_attrs()),
        "status_message": (("config",), np.array(messages, dtype=object)),
        "ball_failures": (
            ("config",),
            failures,
            {"long_name": "right-hand sides with a ball equilibrium not converged"},
        ),
        "balls_lost_contact": (
            ("config",),
            lost,
            {"long_name": "most balls (both bearings) with a contact below 1e-6 F_s at any right-hand side"},
        ),
        "contact_lost": (
            ("config",),
            contact,
            {"long_name": "balls lost contact: during the run, or at the screen (allow_contact_loss)"},
        ),
        "screen": (
            ("config",),
            screen,
            {"long_name": "what the physical screen found before the run (empty: nothing)"},
        ),
        "q_static": (
            ("config", "dof"),
            start.q_static,
            {"units_by_dof": "dof_unit", "long_name": "static equilibrium under gravity"},
        ),
    }
    if dofs is not None:
        for name, part, unit in (
            ("dofs", "position", "dof_unit"),
            ("velocities", "velocity", "dof_velocity_unit"),
            ("accelerations", "acceleration", "dof_acceleration_unit"),
        ):
            data[name] = (("config", "time", "dof"), dofs[..., layout.record(part)], {"units_by_dof": unit})
    w = [p.wheel for p in plist]
    dof_units = layout.dof_units
    coords = {
        "config": np.arange(n),
        "time": ("time", np.arange(n_samples) * sample_dt, {"units": "s"}),
        "channel": list(layout.channels),
        "channel_unit": ("channel", list(layout.channel_units)),
        "dof": list(layout.dof_names),
        "dof_unit": ("dof", list(dof_units)),
        **(
            {
                "dof_velocity_unit": ("dof", [f"{u}/s" for u in dof_units]),
                "dof_acceleration_unit": ("dof", [f"{u}/s^2" for u in dof_units]),
            }
            if dofs is not None
            else {}
        ),
        "speed_rpm": ("config", speeds, {"units": "rpm"}),
        "preload": ("config", [p.operation.preload for p in plist], {"units": "N"}),
        "gravity": ("config", [p.operation.gravity for p in plist], {"units": "m/s^2"}),
        "static_imbalance": ("config", [x.static_imbalance for x in w], {"units": "kg m"}),
        "dynamic_imbalance": ("config", [x.dynamic_imbalance for x in w], {"units": "kg m^2"}),
        "interface_reference_z": (
            "config",
            [s.interface_reference_z for s in systems],
            {"units": "m", "long_name": "height of the interface-moment reference point above the flywheel centre"},
        ),
        "formulation": ("config", [p.model.formulation for p in plist]),
        "waviness_phase": ("config", [p.model.waviness_phase for p in plist]),
    }
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "title": "mwa_kernels time response",
            "summary": f"time response of {len(plist)} wheel configuration{'s' if len(plist) != 1 else ''} on "
            "nonlinear ball bearings (docs/model.md): states and loads over time, integrated with fixed-step RK4",
            "dt_s": dt,
            "integrator": "RK4, fixed step",
            "waviness": int(waviness),
            "inner_solves": inner_solves,
            "allow_contact_loss": int(allow_contact_loss),
            "configs_with_contact_loss": int(np.sum(contact)),
            "wall_time_start_s": wall[0],
            "wall_time_integration_s": wall[1],
            "model": "docs/model.md sections 5, 7 and 17",
            **structure_attrs(p.structure for p in plist),
        },
    )

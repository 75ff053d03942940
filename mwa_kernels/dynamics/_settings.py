"""The one validation of a time integration's settings, shared by ``simulate()``, ``mwa simulate``
and a study's ``[simulation]`` table: a bad value is a ValueError naming the setting (under the
caller's name for it: ``dt``, ``--dt`` or ``simulation.dt``), its value and the valid range, before
any work; and the size limits that refuse a request which cannot run (too many steps, too much memory)."""

from __future__ import annotations

import math
import numbers

import numpy as np

from .._errors import InputError
from ..system import WHEEL_LAYOUT, SystemModel

#: Largest RK4 step [s]: RK4 is stable for omega dt < 2.8 and the highest mode is ~4 kHz
#: (omega_max ~ 2.5e4 rad/s), which puts the limit at 1.1e-4 s.
MAX_DT = 1e-4
#: Smallest RK4 step [s]. At 1e-7 s the highest mode has omega dt = 2.5e-3 and RK4's error per step,
#: ~(omega dt)^5 / 120 = 8e-16, is at f64's round-off already: a finer step adds round-off and run
#: time, nothing else (a step of 1e-12 s once overflowed the kernel's 32-bit step counter).
MIN_DT = 1e-7
#: Most RK4 steps per configuration: 1e9 steps is ~4 h of one CPU core per configuration at the
#: measured ~7e4 steps/s (5e4 s simulated at the default step). A request beyond it is a mistake
#: (a t_end meant in ms, a dt meant in ms), not a run.
MAX_STEPS = 10**9
#: Most memory [bytes] the recorded time series of one simulate() call may take: the channels (and,
#: with record_dofs, q, q', q'') of every configuration and sample are held as float64 until they are
#: returned, and a caller (the line analysis, a NetCDF write) makes a copy or two more: 4 GiB keeps
#: the whole within a 16 GB machine. A study holds one chunk at a time: this bounds its chunk.
MEMORY_BUDGET = 4 * 2**30

_NAMES = ("t_end", "dt", "sample_rate", "chunk_samples")


def time_series_bytes(n_configs: int, n_samples: int, record_dofs: bool = False, layout=WHEEL_LAYOUT) -> int:
    """Bytes of the recorded time series: n_configs x n_samples x values per sample x 8 (float64), the
    values of a sample the state layout's channels and, with ``record_dofs``, its record (q, q', q'')."""
    per_sample = layout.n_channels + (layout.n_record if record_dofs else 0)
    return int(n_configs) * int(n_samples) * per_sample * 8


def _positive(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} = {value!r} {unit} is out of range: must be finite and > 0")
    return float(value)


def check_time_settings(
    t_end: float,
    dt: float,
    sample_rate: float,
    *,
    n_configs: int = 1,
    record_dofs: bool = False,
    chunk_samples: int | None = None,
    names: dict[str, str] | None = None,
    layout=WHEEL_LAYOUT,
) -> tuple[int, int]:
    """(steps per sample, number of samples) of a run of ``t_end`` [s] at the RK4 step ``dt`` [s],
    recorded at ``sample_rate`` [Hz], after checking them: each finite and > 0; MIN_DT <= dt <= MAX_DT;
    the sample rate a divisor of 1/dt; at least one sample; at most MAX_STEPS steps per configuration;
    the time series of ``n_configs`` configurations (``record_dofs``: with q, q', q'') within
    MEMORY_BUDGET; ``chunk_samples`` (if given) an integer >= 1. ``names`` maps these settings to the
    caller's names for them in the messages (``{"dt": "--dt"}``).

    Parameters
    ----------
    t_end : float
        the duration of the run [s], > 0, at least one sample.
    dt : float
        the RK4 step [s], in [MIN_DT, MAX_DT].
    sample_rate : float
        the recording rate [Hz], > 0, a divisor of 1 / dt.
    n_configs : int
        the number of configurations run together (for the memory check).
    record_dofs : bool
        whether q, q', q'' are recorded too (for the memory check).
    chunk_samples : int or None
        samples per chunk, an integer >= 1; None: not checked.
    names : dict or None
        the caller's name of each setting (``{"dt": "--dt"}``) for the messages; None: the parameter names.
    layout : StateLayout
        the state layout of the run (the wheel's, or the wheel on its structure): its channels and record
        size the memory check.

    Returns
    -------
    tuple of (int, int)
        (RK4 steps per sample, number of samples).

    Raises
    ------
    ValueError
        a setting out of range (above), named as in ``names``.
    """
    name = {k: k for k in _NAMES} | (names or {})
    t_end = _positive(name["t_end"], t_end, "s")
    dt = _positive(name["dt"], dt, "s")
    sample_rate = _positive(name["sample_rate"], sample_rate, "Hz")
    if dt > MAX_DT:
        raise InputError(
            f"{name['dt']} = {dt!r} s is out of range: must be <= {MAX_DT:g} s "
            "(RK4 stability with the ~4 kHz highest mode)"
        )
    if dt < MIN_DT:
        raise InputError(
            f"{name['dt']} = {dt!r} s is out of range: must be >= {MIN_DT:g} s (a finer step "
            "only adds round-off and run time: RK4's error per step is at f64's round-off there)"
        )
    every = int(round(1.0 / (sample_rate * dt)))
    if every < 1 or abs(every * dt * sample_rate - 1.0) > 1e-9:
        raise InputError(f"{name['sample_rate']} = {sample_rate!r} Hz must divide 1/dt = {1 / dt:g} Hz")
    n_samples = int(math.floor(t_end / (every * dt) + 1e-9))
    if n_samples < 1:
        raise InputError(
            f"{name['t_end']} = {t_end!r} s is out of range: shorter than one sample "
            f"(1/{name['sample_rate']} = {1 / sample_rate:g} s)"
        )
    steps = n_samples * every
    if steps > MAX_STEPS:
        raise InputError(
            f"{name['t_end']} = {t_end!r} s at {name['dt']} = {dt!r} s is {steps:.3g} RK4 steps per "
            f"configuration: more than the limit of {MAX_STEPS:.0e} (MAX_STEPS, ~4 h of a CPU core); "
            f"shorten {name['t_end']} or use a coarser {name['dt']}"
        )
    size = time_series_bytes(n_configs, n_samples, record_dofs, layout)
    if size > MEMORY_BUDGET:
        what = "q, q', q'' and the channels" if record_dofs else "channels"
        raise InputError(
            f"{name['t_end']} = {t_end!r} s at {name['sample_rate']} = {sample_rate!r} Hz is "
            f"{n_samples} samples x {n_configs} configurations of the {what}: {size / 2**30:.3g} GiB, "
            f"more than the memory budget of {MEMORY_BUDGET / 2**30:g} GiB (MEMORY_BUDGET); shorten "
            f"{name['t_end']}, lower {name['sample_rate']} or run fewer configurations at a time"
        )
    if chunk_samples is not None and (
        isinstance(chunk_samples, bool) or not isinstance(chunk_samples, numbers.Integral) or chunk_samples < 1
    ):
        raise InputError(f"{name['chunk_samples']} = {chunk_samples!r} is out of range: must be an integer >= 1")
    return every, n_samples


#: RK4 is stable for omega dt < 2.83; a mode a structure adds must stay below half of it (omega dt <= 1.4),
#: where RK4's numerical damping, (omega dt)^6 / 144 per step, is 5 % of a cycle's amplitude at most.
STRUCTURE_STEP_LIMIT = 1.4


def _highest_angular_frequency(system: SystemModel) -> float:
    """The highest natural angular frequency [rad/s] of the structural part M^-1 K (bearings removed)."""
    return float(np.sqrt(max(np.max(np.linalg.eigvals(np.linalg.solve(system.mass, system.stiffness)).real), 0.0)))


def check_structure_step(params, dt: float, name: str = "dt") -> None:
    """Refuse a step that a mounting structure's modes cannot be integrated at (docs/model.md section 17):
    the coupled system's highest natural frequency (structure, bracket and spindle springs, bearings
    removed) must not rise above both the wheel's own and what RK4 carries, STRUCTURE_STEP_LIMIT / dt.
    The message names the highest mode of the structure and the step it needs.

    Parameters
    ----------
    params : Parameters
        the configuration (its structure and wheel).
    dt : float
        the RK4 step [s].
    name : str
        the caller's name of the step, in the message (``dt``, ``--dt``, ``simulation.dt``).

    Returns
    -------
    None
        nothing: a step the structure cannot carry raises ValueError.
    """
    system = SystemModel.from_parameters(params)
    if system.structure is None:
        return
    coupled = _highest_angular_frequency(system)
    alone = _highest_angular_frequency(SystemModel.from_parameters(params.replace(structure=type(params.structure)())))
    if coupled <= alone * (1 + 1e-9) or coupled * dt <= STRUCTURE_STEP_LIMIT:
        return
    modes = params.structure.modes_used
    which = ""
    if modes:
        j = max(range(len(modes)), key=lambda k: modes[k].frequency_hz)
        which = f" (structure.mode[{j}] at {modes[j].frequency_hz:g} Hz is the highest)"
    raise InputError(
        f"{name} = {dt!r} s is out of range for this structure: its coupled system has a mode at "
        f"{coupled / (2 * math.pi):.4g} Hz{which}, which RK4 carries only with {name} <= "
        f"{STRUCTURE_STEP_LIMIT / coupled:.3g} s (omega dt <= {STRUCTURE_STEP_LIMIT}); take a finer step or "
        "leave out the modes far above the wheel's lines"
    )

"""The one place that initialises Taichi (once per process, lazily, never at import).

Arch from the argument or the ``MWA_ARCH`` environment variable (``cpu`` default, ``cuda``, ``vulkan``),
precision from the argument or ``MWA_PRECISION`` (``f64`` default, ``f32``). A second call with other
settings is an error: re-initialising Taichi invalidates every kernel and field built before it
(docs/performance.md, Taichi on the CPU), so a process keeps the runtime it started with.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import warnings
from dataclasses import dataclass

from ._errors import InputError

_VALID_ARCHS = ("cpu", "cuda", "vulkan")
_VALID_PRECISIONS = ("f64", "f32")
_lock = threading.Lock()
_state: "RuntimeInfo | None" = None


@dataclass(frozen=True)
class RuntimeInfo:
    """The running Taichi runtime: ``arch`` name, ``precision`` ("f64"/"f32"), numpy ``dtype``."""

    arch: str
    precision: str

    @property
    def dtype(self):
        import numpy as np

        return np.float64 if self.precision == "f64" else np.float32


def _resolve(value: str | None, env: str, default: str, valid: tuple[str, ...], what: str) -> str:
    chosen = (value or os.environ.get(env) or default).strip().lower()
    if chosen not in valid:
        source = "argument" if value else f"environment variable {env}"
        raise InputError(f"{what} = {chosen!r} (from the {source}) is invalid: must be one of {', '.join(valid)}")
    return chosen


def ensure_runtime(arch: str | None = None, precision: str | None = None) -> RuntimeInfo:
    """Start Taichi if it is not running yet and return the runtime's settings.

    Without arguments an already running runtime is returned as it is; with arguments that differ
    from the running one a RuntimeError says so.

    Parameters
    ----------
    arch : str, optional
        'cpu', 'cuda' or 'vulkan' (default: the MWA_ARCH environment variable, else 'cpu').
    precision : str, optional
        'f64' or 'f32' (default: MWA_PRECISION, else 'f64').

    Returns
    -------
    RuntimeInfo
        the running runtime's arch, precision and numpy dtype.

    Raises
    ------
    InputError
        an arch or precision that is not one of the above, or an arch whose device is not available
        (Taichi would silently fall back to the CPU).
    RuntimeError
        settings that differ from those of the runtime already running in this process.
    """
    global _state
    with _lock:
        if _state is not None:
            if (arch and arch.lower() != _state.arch) or (precision and precision.lower() != _state.precision):
                raise RuntimeError(
                    f"Taichi already runs with arch={_state.arch}, precision={_state.precision} in this "
                    f"process; asked for arch={arch}, precision={precision}. Start a new process to change it."
                )
            return _state
        arch_name = _resolve(arch, "MWA_ARCH", "cpu", _VALID_ARCHS, "arch")
        precision_name = _resolve(precision, "MWA_PRECISION", "f64", _VALID_PRECISIONS, "precision")
        # Taichi prints its banner and arch line on stdout, which belongs to our output (--json).
        with warnings.catch_warnings(), contextlib.redirect_stdout(sys.stderr):
            # Taichi 1.7 calls locale.getdefaultlocale(), deprecated since Python 3.11.
            warnings.filterwarnings("ignore", message=".*getdefaultlocale", category=DeprecationWarning)
            _init_taichi(arch_name, precision_name)
        _state = RuntimeInfo(arch_name, precision_name)
        return _state


def _init_taichi(arch_name: str, precision_name: str) -> None:
    import taichi as ti

    fp = ti.f64 if precision_name == "f64" else ti.f32
    options = dict(default_fp=fp, offline_cache=True, log_level=ti.WARN)
    if arch_name == "cpu":
        # Spread small batches over all cores: the default gives each thread >= 512 iterations
        # (docs/performance.md, Taichi on the CPU).
        options.update(make_cpu_multithreading_loop=False, default_cpu_block_dim=1)
        threads = os.environ.get("MWA_CPU_THREADS")
        if threads:  # worker processes sharing a machine (study/_execute.py) split its cores
            if not threads.isdigit() or int(threads) < 1:
                raise InputError(f"MWA_CPU_THREADS = {threads!r} is invalid: must be a positive integer")
            options["cpu_max_num_threads"] = int(threads)
        ti.init(arch=ti.cpu, **options)
    else:
        ti.init(arch=getattr(ti, arch_name), **options)
        running = ti.lang.impl.current_cfg().arch
        if running != getattr(ti, arch_name):  # Taichi falls back to the CPU with only a log line
            raise InputError(
                f"arch = {arch_name!r}: no {arch_name} device is available here (Taichi "
                f"would run on {running}); use arch cpu"
            )


def runtime_info() -> RuntimeInfo | None:
    """The running runtime's settings, or None before the first kernel call.

    Returns
    -------
    RuntimeInfo or None
        the running runtime's settings; None before the first solve.
    """
    return _state

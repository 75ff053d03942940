"""The one place that initialises Taichi (once per process, lazily, never at import).

Arch from the argument or the ``MWA_ARCH`` environment variable (``cpu`` default, ``cuda``, ``vulkan``),
precision from the argument or ``MWA_PRECISION`` (``f64`` default, ``f32``). A second call with other
settings is an error: re-initialising Taichi invalidates every kernel and field built before it
(docs/performance.md, Taichi on the CPU), so a process keeps the runtime it started with.

Taichi talks as it starts: ``import taichi`` prints a ``[Taichi] version ...`` banner and ``ti.init`` a
``[Taichi] Starting on arch=...`` line (Python prints to stdout), and its C++ logger writes ``[I ...]``
info lines to stderr. The package keeps all of that to itself (``set_taichi_output``: only Taichi's
warnings and errors reach stderr by default); ``mwa --verbose`` shows it, on stderr.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import threading
import warnings
from dataclasses import dataclass

from ._errors import InputError

_VALID_ARCHS = ("cpu", "cuda", "vulkan")
_VALID_PRECISIONS = ("f64", "f32")
#: How much of Taichi's own output reaches stderr (``set_taichi_output``).
TAICHI_OUTPUTS = ("quiet", "normal", "verbose")
# Taichi's log level for each: errors only; warnings and errors; its info lines too
_TAICHI_LOG_LEVELS = {"quiet": "error", "normal": "warn", "verbose": "info"}
_lock = threading.Lock()
_state: "RuntimeInfo | None" = None
_taichi_output = "normal"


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
        verbose = _taichi_output == "verbose"
        # Taichi prints its banner and arch line on stdout, which belongs to our output (--json): to
        # stderr when asked for, else nowhere
        sink = sys.stderr if verbose else io.StringIO()
        with warnings.catch_warnings(), contextlib.redirect_stdout(sink):
            # Taichi 1.7 calls locale.getdefaultlocale(), deprecated since Python 3.11.
            warnings.filterwarnings("ignore", message=".*getdefaultlocale", category=DeprecationWarning)
            _init_taichi(arch_name, precision_name)
        _state = RuntimeInfo(arch_name, precision_name)
        return _state


@contextlib.contextmanager
def _taichi_import_environment():
    """The environment Taichi reads once, while it is imported, set for the import only (a variable the
    user set is left as it is): ti.init's own options come too late for these.

    - ``ENABLE_TAICHI_HEADER_PRINT=0``: no ``[Taichi] version`` banner (taichi/_lib/utils.py) unless verbose.
    - ``TI_LOG_LEVEL``: the C++ logger's level from the import on (taichi/_lib/utils.py); ti.init's
      ``log_level`` only applies after the import's own info lines.
    - ``TI_ENABLE_PYBUF=0``: taichi/lang/shell.py takes a ``sys.stdout`` other than ``sys.__stdout__``
      (ensure_runtime's redirect, pytest's capture, Jupyter) for a "graphical shell", logs "Graphical python
      shell detected" and wraps every kernel launch to flush a print buffer that these kernels never
      fill (they do not print).

    A process that imported taichi before (a user's script) has had its banner already: nothing here
    can take it back, and ti.init's log level and stdout redirect still apply.
    """
    settings = {"TI_ENABLE_PYBUF": "0"}
    if _taichi_output != "verbose":
        settings.update(ENABLE_TAICHI_HEADER_PRINT="0", TI_LOG_LEVEL=_TAICHI_LOG_LEVELS[_taichi_output])
    ours = [name for name in settings if name not in os.environ]
    os.environ.update({name: settings[name] for name in ours})
    try:
        yield
    finally:
        # removed again: ti.init warns about a TI_LOG_LEVEL it overrides, and child processes (Dask
        # workers) choose their own
        for name in ours:
            os.environ.pop(name, None)


def _init_taichi(arch_name: str, precision_name: str) -> None:
    user_log_level = "TI_LOG_LEVEL" in os.environ
    with _taichi_import_environment():
        import taichi as ti

    fp = ti.f64 if precision_name == "f64" else ti.f32
    options = dict(default_fp=fp, offline_cache=True)
    if not user_log_level:  # a TI_LOG_LEVEL of the user's wins (ti.init would warn that it overrides it)
        options["log_level"] = _TAICHI_LOG_LEVELS[_taichi_output]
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


def set_taichi_output(level: str) -> str:
    """Choose how much of Taichi's own output reaches stderr, for this process.

    ``"normal"`` (the default) lets through Taichi's warnings and errors only; ``"quiet"`` its errors
    only; ``"verbose"`` also its start-up banner, its ``Starting on arch=...`` line (both moved from
    stdout to stderr) and its info log. Set before the first solve for the start-up lines; the log
    level also applies to a runtime already running.

    Parameters
    ----------
    level : str
        'quiet', 'normal' or 'verbose'.

    Returns
    -------
    str
        the level it replaces.

    Raises
    ------
    InputError
        a level that is not one of the above.
    """
    global _taichi_output
    if level not in TAICHI_OUTPUTS:
        raise InputError(f"level = {level!r} is invalid: must be one of {', '.join(TAICHI_OUTPUTS)}")
    with _lock:
        previous, _taichi_output = _taichi_output, level
        if _state is not None and "TI_LOG_LEVEL" not in os.environ:
            import taichi as ti

            ti.set_logging_level(_TAICHI_LOG_LEVELS[level])
    return previous


def runtime_info() -> RuntimeInfo | None:
    """The running runtime's settings, or None before the first kernel call.

    Returns
    -------
    RuntimeInfo or None
        the running runtime's settings; None before the first solve.
    """
    return _state

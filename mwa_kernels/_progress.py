"""The one progress bar of the package (a study's configurations, a time integration's simulated time):
tqdm on stderr, with its rate and ETA; and the compile phase that comes before the first kernel launch.

On a terminal the bar redraws in place. Into a file or a pipe (a log, a batch job, pytest's capture)
tqdm would still redraw with carriage returns, which leave one unreadable line of every state: there
each update is a line of its own instead, at most one per ``FILE_INTERVAL_S``, and the bar is left out.

A study's chunk is one batched integration of all its configurations, so a bar that counted chunks would
sit at 0/46 through a 46-speed run-up in one chunk. While a chunk runs in this process (``Bar.part``)
the integrator reports the share of its samples done (``report_progress``) and the bar moves by that
share of the chunk's configurations; the count shows the whole configurations done.

Taichi compiles a kernel at its first launch in a process: about a minute for the package's three
kernels on a 2-core machine the first time, a few seconds when it loads them from its offline cache
(every later process). ``compile_phase`` does it up front, on a tiny case, with a line before and after,
so that the wait is named and the bar that follows measures the work.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator

from tqdm import tqdm

#: Least time [s] between two progress lines written into a file (a terminal redraws every 0.1 s).
FILE_INTERVAL_S = 10.0

_BAR = "{desc}: {percentage:3.0f}%|{bar}| {count}{unit} [{elapsed}<{remaining}, {rate_noinv_fmt}]"
_LINE = "{desc}: {percentage:3.0f}% {count}{unit} [{elapsed}<{remaining}, {rate_noinv_fmt}]"


class _Lines:
    """A stream that is not a terminal as tqdm sees it: each of its in-place redraws ("\\r" + text +
    padding) becomes the line "text\\n"; the bare newline and carriage return of its close are dropped,
    and so is a state already written (the same count, only its times newer: the redraw of closing)."""

    def __init__(self, stream):
        self._stream = stream
        self._last = None

    def write(self, text: str) -> int:
        line = text.replace("\r", "").rstrip()
        state = line.split(" [")[0]  # what progressed and how far, without elapsed time and rate
        if line and state != self._last:
            self._stream.write(line + "\n")
            self._last = state
        return len(text)

    def flush(self) -> None:
        getattr(self._stream, "flush", lambda: None)()

    def isatty(self) -> bool:
        return False

    def __getattr__(self, name):  # encoding, fileno: tqdm's unicode and width checks
        return getattr(self._stream, name)


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


# the share reporter of the part running in this context (Bar.part), if any
_running_part: contextvars.ContextVar[Callable[[float], None] | None] = contextvars.ContextVar(
    "mwa_kernels_running_part", default=None
)


class Bar(tqdm):
    """tqdm with parts: ``update(n)`` counts n units finished; ``part(units)`` lets the work inside it move
    the bar as it goes (``report_progress``), and the ``update`` that then counts those units finished adds
    only what the part had not counted yet. ``{done_fmt}`` in the format is the count of whole units."""

    _provisional = 0.0  # counted by parts, not yet by update

    def update(self, n: float = 1):
        counted = min(self._provisional, n)
        self._provisional -= counted
        return super().update(n - counted)

    @contextlib.contextmanager
    def part(self, units: float) -> Iterator[None]:
        """A block whose work is ``units`` of the bar (a chunk's configurations): each
        ``report_progress(fraction)`` inside it advances the bar by fraction x units, up to ``units``."""
        if self.disable:
            yield
            return
        done = 0.0

        def report(fraction: float) -> None:
            nonlocal done
            step = min(max(float(fraction), 0.0) * units, units - done)
            if step > 0:
                done += step
                self._provisional += step
                tqdm.update(self, step)

        token = _running_part.set(report)
        try:
            yield
        finally:
            _running_part.reset(token)

    @property
    def format_dict(self):
        values = super().format_dict
        n = values.get("n") or 0
        values["done_fmt"] = str(math.floor(n + 1e-9))  # a part's share shows once it makes a whole unit
        return values


def report_progress(fraction: float) -> None:
    """Report that ``fraction`` (of 1) more of the running part's work is done (``Bar.part``: a study's
    chunk, which the integrator reports by its samples); outside a part, nothing.

    Parameters
    ----------
    fraction : float
        the share of the part's work done since the last report.

    Returns
    -------
    None
    """
    report = _running_part.get()
    if report is not None:
        report(fraction)


#: The line that names the compile phase (``compile_phase``).
COMPILING = "compiling kernels (a minute or two on a first run; later runs load them from Taichi's cache)..."
# the kernel sets (KERNEL_SETS) this process has launched
_ready: set[str] = set()


#: The kernel sets a run may need, each with the tiny case that makes Taichi compile (or load) it. The
#: layers that own the kernels register them (``register_kernel_set``: bearing's load distribution,
#: dynamics' integrator), so that this module, which they import for their progress, imports none of them.
KERNEL_SETS: dict[str, Callable[[], None]] = {}


def register_kernel_set(name: str, warm_up: Callable[[], None]) -> None:
    """Make the kernel set ``name`` known to ``compile_phase``: ``warm_up`` launches its kernels on a tiny
    case (a fraction of a second once they are compiled).

    Parameters
    ----------
    name : str
        the kernel set's name (what a run's ``kernel_sets`` list).
    warm_up : callable
        takes no argument; launches the set's kernels once.

    Returns
    -------
    None
    """
    KERNEL_SETS[name] = warm_up


def kernels_ready(names: Iterable[str]) -> None:
    """Record that this process has launched the kernel sets ``names`` (``KERNEL_SETS``), so that a
    compile phase after it does not announce them again.

    Parameters
    ----------
    names : iterable of str
        keys of KERNEL_SETS.

    Returns
    -------
    None
    """
    _ready.update(names)


def compile_phase(names: Iterable[str], enabled: bool) -> None:
    """Launch the kernel sets ``names`` (keys of ``KERNEL_SETS``) that this process has not launched yet,
    each on a tiny case, between the line ``COMPILING`` and "kernels ready in N s" on stderr; nothing at
    all unless ``enabled`` (the kernels then compile at their first real launch, as always).

    Parameters
    ----------
    names : iterable of str
        the kernel sets the run needs.
    enabled : bool
        show the phase (progress on); False: do nothing.

    Returns
    -------
    None
    """
    missing = [name for name in dict.fromkeys(names) if name not in _ready]
    unknown = [name for name in missing if name not in KERNEL_SETS]
    if unknown:  # a run names a set whose layer has not registered it: a bug, not an input
        raise KeyError(f"kernel sets {unknown} are not registered (registered: {sorted(KERNEL_SETS)})")
    if not enabled or not missing:
        return
    print(COMPILING, file=sys.stderr, flush=True)
    started = time.perf_counter()
    for name in missing:
        KERNEL_SETS[name]()
        _ready.add(name)
    print(f"kernels ready in {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)


def progress_bar(total: float, desc: str, unit: str, enabled: bool, initial: float = 0, decimals: int = 0) -> Bar:
    """A progress bar of ``total`` units on stderr, already at ``initial``: ``update(n)`` advances it,
    ``close()`` (or leaving its ``with`` block) ends it; disabled (silent, no cost) unless ``enabled``.

    Parameters
    ----------
    total : float
        the count at the end (configurations, simulated seconds).
    desc : str
        what progresses, first on the line.
    unit : str
        the count's unit, as written after it (" configurations", " s simulated").
    enabled : bool
        show it; False: nothing is written.
    initial : float
        the count already done (a resumed study).
    decimals : int
        decimals of the count (0: an integer count).

    Returns
    -------
    Bar
        the bar (a tqdm).
    """
    stream = sys.stderr  # looked up now: pytest and contextlib.redirect_stderr replace it
    terminal = _is_terminal(stream)
    count = "{n:.%df}/{total:.%df}" % (decimals, decimals) if decimals else "{done_fmt}/{total_fmt}"
    return Bar(
        total=total,
        initial=initial,
        desc=desc,
        unit=unit,
        file=stream if terminal else _Lines(stream),
        disable=not enabled or total <= 0,  # nothing to count: no 0/0 line
        bar_format=(_BAR if terminal else _LINE).replace("{count}", count),
        mininterval=0.1 if terminal else FILE_INTERVAL_S,
        dynamic_ncols=terminal,
        leave=True,
    )

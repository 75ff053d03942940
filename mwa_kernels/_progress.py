"""The one progress bar of the package (a study's configurations, a time integration's simulated time):
tqdm on stderr, with its rate and ETA.

On a terminal the bar redraws in place. Into a file or a pipe (a log, a batch job, pytest's capture)
tqdm would still redraw with carriage returns, which leave one unreadable line of every state: there
each update is a line of its own instead, at most one per ``FILE_INTERVAL_S``, and the bar is left out.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

#: Least time [s] between two progress lines written into a file (a terminal redraws every 0.1 s).
FILE_INTERVAL_S = 10.0

_BAR = "{desc}: {percentage:3.0f}%|{bar}| {count}{unit} [{elapsed}<{remaining}, {rate_noinv_fmt}]"
_LINE = "{desc}: {percentage:3.0f}% {count}{unit} [{elapsed}<{remaining}, {rate_noinv_fmt}]"


class _Lines:
    """A stream that is not a terminal as tqdm sees it: each of its in-place redraws ("\\r" + text +
    padding) becomes the line "text\\n"; the bare newline and carriage return of its close are dropped."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        line = text.replace("\r", "").rstrip()
        if line:
            self._stream.write(line + "\n")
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


def progress_bar(total: float, desc: str, unit: str, enabled: bool, initial: float = 0, decimals: int = 0) -> tqdm:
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
    tqdm.tqdm
        the bar.
    """
    stream = sys.stderr  # looked up now: pytest and contextlib.redirect_stderr replace it
    terminal = _is_terminal(stream)
    count = "{n:.%df}/{total:.%df}" % (decimals, decimals) if decimals else "{n_fmt}/{total_fmt}"
    return tqdm(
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

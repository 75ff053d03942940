"""Checks the ``mwa`` commands share: speed lists, output paths, one-line error messages, and the exit
code of a result in which balls lost contact.

Exit codes: 0 everything ran and can be trusted; 1 it ran, but a configuration failed, failed the
physical screen (dynamics/_screen.py) or lost a ball contact (unless ``--allow-contact-loss`` says a
lost contact is expected), every configuration of a study failed, or an internal failure (one line;
``mwa --debug ...`` shows its traceback); 2 a bad argument or input, nothing ran (or, for a run cut
short, the parts written are kept); 3 a study in which some configurations failed (counted by reason);
130 interrupted.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ._errors import InputError

#: Highest speed [rpm] a command accepts (as the bearing solve does).
MAX_RPM = 1e5


def speed_list(option: str, text: str) -> list[float]:
    """The speeds [rpm] of ``option``'s value ``text``: ``A:B:N`` (N points from A to B) or
    ``S1,S2,...``; each in [0, MAX_RPM], at most MAX_SPEEDS of them (linear/_linearize.py), counted
    before any array is made."""
    from .linear._linearize import MAX_SPEEDS

    usage = f"{option} {text!r} is invalid: use A:B:N (N >= 1 points) or a list S1,S2,..."
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            values, count = [float(start), float(stop)], int(count)
        else:
            values = [float(x) for x in text.split(",")]
            count = len(values)
    except ValueError:
        raise InputError(usage) from None
    if count < 1:
        raise InputError(usage)
    if count > MAX_SPEEDS:
        raise InputError(f"{option} {text!r}: {count} speeds is more than the limit of {MAX_SPEEDS} (MAX_SPEEDS)")
    if any(not math.isfinite(x) or not 0 <= x <= MAX_RPM for x in values):
        raise InputError(f"{option} {text!r}: every speed must be in [0, {MAX_RPM:.0f}] rpm")
    return [float(x) for x in np.linspace(values[0], values[1], count)] if ":" in text else values


def check_output(option: str, path: str | os.PathLike | None) -> None:
    """A ValueError naming ``option`` when ``path`` cannot be written (a folder, or in a read-only or
    unwritable place), before any work: a long run is not lost at its end for want of a place to write."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise InputError(f"{option} {path}: is a directory")
    parent = target.parent if str(target.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:  # the folders it would create
        parent = parent.parent
    try:  # by trying: permissions do not tell a read-only file system, nor what root may do
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot write there ({parent}: {exc.strerror or exc})") from None


def error_message(exc: BaseException) -> str:
    """One line for an error of a command: its message, an OSError as ``file: reason``, a MemoryError
    with what to do."""
    if isinstance(exc, MemoryError):
        detail = f" ({exc})" if str(exc) else ""
        return (
            f"out of memory{detail}: ask for less (fewer configurations or speeds, a shorter --t-end, a "
            "lower --sample-rate)"
        )
    if (
        isinstance(exc, OSError) and exc.strerror
    ):  # "[Errno 30] Read-only file system: 'x'" -> "x: Read-only file system"
        return f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    return str(exc) if str(exc) else type(exc).__name__

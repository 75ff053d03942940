"""What the ``mwa`` commands share: the options several of them take (declared once here, given to each
command as argparse parents by ``add_command``), speed lists, output paths, one-line error messages,
informational lines that ``--quiet`` silences, and the exit code of a result in which balls lost contact.

Exit codes: 0 everything ran and can be trusted; 1 it ran, but a configuration failed, failed the
physical screen (dynamics/_screen.py) or lost a ball contact (unless ``--allow-contact-loss`` says a
lost contact is expected), every configuration of a study failed, or an internal failure (one line;
``mwa --debug ...`` shows its traceback); 2 a bad argument or input, nothing ran (or, for a run cut
short, the parts written are kept); 3 a study in which some configurations failed (counted by reason);
130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from ._errors import InputError

#: Highest speed [rpm] a command accepts (as the bearing solve does).
MAX_RPM = 1e5


def global_options(subcommand: bool) -> argparse.ArgumentParser:
    """The options of ``mwa`` itself, taken before or after the command (``mwa -q run S.toml`` and
    ``mwa run S.toml -q``). A command's parser leaves them unset when they are not given
    (argparse.SUPPRESS): argparse copies every attribute of the command's namespace over the main
    parser's, so a default there would undo ``mwa -q run``."""
    parent = argparse.ArgumentParser(add_help=False)
    unset = {"default": argparse.SUPPRESS} if subcommand else {}
    parent.add_argument("--debug", action="store_true", help="show the traceback of an internal failure", **unset)
    verbosity = parent.add_mutually_exclusive_group()
    verbosity.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="only results, warnings and errors: no progress bar, no informational lines",
        **unset,
    )
    verbosity.add_argument(
        "--verbose",
        action="store_true",
        help="also Taichi's own start-up lines and info log (on stderr), hidden by default",
        **unset,
    )
    return parent


#: The options several commands take, by the name ``add_command`` knows them by: (flags, add_argument
#: keywords), declared once, each command's parser inheriting them as an argparse parent.
SHARED_OPTIONS: dict[str, tuple[tuple[str, ...], dict]] = {
    "config": (("--config",), {"metavar": "FILE.toml", "help": "parameter overrides (see 'mwa config --dump')"}),
    "formulation": (
        ("--formulation",),
        {
            "choices": ["consistent", "paper"],
            "help": "bearing formulation (docs/model.md sections 4-6; default model.formulation)",
        },
    ),
    "waviness_phase": (
        ("--waviness-phase",),
        {
            "choices": ["paper", "geometric"],
            "help": "waviness phase convention (docs/model.md section 3; default model.waviness_phase)",
        },
    ),
    "json": (
        ("--json",),
        {
            "action": "store_true",
            "help": "print one JSON object instead of the text (SI units, angles in rad, unless a key names "
            "its unit: speed_rpm, frequency_hz)",
        },
    ),
    "allow_contact_loss": (
        ("--allow-contact-loss",),
        {
            "action": "store_true",
            "help": "balls that lose contact (at the physical screen or during a run) are expected: exit code "
            "0, and simulate runs the configurations whose only fault is a lost contact (default: exit code 1, "
            "and simulate does not run them; the outputs say so)",
        },
    ),
}


def _shared_option(key: str) -> argparse.ArgumentParser:
    """An argparse parent declaring the shared option ``key`` of SHARED_OPTIONS."""
    flags, keywords = SHARED_OPTIONS[key]
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(*flags, **keywords)
    return parent


def add_command(sub, name: str, help: str, shared: tuple[str, ...] = (), **kwargs) -> argparse.ArgumentParser:
    """The parser of the command ``name`` in the subparsers ``sub``, with the global options and the
    ``shared`` options (names in SHARED_OPTIONS) already declared; ``kwargs`` go to add_parser."""
    unknown = [key for key in shared if key not in SHARED_OPTIONS]
    if unknown:  # a programming error of a command's declaration, not the user's input
        raise KeyError(f"shared options {unknown} are not among {sorted(SHARED_OPTIONS)}")
    parents = [_shared_option(key) for key in shared] + [global_options(subcommand=True)]
    return sub.add_parser(name, help=help, parents=parents, **kwargs)


def note(args: argparse.Namespace, message: str) -> None:
    """An informational line on stderr (what was written, what runs), left out under ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


def speed_list(option: str, text: str) -> list[float]:
    """The speeds [rpm] of ``option``'s value ``text``: ``A:B:N`` (N points from A to B) or
    ``S1,S2,...``; each in [0, MAX_RPM], at most MAX_SPEEDS of them (linear/_linearize.py), counted
    before any array is made."""
    from .linear import MAX_SPEEDS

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

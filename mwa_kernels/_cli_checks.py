"""What the ``mwa`` commands share: the options several of them take (declared once here, given to each
command as argparse parents by ``add_command``), speed lists, output paths, one-line error messages,
informational lines that ``--quiet`` silences, and the exit code of a result in which balls lost contact.

Exit codes: 0 everything ran and can be trusted; 1 it ran, but a configuration failed, failed the
physical screen (dynamics/_screen.py) or lost a ball contact (unless ``--allow-contact-loss`` says a
lost contact is expected), every configuration of a study failed, an output that did not fit on the disk
(one line naming the file, no partial file left), or an internal failure (one line; ``mwa --debug ...``
shows its traceback); 2 a bad argument or input, nothing ran (or, for a run cut short, the parts written
are kept); 3 a study in which some configurations failed (counted by reason); 130 interrupted.

Outputs: a command writes only the files it is named (each output its own option), never one of its
own inputs, and nothing that is not a regular file (check_output, before any work; io.atomic_output, at
the write).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ._checks import as_number, bounds, check_range
from ._errors import InputError
from ._params import MAX_SPEED_RPM, Parameters
from .io import check_target, no_space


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
    "config": (
        ("--config",),
        {
            "metavar": "FILE.toml",
            "help": "parameter overrides of the base wheel (see 'mwa config --dump'; default: the default wheel, "
            "the paper's Tables 1-2 without waviness, geometric phase convention)",
        },
    ),
    "paper": (
        ("--paper",),
        {
            "action": "store_true",
            "help": "start from the paper's case (its section 4.1 waviness, 0.1 um on the orders 1-12 of both races, "
            "and its printed phase convention, Parameters.paper()) instead of the default wheel; --config applies "
            "on top",
        },
    ),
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


def base_wheel(args: argparse.Namespace) -> Parameters:
    """The command's wheel: the default wheel (``Parameters()``), or the paper's case with ``--paper``,
    with the overrides of ``--config FILE.toml`` applied on it."""
    from ._config_io import load_parameters

    base = Parameters.paper() if getattr(args, "paper", False) else Parameters()
    config = getattr(args, "config", None)
    return load_parameters(config, base=base) if config else base


def note(args: argparse.Namespace, message: str) -> None:
    """An informational line on stderr (what was written, what runs), left out under ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


def speed_list(option: str, text: str) -> list[float]:
    """The speeds [rpm] of ``option``'s value ``text``: ``A:B:N`` (N points from A to B) or
    ``S1,S2,...``; each in [0, MAX_SPEED_RPM], at most MAX_SPEEDS of them (linear/_linearize.py), counted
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
    for x in values:
        check_range(option, as_number(option, x, "rpm"), "rpm", bounds(0.0, MAX_SPEED_RPM))
    return [float(x) for x in np.linspace(values[0], values[1], count)] if ":" in text else values


PathLike = str | os.PathLike


def _same_file(a: PathLike, b: PathLike) -> bool:
    """True when ``a`` and ``b`` are one file: the same inode when both exist (links, ``./x``, hard links),
    else the same absolute path with links resolved."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return os.path.realpath(a) == os.path.realpath(b)


def check_output(option: str, path: PathLike | None, inputs: Mapping[str, PathLike | None] | None = None) -> None:
    """An InputError naming ``option`` and ``path``, before any work, when the command must not or cannot
    write there: something other than a regular file (a directory, a device such as /dev/null, a FIFO:
    io.check_target, the rule atomic_output applies at the write), a read-only file, one of the
    command's own ``inputs`` (option or argument name -> path), or a read-only or unwritable place: a long
    run is not lost at its end for want of a place to write, and no input is overwritten."""
    if path is None:
        return
    check_target(path, option)
    for name, source in (inputs or {}).items():
        if source is not None and _same_file(path, source):
            what = f"{name} {source}" if name.startswith("-") else str(source)  # an option, or an argument
            raise InputError(
                f"{option} {path}: is {what}, an input of this command: name another file, so that it is "
                "not overwritten"
            )
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:  # the folders it would create
        parent = parent.parent
    try:  # by trying: permissions do not tell a read-only file system, nor what root may do
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot write there ({parent}: {exc.strerror or exc})") from None


def check_outputs(outputs: Mapping[str, PathLike | None], inputs: Mapping[str, PathLike | None] | None = None) -> None:
    """check_output for each of a command's ``outputs`` (option -> path, None: not asked for), and two
    options naming one file refused (the second write would replace the first)."""
    named = [(option, path) for option, path in outputs.items() if path is not None]
    for k, (option, path) in enumerate(named):
        check_output(option, path, inputs)
        for other, earlier in named[:k]:
            if _same_file(path, earlier):
                raise InputError(f"{other} {earlier} and {option} {path} name the same file: give each its own")


def error_message(exc: BaseException) -> str:
    """One line for an error of a command: its message, an OSError as ``file: reason``, a full disk as
    such (error_exit_code: 1), a MemoryError with what to do."""
    if isinstance(exc, MemoryError):
        detail = f" ({exc})" if str(exc) else ""
        return (
            f"out of memory{detail}: ask for less (fewer configurations or speeds, a shorter --t-end, a "
            "lower --sample-rate)"
        )
    if no_space(exc):  # io.atomic_output: the partial file is removed, the file named is the one meant
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{os.strerror(exc.errno).lower()}: the file was not written (no partial file left)"
    if (
        isinstance(exc, OSError) and exc.strerror
    ):  # "[Errno 30] Read-only file system: 'x'" -> "x: Read-only file system"
        return f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    return str(exc) if str(exc) else type(exc).__name__


def error_exit_code(exc: BaseException) -> int:
    """The exit code of an error that ``error_message`` reports: 1 for a full disk (the input was good,
    the run did not fit), 2 for bad input (a usage error, an InputError, a missing, unreadable or
    unwritable file, a request larger than the memory)."""
    return 1 if no_space(exc) else 2

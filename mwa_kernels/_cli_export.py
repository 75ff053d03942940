"""``mwa export RESULT --to FORMAT -o PATH``: a wheel model into the tools that consume one (export/:
Basilisk, s2e-core, 42, ROSS, a plain table), through the one writer registry. RESULT is a run-up result
(``mwa run`` of a speed sweep: its disturbance model is fitted here), a disturbance dataset (``mwa
disturbance --dataset``), or for the bearing formats a parameter file with ``--speeds``. The files written
are listed on stderr, and so are the lines whose C_i was fitted across a resonance (the files warn of them
too). Bad input gives one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._cli_checks import add_command, check_output, note, speed_list
from ._errors import InputError

#: The formats of ``--to``, in the order of the help: the export layer's FORMATS (kept here as names so
#: that ``mwa --help`` does not import the export layer; tests/test_export_cli.py checks they agree).
FORMAT_NAMES = ("basilisk", "s2e", "42", "ross", "csv")
#: The flagged lines the warning on stderr names (the file lists them all).
SHOWN = 5


def add_export_command(sub) -> None:
    """Add the ``export`` subcommand to the subparsers ``sub`` (run it with run_export)."""
    p = add_command(
        sub,
        "export",
        "write a wheel model for Basilisk, s2e-core, 42, ROSS or as a plain table (docs/export.md)",
    )
    p.add_argument(
        "result",
        metavar="RESULT.nc | WHEEL.toml",
        help="a run-up result (mwa run of a speed sweep), a disturbance dataset (mwa disturbance --dataset), or "
        "for --to ross a parameter file with --speeds",
    )
    p.add_argument(
        "--to",
        required=True,
        choices=FORMAT_NAMES,
        help="basilisk: rwFactory's custom wheel (X.json and the script X.py); s2e: a directory with the RW "
        "jitter tables and ini section; 42: its wheel drag-and-jitter file (Whl_*.txt); ross: BearingElement TOML "
        "per bearing and the terms ROSS cannot take (beside them); csv: the harmonic table with units",
    )
    p.add_argument("-o", "--output", required=True, metavar="PATH", help="the file to write (s2e: a directory)")
    p.add_argument(
        "--config",
        metavar="WHEEL.toml",
        help="the wheel's parameter file, for a result that does not hold its study file (a campaign's "
        "disturbance dataset) or in place of the study's wheel",
    )
    p.add_argument(
        "--speeds",
        metavar="A:B:N | S1,S2,...",
        help="with a parameter file: the speeds [rpm] to export its bearings at",
    )
    p.add_argument(
        "--wheel",
        type=int,
        metavar="K",
        help="the wheel of a result that holds several (a speed x imbalance grid), 0 .. n - 1",
    )


def _run(args: argparse.Namespace) -> int:
    from .export import FORMATS, export, export_source

    is_parameters = str(args.result).lower().endswith(".toml")
    if args.speeds is not None and not is_parameters:
        raise InputError(f"--speeds {args.speeds}: a result's speeds are its own: --speeds goes with WHEEL.toml")
    if is_parameters and args.speeds is None:
        raise InputError(f"{args.result} is a parameter file: give the speeds to export it at (--speeds A:B:N)")
    fmt, output = FORMATS[args.to], Path(args.output)
    if fmt.directory and output.exists() and not output.is_dir():
        raise InputError(f"-o {output}: --to {args.to} writes a directory of files: {output} is not a directory")
    for target in fmt.files(output):
        check_output("-o", target, {"RESULT": args.result, "--config": args.config})
    speeds = speed_list("--speeds", args.speeds) if args.speeds is not None else None
    source = export_source(args.result, config=args.config, speeds_rpm=speeds, wheel=args.wheel)
    flags = source.resonance_flags()
    if flags:  # a real run-up flags many lines: one warning that counts them, the file lists each
        fitted = len(source.model.table())
        named = ", ".join(f"{family} {line}" for family, line in list(flags)[:SHOWN])
        more = f" and {len(flags) - SHOWN} more" if len(flags) > SHOWN else ""
        print(
            f"warning: {len(flags)} of the {fitted} fitted lines' C_i were fitted across a resonance, where "
            f"A = C_i Omega^2 misleads: {named}{more} (the file lists each, with its speed ranges)",
            file=sys.stderr,
        )
    written = export(source, args.to, output)
    note(args, "wrote " + ", ".join(str(p) for p in written))
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Run ``mwa export`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"export": run_export}

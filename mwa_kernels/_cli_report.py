"""``mwa report RESULT.nc -o REPORT.html``: a self-contained HTML report of any result the package writes
(mwa_kernels.report: figures embedded, no script, no external resource; docs/report.md). Bad input (a
missing or unreadable result, an output that is not an .html file or is the input) gives one line on
stderr and exit code 2, before any work."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._cli_checks import add_command, check_output, note
from ._errors import InputError


def add_report_command(sub) -> None:
    """Add the ``report`` subcommand to the subparsers ``sub`` (run it with run_report)."""
    p = add_command(
        sub,
        "report",
        "write a self-contained HTML report of a result (a study, a run-up, a Campbell result, a tolerance design, "
        "an identification, a disturbance model, or any dataset)",
    )
    p.add_argument(
        "result", metavar="RESULT.nc", help="the result dataset (NetCDF), as mwa run and the other commands write it"
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,  # a command writes only the files its options name
        metavar="REPORT.html",
        help="the report to write, a .html (or .htm) file",
    )
    p.add_argument("--title", metavar="TEXT", help="the report's title (default: the result's title attribute)")


def _run(args: argparse.Namespace) -> int:
    from .io import read_dataset, writer, writer_for
    from .report import write_report

    output = Path(args.output)
    if writer_for(output) is not writer("html"):
        raise InputError(f"-o {output}: a report is an HTML file: name a .html (or .htm) file")
    check_output("-o", output, {"RESULT.nc": args.result})
    ds = read_dataset(args.result)  # a missing or unreadable file is a one-line error of the I/O layer
    write_report(ds, output, title=args.title, source=args.result)
    note(args, f"wrote {output}")
    return 0


def run_report(args: argparse.Namespace) -> int:
    """Run ``mwa report`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"report": run_report}

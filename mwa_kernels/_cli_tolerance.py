"""``mwa tolerance``: the tolerance design of a study file's ``[tolerance]`` table (the largest waviness
tolerances that meet a line requirement with probability p at confidence c), or with ``--gains`` the
first-order gain table (line amplitude per micrometre of waviness). Bad input gives one line on stderr
and exit code 2; a requirement no tolerance within the bounds meets gives exit code 1."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._cli_checks import add_command, base_wheel, check_outputs, note
from ._errors import InputError

_SURFACES = ("inner_radial", "outer_radial")


def add_tolerance_command(sub) -> None:
    """Add the ``tolerance`` subcommand to the subparsers ``sub`` (run it with run_tolerance)."""
    p = add_command(
        sub,
        "tolerance",
        "largest waviness tolerances meeting a line requirement (first order, "
        "verified by the harmonic balance), or the gain table (--gains)",
    )
    p.add_argument("study", metavar="STUDY.toml", nargs="?", help="study file with a [tolerance] table")
    p.add_argument(
        "-o",
        "--output",
        metavar="OUT.nc | GAINS.csv",
        help="write the result dataset (NetCDF); with --gains the gain table as CSV (only this file: the "
        "gains dataset is --dataset)",
    )
    p.add_argument("--dataset", metavar="GAINS.nc", help="with --gains: write the gains dataset (NetCDF)")
    p.add_argument(
        "--plot", metavar="FIG.png", help="save P(exceed) against the tolerance (two tolerances: and the Pareto set)"
    )
    p.add_argument("--gains", action="store_true", help="print (and with -o write) the first-order gain table")
    p.add_argument("--gains-from", metavar="GAINS.nc", help="use this gains dataset instead of computing it")
    p.add_argument("--config", metavar="FILE.toml", help="--gains without a study: parameter overrides")
    p.add_argument(
        "--paper",
        action="store_true",
        help="--gains without a study: start from the paper's case (Parameters.paper()) instead of the "
        "default wheel; --config applies on top",
    )
    p.add_argument("--speeds", metavar="S1,S2,...", help="--gains without a study: speeds [rpm]")
    p.add_argument(
        "--surfaces", metavar="A,B", help=f"--gains without a study: surfaces (default {','.join(_SURFACES)})"
    )
    p.add_argument("--orders", metavar="A:B", default="1:30", help="--gains without a study: orders (default 1:30)")
    p.add_argument("--wheels", type=int, metavar="N", help="override tolerance.wheels")
    p.add_argument("--seed", type=int, metavar="S", help="override tolerance.seed")
    p.add_argument(
        "--no-verify", action="store_true", help="skip the harmonic-balance and time-integrator verification"
    )


def _list(option: str, text: str, kind=float) -> list:
    try:
        out = [kind(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"{option} {text!r} is invalid: must be a comma-separated list") from None
    if not out:
        raise InputError(f"{option} {text!r} is empty")
    return out


def _orders(text: str) -> range:
    try:
        low, high = (int(x) for x in text.split(":"))
    except ValueError:
        raise InputError(f"--orders {text!r} is invalid: must be A:B (integers, 1 <= A <= B)") from None
    if not 1 <= low <= high:
        raise InputError(f"--orders {text!r} is out of range: must have 1 <= A <= B")
    return range(low, high + 1)


def _read_gains(path: str):
    from .io import read_dataset

    try:
        return read_dataset(path)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise InputError(f"--gains-from {path}: cannot be read as a NetCDF dataset ({exc})") from None


def _spec(args):
    from .tolerance import load_tolerance_study

    return load_tolerance_study(args.study).with_settings(
        wheels=args.wheels, seed=args.seed, names={"wheels": "--wheels", "seed": "--seed"}
    )


def _verifier(args):
    """The harmonic-balance hook (None: no verification), or None with a note when steady is absent."""
    if args.no_verify:
        return None
    from .tolerance import steady_verifier

    try:
        return steady_verifier()
    except RuntimeError as exc:
        print(f"mwa: note: {exc}", file=sys.stderr)
        return None


def _run_gains(args) -> int:
    from .io import write_dataset, write_table, writer, writer_for
    from .tolerance import compute_gains, gains_table, gains_text, spec_gains

    csv, nc = args.output, args.dataset
    if csv is not None and writer_for(csv) is writer("netcdf"):
        raise InputError(f"-o {csv}: names the CSV gain table with --gains: the gains dataset is --dataset {csv}")
    if nc is not None and writer_for(nc) is writer("csv"):
        raise InputError(f"--dataset {nc}: names the NetCDF gains dataset: the table (CSV) is -o {nc}")
    check_outputs(
        {"-o": csv, "--dataset": nc},
        {"STUDY.toml": args.study, "--gains-from": args.gains_from, "--config": args.config},
    )
    if args.gains_from:
        gains = _read_gains(args.gains_from)
    elif args.study:
        gains = spec_gains(_spec(args))
    else:
        if not args.speeds:
            raise InputError("--gains needs STUDY.toml, --gains-from GAINS.nc or --speeds S1,S2,...")
        params = base_wheel(args)
        surfaces = _list("--surfaces", args.surfaces, str) if args.surfaces else list(_SURFACES)
        gains = compute_gains(params, _list("--speeds", args.speeds), surfaces=surfaces, orders=_orders(args.orders))
    print(gains_text(gains))
    if csv is not None:
        write_table(gains_table(gains), csv)
        note(args, f"wrote {csv}")
    if nc is not None:
        write_dataset(gains, nc)
        note(args, f"wrote {nc}")
    return 0


def _save_figure(result, path: Path) -> None:
    # a Figure without pyplot: no backend is chosen and no global figure is left open
    from matplotlib.figure import Figure

    two = result.dataset.sizes["variable"] >= 2
    fig = Figure(figsize=(12.0 if two else 7.0, 4.5), layout="constrained")
    axes = fig.subplots(1, 2 if two else 1)
    result.plot(ax=axes[0] if two else axes)
    if two:
        result.plot(ax=axes[1], kind="pareto")
    from .plotting._figure import save_figure

    save_figure(fig, path)


def _run(args: argparse.Namespace) -> int:
    if args.paper and (args.study or args.gains_from):
        # a study names its own wheel; a gains dataset was computed for one
        raise InputError(
            '--paper applies to --gains without a study: a study file names its wheel ([study] wheel = "paper")'
        )
    if args.gains:
        return _run_gains(args)
    from .io import write_dataset
    from .tolerance import design_tolerance, spec_gains

    if not args.study:
        raise InputError("mwa tolerance needs STUDY.toml (or --gains for the gain table)")
    if args.dataset:
        raise InputError(f"--dataset {args.dataset} is the gains dataset of --gains: the result dataset is -o OUT.nc")
    check_outputs(
        {"-o": args.output, "--plot": args.plot},
        {"STUDY.toml": args.study, "--gains-from": args.gains_from, "--config": args.config},
    )
    spec = _spec(args)
    gains = _read_gains(args.gains_from) if args.gains_from else spec_gains(spec)
    verify = _verifier(args) if spec.verify_wheels else None
    integrate = None
    if verify is not None and spec.verify_integrator and spec.study is not None:
        from .tolerance import integrator_verifier

        integrate = integrator_verifier(spec.study)
    result = design_tolerance(spec, gains, verify=verify, integrate=integrate)
    print(result.summary())
    if args.output:
        write_dataset(result.dataset, args.output)
        note(args, f"wrote {args.output}")
    if args.plot:
        _save_figure(result, Path(args.plot))
        note(args, f"wrote {args.plot}")
    return 1 if str(result.dataset.status.values[result.best]) == "infeasible" else 0


def run_tolerance(args: argparse.Namespace) -> int:
    """Run ``mwa tolerance`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"tolerance": run_tolerance}

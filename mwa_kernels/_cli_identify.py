"""``mwa identify CAMPAIGN.toml -o IDENTIFIED.toml [--report REPORT.nc] [--plot FIG.png]``: the waviness
harmonics and imbalance of a wheel identified from a test campaign (docs/identification.md): the campaign
file and its records read and checked (identify.read_campaign), the lines measured in each record
(identify.measured_lines), the wheel identified from them through the first-order gains and refined
against the nonlinear model (identify.identify_wheel). Writes the identified wheel as a complete
parameter file, optionally the report dataset (NetCDF) and its figure, and prints a summary. Bad input
gives one line on stderr and exit code 2, before any work."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from ._cli_checks import add_command, check_outputs, note
from ._cli_tolerance import _list, _orders
from ._errors import InputError

_SURFACES = ("inner_radial", "outer_radial")
#: A line whose adequacy (RMS normalised residual) exceeds this is one the model does not explain within
#: its noise: 3 standard deviations of a line that the model fits.
POOR_ADEQUACY = 3.0
#: Lines listed as the worst-fitting in the summary.
WORST_LINES = 5
#: An observable estimate within this many standard uncertainties of zero is consistent with none.
SIGNIFICANT = 2.0

_DESCRIPTION = (
    "Identify the waviness harmonics and imbalance of a wheel from a test campaign (the wheel hard-mounted "
    "on a force platform, one record of the interface loads per steady speed; the campaign file: "
    "docs/campaign.md). Each record's speed is estimated from the data and every catalogue line fitted "
    "with its noise floor; the amplitude of each waviness harmonic the lines can see, the static and "
    "dynamic imbalance (and the preload unless --no-preload) are fitted over all records through the "
    "first-order gains and refined against the nonlinear model (unless --no-refine). "
    "Outputs: -o IDENTIFIED.toml, a complete parameter file (as 'mwa config --dump' writes; loads with "
    "--config in every command): the campaign's wheel with the identified [waviness] harmonics and [wheel] "
    "imbalances, each value's standard uncertainty and the orders the data cannot see in comments. "
    "--report REPORT.nc (CF NetCDF): per record the estimated speed, the measured lines with their floor, "
    "the predicted lines and the normalised residuals; per line its adequacy; per parameter "
    "(<surface>_<order>, static_imbalance, ...) the estimate, standard uncertainty (SI) and whether it is "
    "observable, their correlation matrix; the provenance (the campaign file and its sha256, each record's "
    "sha256, the package version). --plot FIG.png: measured against predicted line amplitudes over speed "
    "for the strongest lines, and the identified spectrum of each surface with its uncertainty bars. "
    "The summary on stdout: each estimate with its uncertainty and unit, the unobservable orders, the "
    "worst-fitting lines and the time taken."
)


def add_identify_command(sub) -> None:
    """Add the ``identify`` subcommand to the subparsers ``sub`` (run it with run_identify)."""
    p = add_command(
        sub,
        "identify",
        "identify a wheel's waviness and imbalance from a test campaign (measured interface loads)",
        description=_DESCRIPTION,
    )
    p.add_argument("campaign", metavar="CAMPAIGN.toml", help="the campaign file (docs/campaign.md)")
    p.add_argument(
        "-o",
        "--output",
        metavar="IDENTIFIED.toml",
        required=True,
        help="write the identified wheel: a complete parameter file (--config in every command), "
        "uncertainties and unobservable orders in comments",
    )
    p.add_argument(
        "--report",
        metavar="REPORT.nc",
        help="write the report dataset (NetCDF): measured and predicted lines per record, estimates, "
        "uncertainties, correlations, provenance",
    )
    p.add_argument(
        "--plot",
        metavar="FIG.png",
        help="save the figure: measured vs predicted lines over speed, the identified spectrum with its "
        "uncertainty bars",
    )
    p.add_argument(
        "--surfaces",
        metavar="A,B",
        default=",".join(_SURFACES),
        help=f"waviness surfaces identified (default {','.join(_SURFACES)})",
    )
    p.add_argument("--orders", metavar="A:B", default="1:30", help="waviness orders identified (default 1:30)")
    p.add_argument(
        "--max-drift",
        type=float,
        default=2e-3,
        metavar="FRACTION",
        help="largest relative speed drift over a record, from the 1x line in sub-windows (default 2e-3)",
    )
    p.add_argument(
        "--no-preload", action="store_true", help="keep the wheel file's preload (default: fit it to the records)"
    )
    p.add_argument(
        "--no-refine",
        action="store_true",
        help="first order only: no refinement against the nonlinear model (faster, less accurate)",
    )
    p.add_argument(
        "--channel",
        metavar="NAME",
        help="the channel of the figure's lines over speed (default interface_Fy when measured)",
    )
    p.add_argument("--top", type=int, metavar="K", help="lines drawn over speed in the figure (default 6)")


def _check_arguments(args: argparse.Namespace) -> tuple[list[str], range]:
    """The surfaces and orders asked for, and every output path checked, before anything is read."""
    from .io import writer, writer_for

    surfaces = _list("--surfaces", args.surfaces, str)
    orders = _orders(args.orders)
    if not (math.isfinite(args.max_drift) and 0 < args.max_drift < 1):
        raise InputError(f"--max-drift = {args.max_drift:g} is out of range: must be a fraction in (0, 1)")
    if args.top is not None and args.top < 1:
        raise InputError(f"--top = {args.top} is out of range: must be >= 1")
    if (args.channel is not None or args.top is not None) and not args.plot:  # plot settings: refused, not ignored
        raise InputError("--channel and --top set the figure: they need --plot FIG.png")
    if Path(args.output).suffix.lower() != ".toml":
        raise InputError(f"-o {args.output}: the identified wheel is a parameter file (TOML): name it IDENTIFIED.toml")
    if args.report is not None and writer_for(args.report) is not writer("netcdf"):
        suffixes = " ".join(writer("netcdf").suffixes)
        raise InputError(f"--report {args.report}: the report is a NetCDF dataset: name it REPORT.nc ({suffixes})")
    if args.plot is not None and writer_for(args.plot) is not writer("figure"):
        suffixes = " ".join(writer("figure").suffixes)
        raise InputError(f"--plot {args.plot}: not a figure file: name it FIG.png (one of {suffixes})")
    check_outputs(_outputs(args), {"CAMPAIGN.toml": args.campaign})
    return surfaces, orders


def _outputs(args: argparse.Namespace) -> dict:
    return {"-o": args.output, "--report": args.report, "--plot": args.plot}


def provenance(campaign, campaign_sha256: str) -> dict[str, str]:
    """The report's provenance attributes: the campaign (name, file, its text and sha256), each record's
    sha256 by name, the package version.

    Parameters
    ----------
    campaign : Campaign
        the campaign read (identify.read_campaign).
    campaign_sha256 : str
        the campaign file's sha256 (hex).

    Returns
    -------
    dict
        attribute name -> text.
    """
    from ._version import __version__

    return {
        "title": f"mwa_kernels identification of campaign {campaign.name}",
        "summary": f"the waviness and imbalance of a wheel identified from the force-platform records of test "
        f"campaign {campaign.name} (docs/identification.md), with their uncertainties and the lines' fit",
        "campaign_name": campaign.name,
        "campaign_path": str(campaign.path),
        "campaign_sha256": campaign_sha256,
        "campaign_file": campaign.text,
        "wheel_path": "" if campaign.wheel_path is None else str(campaign.wheel_path),
        "records_sha256": "\n".join(f"{r.name} {r.sha256}" for r in campaign.records),
        "package_version": __version__,
    }


def _unit_and_factor(unit: str, values) -> tuple[float, str]:
    from .plotting._study_common import _display_unit  # the units the figures write the quantity in

    return _display_unit(unit, values)


def summary_text(report, *, timings: dict[str, float] | None = None) -> str:
    """The identification's summary as text: the records, the estimates that stand out of their noise
    (value, standard uncertainty, unit, relative uncertainty), the observable parameters consistent with
    zero, the unobservable orders, the worst-fitting lines and the time taken.

    Parameters
    ----------
    report : xarray.Dataset
        the REPORT dataset (Identification.dataset).
    timings : dict, optional
        stage -> wall time [s].

    Returns
    -------
    str
        the text.
    """
    speed = np.asarray(report["speed_rpm"].values, float)
    channels = [str(c) for c in report["channel"].values]
    name = report.attrs.get("campaign_name", "")
    lines = [
        f"Identified wheel{f' of campaign {name!r}' if name else ''}: {speed.size} records, "
        f"{np.nanmin(speed):.0f}-{np.nanmax(speed):.0f} rpm (estimated), channels {', '.join(channels)}",
        "",
        f"  {'parameter':<20} {'estimate':>10} {'std. unc.':>10}  {'unit':<7} {'rel. unc.':>9}",
    ]
    estimate = np.asarray(report["estimate"].values, float)
    sigma = np.asarray(report["standard_uncertainty"].values, float)
    observable = np.asarray(report["observable"].values, bool)
    units = (
        [str(u) for u in report["parameter_unit"].values]
        if "parameter_unit" in report.variables
        else [str(report["estimate"].attrs.get("units", ""))] * estimate.size
    )
    names = [str(p) for p in report["parameter"].values]
    significant = observable & np.isfinite(estimate) & (np.abs(estimate) > SIGNIFICANT * np.nan_to_num(sigma))
    # one display unit per SI unit (every waviness amplitude in um, or every one in nm)
    shown = {u: _unit_and_factor(u, estimate[significant & (np.array(units) == u)]) for u in set(units)}
    zero = [label for k, label in enumerate(names) if observable[k] and not significant[k]]
    for k, label in enumerate(names):
        if not significant[k]:
            continue
        factor, unit = shown[units[k]]
        relative = f"{100 * sigma[k] / abs(estimate[k]):8.1f} %" if np.isfinite(sigma[k]) else "        -"
        lines.append(f"  {label:<20} {estimate[k] * factor:10.4g} {sigma[k] * factor:10.2g}  {unit:<7} {relative:>9}")
    if zero:
        lines.append(
            f"  observable but within {SIGNIFICANT:g} standard uncertainties of zero (not in the wheel): "
            + ", ".join(zero)
        )
    unobservable = str(report.attrs.get("unobservable", "")).strip()
    hidden = [label for label, seen in zip(names, observable) if not seen]
    if unobservable or hidden:
        lines += ["", "not observable:" + (f" {', '.join(hidden)}" if hidden and not unobservable else "")]
        rows = [part.strip() for row in unobservable.splitlines() for part in row.split("; ")]
        lines += [f"  {row}" for row in rows if row]
    if "line_adequacy" in report:
        q = np.asarray(report["line_adequacy"].values, float)
        peaks = [str(p) for p in report["peak"].values]
        worst = [k for k in np.argsort(-np.nan_to_num(q, nan=-np.inf), kind="stable") if np.isfinite(q[k])]
        worst = worst[:WORST_LINES]
        if worst:
            lines += [
                "",
                "worst-fitting lines (adequacy: RMS of (measured - predicted) / noise where measured above the "
                f"floor; ~1 within the noise, > {POOR_ADEQUACY:g} not explained by the model):",
                "  " + ", ".join(f"{peaks[k]} {q[k]:.3g}" for k in worst),
            ]
    if timings:
        total = sum(timings.values())
        parts = ", ".join(f"{stage} {seconds:.1f} s" for stage, seconds in timings.items())
        lines += ["", f"time: {total:.1f} s ({parts})"]
    return "\n".join(lines)


def _poor_lines(report) -> list[str]:
    if "line_adequacy" not in report:
        return []
    q = np.asarray(report["line_adequacy"].values, float)
    return [str(p) for p, v in zip(report["peak"].values, q) if np.isfinite(v) and v > POOR_ADEQUACY]


def _run(args: argparse.Namespace) -> int:
    surfaces, orders = _check_arguments(args)
    from .identify import read_campaign
    from .io import atomic_output, file_sha256, write

    timings: dict[str, float] = {}
    start = time.perf_counter()
    campaign_sha256 = file_sha256(args.campaign)  # a missing campaign file: one line, exit 2 (OSError)
    campaign = read_campaign(args.campaign)
    # the wheel file and the records are inputs too: none of them is overwritten
    inputs = {
        "the campaign's wheel file": campaign.wheel_path,
        **{f"record {r.name}": r.path for r in campaign.records},
    }
    check_outputs(_outputs(args), inputs)
    if args.channel is not None and args.channel not in campaign.channels:
        raise InputError(f"--channel {args.channel} is not measured: the campaign has {list(campaign.channels)}")
    timings["read"] = time.perf_counter() - start
    note(
        args,
        f"read {args.campaign}: {len(campaign.records)} records, channels {', '.join(campaign.channels)} "
        f"({timings['read']:.1f} s)",
    )
    from .identify import measured_lines

    start = time.perf_counter()
    lines = measured_lines(campaign, surfaces=surfaces, orders=orders, max_drift=args.max_drift)
    timings["lines"] = time.perf_counter() - start
    note(args, f"measured the lines of {len(campaign.records)} records ({timings['lines']:.1f} s); identifying")
    from .identify import identify_wheel

    start = time.perf_counter()
    result = identify_wheel(
        lines,
        campaign.params,
        surfaces=surfaces,
        orders=orders,
        fit_preload=not args.no_preload,
        refine=not args.no_refine,
    )
    timings["identification"] = time.perf_counter() - start
    # the identification's own attributes (its title, the campaign's text) kept where both have one
    report = result.dataset.assign_attrs({**provenance(campaign, campaign_sha256), **result.dataset.attrs})
    with atomic_output(args.output) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(result.to_toml())
    note(args, f"wrote {args.output}")
    if args.report is not None:
        write(report, args.report)
        note(args, f"wrote {args.report}")
    if args.plot is not None:
        from .plotting import plot_identification

        write(plot_identification(report, top=args.top or 6, channel=args.channel), args.plot)
        note(args, f"wrote {args.plot}")
    print(summary_text(report, timings=timings))
    poor = _poor_lines(report)
    if poor:
        print(
            f"warning: {len(poor)} lines are not explained by the model within their noise (adequacy > "
            f"{POOR_ADEQUACY:g}): {', '.join(poor[:8])}{', ...' if len(poor) > 8 else ''}: a source the model "
            "lacks, or a resonance it misplaces",
            file=sys.stderr,
        )
    return 0


def run_identify(args: argparse.Namespace) -> int:
    """Run ``mwa identify`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2).

    Parameters
    ----------
    args : argparse.Namespace
        the parsed arguments.

    Returns
    -------
    int
        the exit code.
    """
    return _run(args)


COMMANDS = {"identify": run_identify}

"""``mwa disturbance``: fit the empirical harmonic disturbance model (Masterson et al. 2002) to a run-up
result, print its table, optionally write it (CSV and NetCDF) and plot it. Bad input gives one line on
stderr and exit code 2."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ._cli_checks import add_command, note
from ._errors import InputError
from .disturbance import FAMILIES

_DPI = 120


def add_disturbance_command(sub) -> None:
    """Add the ``disturbance`` subcommand to the subparsers ``sub`` (run it with run_disturbance)."""
    p = add_command(sub, "disturbance", "fit the empirical disturbance model A_i = C_i Omega^2 to a run-up result")
    p.add_argument("runup", metavar="RUNUP.nc", help="run-up study result (one configuration per speed)")
    p.add_argument(
        "-o",
        "--output",
        metavar="TABLE.csv",
        help="write the table as CSV and the model dataset next to it as TABLE.nc",
    )
    p.add_argument(
        "--family", choices=list(FAMILIES), help="fit, print and plot this load family only (default: all three)"
    )
    p.add_argument("--plot", metavar="FIG.png", help="save the figure of the model (the --family, or radial_force)")
    p.add_argument("--top", type=int, default=6, metavar="K", help="lines drawn over speed in the figure (default 6)")


def _read_runup(path: str):
    from .io import read_dataset

    return read_dataset(path)  # a missing or unreadable file is a one-line error of the I/O layer


def _text(value: float, spec: str) -> str:
    return "-" if not math.isfinite(value) else format(value, spec)


def disturbance_table_text(model, family: str | None = None) -> str:
    """The model's table as fixed-width text: family, line, h, C with unit, residual, speed range,
    configurations used, amplified and attenuated ranges; then the lines skipped and ignored."""
    table = model.table(family)
    attrs = model.dataset.attrs
    factor = float(attrs.get("amplification_factor", 2.0))
    lines = [
        "Empirical disturbance model A_i = C_i Omega^2 (Omega in rad/s; Masterson et al. 2002)",
        f"  amplified: A / (C Omega^2) > {factor:g}, attenuated: < 1/{factor:g} (the model misses these)",
        "",
    ]
    table = table.assign(line=[f"{x} = {a}" if a else x for x, a in zip(table.line, table.aliases)])
    width = max([4, *(len(str(x)) for x in table.line)])
    head = (
        f"{'family':<14} {'line':<{width}} {'h':>9} {'C':>10} {'unit':<5} {'residual':>8} "
        f"{'speeds [rpm]':>13} {'n':>3}  amplified / attenuated"
    )
    lines += [head, "-" * len(head)]
    for row in table.itertuples(index=False):
        speeds = f"{row.speed_min_rpm:.0f}-{row.speed_max_rpm:.0f}"
        ranges = (
            "; ".join(
                x
                for x in (
                    row.amplified_ranges and f"up {row.amplified_ranges}",
                    row.attenuated_ranges and f"down {row.attenuated_ranges}",
                )
                if x
            )
            or "-"
        )
        lines.append(
            f"{row.family:<14} {row.line:<{width}} {_text(row.h, '9.5f')} {_text(row.C, '10.4g')} "
            f"{row.unit:<5} {_text(row.fit_residual, '8.3f')} {speeds:>13} {row.n_speeds:>3}  {ranges}"
        )
    if table.empty:
        lines.append("(no line could be fitted)")
    skipped = model.skipped(family)
    if len(skipped):
        families = tuple(model.families if family is None else (family,))
        lines += ["", "skipped:"]
        groups: dict[tuple, list] = {}
        for line, part in skipped.groupby("line", sort=False):
            reasons = set(part.reason)
            if len(reasons) == 1 and tuple(part.family) == families:
                key = ("all families" if len(families) > 1 else families[0], part.reason.iloc[0])
                groups.setdefault(key, []).append(line)
            else:
                for row in part.itertuples(index=False):
                    groups.setdefault((row.family, row.reason), []).append(line)
        for (where, reason), names in groups.items():
            lines.append(f"  [{where}] {reason}: {', '.join(names)}")
    if attrs.get("ignored_lines"):
        lines.append(f"ignored (natural frequencies, not tied to the speed): {attrs['ignored_lines']}")
    return "\n".join(lines)


def _save_figure(model, family: str, top: int, path: Path) -> None:
    # a Figure without pyplot: no backend is chosen and no global figure is left open; savefig
    # renders the PNG with the Agg canvas on its own
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 4.8), layout="constrained")
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    model.plot(family=family, top=top, axes=axes)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)


def _run(args: argparse.Namespace) -> int:
    from .disturbance import fit_disturbance_model
    from .io import write_dataset, write_table

    if args.top < 1:
        raise InputError(f"--top = {args.top} is out of range: must be >= 1")
    csv = nc = None
    if args.output:
        csv = Path(args.output)
        if csv.suffix.lower() == ".nc":
            raise InputError(f"-o {csv}: must name the CSV table (the NetCDF is written next to it as .nc)")
        if csv.is_dir():
            raise IsADirectoryError(f"-o {csv}: is a directory")
        nc = csv.with_suffix(".nc")
    runup = _read_runup(args.runup)
    families = (args.family,) if args.family else tuple(FAMILIES)
    model = fit_disturbance_model(runup, families=families)
    print(disturbance_table_text(model))
    if csv is not None:
        write_table(model.table(), csv)
        write_dataset(model.dataset, nc)
        note(args, f"wrote {csv}")
        note(args, f"wrote {nc}")
    if args.plot:
        family = args.family or ("radial_force" if "radial_force" in model.families else model.families[0])
        _save_figure(model, family, args.top, Path(args.plot))
        note(args, f"wrote {args.plot}")
    return 0


def run_disturbance(args: argparse.Namespace) -> int:
    """Run ``mwa disturbance`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"disturbance": run_disturbance}

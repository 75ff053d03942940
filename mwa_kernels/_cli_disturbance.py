"""``mwa disturbance``: fit the empirical harmonic disturbance model (Masterson et al. 2002) to a run-up
result, or to the lines measured in a test campaign's records (a CAMPAIGN.toml argument: identify's
read_campaign and measured_lines), print its table, optionally write it (the table as CSV with -o, the
model dataset as NetCDF with --dataset) and plot it. With a campaign, ``--config WHEEL.toml`` fits the
same model to that wheel's first-order lines at the measured speeds and prints its C beside the measured
ones. Bad input gives one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ._cli_checks import add_command, check_outputs, note
from ._errors import InputError
from .disturbance import FAMILIES


def add_disturbance_command(sub) -> None:
    """Add the ``disturbance`` subcommand to the subparsers ``sub`` (run it with run_disturbance)."""
    p = add_command(
        sub,
        "disturbance",
        "fit the empirical disturbance model A_i = C_i Omega^2 to a run-up result or a measured test campaign",
    )
    p.add_argument(
        "runup",
        metavar="RUNUP.nc | CAMPAIGN.toml",
        help="run-up study result (one configuration per speed; several wheels one by one), or a test campaign "
        "(docs/campaign.md; a .toml file): the lines measured in its records, at the speeds estimated from them",
    )
    p.add_argument(
        "--config",
        metavar="WHEEL.toml",
        help="with a campaign: a parameter file (the drawing's wheel, or mwa identify's IDENTIFIED.toml) whose "
        "first-order lines at the measured speeds are fitted too: its C beside the measured one (the table's "
        "C_model and model_ratio = C_model / C)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="TABLE.csv",
        help="write the table as CSV (only this file: the model dataset is --dataset)",
    )
    p.add_argument("--dataset", metavar="OUT.nc", help="write the model dataset (C_i, h_i, the fits) as NetCDF")
    p.add_argument(
        "--family", choices=list(FAMILIES), help="fit, print and plot this load family only (default: all three)"
    )
    p.add_argument("--plot", metavar="FIG.png", help="save the figure of the model (the --family, or radial_force)")
    p.add_argument("--top", type=int, default=6, metavar="K", help="lines drawn over speed in the figure (default 6)")
    p.add_argument(
        "--wheel",
        type=int,
        default=0,
        metavar="K",
        help="the wheel --plot draws when the run-up holds several (each fitted on its own, the table lists them; "
        "default 0)",
    )


def _read_runup(path: str):
    from .io import read_dataset

    return read_dataset(path)  # a missing or unreadable file is a one-line error of the I/O layer


def _text(value: float, spec: str) -> str:
    return "-" if not math.isfinite(value) else format(value, spec)


def disturbance_table_text(model, family: str | None = None) -> str:
    """The model's table as fixed-width text: family, line, h, C with unit, residual, speed range,
    configurations used, amplified and attenuated ranges; then the lines skipped and ignored."""
    if model.n_wheels > 1:  # each wheel's table under its inputs
        return "\n\n".join(
            f"{model.wheel(k).dataset.attrs['wheel']}\n{disturbance_table_text(model.wheel(k), family)}"
            for k in range(model.n_wheels)
        )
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
    if attrs.get("structure_mode_frequency_hz"):
        crossing = [f"{row.line}: {row.structure_crossings}" for row in table.itertuples() if row.structure_crossings]
        lines += [
            "",
            f"mounting structure ({attrs.get('structure_kind', '')}): modes at {attrs['structure_mode_frequency_hz']} Hz "
            "(the wheel removed); a line's C_i across a crossing is the coupled wheel's",
            *(f"  {c}" for c in crossing),
        ]
    return "\n".join(lines)


def _save_figure(model, family: str, top: int, path: Path) -> None:
    # a Figure without pyplot: no backend is chosen and no global figure is left open; savefig
    # renders the PNG with the Agg canvas on its own
    from matplotlib.figure import Figure

    from .plotting._figure import save_figure

    fig = Figure(figsize=(12.0, 4.8), layout="constrained")
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    model.plot(family=family, top=top, axes=axes)
    save_figure(fig, path)


def _run(args: argparse.Namespace) -> int:
    from .disturbance import fit_disturbance_model
    from .io import write_dataset, write_table, writer, writer_for

    if args.top < 1:
        raise InputError(f"--top = {args.top} is out of range: must be >= 1")
    if args.wheel < 0:
        raise InputError(f"--wheel = {args.wheel} is out of range: must be >= 0")
    csv, nc = args.output, args.dataset
    if csv is not None and writer_for(csv) is writer("netcdf"):
        raise InputError(f"-o {csv}: names the CSV table: the model dataset (NetCDF) is --dataset {csv}")
    if nc is not None and writer_for(nc) is writer("csv"):
        raise InputError(f"--dataset {nc}: names the NetCDF dataset: the table (CSV) is -o {nc}")
    campaign = is_campaign(args.runup)
    if args.config is not None and not campaign:
        raise InputError(
            f"--config {args.config}: the model's lines go beside a measured campaign's (CAMPAIGN.toml); a run-up "
            "result is the model's own lines"
        )
    source = "CAMPAIGN.toml" if campaign else "RUNUP.nc"
    check_outputs({"-o": csv, "--dataset": nc, "--plot": args.plot}, {source: args.runup, "--config": args.config})
    if campaign:
        runup, families, wheel = _campaign_lines(args)
    else:
        runup, wheel = _read_runup(args.runup), None
        families = (args.family,) if args.family else tuple(FAMILIES)
    model = fit_disturbance_model(runup, families=families)
    table = model.table()
    if wheel is not None:
        table = _beside_the_model(table, _model_lines(wheel, runup), families)
    if args.plot and args.wheel >= model.n_wheels:
        raise InputError(
            f"--wheel = {args.wheel} is out of range: the run-up holds {model.n_wheels} wheel"
            f"{'s' if model.n_wheels > 1 else ''} (0 .. {model.n_wheels - 1})"
        )
    print(disturbance_table_text(model))
    if wheel is not None:
        print(_model_table_text(table, args.config))
    if csv is not None:
        write_table(table, csv)
        note(args, f"wrote {csv}")
    if nc is not None:
        write_dataset(model.dataset, nc)
        note(args, f"wrote {nc}")
    if args.plot:
        family = args.family or ("radial_force" if "radial_force" in model.families else model.families[0])
        _save_figure(model.wheel(args.wheel), family, args.top, Path(args.plot))
        note(args, f"wrote {args.plot}")
    return 0


def is_campaign(path: str) -> bool:
    """Whether ``mwa disturbance``'s input ``path`` is a test campaign (a campaign file, TOML) rather than a
    run-up result.

    Parameters
    ----------
    path : str
        the command's input.

    Returns
    -------
    bool
        True for a name ending in .toml.
    """
    return str(path).lower().endswith(".toml")


def _campaign_lines(args: argparse.Namespace):
    """(the measured lines in the run-up layout, the families the campaign's channels hold, the --config
    wheel or None), the campaign read and checked before the wheel file is."""
    from .identify import measured_lines, read_campaign

    campaign = read_campaign(args.runup)
    # the campaign's wheel file and records are inputs too: none of them is overwritten
    check_outputs(
        {"-o": args.output, "--dataset": args.dataset, "--plot": args.plot},
        {"the campaign's wheel file": campaign.wheel_path, **{f"record {r.name}": r.path for r in campaign.records}},
    )
    measured = set(campaign.channels)
    if args.family:
        lacking = [c for c in FAMILIES[args.family][1] if c not in measured]
        if lacking:
            raise InputError(
                f"--family {args.family} needs the channels {list(FAMILIES[args.family][1])}: the campaign "
                f"{args.runup} lacks {lacking} (it has {list(campaign.channels)})"
            )
        families = (args.family,)
    else:  # the families whose channels were measured
        families = tuple(f for f, (_, channels) in FAMILIES.items() if measured.issuperset(channels))
        if not families:
            raise InputError(
                f"{args.runup}: the campaign's channels {list(campaign.channels)} hold no load family: each needs "
                + "; ".join(f"{f} {list(c)}" for f, (_, c) in FAMILIES.items())
            )
    wheel = None
    if args.config is not None:
        from ._config_io import load_parameters

        # the moments are measured about the campaign's reference point, whatever the file says
        wheel = load_parameters(args.config).with_values(
            "wheel", interface_reference_height=campaign.reference_height_m
        )
        waviness = wheel.waviness
        if not (any(getattr(waviness, x) for x in waviness.SURFACES) or waviness.balls) and not (
            wheel.wheel.static_imbalance or wheel.wheel.dynamic_imbalance
        ):
            raise InputError(
                f"--config {args.config}: the wheel has no waviness and no imbalance: it makes no line at first order"
            )
    note(args, f"read {args.runup}: {len(campaign.records)} records, channels {', '.join(campaign.channels)}")
    return measured_lines(campaign), families, wheel


def _model_lines(params, runup):
    """The wheel ``params``' first-order lines (steady.wheel_first_order_lines) at the run-up's speeds, in
    its channels, in the run-up layout fit_disturbance_model reads."""
    import numpy as np
    import xarray as xr

    from .steady import first_order_gains, wheel_first_order_lines
    from .steady._first_order import GAIN_SURFACES

    waviness = params.waviness
    surfaces = [s for s in GAIN_SURFACES if getattr(waviness, s) or (s == "ball" and waviness.balls)]
    harmonics = [h for s in surfaces for h in getattr(waviness, s)] + [h for ball in waviness.balls for h in ball]
    highest = max([h.order for h in harmonics], default=1)
    speeds = np.asarray(runup["speed_rpm"].values, float)
    gains = first_order_gains(
        params,
        speeds,
        surfaces=surfaces,
        orders=range(1, highest + 1),
        channels=[str(c) for c in runup["channel"].values],
        lines=["Omega"],
    )
    lines = wheel_first_order_lines(params, gains).values  # (speed, peak, channel) complex
    peak_coords = {k: ("peak", gains[k].values) for k in gains.coords if gains[k].dims == ("peak",) and k != "peak"}
    return xr.Dataset(
        {
            "line_frequency": (("config", "peak"), gains["line_frequency"].values, {"units": "Hz"}),
            "peak_amplitude": (("config", "peak", "channel"), np.abs(lines)),
            "peak_phase": (("config", "peak", "channel"), np.angle(lines), {"units": "rad"}),
        },
        coords={
            "speed_rpm": ("config", speeds, {"units": "rpm"}),
            "peak": gains["peak"].values,
            "channel": gains["channel"].values,
            **peak_coords,
        },
    )


def _beside_the_model(table, model_runup, families):
    """The measured table with the model's C of each line (``C_model``, NaN where the model has no such
    line) and ``model_ratio`` = C_model / C."""
    from .disturbance import fit_disturbance_model

    # the model's lines have no floor: every speed where it makes the line counts
    model = fit_disturbance_model(model_runup, families=families, min_above_floor=0.0).table()
    c_model = {(f, line): c for f, line, c in zip(model.family, model.line, model.C)}
    table = table.copy()
    table["C_model"] = [c_model.get((f, line), float("nan")) for f, line in zip(table.family, table.line)]
    table["model_ratio"] = table["C_model"] / table["C"]
    return table


def _model_table_text(table, config: str) -> str:
    lines = [
        "",
        f"The model's lines beside the measured ones: {config} at first order, at the measured speeds "
        "(C_model; '-': no such line in the model)",
    ]
    width = max([4, *(len(str(x)) for x in table.line)])
    head = f"{'family':<14} {'line':<{width}} {'C measured':>11} {'C model':>11} {'unit':<5} {'model/meas.':>11}"
    lines += [head, "-" * len(head)]
    for row in table.itertuples(index=False):
        lines.append(
            f"{row.family:<14} {row.line:<{width}} {_text(row.C, '11.4g')} {_text(row.C_model, '11.4g')} "
            f"{row.unit:<5} {_text(row.model_ratio, '11.3f')}"
        )
    return "\n".join(lines)


def run_disturbance(args: argparse.Namespace) -> int:
    """Run ``mwa disturbance`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"disturbance": run_disturbance}

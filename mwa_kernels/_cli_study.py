"""The study commands of ``mwa``: run a study file, summarise a result, plot it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ._cli_checks import add_command, check_output, note
from ._cli_plot import PLOT_KINDS  # the kinds study_figure draws (matplotlib not imported)
from ._errors import InputError
from ._status import Status
from .io import writer, writer_for
from .plotting import DEFAULT_CHANNEL  # the channel a figure shows unless told


def add_study_commands(sub) -> None:
    run = add_command(sub, "run", "run a study file (TOML) and write its dataset as NetCDF")
    run.add_argument("study", metavar="STUDY.toml")
    run.add_argument("-o", "--output", metavar="OUT.nc", help="output file (default datasets/<study name>.nc)")
    run.add_argument("--n", type=int, metavar="N", help="sample size of a random, sobol or morris design")
    run.add_argument("--seed", type=int, metavar="S", help="seed of the random draws (default: the study's)")
    run.add_argument("--arch", choices=["cpu", "cuda"], help="Taichi backend (default cpu, or MWA_ARCH)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar on stderr (as with -q)")
    run.add_argument(
        "--workers", type=int, metavar="N", help="run the chunks on a local Dask cluster of N worker processes"
    )
    run.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="run the chunks on an existing dask.distributed cluster"
    )
    run.add_argument(
        "--resume", action="store_true", help="continue an interrupted run from its OUT.nc.parts checkpoints"
    )
    run.add_argument(
        "--skip-invalid",
        action="store_true",
        help="run the valid configurations and flag the invalid ones (default: an error before anything runs)",
    )
    run.add_argument(
        "--chunk-size", type=int, metavar="K", help="configurations per batched kernel run (default: the study's)"
    )

    info = add_command(
        sub,
        "info",
        "summarise a result dataset",
        description="Summarise a result dataset: its inputs and failures, every variable with its dims and "
        "unit (a per-channel quantity in each channel's channel_unit), and its largest lines; a line that "
        "is one with another (the same frequency, peak_coincident_with) is listed once under both names.",
    )
    info.add_argument("dataset", metavar="OUT.nc")

    plot = add_command(sub, "plot", "plot a result dataset")
    plot.add_argument("dataset", metavar="OUT.nc")
    plot.add_argument("--kind", required=True, choices=PLOT_KINDS)
    plot.add_argument("-o", "--output", metavar="FIG.png", help="figure file (default OUT.<kind>.png)")
    plot.add_argument(
        "--channel", default=DEFAULT_CHANNEL, help=f"channel (default {DEFAULT_CHANNEL}, the lateral force on the base)"
    )
    plot.add_argument("--config", type=int, default=0, help="configuration of a spectrum plot (default 0)")
    plot.add_argument(
        "--peak",
        default=None,
        help="line of an effect, map or mc plot (e.g. IF_4; effect: a comma-separated list); "
        "refused by the other kinds",
    )
    plot.add_argument(
        "--by", default=None, help="input of an effect or waterfall plot (default speed_rpm for waterfalls)"
    )
    plot.add_argument("--x", default=None, help="input along x of a map")
    plot.add_argument("--y", default=None, help="input along y of a map")
    plot.add_argument("--limit", type=float, default=None, help="amplitude limit of an mc plot [N or N m]")
    plot.add_argument(
        "--max-frequency",
        type=float,
        default=None,
        metavar="HZ",
        help="upper end of the frequency axis (spectrum, waterfall, psd, effect) or of a Campbell plot",
    )
    plot.add_argument("--cdf", action="store_true", help="mc plot: the empirical CDF instead of the histogram")


def cmd_run(args: argparse.Namespace) -> int:
    from ._runtime import ensure_runtime
    from .study import (
        ExecutorLost,
        check_executor,
        invalid_report,
        load_study,
        prepare_design,
        resolve_catalogue,
        resolve_window,
        run_study_to_file,
    )

    flags = {"workers": "--workers", "scheduler": "--scheduler", "output": "-o", "resume": "--resume"}
    check_executor(args.workers, args.scheduler, flags)  # before the study is read and the runtime started
    spec = load_study(args.study).with_settings(
        n=args.n,
        seed=args.seed,
        chunk_size=args.chunk_size,
        names={"n": "--n", "seed": "--seed", "chunk_size": "--chunk-size"},
    )
    output = Path(args.output) if args.output else Path("datasets") / f"{spec.name}.nc"
    named = writer_for(output)
    if named is not None and named is not writer("netcdf"):
        raise InputError(f"-o {output}: names a {named.name} file: a study writes a NetCDF dataset (OUT.nc)")
    check_output("-o", output, {"STUDY.toml": args.study})
    ensure_runtime(args.arch)
    progress = not (args.no_progress or args.quiet)
    # everything validated before any run; the compile phase named (progress) before the screen's solves
    design = prepare_design(spec, skip_invalid=args.skip_invalid, progress=progress)
    spec, warnings = resolve_window(resolve_catalogue(spec, design), design)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    note(args, f"{spec.name}: {len(design.params)} configurations ({spec.design} design, {spec.analysis})")
    if design.invalid:
        print(invalid_report(design), file=sys.stderr)
    try:
        run_study_to_file(
            spec,
            output,
            design=design,
            progress=progress,
            resume=args.resume,
            workers=args.workers,
            scheduler=args.scheduler,
            arch=args.arch,
            names=flags,
        )
    except KeyboardInterrupt:  # the lock is released, the finished parts are kept: say how to go on
        parts = output.with_name(output.name + ".parts")
        kept = f": the finished chunks are kept in {parts}, add --resume to continue" if parts.is_dir() else ""
        print(f"\nmwa: interrupted{kept}", file=sys.stderr)
        return 130
    except ExecutorLost as exc:  # the Dask cluster went away: one line, the finished parts kept as above
        parts = output.with_name(output.name + ".parts")
        kept = f"; the finished chunks are kept in {parts}, add --resume to continue" if parts.is_dir() else ""
        where = f"--scheduler {args.scheduler}" if args.scheduler else f"--workers {args.workers}"
        print(f"\nmwa: error: {where}: {exc.what}{kept}", file=sys.stderr)
        return 2
    import numpy as np
    import xarray as xr

    with xr.open_dataset(output) as ds:  # only the status is read back: the file may be large
        if "status" not in ds:
            print(f"wrote {output}")
            return 0
        status = ds.status.values
        lost = ds.balls_lost_contact.values if "balls_lost_contact" in ds else np.zeros(status.size)
    print(f"wrote {output}: {int((status == Status.CONVERGED).sum())} of {status.size} configurations ok")
    for code in sorted(set(status[status != Status.CONVERGED].tolist())):
        print(f"  {int((status == code).sum())} x status {Status.describe(code)}")
    if ((status == Status.CONVERGED) & (lost > 0)).any():  # ran and can be trusted, but say so (balls_lost_contact)
        print(
            f"  {int(((status == Status.CONVERGED) & (lost > 0)).sum())} of the ok configurations lost ball contacts during "
            "the run (balls_lost_contact)"
        )
    # 0 every configuration succeeded, 3 some failed (counted by reason above), 1 none succeeded
    ok = int((status == Status.CONVERGED).sum())
    return 0 if ok == status.size else (1 if ok == 0 else 3)


def cmd_info(args: argparse.Namespace) -> int:
    from .io import read_dataset

    print(info_text(read_dataset(args.dataset)))
    return 0


#: Lines listed by ``mwa info``, the largest first.
INFO_LINES = 8


def info_text(ds) -> str:
    """``mwa info``: the dataset's summary (io.dataset_summary) with every variable and coordinate, its
    dims and unit, the channels with their units, and the largest lines in their channel's unit, each
    line that is one with others (the same frequency) listed once under all its names."""
    from .io import dataset_summary

    # the summary's own line list has neither units nor merged names: the one below replaces it
    lines = [dataset_summary(ds.drop_vars(["peak_amplitude"], errors="ignore"))]
    if "channel" in ds.coords and "channel_unit" in ds.coords:
        lines.append("  channels [channel_unit]: " + _channels_text(ds))
    for title, names in (("data variables", list(ds.data_vars)), ("coordinates", list(ds.coords))):
        if names:
            lines.append(f"  {title} (dims) [unit]:")
            lines += [_variable_text(ds, name) for name in names]
    lines += _lines_text(ds)
    return "\n".join(lines)


def _channels_text(ds) -> str:
    """``a, b [N]; c [N m]; ...``: consecutive channels of one unit together."""
    groups: list[tuple[str, list[str]]] = []
    for name, unit in zip(ds.channel.values, ds.channel_unit.values):
        if groups and groups[-1][0] == str(unit):
            groups[-1][1].append(str(name))
        else:
            groups.append((str(unit), [str(name)]))
    return "; ".join(f"{', '.join(names)} [{unit}]" for unit, names in groups)


def _unit_text(ds, name: str) -> str:
    """The unit of ``ds[name]`` from its attrs; for a quantity whose entries along a dim D have units of
    their own (``units_by_D`` naming the coordinate along D that holds them, io/_cf.py; older files:
    units "N, N m (see channel_unit)", "see psd_unit"; no units but a ``D_unit`` coordinate, as
    q_static and dof_unit), that coordinate's units."""
    var = ds[name]
    units = var.attrs.get("units")
    for dim in var.dims:
        along = [k for k, c in ds.coords.items() if c.dims == (dim,) and k != dim]
        pointer = str(var.attrs.get(f"units_by_{dim}", ""))
        named = [k for k in along if units is not None and k in str(units)]
        numeric = var.dtype.kind in "fiuc"  # a text coordinate (psd_unit itself) has no unit
        fallback = [f"{dim}_unit"] if units is None and numeric and f"{dim}_unit" in along else []
        for coord in ([pointer] if pointer in along else []) + named + fallback:
            return f"{coord}: " + ", ".join(dict.fromkeys(map(str, ds[coord].values)))
    return "-" if units is None or str(units) == "" else str(units)


def _variable_text(ds, name: str) -> str:
    var = ds[name]
    text = f"    {name} ({', '.join(map(str, var.dims))}) [{_unit_text(ds, name)}]"
    long_name = " ".join(str(var.attrs.get("long_name", "")).split())
    return f"{text}  {long_name[:70]}{'...' if len(long_name) > 70 else ''}" if long_name else text


def _coincident_groups(ds) -> list[list[int]]:
    """The lines (indices along peak, catalogue order) that are one line under several names: those
    that ``peak_coincident_with`` (else an equal ``line_frequency``, to 1e-9 relative) pairs in every
    configuration in which either is present. Each group, of two or more, in catalogue order."""
    names = [str(p) for p in ds.peak.values]
    index = {n: k for k, n in enumerate(names)}
    n_peak = len(names)
    if "peak_found" in ds:
        found = np.asarray(ds.peak_found.transpose(..., "peak").values, bool).reshape(-1, n_peak)
    else:
        found = None
    parent = list(range(n_peak))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    def join(a: int, b: int) -> None:
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)

    if "peak_coincident_with" in ds:
        text = np.asarray(ds.peak_coincident_with.transpose(..., "peak").values).astype(str).reshape(-1, n_peak)
        for p in range(n_peak):
            candidates = {q for row in np.unique(text[:, p]) for q in row.split(",") if q in index}
            for q in candidates:
                k = index[q]
                rows = np.ones(text.shape[0], bool) if found is None else found[:, p] | found[:, k]
                if rows.any() and all(q in row.split(",") for row in np.unique(text[rows, p])):
                    join(p, k)
    elif "line_frequency" in ds:
        hz = np.asarray(ds.line_frequency.transpose(..., "peak").values, float).reshape(-1, n_peak)
        for p in range(n_peak):
            for k in range(p + 1, n_peak):
                present = np.isfinite(hz[:, p]) | np.isfinite(hz[:, k])
                if present.any() and np.allclose(hz[present, p], hz[present, k], rtol=1e-9, atol=0.0):
                    join(p, k)
    groups: dict[int, list[int]] = {}
    for k in range(n_peak):
        groups.setdefault(root(k), []).append(k)
    return [g for g in groups.values() if len(g) > 1]


def _lines_text(ds) -> list[str]:
    """The largest median lines of one channel (bearing_Fy, else the first) in its unit, coincident
    lines once as ``IF_1 = Omega-OF_1``; a line not separable from a neighbour somewhere marked ``*``."""
    if "peak_amplitude" not in ds or "peak" not in ds.dims:
        return []
    amp = ds.peak_amplitude
    channel = None
    if "channel" in amp.dims:
        channel = "bearing_Fy" if "bearing_Fy" in ds.channel.values else str(ds.channel.values[0])
        amp = amp.sel(channel=channel)
    if "config" in amp.dims:
        amp = amp.median("config")
    amp = amp.transpose("peak", ...).values.reshape(ds.sizes["peak"], -1)[:, 0]
    unit = str(amp_unit) if (amp_unit := ds.peak_amplitude.attrs.get("units")) else "-"
    pointer = str(ds.peak_amplitude.attrs.get("units_by_channel", "channel_unit"))  # io/_cf.py
    if channel is not None and pointer in ds.coords and ds[pointer].dims == ("channel",):
        unit = str(ds[pointer].sel(channel=channel).values)
    names = [str(p) for p in ds.peak.values]
    merged = _coincident_groups(ds)
    member = {k for g in merged for k in g}
    groups = merged + [[k] for k in range(len(names)) if k not in member]
    inseparable = set()
    if "peak_separable" in ds:
        separable = np.asarray(ds.peak_separable.transpose(..., "peak").values, bool).reshape(-1, len(names))
        present = (
            np.asarray(ds.peak_found.transpose(..., "peak").values, bool).reshape(-1, len(names))
            if "peak_found" in ds
            else np.ones_like(separable)
        )
        inseparable = set(np.flatnonzero((present & ~separable).any(axis=0)).tolist())
    # a group's lines are one fitted line: its first name's amplitude is everyone's
    ranked = sorted((g for g in groups if np.isfinite(amp[g[0]])), key=lambda g: (-amp[g[0]], g[0]))[:INFO_LINES]
    where = f" ({channel})" if channel is not None else ""
    text = [
        " = ".join(names[k] for k in g) + ("*" if any(k in inseparable for k in g) else "") + f" {amp[g[0]]:.3g}"
        for g in ranked
    ]
    out = [f"  largest median lines{where} [{unit}]: " + (", ".join(text) if text else "(none fitted)")]
    if merged:
        out.append(
            "  one line under several names (the same frequency in every configuration): "
            + ", ".join(" = ".join(names[k] for k in g) for g in merged)
        )
    if any("*" in t for t in text):
        out.append(
            "  * not separable from a neighbouring line in some configuration (peak_separable): the group's amplitude"
        )
    return out


def cmd_plot(args: argparse.Namespace) -> int:
    from ._cli_plot import study_figure
    from .io import read_dataset

    output = Path(args.output) if args.output else Path(args.dataset).with_suffix(f".{args.kind}.png")
    check_output("-o", output, {"OUT.nc": args.dataset})
    ds = read_dataset(args.dataset)
    study_figure(
        ds,
        args.kind,
        output,
        channel=args.channel,
        config=args.config,
        peak=args.peak,
        by=args.by,
        x=args.x,
        y=args.y,
        limit=args.limit,
        max_frequency_hz=args.max_frequency,
        cdf=args.cdf,
    )
    if not args.quiet:  # the figure is the result; this line only says where it went
        print(f"wrote {output}")
    return 0


COMMANDS = {"run": cmd_run, "info": cmd_info, "plot": cmd_plot}

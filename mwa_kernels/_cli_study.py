"""The study commands of ``mwa``: run a study file, summarise a result, plot it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .plotting import FIGURE_KINDS as PLOT_KINDS  # the kinds study_figure draws (matplotlib not imported)


def add_study_commands(sub) -> None:
    run = sub.add_parser("run", help="run a study file (TOML) and write its dataset as NetCDF")
    run.add_argument("study", metavar="STUDY.toml")
    run.add_argument("-o", "--output", metavar="OUT.nc", help="output file (default datasets/<study name>.nc)")
    run.add_argument("--n", type=int, metavar="N", help="sample size of a random, sobol or morris design")
    run.add_argument("--seed", type=int, metavar="S", help="seed of the random draws (default: the study's)")
    run.add_argument("--arch", choices=["cpu", "cuda"], help="Taichi backend (default cpu, or MWA_ARCH)")
    run.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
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

    info = sub.add_parser("info", help="summarise a result dataset")
    info.add_argument("dataset", metavar="OUT.nc")

    plot = sub.add_parser("plot", help="plot a result dataset")
    plot.add_argument("dataset", metavar="OUT.nc")
    plot.add_argument("--kind", required=True, choices=PLOT_KINDS)
    plot.add_argument("-o", "--output", metavar="FIG.png", help="figure file (default OUT.<kind>.png)")
    plot.add_argument("--channel", default="bearing_Fy", help="channel (default bearing_Fy)")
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
    from .study import invalid_report, load_study, prepare_design, resolve_window, run_study_to_file
    from .study._execute import ExecutorLost, check_executor

    check_executor(args.workers, args.scheduler)  # before the study is read and the runtime started
    spec = load_study(args.study).with_settings(n=args.n, seed=args.seed, chunk_size=args.chunk_size)
    output = Path(args.output) if args.output else Path("datasets") / f"{spec.name}.nc"
    if output.exists() and output.is_dir():
        raise IsADirectoryError(f"-o {output}: is a directory")
    ensure_runtime(args.arch)
    design = prepare_design(spec, skip_invalid=args.skip_invalid)  # everything validated before any run
    spec, warnings = resolve_window(spec, design)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"{spec.name}: {len(design.params)} configurations ({spec.design} design, {spec.analysis})", file=sys.stderr)
    if design.invalid:
        print(invalid_report(design), file=sys.stderr)
    try:
        run_study_to_file(
            spec,
            output,
            design=design,
            progress=not args.no_progress,
            resume=args.resume,
            workers=args.workers,
            scheduler=args.scheduler,
            arch=args.arch,
        )
    except KeyboardInterrupt:  # the lock is released, the finished parts are kept: say how to go on
        parts = output.with_name(output.name + ".parts")
        kept = f": the finished chunks are kept in {parts}, add --resume to continue" if parts.is_dir() else ""
        print(f"\nmwa: interrupted{kept}", file=sys.stderr)
        return 130
    except ExecutorLost as exc:  # the Dask cluster went away: one line, the finished parts kept as above
        parts = output.with_name(output.name + ".parts")
        kept = f"; the finished chunks are kept in {parts}, add --resume to continue" if parts.is_dir() else ""
        print(f"\nmwa: error: {exc}{kept}", file=sys.stderr)
        return 2
    import numpy as np
    import xarray as xr

    with xr.open_dataset(output) as ds:  # only the status is read back: the file may be large
        if "status" not in ds:
            print(f"wrote {output}")
            return 0
        status, messages = ds.status.values, ds.status_message.values
        lost = ds.balls_lost_contact.values if "balls_lost_contact" in ds else np.zeros(status.size)
    print(f"wrote {output}: {int((status == 0).sum())} of {status.size} configurations ok")
    for code in sorted(set(status[status != 0].tolist())):
        message = str(messages[status == code][0]).split(":")[0]
        print(f"  {int((status == code).sum())} x status {code}: {message}")
    if ((status == 0) & (lost > 0)).any():  # ran and can be trusted, but say so (balls_lost_contact)
        print(
            f"  {int(((status == 0) & (lost > 0)).sum())} of the ok configurations lost ball contacts during "
            "the run (balls_lost_contact)"
        )
    # 0 every configuration succeeded, 3 some failed (counted by reason above), 1 none succeeded
    ok = int((status == 0).sum())
    return 0 if ok == status.size else (1 if ok == 0 else 3)


def cmd_info(args: argparse.Namespace) -> int:
    from .io import dataset_summary, read_dataset

    print(dataset_summary(read_dataset(args.dataset)))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from .io import read_dataset
    from .plotting import study_figure

    ds = read_dataset(args.dataset)
    output = Path(args.output) if args.output else Path(args.dataset).with_suffix(f".{args.kind}.png")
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
    print(f"wrote {output}")
    return 0


COMMANDS = {"run": cmd_run, "info": cmd_info, "plot": cmd_plot}

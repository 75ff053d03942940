"""``mwa lines RESULT.nc``: the line amplitudes of a study result (``analysis = "response"`` or ``"lines"``,
as ``mwa run`` writes it) at chosen speeds, as a table or CSV: per speed (its nearest configuration) each
line's name, frequency [Hz], amplitude in the channel's unit, height above its floor [dB] and whether the
analysis resolved it. Bad input gives one line on stderr and exit code 2; the input is never written."""

from __future__ import annotations

import argparse
import fnmatch
import math
import sys

import numpy as np

from ._cli_checks import add_command, check_output, note, speed_list
from ._errors import InputError
from ._status import Status
from .plotting import DEFAULT_CHANNEL  # the channel a figure shows unless told: the same here

#: Lines shown without ``--lines``: those at least this far above their floor [dB] (10 x in amplitude, the
#: height from which the response analysis's amplitudes agree with the harmonic balance, study/_lines.py).
DEFAULT_MIN_DB = 20.0
#: The table's columns, in order (the CSV's header).
COLUMNS = ("speed_rpm", "config", "line", "frequency_hz", "amplitude", "unit", "above_floor_db", "resolved", "settled")
_NEEDED = ("peak_amplitude", "line_frequency")


def add_lines_command(sub) -> None:
    """Add the ``lines`` subcommand to the subparsers ``sub``."""
    p = add_command(
        sub,
        "lines",
        "print the line amplitudes of a study result at chosen speeds (a table, or CSV)",
        description="The line amplitudes of a study result (analysis response or lines, as mwa run writes it) "
        "at chosen speeds: per speed, the configurations at the result's nearest speed, each line's name, "
        "frequency [Hz], amplitude in the channel's unit, height above its floor [dB] and whether the analysis "
        "resolved it (a line it cannot separate from a neighbour carries the group's amplitude). Lines at one "
        "frequency are one line, listed once under all their names (IF_1 = Omega-OF_1).",
    )
    p.add_argument("dataset", metavar="RESULT.nc", help="a study result (mwa run)")
    p.add_argument(
        "--speeds",
        metavar="S1,S2,... | A:B:N",
        help="wheel speeds [rpm], each within the result's speeds: the configurations at the nearest speed "
        "(default: every speed of the result)",
    )
    p.add_argument(
        "--channel", default=DEFAULT_CHANNEL, help=f"channel (default {DEFAULT_CHANNEL}, the lateral force on the base)"
    )
    p.add_argument(
        "--lines",
        metavar="PATTERN[,PATTERN...]",
        help="lines by name or glob pattern (Omega,IF_*,Omega-OF_*; default every line at least --min-db above "
        "its floor)",
    )
    p.add_argument(
        "--min-db",
        type=float,
        metavar="DB",
        help=f"only lines at least this far above their floor [dB] (default {DEFAULT_MIN_DB:g} without --lines; "
        "with --lines, every line named that the configuration has)",
    )
    p.add_argument("--csv", metavar="OUT.csv", help="write the table as CSV instead of printing it")


def _check_result(ds, path: str) -> None:
    missing = [k for k in _NEEDED if k not in ds]
    if missing or "config" not in ds.dims or "speed_rpm" not in ds.coords or "channel" not in ds.dims:
        raise InputError(
            f"{path} is not a study result with line amplitudes (it lacks "
            f"{', '.join(missing) or 'the config, channel or speed_rpm coordinates'}): mwa lines reads what "
            'mwa run writes for analysis = "response" or "lines"'
        )


def _chosen_configs(ds, speeds: list[float] | None, option: str = "--speeds") -> list[int]:
    """The configurations of each speed: those at the result's speed nearest to it (every speed of the
    result by default), each once, in the order of the speeds."""
    rpm = np.asarray(ds.speed_rpm.values, float)
    values = np.unique(rpm[np.isfinite(rpm)])
    if values.size == 0:
        raise InputError("the result has no finite speed_rpm: nothing to tabulate")
    picks: list[float] = list(values) if speeds is None else []
    slack = 1e-9 * max(1.0, float(values[-1]))
    for s in speeds or []:
        if not values[0] - slack <= s <= values[-1] + slack:
            span = f"{values[0]:g} rpm" if values.size == 1 else f"{values[0]:g} to {values[-1]:g} rpm"
            raise InputError(f"{option} {s:g} rpm is not within the result's speeds ({span})")
        nearest = float(values[np.argmin(np.abs(values - s))])
        if nearest not in picks:
            picks.append(nearest)
    return [int(c) for v in picks for c in np.flatnonzero(rpm == v)]


def _chosen_lines(names: list[str], text: str | None) -> list[str] | None:
    """The catalogue names that the comma-separated patterns ``text`` match (None: not given); a pattern
    that matches none is an error."""
    if text is None:
        return None
    patterns = [t.strip() for t in text.split(",") if t.strip()]
    if not patterns:
        raise InputError(f"--lines {text!r} names no line: give names or patterns, e.g. Omega,IF_*")
    unmatched = [t for t in patterns if not fnmatch.filter(names, t)]
    if unmatched:
        raise InputError(
            f"--lines {', '.join(unmatched)} matches no line of this result (its lines: "
            f"{', '.join(names[:8])}{', ...' if len(names) > 8 else ''})"
        )
    return [n for n in names if any(fnmatch.fnmatchcase(n, t) for t in patterns)]


def _db(ratio: float) -> float:
    """An amplitude ratio in dB (NaN where there is none, inf over a zero floor)."""
    if ratio == math.inf:
        return math.inf
    return 20.0 * math.log10(ratio) if math.isfinite(ratio) and ratio > 0 else math.nan


def line_table(ds, *, speeds_rpm=None, channel=DEFAULT_CHANNEL, lines=None, min_db=None):
    """The line table of a study result (``mwa lines``): one row per line and configuration at the chosen
    speeds (COLUMNS), lines at one frequency merged into one row named ``A = B``, sorted by speed,
    configuration and frequency; and the notes on the configurations left out (failed).

    Parameters
    ----------
    ds : xarray.Dataset
        a study result with ``peak_amplitude`` (config, peak, channel) and ``line_frequency``.
    speeds_rpm : list of float, optional
        wheel speeds [rpm], each within the result's; default every speed of the result.
    channel : str
        the channel.
    lines : str, optional
        comma-separated names or glob patterns; default every line at least ``min_db`` above its floor.
    min_db : float, optional
        the least height above the floor [dB] (default DEFAULT_MIN_DB without ``lines``, none with them).

    Returns
    -------
    tuple
        (pandas.DataFrame with COLUMNS, list of str notes).

    Raises
    ------
    ValueError
        not a study result, an unknown channel, a speed outside the result's, or a pattern that matches no line.
    """
    import pandas as pd

    _check_result(ds, "the dataset")
    channels = [str(c) for c in ds.channel.values]
    if channel not in channels:
        raise InputError(f"--channel {channel!r} is not in this result (channels: {', '.join(channels)})")
    if min_db is not None and not math.isfinite(min_db):
        raise InputError(f"--min-db = {min_db} is not finite: give a height above the floor [dB]")
    names = [str(p) for p in ds.peak.values]
    chosen = _chosen_lines(names, lines)
    floor_db = (DEFAULT_MIN_DB if chosen is None else None) if min_db is None else float(min_db)
    configs = _chosen_configs(ds, speeds_rpm)
    one = ds.sel(channel=channel)
    unit = str(ds.channel_unit.sel(channel=channel).values) if "channel_unit" in ds.coords else ""

    def values(name, default):
        if name not in one:
            return np.full((ds.sizes["config"], len(names)), default)
        return np.asarray(one[name].transpose("config", "peak").values)

    amp, hz = values("peak_amplitude", np.nan).astype(float), values("line_frequency", np.nan).astype(float)
    fitted_hz = values("peak_frequency", np.nan).astype(float)
    above, resolved = values("peak_above_floor", np.nan).astype(float), values("peak_resolved", True).astype(bool)
    settled = values("peak_settled", True).astype(bool)  # a result without the check: nothing flagged
    status = np.asarray(ds.status.values) if "status" in ds else np.full(ds.sizes["config"], Status.CONVERGED)
    messages = ds.status_message.values if "status_message" in ds else None
    index = {n: k for k, n in enumerate(names)}
    rows, notes = [], []
    for c in configs:
        speed = float(ds.speed_rpm.values[c])
        if status[c] != Status.CONVERGED:
            why = f": {messages[c]}" if messages is not None else ""
            notes.append(f"{speed:g} rpm (configuration {c}) failed (status {int(status[c])}){why}; left out")
            continue
        candidates = chosen if chosen is not None else names
        keep = []
        for n in candidates:
            k = index[n]
            if not math.isfinite(hz[c, k]):
                continue  # the configuration's sources cannot make it (spectra.restrict_to_sources)
            if chosen is None and not (math.isfinite(amp[c, k]) and amp[c, k] > 0):
                continue
            if floor_db is not None and not _db(above[c, k]) >= floor_db:
                continue
            keep.append(k)
        merged: list[list[int]] = []
        for k in keep:  # one frequency, one line (IF_1 = Omega-OF_1): the amplitude fitted there is all of theirs
            group = next((g for g in merged if math.isclose(hz[c, g[0]], hz[c, k], rel_tol=1e-9)), None)
            if group is None:
                merged.append([k])
            else:
                group.append(k)
        for group in merged:
            k = group[0]
            f = fitted_hz[c, k] if math.isfinite(fitted_hz[c, k]) else hz[c, k]
            rows.append(
                {
                    "speed_rpm": speed,
                    "config": int(ds.config.values[c]),
                    "line": " = ".join(names[j] for j in group),
                    "frequency_hz": float(f),
                    "amplitude": float(amp[c, k]),
                    "unit": unit,
                    "above_floor_db": _db(above[c, k]),
                    "resolved": bool(resolved[c, k]),
                    "settled": bool(settled[c, k]),
                }
            )
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    if len(table):
        table = table.sort_values(["speed_rpm", "config", "frequency_hz"], kind="stable").reset_index(drop=True)
    return table, notes


def _text(table, channel: str, floor_db, n_configs_per_speed: int) -> str:
    """The table as text: a block per configuration, its lines by frequency."""
    from .plotting._study_common import channel_words

    unit = str(table.unit.iloc[0]) if len(table) else ""
    head = f"lines of the {channel_words(channel)}"
    head += f", at least {floor_db:g} dB above their floor" if floor_db is not None else ""
    out = [head]
    if not len(table):
        return "\n".join(out + ["  (no line)"])
    width = max(12, int(table.line.str.len().max()))
    for (speed, config), block in table.groupby(["speed_rpm", "config"], sort=False):
        where = f"  {speed:g} rpm" + (f" (configuration {config})" if n_configs_per_speed > 1 else "")
        out += [
            where,
            f"    {'line':<{width}}  {'frequency [Hz]':>14}  {f'amplitude [{unit}]':>15}  {'above floor [dB]':>16}  "
            "resolved  settled",
        ]
        for row in block.itertuples():
            db = "-" if not math.isfinite(row.above_floor_db) else f"{row.above_floor_db:.1f}"
            out.append(
                f"    {row.line:<{width}}  {row.frequency_hz:14.3f}  {row.amplitude:15.4g}  {db:>16}  "
                f"{'yes' if row.resolved else 'no':<8}  {'yes' if row.settled else 'no'}"
            )
    if not table.resolved.all():
        out.append(
            "  resolved no: the analysis window cannot separate the line from a neighbour; its amplitude is "
            "the group's (peak_resolved)"
        )
    if not table.settled.all():
        out.append(
            "  settled no: the start transient of a mode still biases the line above its floor at "
            "simulation.settle (peak_settle_needed says how long it needs)"
        )
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    """``mwa lines``: the table on stdout, or the CSV at --csv (never the input)."""
    from .io import read_dataset, write_table

    check_output("--csv", args.csv, {"RESULT.nc": args.dataset})
    speeds = None if args.speeds is None else speed_list("--speeds", args.speeds)
    ds = read_dataset(args.dataset)
    _check_result(ds, args.dataset)
    table, notes = line_table(ds, speeds_rpm=speeds, channel=args.channel, lines=args.lines, min_db=args.min_db)
    floor_db = (DEFAULT_MIN_DB if args.lines is None else None) if args.min_db is None else args.min_db
    if args.csv:
        write_table(table, args.csv)
        note(args, f"wrote {args.csv}: {len(table)} lines")
    else:
        per_speed = int(table.groupby("speed_rpm").config.nunique().max()) if len(table) else 1
        print(_text(table, args.channel, floor_db, per_speed))
    for line in notes:  # a warning, not information: it says what the table leaves out
        print(f"warning: {line}", file=sys.stderr)
    return 0


COMMANDS = {"lines": run}

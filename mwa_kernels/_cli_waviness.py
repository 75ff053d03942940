"""``mwa waviness PROFILE``: fit a measured waviness profile (CSV or NetCDF) with harmonics, print them
and optionally plot the profile with its reconstruction (docs/model.md, Measured waviness). Bad input
gives one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ._cli_checks import add_command, check_output, note
from ._errors import InputError
from ._params import Waviness

_SURFACES = Waviness.SURFACES


def add_waviness_command(sub) -> None:
    """Add the ``waviness`` subcommand to the subparsers ``sub``."""
    p = add_command(
        sub, "waviness", "fit a measured waviness profile with harmonics (order, amplitude, phase)", ("json",)
    )
    p.add_argument(
        "profile", metavar="PROFILE", help="the profile: CSV (angle, deviation, units in the header) or NetCDF"
    )
    p.add_argument(
        "--orders",
        default=None,
        metavar="LOW:HIGH",
        help="order range kept (lower orders are fitted too and reported as removed; default 1:60, "
        "or as many as the points determine)",
    )
    p.add_argument(
        "--threshold",
        type=float,
        default=0.0,
        metavar="M",
        help="drop harmonics of amplitude below this [m] (default 0)",
    )
    p.add_argument("--angle-unit", metavar="UNIT", help="angle unit if the file does not give it (rad, deg)")
    p.add_argument(
        "--deviation-unit", metavar="UNIT", help="deviation unit if the file does not give it (m, mm, um, nm)"
    )
    p.add_argument("--angle-column", metavar="NAME", help="the angle column or variable (default: angle)")
    p.add_argument("--deviation-column", metavar="NAME", help="the deviation column or variable (default: deviation)")
    p.add_argument(
        "--surface",
        choices=_SURFACES,
        default="inner_radial",
        help="the surface the profile is of: sets the phases in the --convention (default inner_radial)",
    )
    p.add_argument(
        "--convention",
        choices=("paper", "geometric"),
        default="geometric",
        help="phase convention of the printed harmonics (model.waviness_phase; default geometric, "
        "the surface's own angle)",
    )
    p.add_argument("--plot", metavar="FIG.png", help="save the profile (polar and unrolled) with its reconstruction")


def _orders(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        low, high = (int(x) for x in text.split(":"))
    except ValueError:
        raise InputError(f"--orders {text!r} is invalid: must be LOW:HIGH, two integers (e.g. 2:60)") from None
    if not 1 <= low <= high:
        raise InputError(f"--orders {text!r} is out of range: must have 1 <= LOW <= HIGH (e.g. 2:60)")
    return low, high


def waviness_table_text(fit, harmonics, surface: str, convention: str) -> str:
    """The fit as fixed-width text: what was fitted and removed, then one harmonic per line."""
    lines = [
        f"Waviness profile {fit.source}: {fit.n_points} points "
        f"({'equally' if fit.equally_spaced else 'unequally'} spaced), orders {fit.order_range[0]}-{fit.order_range[1]}",
        f"  profile RMS {fit.profile_rms * 1e6:.5g} um, residual RMS {fit.residual_rms * 1e6:.5g} um, "
        f"condition number {fit.condition:.3g}",
        f"  removed: mean {fit.mean * 1e6:.5g} um"
        + "".join(
            f", order {n} ({'eccentricity' if n == 1 else 'low order'}) {a * 1e6:.5g} um at {p:.4f} rad"
            for n, a, p in fit.removed
        ),
    ]
    if fit.dropped:
        lines.append(f"  {fit.dropped} orders below the threshold {fit.threshold:g} m dropped")
    lines += [
        f"  harmonics of {surface} in the {convention} convention: A cos(n x + phase), x as docs/model.md section 3",
        "",
        f"  {'order':>5}  {'amplitude [um]':>14}  {'phase [rad]':>11}",
    ]
    lines += [f"  {h.order:5d}  {h.amplitude * 1e6:14.6g}  {h.phase:11.6f}" for h in harmonics]
    if not harmonics:
        lines.append("  (none above the threshold)")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from .bearing import fit_profile
    from .io import read_profile

    if not (math.isfinite(args.threshold) and args.threshold >= 0):
        raise InputError(f"--threshold = {args.threshold} m is out of range: must be >= 0 m")
    orders = _orders(args.orders)
    check_output("--plot", args.plot, {"PROFILE": args.profile})
    profile = read_profile(
        args.profile,
        angle_unit=args.angle_unit,
        deviation_unit=args.deviation_unit,
        angle_column=args.angle_column,
        deviation_column=args.deviation_column,
    )
    fit = fit_profile(profile, orders, args.threshold)
    harmonics = fit.harmonics(args.convention, args.surface)
    if args.json:
        report = fit.summary()
        report.update(
            surface=args.surface,
            convention=args.convention,
            harmonics=[{"order": h.order, "amplitude": h.amplitude, "phase": h.phase} for h in harmonics],
        )
        print(json.dumps(report))
    else:
        print(waviness_table_text(fit, harmonics, args.surface, args.convention))
    if args.plot:
        from .plotting import plot_profile
        from .plotting._figure import save_figure

        save_figure(plot_profile(profile, fit, title=Path(profile.source).name), args.plot)
        note(args, f"wrote {args.plot}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``mwa waviness`` with parsed ``args``; returns the exit code (bad input raises: mwa_kernels.cli.main
    reports it as one line, exit 2)."""
    return _run(args)


COMMANDS = {"waviness": run}

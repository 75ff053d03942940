"""The ``mwa`` command line: ``mwa config``, ``bearing``, ``campbell``, ``simulate``, the study,
disturbance, tolerance, identification, export and report commands. Bad arguments give one line on stderr and exit code 2; a result with a failed
configuration, one that fails the physical screen or balls that lost contact exits with 1 unless
``--allow-contact-loss`` expects the lost contacts (_cli_checks.py)."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import stat
import sys
from collections.abc import Sequence

import numpy as np

from ._cli_checks import (
    add_command,
    base_wheel,
    check_output,
    error_exit_code,
    error_message,
    global_options,
    speed_list,
)
from ._cli_disturbance import COMMANDS as DISTURBANCE_COMMANDS
from ._cli_disturbance import add_disturbance_command
from ._cli_export import COMMANDS as EXPORT_COMMANDS
from ._cli_export import add_export_command
from ._cli_identify import COMMANDS as IDENTIFY_COMMANDS
from ._cli_identify import add_identify_command
from ._cli_lines import COMMANDS as LINES_COMMANDS
from ._cli_lines import add_lines_command
from ._cli_report import COMMANDS as REPORT_COMMANDS
from ._cli_report import add_report_command
from ._cli_study import COMMANDS as STUDY_COMMANDS
from ._cli_study import add_study_commands
from ._cli_tolerance import COMMANDS as TOLERANCE_COMMANDS
from ._cli_tolerance import add_tolerance_command
from ._cli_waviness import COMMANDS as WAVINESS_COMMANDS
from ._cli_waviness import add_waviness_command
from ._config_io import parameters_to_toml
from ._errors import InputError
from ._params import Parameters
from ._runtime import set_taichi_output
from ._status import Status
from ._version import __version__
from .io import atomic_output, write_dataset


class UsageError(Exception):
    """A bad argument: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # a value that starts with "-" and a digit ("--orders -3:5", "--speeds -5,3") is the option's
        # value, refused by the option's own range message, not "expected one argument": argparse before
        # Python 3.13 takes only "-3" and "-.5" for negative numbers (3.13 takes this same pattern); no
        # option of mwa looks like a negative number
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> None:  # one line instead of argparse's usage block
        raise UsageError(message)


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mwa",
        description="Moment wheel assemblies on nonlinear ball bearings (Wang et al. 2017).",
        epilog="-q/--quiet, --verbose and --debug go before or after the command. Progress bars, "
        "informational lines, warnings and errors go to stderr; Taichi's start-up lines only with --verbose.",
        parents=[global_options(subcommand=False)],
    )
    parser.add_argument("--version", action="version", version=f"mwa {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    config = add_command(
        sub,
        "config",
        "write the parameter set as commented TOML: the default wheel (the paper's Tables 1-2, no waviness, "
        "geometric phase convention), or with --paper the paper's case",
        ("config", "paper"),
    )
    config.add_argument(
        "--dump", nargs="?", const="-", metavar="FILE", required=True, help="write to FILE (stdout without FILE)"
    )
    config.add_argument(
        "file", nargs="?", metavar="FILE", help="the file of --dump, given after other options (--dump --paper FILE)"
    )

    bearing = add_command(
        sub,
        "bearing",
        "solve one bearing's load distribution and stiffness",
        ("config", "paper", "formulation", "waviness_phase", "json", "allow_contact_loss"),
    )
    bearing.add_argument(
        "--preload",
        "--axial",
        type=float,
        metavar="N",
        help="axial load F_w [N], any sign, 0 included (default: operation.preload, the wheel's preload)",
    )
    bearing.add_argument("--radial", type=float, default=0.0, metavar="N", help="radial load F_u along u [N]")
    bearing.add_argument(
        "--moment",
        type=float,
        default=0.0,
        metavar="NM",
        help="moment M_v about v, in the plane of the radial load [N m]",
    )
    bearing.add_argument(
        "--load",
        metavar="FU,FV,FW,MU,MV",
        help="the whole external load [N, N, N, N m, N m] (instead of --preload, --radial, --moment)",
    )
    bearing.add_argument(
        "--clearance",
        type=float,
        metavar="M",
        help="diametral clearance P_d [m] instead of the contact angle (bearing.diametral_clearance)",
    )
    bearing.add_argument("--speed", type=float, metavar="RPM", help="wheel speed [rpm] (default: operation.speed_rpm)")
    bearing.add_argument(
        "--hertz", choices=["exact", "hamrock-brewe"], help="contact stiffness (docs/model.md section 2)"
    )
    bearing.add_argument(
        "--waviness-at",
        type=float,
        metavar="T",
        help="use the configured waviness frozen at time T [s] (default: smooth races and balls)",
    )
    bearing.add_argument("--plot", metavar="FILE.png", help="save a figure of the contact loads and angles")

    campbell = add_command(
        sub,
        "campbell",
        "Campbell diagram of the linearised wheel",
        ("config", "paper", "formulation", "json", "allow_contact_loss"),
    )
    campbell.add_argument(
        "--speeds",
        default="0:5000:51",
        metavar="A:B:N | S1,S2,...",
        help="speed grid [rpm]: N points from A to B, or a list (default 0:5000:51)",
    )
    campbell.add_argument(
        "--preload", type=float, metavar="N", help="axial preload F_a [N] (default: operation.preload)"
    )
    campbell.add_argument("--modes", type=int, default=8, metavar="K", help="modes to report and plot (default 8)")
    campbell.add_argument("--plot", metavar="FILE.png", help="save the Campbell diagram")
    campbell.add_argument(
        "--lines",
        metavar="NAME[,NAME...]",
        help="excitation lines drawn and crossed, named as in the spectra (e.g. Omega,IF_10,OF_10,Omega-OF_10; "
        "default: the wheel's own: Omega, 2Omega, the ball-pass lines IF_kNb, OF_kNb and Omega +- them, k = 1, 2, "
        "and the lines its waviness and imbalance make)",
    )
    campbell.add_argument(
        "--max-frequency",
        type=float,
        metavar="HZ",
        help="upper end of the Campbell diagram's frequency axis (default: 1.15 x the highest mode at the first speed)",
    )

    simulate = add_command(
        sub,
        "simulate",
        "nonlinear time response of the wheel (batched RK4 in Taichi)",
        ("config", "paper", "formulation", "waviness_phase", "json", "allow_contact_loss"),
        description="Nonlinear time response of the wheel (batched RK4 in Taichi). The summary (text, or "
        "--json) gives per configuration its status and per channel the settled RMS and the line amplitudes "
        "(the catalogue lines and the linear model's natural frequencies fitted over the window after --settle). "
        "A line the window cannot separate from a neighbour, or near a mode whose start transient has not "
        "decayed below the line's floor, is flagged (resolved, settled in --json) and left out of the lines "
        "reported, and a warning names the window and the settling time every line needs.",
    )
    simulate.add_argument(
        "--speed",
        default=None,
        metavar="RPM[,RPM...]",
        help="wheel speed(s) [rpm]; a list runs as one batch (default: operation.speed_rpm)",
    )
    simulate.add_argument("--t-end", type=float, default=0.5, metavar="S", help="simulated time [s] (default 0.5)")
    simulate.add_argument("--dt", type=float, default=None, metavar="S", help="RK4 step [s] (default 5e-5)")
    simulate.add_argument(
        "--sample-rate", type=float, default=10_000.0, metavar="HZ", help="output rate (default 10 kHz)"
    )
    simulate.add_argument(
        "--settle",
        type=float,
        default=0.1,
        metavar="S",
        help="initial interval left out of the line analysis and the RMS [s] (default 0.1): the start "
        "transient's; a warning says when the lines need more",
    )
    simulate.add_argument("--smooth", action="store_true", help="smooth races and balls (no waviness)")
    simulate.add_argument("-o", "--output", metavar="OUT.nc", help="write the time series dataset as NetCDF")
    simulate.add_argument(
        "--psd",
        action="store_true",
        help="add the power spectral densities (Welch) and cumulative RMS of the settled window "
        "to OUT.nc and the summary",
    )
    add_study_commands(sub)
    add_disturbance_command(sub)
    add_export_command(sub)
    add_waviness_command(sub)
    add_tolerance_command(sub)
    add_lines_command(sub)
    add_identify_command(sub)
    add_report_command(sub)
    return parser


def _parameters(args: argparse.Namespace, speed: float | None = None, preload: float | None = None) -> Parameters:
    """The command's wheel (base_wheel: the default wheel or, with --paper, the paper's case; --config on
    it) with the command's model options, ``speed`` [rpm] and ``preload`` [N]."""
    params = base_wheel(args)
    options = {k: getattr(args, k, None) for k in ("formulation", "waviness_phase", "hertz")}
    # validated like any parameter: a bad value is a ValueError naming the option's field
    return params.with_values("model", **options).with_values("operation", speed_rpm=speed, preload=preload)


def _cmd_config(args: argparse.Namespace) -> int:
    if args.file is not None:  # `mwa config --dump --paper FILE`: --dump took no value, FILE came after
        if args.dump != "-":
            raise InputError(f"--dump {args.dump} and {args.file}: name one file to write")
        args.dump = args.file
    if args.dump != "-":
        check_output("--dump", args.dump, {"--config": args.config})
    text = parameters_to_toml(base_wheel(args))
    if args.dump == "-":
        sys.stdout.write(text)
    else:
        with atomic_output(args.dump) as tmp, open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return 0


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise InputError(f"--{name} = {value} is not finite")
    return value


def _cmd_bearing(args: argparse.Namespace) -> int:
    for name in ("preload", "radial", "moment", "waviness_at", "clearance"):
        value = getattr(args, name)
        if value is not None:
            _finite(name.replace("_", "-"), value)
    check_output("--plot", args.plot, {"--config": args.config})
    # the bearing's own load case: any load, no axial load included (the wheel's preload rule,
    # operation.preload > 0, is not for it)
    params = _parameters(args, speed=args.speed)
    if args.clearance is not None:
        params = params.with_overrides({"bearing": {"diametral_clearance": args.clearance}})
    from .bearing import bearing_load, solve_load_distribution
    from .dynamics import physical_screen

    load = bearing_load(
        args.load,
        preload=args.preload,
        radial=args.radial,
        moment=args.moment,
        default_preload=params.operation.preload,
        names={"text": "--load", "preload": "--preload/--axial", "radial": "--radial", "moment": "--moment"},
    )
    ds = solve_load_distribution(params, load=load, waviness_time=args.waviness_at).isel(config=0)
    report = _bearing_report(ds, params)
    # the screen of the configuration's bearing (the preload, its waviness): no wheel, no gravity here
    screened = physical_screen(params, gravity=False)
    reason = screened.reasons.get(0)
    failed = screened.failures(args.allow_contact_loss)
    report["screen"] = reason
    report["allow_contact_loss"] = bool(args.allow_contact_loss)
    report["contact_lost"] = report["balls_unloaded"] > 0 or 0 in screened.contact_lost
    if 0 in failed and report["status_code"] == Status.CONVERGED:
        report["status"], report["status_code"] = f"fails the physical screen: {reason}", int(Status.SCREENED)
    if args.plot:
        from .plotting import plot_load_distribution

        plot_load_distribution(
            ds.expand_dims("config"),
            labels=[f"{params.operation.speed_rpm:g} rpm"],
            path=args.plot,
            title=f"F_a {load[2]:g} N, F_u {load[0]:g} N, M_v {load[4]:g} N m",
        )
    if args.json:
        print(json.dumps(report))
    else:
        print(_bearing_table(report))
        if report["balls_unloaded"]:
            print(f"  {report['balls_unloaded']} of {params.bearing.n_balls} balls carry no load")
        if reason and 0 not in failed:
            print(f"  physical screen (allowed: --allow-contact-loss): {reason}")
    # balls that carry no load under the given load are the answer of a bearing load case (a radial load
    # on a deep-groove bearing unloads half of them), not a failure: they are reported, the exit is 0;
    # the screen's contact loss (the configuration's own preload or waviness opens contacts) is not
    return 0 if report["status_code"] == Status.CONVERGED else 1


def _bearing_report(ds, params: Parameters) -> dict:
    from .kernels import _layout as L

    balls = []
    for j in range(params.bearing.n_balls):
        ball = {name: float(ds[name].values[j]) for name in L.BALL_OUTPUTS}  # the kernel's per-ball outputs
        ball["azimuth"] = 2 * math.pi * j / params.bearing.n_balls
        ball["contact_lost"] = bool(ds.contact_lost_inner.values[j] or ds.contact_lost_outer.values[j])
        ball["loaded"] = bool(ds.ball_loaded.values[j])
        balls.append(ball)
    stiffness = ds.linear_stiffness.values
    return {
        "status": str(ds.status_message.values),
        "status_code": int(ds.status),
        "formulation": params.model.formulation,
        "waviness_phase": params.model.waviness_phase,
        "hertz": params.model.hertz,
        "speed_rpm": float(ds.speed_rpm),
        "waviness_time": None if math.isnan(float(ds.waviness_time)) else float(ds.waviness_time),
        "load": [float(x) for x in ds.external_load.values],
        "K_inner": float(ds.K_inner),
        "K_outer": float(ds.K_outer),
        "displacement": [float(x) for x in ds.displacement.values],
        "displacement_centred": [float(x) for x in ds.displacement_centred.values],
        "contact_angle_deg": float(ds.contact_angle_deg),
        "diametral_clearance": float(ds.diametral_clearance),
        "axial_play": float(ds.axial_play),
        "balls_loaded": int(ds.balls_loaded),
        "dofs": ["u", "v", "w", "theta_u", "theta_v"],
        "restoring_force": [float(x) for x in ds.restoring_force.values],
        "stiffness": [[float(x) for x in row] for row in stiffness],
        "stiffness_full": [[float(x) for x in row] for row in ds.stiffness.values],
        "centrifugal_force": float(ds.centrifugal_force),
        "gyroscopic_moment": float(ds.gyroscopic_moment),
        "balls_unloaded": int(ds.balls_unloaded),
        "iterations": int(ds.iterations),
        "balls": balls,
    }


def _bearing_table(r: dict) -> str:
    u, uc = r["displacement"], r["displacement_centred"]
    lines = [
        f"Bearing load distribution: {r['status']}",
        f"  formulation {r['formulation']}, Hertz {r['hertz']}, speed {r['speed_rpm']:g} rpm, "
        + (
            "smooth races and balls"
            if r["waviness_time"] is None
            else f"waviness ({r['waviness_phase']} phase) frozen at t = {r['waviness_time']:g} s"
        ),
        f"  load F_u {r['load'][0]:g} N, F_v {r['load'][1]:g} N, F_w (axial) {r['load'][2]:g} N, "
        f"M_u {r['load'][3]:g} N m, M_v {r['load'][4]:g} N m",
        f"  free contact angle {r['contact_angle_deg']:.4f} deg, diametral clearance {r['diametral_clearance'] * 1e6:.4f} um, "
        f"axial play {r['axial_play'] * 1e6:.4f} um",
        f"  K_inner {r['K_inner']:.5e} N/m^1.5   K_outer {r['K_outer']:.5e} N/m^1.5",
        f"  F_c {r['centrifugal_force']:.4g} N   M_g {r['gyroscopic_moment']:.4g} N m",
        f"  pre-deflection (from the free-contact position): u {u[0] * 1e6:.4f} um, v {u[1] * 1e6:.4f} um, "
        f"w {u[2] * 1e6:.4f} um, theta_u {u[3] * 1e3:.4f} mrad, theta_v {u[4] * 1e3:.4f} mrad",
        f"  displacement from the centred position:          u {uc[0] * 1e6:.4f} um, v {uc[1] * 1e6:.4f} um, "
        f"w {uc[2] * 1e6:.4f} um, theta_u {uc[3] * 1e3:.4f} mrad, theta_v {uc[4] * 1e3:.4f} mrad",
        f"  balls carrying load: {r['balls_loaded']} of {len(r['balls'])}",
        "",
        "  ball  azimuth   Q_i [N]   Q_o [N]  beta_i  beta_o  delta_i [um] delta_o [um]  h_i [nm]  h_o [nm]",
    ]
    for j, b in enumerate(r["balls"]):
        lines.append(
            f"  {j:4d} {math.degrees(b['azimuth']):7.1f}  {b['Q_inner']:8.3f}  {b['Q_outer']:8.3f}"
            f"  {math.degrees(b['beta_inner']):6.2f}  {math.degrees(b['beta_outer']):6.2f}"
            f"  {b['delta_inner'] * 1e6:11.4f}  {b['delta_outer'] * 1e6:11.4f}"
            f"  {b['film_inner'] * 1e9:8.2f}  {b['film_outer'] * 1e9:8.2f}"
            + ("" if b["loaded"] else "  no load" if b["Q_inner"] <= 0 and b["Q_outer"] <= 0 else "  lost contact")
        )
    lines += [
        "",
        "  stiffness -df/du (rows f_u f_v f_w m_u m_v; columns u v w theta_u theta_v; N/m, N/rad, N m/m, N m/rad)"
        + (" [paper: diagonal by finite differences]" if r["formulation"] == "paper" else ""),
    ]
    for row in r["stiffness"]:
        lines.append("  " + " ".join(f"{x:12.4e}" for x in row))
    k = np.array(r["stiffness"])
    lines.append(f"  axial {k[2, 2]:.4e} N/m, radial {k[0, 0]:.4e} N/m, tilt {k[3, 3]:.4e} N m/rad")
    return "\n".join(lines)


def _cmd_campbell(args: argparse.Namespace) -> int:
    speeds = speed_list("--speeds", args.speeds)
    if args.modes < 1:
        raise InputError(f"--modes = {args.modes} is out of range: must be >= 1")
    if args.max_frequency is not None:  # a plot setting: refused, not ignored, without --plot
        if not args.plot:
            raise InputError("--max-frequency sets the plot's frequency axis: it needs --plot FILE.png")
        if not (math.isfinite(args.max_frequency) and args.max_frequency > 0):
            raise InputError(
                f"--max-frequency = {args.max_frequency:g} is out of range: must be a positive frequency [Hz]"
            )
    check_output("--plot", args.plot, {"--config": args.config})
    params = _parameters(args, preload=args.preload)
    from .dynamics import physical_screen
    from .linear import linearize, modal_analysis

    lines = None if args.lines is None else [n for n in args.lines.split(",") if n.strip()]
    if lines is not None:
        from .linear import wheel_excitation_lines

        try:  # refused before the linearisation, under the option's name
            wheel_excitation_lines(params, lines)
        except InputError as exc:
            raise InputError(f"--lines {args.lines}: {exc}") from None
    campbell = modal_analysis(linearize(params, speeds), lines=lines)
    # the wheel as configured at each speed (its preload under its weight; the waviness does not enter)
    screened = physical_screen([params.with_values("operation", speed_rpm=float(v)) for v in speeds], waviness=False)
    failed = screened.failures(args.allow_contact_loss)
    n = min(args.modes, campbell.dataset.sizes["mode"])
    if args.plot:
        campbell.plot(args.plot, n_modes=n, max_frequency_hz=args.max_frequency)
    report = campbell.to_json()
    for key in ("frequency_hz", "damping_ratio", "whirl"):
        report[key] = [row[:n] for row in report[key]]
    report["crossings"] = [c for c in report["crossings"] if c["mode"] < n]
    report["screen"] = [
        {"speed_rpm": float(speeds[k]), "reason": r, "contact_lost": k in screened.contact_lost}
        for k, r in sorted(screened.reasons.items())
    ]
    report["allow_contact_loss"] = bool(args.allow_contact_loss)
    if args.json:
        print(json.dumps(report))
    else:
        print(_campbell_table(report))
        for item in report["screen"][:5]:
            print(f"  physical screen at {item['speed_rpm']:g} rpm: {item['reason']}")
        if len(report["screen"]) > 5:
            print(f"  ... and at {len(report['screen']) - 5} more speeds")
    return 1 if failed else 0


def _campbell_table(r: dict) -> str:
    lines = [
        f"Campbell diagram: {r['formulation']} formulation, preload {r['preload']:g} N",
        "",
        "  speed [rpm]  " + "  ".join(f"mode {m + 1:>2}  " for m in range(len(r["frequency_hz"][0]))),
    ]
    short = {"forward": "F", "backward": "B", "none": "-"}
    for speed, freqs, whirls in zip(r["speed_rpm"], r["frequency_hz"], r["whirl"]):
        lines.append(f"  {speed:11.1f}  " + "  ".join(f"{f:8.2f} {short[w]}" for f, w in zip(freqs, whirls)))
    lines += ["", "  frequencies in Hz; F forward, B backward whirl, - none (axial or planar)", "", "  crossings:"]
    width = max([5] + [len(c["line"]) for c in r["crossings"]])  # Omega-OF_20 as aligned as IF_1
    for c in r["crossings"]:
        lines.append(
            f"    mode {c['mode'] + 1} x {c['line']:>{width}} at {c['speed_rpm']:8.1f} rpm, {c['frequency_hz']:7.2f} Hz ({c['whirl']})"
        )
    return "\n".join(lines)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .dynamics import DEFAULT_DT, check_time_settings, simulate

    speeds = None if args.speed is None else speed_list("--speed", args.speed)
    dt = DEFAULT_DT if args.dt is None else args.dt
    # the settings under their option names, before --settle (which is checked against --t-end) and any work
    check_time_settings(
        args.t_end,
        dt,
        args.sample_rate,
        n_configs=1 if speeds is None else len(speeds),
        names={"t_end": "--t-end", "dt": "--dt", "sample_rate": "--sample-rate"},
    )
    if not (math.isfinite(args.settle) and 0 <= args.settle < args.t_end):
        raise InputError(f"--settle = {args.settle} s is out of range: must be in [0, --t-end = {args.t_end:g} s)")
    check_output("-o", args.output, {"--config": args.config})
    params = _parameters(args)
    ds = simulate(
        params,
        speed_rpm=speeds,
        t_end=args.t_end,
        dt=dt,
        sample_rate=args.sample_rate,
        waviness=not args.smooth,
        progress=not args.quiet,
        allow_contact_loss=args.allow_contact_loss,
    )
    params_list = [params.with_values("operation", speed_rpm=float(v)) for v in ds.speed_rpm.values]
    analysis = _settled_analysis(ds, params_list, args.settle, waviness=not args.smooth, psd=args.psd)
    if args.output:
        write_dataset(ds.assign({k: analysis[k] for k in ("psd", "cumulative_rms") if k in analysis}), args.output)
    summary = _simulation_summary(ds, analysis, args.settle)
    summary["allow_contact_loss"] = bool(args.allow_contact_loss)
    for c, row in enumerate(summary["configs"]):
        row["contact_lost"] = bool(ds.contact_lost[c])
        row["screen"] = str(ds.screen.values[c]) or None
    for c in summary["configs"]:  # warnings on stderr, as mwa run's; --json has them in the summary too
        for warning in c["warnings"]:
            print(f"warning: config {c['config']}, {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    else:
        for c in summary["configs"]:
            print(f"config {c['config']}: {c['speed_rpm']:g} rpm, {c['status']}")
            if c["balls_lost_contact"]:
                print(
                    f"  {c['balls_lost_contact']} balls lost contact during the run"
                    + ("" if args.allow_contact_loss else " (--allow-contact-loss if expected)")
                )
            if c["screen"] and c["status_code"] == Status.CONVERGED:
                print(f"  physical screen (allowed: --allow-contact-loss): {c['screen']}")
            omega = c["lines"].get("Omega")
            marks = (
                []
                if omega is None
                else ["not resolved"] * (not omega["resolved"]) + ["not settled"] * (not omega["settled"])
            )
            flag = f" ({', '.join(marks)})" if marks else ""
            for name, value in c["channels"].items():
                if value["rms"] is None:
                    continue
                print(
                    f"  {name:12s} RMS {value['rms']:.5g} {value['unit']}  Omega line {value['omega_amplitude']:.5g} "
                    f"{value['unit']}{flag}  ({len(value['lines'])} resolved, settled lines >= 10 x floor)"
                )
    ok = all(
        c["status_code"] == Status.CONVERGED and (args.allow_contact_loss or not c["contact_lost"])
        for c in summary["configs"]
    )
    return 0 if ok else 1


def _settled_analysis(ds, params_list, settle: float, *, waviness: bool, psd: bool):
    """The line analysis of the settled window (study/_window.py ``settled_lines``, a study's response
    analysis under the spectrum defaults: the catalogue lines and the linear model's natural-frequency
    lines, which take up what is left of the start transient, fitted up to 0.8 x Nyquist; its settling
    time per line ``peak_settle_needed`` (config, peak) [s] in this window) and its PSD up to Nyquist if
    asked, with the checks of the record: ``window_needed`` (config) [s], the window that separates every
    kinematic line from its neighbours (the natural-frequency lines included); ``settle_needed`` (config)
    [s], the settling time the lines need in a window of window_needed (at most MAX_SEPARATING_WINDOW) if
    longer."""
    from .spectra import catalogue_orders
    from .study._keys import MAX_SEPARATING_WINDOW, defaults
    from .study._window import linear_modes, settled_lines, settling_time

    sp, modes = defaults("spectrum"), int(defaults("campbell")["modes"])
    linear = linear_modes(params_list, ds.speed_rpm.values, modes)
    decay = linear[1]
    # every first-order line of the wheels' sources: one left out biases its neighbours' fits
    orders = catalogue_orders(params_list, sp["inner_orders"], sp["outer_orders"], sp["spin_orders"])
    dt = float(ds.time.values[1] - ds.time.values[0])
    spectrum = {**sp, **orders, "max_frequency": 0.4 / dt, "psd": psd}
    out = settled_lines(ds, params_list, spectrum, settle=settle, modes=modes, waviness=waviness, linear=linear)
    kinematic = out.peak_found.values & ~np.isin(out.peak_kind.values, ("natural", "extra"))[None]
    needed = np.where(kinematic & np.isfinite(out.peak_window_needed.values), out.peak_window_needed.values, -np.inf)
    needed = np.where(needed.max(axis=1) > 0, needed.max(axis=1), np.nan)  # NaN: fewer than two lines
    out["window_needed"] = ("config", needed, {"units": "s", "long_name": "window that separates every line"})
    check = {"fit_window": sp["fit_window"], "separation": sp["separation"]}
    window = float(out.attrs["line_fit_record_length_s"])
    longest = np.nan_to_num(out.peak_settle_needed.values).max(axis=1, initial=0.0)
    # in the window the lines need (the ringing as measured in this one), for the converged configurations
    for c in np.flatnonzero(np.isfinite(needed) & (needed > window) & (ds.status.values == Status.CONVERGED)):
        wide = min(float(needed[c]), MAX_SEPARATING_WINDOW)
        # sampled only as finely as the fitted lines need (a long record stays small)
        top = np.nanmax(np.where(out.peak_found.values[c], out.line_frequency.values[c], np.nan))
        step = max(dt, 1.0 / (2.5 * top))
        times = settling_time(
            out.isel(config=[c]),
            decay[[c]],
            settle=settle,
            time=settle + np.arange(math.ceil(wide / step)) * step,
            **check,
        )
        longest[c] = np.nan_to_num(times.values).max(initial=0.0)
    out["settle_needed"] = ("config", longest, {"units": "s", "long_name": "settling time the lines need"})
    return out


def _round_up(value: float) -> float:
    """``value`` rounded up to two significant digits (a setting to suggest that is enough)."""
    if not (math.isfinite(value) and value > 0):
        return value
    step = 10.0 ** (math.floor(math.log10(value)) - 1)
    return math.ceil(value / step * (1 - 1e-12)) * step


def _record_warning(speed: float, record: dict, settle: float) -> str | None:
    """The warning of a configuration whose window cannot separate its lines or whose start transient has
    not decayed below their floor: how many lines are flagged and why, and the window and settling time
    every line needs; None if no line is flagged. The settling time is a lower bound where the window is
    too short: there the floors are high (what the fit does not separate), and a longer window lowers them."""
    lines = record["lines"]
    unresolved = [n for n, v in lines.items() if not v["resolved"]]
    unsettled = [n for n, v in lines.items() if not v["settled"]]
    if not (unresolved or unsettled):
        return None
    window = record["window_s"]
    needed = _round_up(max(window, record["window_needed_s"] or window))
    reasons = []
    if unresolved:
        reasons.append(
            f"the {window:.3g} s window after settling cannot separate {len(unresolved)} of them from their neighbours"
        )
    if unsettled:
        reasons.append(f"the start transient near {len(unsettled)} of them has not decayed below their floor")
    new_settle = _round_up(max(settle, record["settle_needed_s"]))
    flagged = [n for n in lines if n in unresolved or n in unsettled]
    named = "Omega among them" if "Omega" in flagged else ", ".join(flagged[:3]) + (", ..." if len(flagged) > 3 else "")
    verb = "is" if len(flagged) == 1 else "are"
    return (
        f"{speed:g} rpm: {len(flagged)} of its {len(lines)} lines {verb} flagged ({named}): "
        + "; ".join(reasons)
        + f". It needs a window of {needed:.3g} s after {new_settle:.3g} s of settling at least: "
        f"--settle {new_settle:.3g} --t-end {_round_up(new_settle + needed):.3g}"
    )


def _simulation_summary(ds, analysis, settle: float) -> dict:
    """Per configuration: status, balls that lost contact, the checks of the record (``window_s``,
    ``window_needed_s``, ``settle_needed_s``, per kinematic line its frequency and whether it is resolved and
    settled, ``warnings``) and per channel the settled mean and RMS, the Omega-line amplitude and the lines
    measured at least 10 x above their floor, resolved and settled (fitted amplitudes); a configuration
    that failed has null values (nothing it computed can be trusted)."""
    time = ds.time.values
    keep = time >= settle
    window = float(analysis.attrs["line_fit_record_length_s"])
    kinematic = ~np.isin(analysis.peak_kind.values, ("natural", "extra"))
    out = []
    for c in range(ds.sizes["config"]):
        channels = {}
        failed = int(ds.status[c]) != Status.CONVERGED
        record = {"window_s": window, "window_needed_s": None, "settle_needed_s": None, "lines": {}, "warnings": []}
        row = analysis.isel(config=c)
        if not failed:
            needed = float(row.window_needed)
            record["window_needed_s"] = needed if math.isfinite(needed) else None
            record["settle_needed_s"] = float(row.settle_needed)
            for k in np.flatnonzero(kinematic & row.peak_found.values):
                line = row.isel(peak=k)
                time_needed = float(line.peak_settle_needed)
                record["lines"][str(line.peak.values)] = {
                    "frequency_hz": float(line.line_frequency),
                    "resolved": bool(line.peak_separable),
                    "unresolved_with": str(line.peak_unresolved_with.values) or None,
                    "settled": bool(settle >= time_needed * (1 - 1e-9)),
                    "settle_needed_s": time_needed,
                }
            warning = _record_warning(float(ds.speed_rpm[c]), record, settle)
            record["warnings"] = [warning] if warning else []
        trusted = [n for n, v in record["lines"].items() if v["resolved"] and v["settled"]]
        for name in ds.channel.values:
            unit = str(ds.channel_unit.sel(channel=name).values)
            if failed:
                channels[str(name)] = {"rms": None, "mean": None, "omega_amplitude": None, "lines": {}, "unit": unit}
                continue
            x = ds.channels.sel(channel=name).values[c][keep]
            lines = row.sel(channel=name, peak=trusted)
            strong = lines.peak_above_floor.values >= 10
            omega = (
                float(row.peak_amplitude.sel(channel=name, peak="Omega")) if "Omega" in row.peak.values else math.nan
            )
            channels[str(name)] = {
                "rms": float(np.std(x)),
                "mean": float(x.mean()),
                "omega_amplitude": omega if math.isfinite(omega) else 0.0,
                "lines": {
                    str(p): float(a) for p, a, s in zip(lines.peak.values, lines.peak_amplitude.values, strong) if s
                },
                "unit": unit,
            }
            if "psd" in analysis:
                channels[str(name)]["rms_from_psd"] = float(row.cumulative_rms.sel(channel=name).values[-1])
        out.append(
            {
                "config": c,
                "speed_rpm": float(ds.speed_rpm[c]),
                "status": str(ds.status_message.values[c]),
                "status_code": int(ds.status[c]),
                "ball_failures": int(ds.ball_failures[c]),
                "balls_lost_contact": int(ds.balls_lost_contact[c]),
                **record,
                "channels": channels,
            }
        )
    return {"t_end": float(time[-1]), "settle": settle, "configs": out}


_COMMANDS = {
    "config": _cmd_config,
    "bearing": _cmd_bearing,
    "campbell": _cmd_campbell,
    "simulate": _cmd_simulate,
    **STUDY_COMMANDS,
    **DISTURBANCE_COMMANDS,
    **EXPORT_COMMANDS,
    **WAVINESS_COMMANDS,
    **TOLERANCE_COMMANDS,
    **LINES_COMMANDS,
    **IDENTIFY_COMMANDS,
    **REPORT_COMMANDS,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mwa`` console script; returns the exit code (see _cli_checks.py): bad input
    (a usage error, an InputError, a missing, unreadable or unwritable file, a request that does not fit in
    memory) is one line and exit 2; a full disk is one line naming the file and exit 1; any other failure
    is one line and exit 1, its traceback shown with ``--debug``; a reader of stdout that has gone
    (``mwa info ... | head``) ends the command quietly, exit 1; Ctrl-C is one line, exit 130.
    ``-q/--quiet`` and ``--verbose`` set how much of Taichi's output gets through
    (_runtime.set_taichi_output) for the command, and ``--quiet`` leaves out progress and informational
    lines."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug, previous = False, None
    try:
        args = _build_parser().parse_args(argv)
        debug = args.debug
        if args.quiet and args.verbose:  # one before the command, the other after it
            raise UsageError("-q/--quiet and --verbose exclude each other")
        previous = set_taichi_output("verbose" if args.verbose else "quiet" if args.quiet else "normal")
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # here, not at exit: a reader that has gone (mwa info | head) is seen below
        return code
    except BrokenPipeError as exc:
        if not _stdout_is_pipe():  # a pipe of something else: an error like any other
            print(f"mwa: error: {error_message(exc)}", file=sys.stderr)
            return 1
        # docs.python.org, "Note on SIGPIPE": the reader of stdout has gone (head); the rest of the
        # output goes nowhere, without a message, and Python's own flush at exit does not fail again
        _stdout_to_devnull()
        return 1
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's code for SIGINT (mwa run says what it kept)
        print("\nmwa: interrupted", file=sys.stderr)
        return 130
    except (UsageError, InputError, OSError, MemoryError) as exc:
        # OSError: a missing, unreadable or unwritable file (a read-only folder); MemoryError: a request
        # larger than the machine, like the size limits the inputs are checked against; one line, exit 2
        # (a full disk: exit 1, error_exit_code)
        print(f"mwa: error: {error_message(exc)}", file=sys.stderr)
        return error_exit_code(exc)
    except Exception as exc:  # a failure that is not the input's: say so, the traceback on request
        if debug:
            raise
        print(
            f"mwa: internal error: {error_message(exc)} ({type(exc).__name__}; --debug shows the traceback)",
            file=sys.stderr,
        )
        return 1
    finally:
        if previous is not None:  # main() called in a process that goes on (tests, scripts): as it was
            set_taichi_output(previous)


def _stdout_is_pipe() -> bool:
    try:
        return stat.S_ISFIFO(os.fstat(sys.stdout.fileno()).st_mode)
    except (OSError, ValueError):  # no file descriptor (a test's captured stdout): not a pipe
        return False


def _stdout_to_devnull() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())

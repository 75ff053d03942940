"""The ``mwa`` command line: ``mwa config``, ``bearing``, ``campbell``, ``simulate``, the study and
disturbance commands. Bad arguments give one line on stderr and exit code 2; a result with a failed
configuration, one that fails the physical screen or balls that lost contact exits with 1 unless
``--allow-contact-loss`` expects the lost contacts (_cli_checks.py)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from . import __version__
from ._cli_checks import add_command, check_output, error_message, global_options, speed_list
from ._cli_disturbance import COMMANDS as DISTURBANCE_COMMANDS
from ._cli_disturbance import add_disturbance_command
from ._cli_study import COMMANDS as STUDY_COMMANDS
from ._cli_study import add_study_commands
from ._cli_tolerance import COMMANDS as TOLERANCE_COMMANDS
from ._cli_tolerance import add_tolerance_command
from ._cli_waviness import COMMANDS as WAVINESS_COMMANDS
from ._cli_waviness import add_waviness_command
from ._config_io import load_parameters, parameters_to_toml
from ._errors import InputError
from ._params import Parameters
from ._runtime import set_taichi_output
from .io import write_dataset


class UsageError(Exception):
    """A bad argument: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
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
        sub, "config", "write the default parameter set (paper Tables 1-2) as commented TOML", ("config",)
    )
    config.add_argument(
        "--dump", nargs="?", const="-", metavar="FILE", required=True, help="write to FILE (stdout without FILE)"
    )

    bearing = add_command(
        sub,
        "bearing",
        "solve one bearing's load distribution and stiffness",
        ("config", "formulation", "waviness_phase", "json", "allow_contact_loss"),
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
        ("config", "formulation", "json", "allow_contact_loss"),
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
        "--max-frequency",
        type=float,
        metavar="HZ",
        help="upper end of the Campbell diagram's frequency axis (default: 1.15 x the highest mode at the first speed)",
    )

    simulate = add_command(
        sub,
        "simulate",
        "nonlinear time response of the wheel (batched RK4 in Taichi)",
        ("config", "formulation", "waviness_phase", "json", "allow_contact_loss"),
        description="Nonlinear time response of the wheel (batched RK4 in Taichi). The summary (text, or "
        "--json) gives per configuration its status and per channel the settled RMS and the line amplitudes.",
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
        help="initial interval left out of the --json summary [s] (default 0.1)",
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
    add_waviness_command(sub)
    add_tolerance_command(sub)
    return parser


def _parameters(args: argparse.Namespace, speed: float | None = None, preload: float | None = None) -> Parameters:
    """The configured parameters with the command's model options, ``speed`` [rpm] and ``preload`` [N]."""
    params = load_parameters(args.config) if args.config else Parameters.paper()
    options = {k: getattr(args, k, None) for k in ("formulation", "waviness_phase", "hertz")}
    # validated like any parameter: a bad value is a ValueError naming the option's field
    return params.with_values("model", **options).with_values("operation", speed_rpm=speed, preload=preload)


def _cmd_config(args: argparse.Namespace) -> int:
    params = load_parameters(args.config) if args.config else Parameters.paper()
    text = parameters_to_toml(params)
    if args.dump == "-":
        sys.stdout.write(text)
    else:
        with open(args.dump, "w", encoding="utf-8") as fh:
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
    check_output("--plot", args.plot)
    # the bearing's own load case: any load, no axial load included (the wheel's preload rule,
    # operation.preload > 0, is not for it)
    params = _parameters(args, speed=args.speed)
    if args.clearance is not None:
        params = params.with_overrides({"bearing": {"diametral_clearance": args.clearance}})
    from .bearing import bearing_load, solve_load_distribution
    from .dynamics import physical_screen
    from .kernels import _layout as L

    load = bearing_load(
        args.load,
        preload=args.preload,
        radial=args.radial,
        moment=args.moment,
        default_preload=params.operation.preload,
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
    if 0 in failed and report["status"] == "converged":
        report["status"], report["status_code"] = f"fails the physical screen: {reason}", L.STATUS_SCREENED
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
    return 0 if report["status"] == "converged" else 1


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
    check_output("--plot", args.plot)
    params = _parameters(args, preload=args.preload)
    from .dynamics import physical_screen
    from .linear import linearize, modal_analysis

    campbell = modal_analysis(linearize(params, speeds))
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
    for c in r["crossings"]:
        lines.append(
            f"    mode {c['mode'] + 1} x {c['line']:>5} at {c['speed_rpm']:8.1f} rpm, {c['frequency_hz']:7.2f} Hz ({c['whirl']})"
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
    check_output("-o", args.output)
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
            if c["screen"] and c["status"] == "converged":
                print(f"  physical screen (allowed: --allow-contact-loss): {c['screen']}")
            for name, value in c["channels"].items():
                if value["rms"] is None:
                    continue
                print(
                    f"  {name:12s} RMS {value['rms']:.5g} {value['unit']}  Omega line {value['omega_amplitude']:.5g} "
                    f"{value['unit']}  ({len(value['lines'])} lines >= 10 x floor)"
                )
    ok = all(
        c["status"] == "converged" and (args.allow_contact_loss or not c["contact_lost"]) for c in summary["configs"]
    )
    return 0 if ok else 1


def _settled_analysis(ds, params_list, settle: float, *, waviness: bool, psd: bool):
    """The line analysis (spectra.analyse_lines: the catalogue lines fitted at their kinematic
    frequencies) of the settled window of a time response, and its PSD if asked."""
    import xarray as xr

    from .spectra import analyse_lines, cumulative_rms, power_spectral_density, wheel_line_catalogue

    ok = xr.DataArray(ds.status.values == 0, dims="config")
    settled = ds.channels.sel(time=slice(settle - 1e-12, None)).where(ok, 0.0)  # failed: masked below
    settled.attrs = ds.channels.attrs
    lines = wheel_line_catalogue(params_list, waviness=waviness).assign_coords(config=ds.config.values)
    nyquist = 0.5 / float(ds.time.values[1] - ds.time.values[0])
    out = analyse_lines(settled, lines, max_frequency=0.8 * nyquist)
    if psd:
        density = power_spectral_density(settled, dim="time")
        out["psd"], out["cumulative_rms"] = density.where(ok), cumulative_rms(density).where(ok)
    return out


def _simulation_summary(ds, analysis, settle: float) -> dict:
    """Per configuration: status, balls that lost contact, and per channel the settled mean and RMS, the
    Omega-line amplitude and the lines measured at least 10 x above their floor (fitted amplitudes);
    a configuration that failed has null values (nothing it computed can be trusted)."""
    time = ds.time.values
    keep = time >= settle
    out = []
    for c in range(ds.sizes["config"]):
        channels = {}
        for name in ds.channel.values:
            if int(ds.status[c]) != 0:
                channels[str(name)] = {
                    "rms": None,
                    "mean": None,
                    "omega_amplitude": None,
                    "lines": {},
                    "unit": str(ds.channel_unit.sel(channel=name).values),
                }
                continue
            x = ds.channels.sel(channel=name).values[c][keep]
            row = analysis.isel(config=c).sel(channel=name)
            amplitude = row.peak_amplitude.values
            strong = (row.peak_above_floor.values >= 10) & row.peak_separable.values
            omega = float(row.peak_amplitude.sel(peak="Omega")) if "Omega" in row.peak.values else math.nan
            channels[str(name)] = {
                "rms": float(np.std(x)),
                "mean": float(x.mean()),
                "omega_amplitude": omega if math.isfinite(omega) else 0.0,
                "lines": {str(p): float(a) for p, a, s in zip(row.peak.values, amplitude, strong) if s},
                "unit": str(ds.channel_unit.sel(channel=name).values),
            }
            if "psd" in analysis:
                channels[str(name)]["rms_from_psd"] = float(row.cumulative_rms.values[-1])
        out.append(
            {
                "config": c,
                "speed_rpm": float(ds.speed_rpm[c]),
                "status": str(ds.status_message.values[c]),
                "ball_failures": int(ds.ball_failures[c]),
                "balls_lost_contact": int(ds.balls_lost_contact[c]),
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
    **WAVINESS_COMMANDS,
    **TOLERANCE_COMMANDS,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mwa`` console script; returns the exit code (see _cli_checks.py): bad input
    (a usage error, an InputError, a missing, unreadable or unwritable file, a request that does not fit in
    memory) is one line and exit 2; any other failure is one line and exit 1, its traceback shown with
    ``--debug``. ``-q/--quiet`` and ``--verbose`` set how much of Taichi's output gets through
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
        return _COMMANDS[args.command](args)
    except (UsageError, InputError, OSError, MemoryError) as exc:
        # OSError: a missing, unreadable or unwritable file (a read-only folder); MemoryError: a request
        # larger than the machine, like the size limits the inputs are checked against; one line
        print(f"mwa: error: {error_message(exc)}", file=sys.stderr)
        return 2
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


if __name__ == "__main__":
    sys.exit(main())

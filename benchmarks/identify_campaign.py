"""The issue's accuracy and speed goals for the identification (issue 22, section 5), on its campaign: the
built wheel of ``identify.example_wheels`` (3 radial waviness harmonics per race of 0.05-0.3 um, the static
and dynamic imbalance 1.5 and 0.7 times the drawing's, the preload 15 % above it) run by the integrator at 11
speeds 1500-4800 rpm, 3 s records at 5 kHz, 1 % noise, stated speeds up to 0.3 % off (``make_campaign``), the
integrator at a 2.5e-5 s step with converged ball solves (CAMPAIGN_DT: records as close to the model as their
noise can tell).

    python benchmarks/identify_campaign.py [--keep DIR [--reuse]] [--make-only] [--predict 2000,3300,4500] [--seed 0]
                                           [--model-floor] [--couplings] [--dt 2.5e-5] [--inner-solves converged]

Makes the campaign (in a temporary folder, or DIR with ``--keep``), prints the simulation's wall time and the
campaign's size, then runs read_campaign -> measured_lines -> identify_wheel on it and prints every figure of
the goals, each with the goal and PASS or FAIL beside it:

- each true waviness amplitude against its estimate: relative error (<= 5 %), error / reported standard
  uncertainty (<= 3) and uncertainty / amplitude (< 10 %: honest, not inflated);
- U_s (<= 5 %) and U_d (<= 10 %), and the preload (no goal: for information);
- the largest invented order (an order of the identified wheel that the truth lacks) against a fifth of the
  smallest true amplitude;
- the lines at speeds that were not in the campaign (``--predict``), simulated by the integrator from the
  truth, against the identified wheel's first-order lines and its harmonic balance (<= 15 %), on every channel
  where the line has at least LINE_SHARE of its strongest channel;
- the identification's wall time, from the campaign file to the identified wheel (< 5 min on the 2-core
  machine);
- with ``--model-floor``, how closely the truth's own harmonic balance reproduces the campaign (no goal: the
  residuals the model's agreement with the integrator leaves at the truth);
- with ``--couplings``, the truth's balance elasticities of the strongest entry of each line to each true source
  (no goal: why a correction of the first order by a ratio per line does not converge).

Exit status 1 where a goal fails, 2 where the identification's modules are missing. ``--make-only`` stops after
the campaign; ``--reuse`` identifies the campaign an earlier run left in ``--keep DIR``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: The goals of the issue (section 5).
AMPLITUDE_GOAL = 0.05
SIGMA_GOAL = 3.0
HONEST_GOAL = 0.10
STATIC_GOAL = 0.05
DYNAMIC_GOAL = 0.10
INVENTED_GOAL = 0.2
PREDICTION_GOAL = 0.15
WALL_GOAL_S = 300.0
#: The campaign's integrator step [s] (with converged ball solves): the records within about 1e-4 of the
#: model's steady state on their strong lines, as closely as 1 % noise over 3 s measures them (make_campaign's
#: ``inner_solves``; the simulator's defaults leave them about 1e-3 off, 8-12 standard uncertainties).
CAMPAIGN_DT = 2.5e-5
#: A line is compared on the channels where its amplitude is at least this share of its strongest channel's.
LINE_SHARE = 0.1
SURFACES = ("inner_radial", "outer_radial")
#: The imbalances (wheel keys), the sources besides the waviness.
IMBALANCES = ("static_imbalance", "dynamic_imbalance")


class Goals:
    """The figures printed, and whether each met its goal."""

    def __init__(self):
        self.failed: list[str] = []

    def check(self, label: str, value: float, ok: bool, goal: str) -> None:
        """Print ``label`` = its value, the goal and PASS / FAIL."""
        verdict = "PASS" if ok else "FAIL"
        if not ok:
            self.failed.append(label)
        print(f"  {label:<52s} {value:>10.4g}   goal {goal:<12s} {verdict}")


def _folder_size(folder: Path) -> tuple[int, int]:
    files = [p for p in folder.iterdir() if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def make(args, folder: Path):
    """The accuracy campaign in ``folder``: (campaign file, truth, drawing, settling time [s])."""
    from mwa_kernels.identify import ACCURACY_SPEEDS_RPM, example_wheels, make_campaign, settling_time

    truth, drawing = example_wheels()
    started = time.perf_counter()
    settle = settling_time(truth, ACCURACY_SPEEDS_RPM)
    modal = time.perf_counter() - started
    if args.reuse:
        print(f"campaign: {folder / 'campaign.toml'} (made by an earlier run, --reuse)")
        return folder / "campaign.toml", truth, drawing, settle
    started = time.perf_counter()
    path = make_campaign(
        folder,
        truth,
        drawing,
        ACCURACY_SPEEDS_RPM,
        duration_s=args.duration,
        sample_rate_hz=args.rate,
        noise=args.noise,
        seed=args.seed,
        settle_s=settle,
        overwrite=True,
        name="issue 22 accuracy campaign",
        dt=args.dt,
        inner_solves=args.inner_solves,
    )
    wall = time.perf_counter() - started
    n, size = _folder_size(folder)
    print(
        f"campaign: {len(ACCURACY_SPEEDS_RPM)} speeds {ACCURACY_SPEEDS_RPM[0]:g}-{ACCURACY_SPEEDS_RPM[-1]:g} rpm, "
        f"{args.duration:g} s at {args.rate:g} Hz, {100 * args.noise:g} % noise, seed {args.seed}: {path}"
    )
    print(
        f"  settling {settle:.2f} s (4 decay times of the slowest mode; modal analysis {modal:.1f} s); "
        f"make_campaign {wall:.1f} s (one simulate batch of {len(ACCURACY_SPEEDS_RPM)} configurations x "
        f"{settle + args.duration:.2f} s, and the writing); {n} files, {size / 1e6:.2f} MB"
    )
    return path, truth, drawing, settle


def _true_harmonics(truth):
    return {f"{s}_{h.order}": h.amplitude for s in SURFACES for h in getattr(truth.waviness, s)}


def amplitudes(goals: Goals, report, truth, identified) -> None:
    """Each true amplitude against its estimate; the imbalances, the preload; the invented orders."""
    labels = [str(x) for x in report.parameter.values]
    est, sig, seen = report.estimate.values, report.standard_uncertainty.values, report.observable.values
    unobservable = str(report.attrs.get("unobservable", ""))
    true = _true_harmonics(truth)
    print("waviness amplitudes (truth -> estimate, um):")
    for label, a in true.items():
        if label not in labels or not seen[labels.index(label)]:
            named = label.rsplit("_", 1)[1] in unobservable and label.rsplit("_", 1)[0] in unobservable
            print(f"  {label}: {a * 1e6:.4f} um not identified" + (f" (reported: {unobservable})" if named else ""))
            goals.failed.append(f"{label} not identified")
            continue
        k = labels.index(label)
        print(f"  {label}: {a * 1e6:.4f} -> {est[k] * 1e6:.4f} +- {sig[k] * 1e6:.4f}")
        goals.check(
            f"{label} |error| / amplitude", abs(est[k] - a) / a, abs(est[k] - a) <= AMPLITUDE_GOAL * a, "<= 0.05"
        )
        goals.check(
            f"{label} |error| / uncertainty", abs(est[k] - a) / sig[k], abs(est[k] - a) <= SIGMA_GOAL * sig[k], "<= 3"
        )
        goals.check(f"{label} uncertainty / amplitude", sig[k] / a, sig[k] < HONEST_GOAL * a, "< 0.1")
    print("imbalance and preload:")
    for label, value, goal in (
        ("static_imbalance", truth.wheel.static_imbalance, STATIC_GOAL),
        ("dynamic_imbalance", truth.wheel.dynamic_imbalance, DYNAMIC_GOAL),
    ):
        if label not in labels:
            goals.failed.append(f"{label} not identified")
            print(f"  {label}: not identified")
            continue
        k = labels.index(label)
        print(f"  {label}: {value:.4g} -> {est[k]:.4g} +- {sig[k]:.2g} (SI)")
        goals.check(
            f"{label} |error| / truth", abs(est[k] - value) / value, abs(est[k] - value) <= goal * value, f"<= {goal:g}"
        )
    if "preload" in labels:
        k = labels.index("preload")
        print(
            f"  preload: {truth.operation.preload:.4g} N -> {est[k]:.4g} +- {sig[k]:.2g} N "
            f"(error {100 * (est[k] / truth.operation.preload - 1):+.2f} %; no goal)"
        )
    invented = {
        f"{s}_{h.order}": h.amplitude
        for s in SURFACES
        for h in getattr(identified.waviness, s)
        if f"{s}_{h.order}" not in true and h.amplitude > 0
    }
    largest = max(invented.values(), default=0.0)
    which = max(invented, key=invented.get) if invented else "none"
    limit = INVENTED_GOAL * min(true.values())
    print(f"invented orders in the identified wheel: {len(invented)} ({', '.join(invented) or 'none'})")
    goals.check(f"largest invented amplitude [um] ({which})", largest * 1e6, largest <= limit, f"<= {limit * 1e6:.3g}")


def _truth_lines(truth, speeds, settle, args):
    """(the integrator's lines of the truth at ``speeds``, run as the campaign was (``--dt``, ``--inner-solves``):
    (config, peak, channel) amplitudes, the simulation)."""
    from mwa_kernels.dynamics import simulate
    from mwa_kernels.spectra import fit_lines, wheel_line_catalogue
    from mwa_kernels.system import INTERFACE_CHANNELS

    ds = simulate(
        truth,
        speed_rpm=speeds,
        t_end=settle + args.duration,
        dt=args.dt,
        sample_rate=args.rate,
        inner_solves=args.inner_solves,
    )
    kept = ds.channels.sel(channel=list(INTERFACE_CHANNELS)).isel(time=slice(int(round(settle * args.rate)), None))
    catalogue = wheel_line_catalogue(
        [truth.with_values("operation", speed_rpm=float(v)) for v in speeds], inner_orders=30, outer_orders=30
    )
    frequency = catalogue.line_frequency.where(catalogue.line_possible)
    fit = fit_lines(kept, frequency.assign_coords(config=kept.config.values))
    return fit.line_amplitude.transpose("config", "peak", "channel"), ds


def predictions(goals: Goals, truth, identified, speeds, settle, args) -> None:
    """The lines at the untested ``speeds``: integrator (truth) against the identified wheel's first order
    and harmonic balance."""
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import first_order_gains, harmonic_balance, steady_lines, wheel_first_order_lines
    from mwa_kernels.system import INTERFACE_CHANNELS

    started = time.perf_counter()
    measured, _ = _truth_lines(truth, speeds, settle, args)
    orders = sorted({h.order for s in SURFACES for h in getattr(identified.waviness, s)} | {1})
    truth_orders = sorted({h.order for s in SURFACES for h in getattr(truth.waviness, s)})
    # the truth's own first-order lines name the lines its sources make (the ones compared)
    own = wheel_first_order_lines(
        truth,
        first_order_gains(
            truth, speeds, surfaces=SURFACES, orders=truth_orders, channels=list(INTERFACE_CHANNELS), lines=["Omega"]
        ),
    )
    names = [str(p) for p in own.peak.values if np.isfinite(own.sel(peak=p).values).all()]
    first = np.abs(
        wheel_first_order_lines(
            identified,
            first_order_gains(
                identified, speeds, surfaces=SURFACES, orders=orders, channels=list(INTERFACE_CHANNELS), lines=["Omega"]
            ),
        )
    )
    plist = [identified.with_values("operation", speed_rpm=float(v)) for v in speeds]
    balance = steady_lines(
        harmonic_balance(plist, speed_rpm=speeds), wheel_line_catalogue(plist, inner_orders=30, outer_orders=30)
    )
    balance = balance.peak_amplitude.sel(channel=list(INTERFACE_CHANNELS))
    print(
        f"lines at speeds not in the campaign ({', '.join(f'{v:g}' for v in speeds)} rpm; {time.perf_counter() - started:.0f} s):"
    )
    for method, predicted in (("first order", first), ("harmonic balance", balance)):
        worst, where = 0.0, ""
        for i, v in enumerate(speeds):
            for name in names:
                if name not in measured.peak.values or name not in predicted.peak.values:
                    continue
                m = measured.sel(peak=name).values[i]
                p = predicted.sel(peak=name).values[i]
                for j, c in enumerate(INTERFACE_CHANNELS):
                    if not m[j] >= LINE_SHARE * np.nanmax(m):
                        continue
                    err = abs(p[j] - m[j]) / m[j] if np.isfinite(p[j]) else math.inf
                    if err > worst:
                        worst, where = err, f"{name} {c} at {v:g} rpm: {m[j]:.4g} -> {p[j]:.4g}"
                    if args.verbose:
                        print(
                            f"    {method:16s} {v:6g} rpm {name:12s} {c:13s} {m[j]:10.4g} {p[j]:10.4g} {100 * err:6.2f} %"
                        )
        goals.check(f"{method}: largest line error", worst, worst <= PREDICTION_GOAL, "<= 0.15")
        print(f"    (the worst: {where})")


def model_floor(lines, truth, top: int = 5) -> None:
    """How closely the model itself reproduces the campaign: the truth's own harmonic balance at each record's
    estimated speed against the measured amplitudes, (|measured| - |balance|) / standard uncertainty on
    every entry above its floor: the residuals a fit that recovered the truth exactly would leave. Where they
    are many standard uncertainties, "the truth within 3 reported standard uncertainties" asks the model and
    the integrator that made the records to agree better than the records' noise (a fit can only lower its
    chi^2 below this by moving off the truth)."""
    from mwa_kernels.identify._unknowns import ABOVE_FLOOR
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import harmonic_balance, steady_lines

    started = time.perf_counter()
    speeds = np.asarray(lines.speed_rpm.values, float)
    plist = [truth.with_values("operation", speed_rpm=float(v)) for v in speeds]
    balance = steady_lines(
        harmonic_balance(plist, speed_rpm=speeds), wheel_line_catalogue(plist, inner_orders=30, outer_orders=30)
    )
    names = [str(n) for n in lines.peak.values if n in balance.peak.values]
    channels = [str(c) for c in lines.channel.values]
    dims = ("config", "peak", "channel")
    measured = lines.peak_amplitude.sel(peak=names).transpose(*dims).values
    sigma = lines.peak_amplitude_uncertainty.sel(peak=names).transpose(*dims).values
    above = lines.peak_above_floor.sel(peak=names).transpose(*dims).values >= ABOVE_FLOOR
    model = balance.peak_amplitude.sel(peak=names, channel=channels).transpose(*dims).values
    use = above & np.isfinite(model) & np.isfinite(measured) & (sigma > 0)
    z = np.where(use, (measured - model) / np.where(use, sigma, 1), 0.0)
    print(
        f"the model's own floor (the truth's harmonic balance against the campaign, {time.perf_counter() - started:.0f} s): "
        f"rms {np.sqrt(np.mean(z[use] ** 2)):.2f} standard uncertainties over {int(use.sum())} entries above their floor"
    )
    for i in np.argsort(-np.abs(z), axis=None)[:top]:
        r, k, c = np.unravel_index(i, z.shape)
        share = (measured[r, k, c] - model[r, k, c]) / model[r, k, c] if model[r, k, c] > 0 else math.inf
        print(
            f"    {names[k]:12s} {channels[c]:13s} at {speeds[r]:6.0f} rpm: {z[r, k, c]:+7.1f} "
            f"({100 * share:+.3f} % of {model[r, k, c]:.4g})"
        )


def couplings(lines, truth, top: int = 6, step: float = 1e-3) -> None:
    """How the truth's harmonic balance couples its sources: the elasticity d ln|line| / d ln a of the
    ``top`` strongest measured entries (line, channel, record; one per line) to each
    true waviness amplitude and imbalance, by a forward difference of ``step`` from the truth's balance
    (warm-started, harmonic_balance's ``start``). The first order makes a line proportional to its own
    sources and blind to the others; where an entry moves with another source, or with its own by more or
    less than 1, a correction of the first order by a ratio per line cannot follow a fit."""
    import dataclasses

    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import harmonic_balance, steady_lines

    started = time.perf_counter()
    strength = (lines.peak_amplitude / lines.peak_amplitude_uncertainty).transpose("config", "peak", "channel")
    values = np.nan_to_num(strength.values)
    chosen, seen = [], set()
    for i in np.argsort(-values, axis=None):
        r, k, c = np.unravel_index(i, values.shape)
        if k not in seen:
            seen.add(k)
            chosen.append((int(r), str(lines.peak.values[k]), str(lines.channel.values[c])))
        if len(chosen) == top:
            break
    records = sorted({r for r, _, _ in chosen})
    speeds = np.asarray(lines.speed_rpm.values, float)[records]

    def scaled(label):
        if label in IMBALANCES:
            return truth.replace(
                wheel=dataclasses.replace(truth.wheel, **{label: getattr(truth.wheel, label) * (1 + step)})
            )
        surface, order = label.rsplit("_", 1)
        harmonics = tuple(
            dataclasses.replace(h, amplitude=h.amplitude * (1 + step)) if h.order == int(order) else h
            for h in getattr(truth.waviness, surface)
        )
        return truth.replace(waviness=truth.waviness.with_surfaces(**{surface: harmonics}))

    labels = list(_true_harmonics(truth)) + list(IMBALANCES)
    wheels = [truth] + [scaled(label) for label in labels]
    plist = [w.with_values("operation", speed_rpm=float(v)) for w in wheels for v in speeds]
    catalogue = wheel_line_catalogue(plist, inner_orders=30, outer_orders=30)
    base = harmonic_balance(plist[: len(records)])
    start = dataclasses.replace(base, dofs=np.tile(base.dofs, (len(wheels), 1, 1)))
    state = harmonic_balance(plist, start=start)
    amplitude = steady_lines(state, catalogue).peak_amplitude
    print(
        f"couplings of the truth's harmonic balance (d ln|line| / d ln a, {time.perf_counter() - started:.0f} s; "
        "the first order: 1 on a line's own sources, 0 on the others):"
    )
    print("    " + " " * 38 + " ".join(f"{label[:15]:>15s}" for label in labels))
    for r, peak, channel in chosen:
        at = records.index(r)
        a0 = float(amplitude.sel(peak=peak, channel=channel).values[at])
        moved = [
            (float(amplitude.sel(peak=peak, channel=channel).values[(1 + j) * len(records) + at]) / a0 - 1) / step
            for j in range(len(labels))
        ]
        print(f"    {peak:12s} {channel:13s} at {speeds[at]:6.0f} rpm " + " ".join(f"{m:15.3f}" for m in moved))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", type=Path, help="make the campaign in this folder and keep it")
    ap.add_argument("--make-only", action="store_true", help="only make the campaign (and time it)")
    ap.add_argument("--reuse", action="store_true", help="use the campaign an earlier run left in --keep DIR")
    ap.add_argument("--predict", default="2000,3300,4500", help="speeds not in the campaign [rpm], comma-separated")
    ap.add_argument("--seed", type=int, default=0, help="the campaign's seed")
    ap.add_argument("--duration", type=float, default=3.0, help="record length [s]")
    ap.add_argument("--rate", type=float, default=5000.0, help="sample rate [Hz]")
    ap.add_argument("--noise", type=float, default=0.01, help="noise, fraction of each channel's AC RMS")
    ap.add_argument("--dt", type=float, default=CAMPAIGN_DT, help="the integrator's step [s] for the campaign")
    ap.add_argument(
        "--inner-solves",
        default="converged",
        choices=("converged", "one-step"),
        help="the integrator's ball and film solves for the campaign",
    )
    ap.add_argument("--verbose", action="store_true", help="print every line compared")
    ap.add_argument(
        "--model-floor",
        action="store_true",
        help="also print how closely the truth's own harmonic balance reproduces the campaign (about a minute)",
    )
    ap.add_argument(
        "--couplings",
        action="store_true",
        help="also print how the truth's harmonic balance couples its sources on the strongest lines (minutes)",
    )
    args = ap.parse_args(argv)
    if args.reuse and not (args.keep and (args.keep / "campaign.toml").is_file()):
        ap.error("--reuse needs --keep DIR holding a campaign.toml")
    from mwa_kernels._runtime import ensure_runtime

    ensure_runtime()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        path, truth, drawing, settle = make(args, folder)
        if args.make_only:
            return 0
        try:
            from mwa_kernels.identify import identify_wheel, measured_lines, read_campaign
        except ImportError as exc:
            print(f"the identification is not available: {exc}")
            return 2
        goals = Goals()
        started = time.perf_counter()
        campaign = read_campaign(path)
        read = time.perf_counter() - started
        lines = measured_lines(campaign)
        measured = time.perf_counter() - started - read
        identification = identify_wheel(lines, campaign.params)
        wall = time.perf_counter() - started
        print(
            f"identification: read_campaign {read:.1f} s, measured_lines {measured:.1f} s, identify_wheel "
            f"{wall - read - measured:.1f} s"
        )
        for key in ("preload", "refinement", "uncertainty_scaled"):
            print(f"  [{key}] {identification.dataset.attrs[key]}")
        goals.check("identification wall time [s]", wall, wall < WALL_GOAL_S, "< 300")
        amplitudes(goals, identification.dataset, truth, identification.parameters)
        if args.model_floor:
            model_floor(lines, truth)
        if args.couplings:
            couplings(lines, truth)
        predictions(goals, truth, identification.parameters, [float(v) for v in args.predict.split(",")], settle, args)
    print("all goals met" if not goals.failed else f"{len(goals.failed)} goal(s) not met: {'; '.join(goals.failed)}")
    return 1 if goals.failed else 0


if __name__ == "__main__":
    sys.exit(main())

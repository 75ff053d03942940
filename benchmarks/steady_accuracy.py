"""Harmonic balance against the time integrator, line by line (mwa_kernels/steady).

Runs the paper's 5000 rpm case in both formulations and both waviness phase conventions, and random
wheels (12-24 radial harmonics per race, orders 1-30, amplitudes up to 0.3 um, 1000-5000 rpm, random
formulation and convention), through ``simulate`` (settle, then a window that separates the lines,
``analyse_lines`` with the natural-frequency lines absorbing what is left of the start transient) and
through ``harmonic_balance``. Compares every line at least 20 dB above the nonlinear run's floor and
separable; writes the table and the integrator's line amplitudes (the reference of
tests/test_steady_accuracy.py) to a JSON file.

    python benchmarks/steady_accuracy.py --random 8 --output tests/steady_reference.json
    python benchmarks/steady_accuracy.py --random 32 --settle 4 --window 8 --dt 2.5e-5 \
        --inner-solves converged --output benchmarks/steady_accuracy_long.json   (~28 min)
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def random_wheels(count: int, seed: int):
    """``count`` random wheels (module docstring)."""
    from mwa_kernels import Parameters
    from mwa_kernels._params import Harmonic, Waviness

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        surfaces = {}
        for surface in ("inner_radial", "outer_radial"):
            k = int(rng.integers(12, 25))
            orders = np.sort(rng.choice(np.arange(1, 31), k, replace=False))
            surfaces[surface] = tuple(
                Harmonic(int(n), float(rng.uniform(0, 3e-7)), float(rng.uniform(0, 2 * np.pi))) for n in orders
            )
        p = Parameters.paper().replace(waviness=Waviness(**surfaces))
        p = p.with_values("operation", speed_rpm=float(rng.uniform(1000, 5000)))
        p = p.with_values(
            "model",
            formulation=str(rng.choice(["consistent", "paper"])),
            waviness_phase=str(rng.choice(["paper", "geometric"])),
        )
        out.append(p)
    return out


def paper_cases():
    from mwa_kernels import Parameters

    p = Parameters.paper().with_values("operation", speed_rpm=5000.0)
    return [
        p.with_values("model", formulation=f, waviness_phase=w)
        for f in ("consistent", "paper")
        for w in ("paper", "geometric")
    ]


#: Catalogue orders of the comparison: every waviness order's first-order line is catalogued, so that
#: the integrator's line fit does not leave a strong line out to leak into a neighbour.
ORDERS = 31


def catalogue(params, natural=None):
    from mwa_kernels.spectra import wheel_line_catalogue

    return wheel_line_catalogue(params, inner_orders=ORDERS, outer_orders=ORDERS, natural_hz=natural)


def integrator_lines(params, settle: float, window: float, dt: float = 5e-5, inner_solves: str = "one-step"):
    """analyse_lines of a simulate() run: (amplitude, phase, above floor, separable) (config, peak, channel)."""
    from mwa_kernels.dynamics import simulate
    from mwa_kernels.spectra import analyse_lines
    from mwa_kernels.study._run import _natural_frequencies

    speeds = np.array([p.operation.speed_rpm for p in params])
    natural = _natural_frequencies(params, speeds, 8)
    lines = catalogue(params, natural)
    response = simulate(params, t_end=settle + window, sample_rate=5000.0, dt=dt, inner_solves=inner_solves)
    settled = response.channels.sel(time=slice(settle - 1e-12, None))
    out = analyse_lines(settled, lines.assign_coords(config=response.config.values), max_frequency_hz=1000.0)
    return out, response.status.values


def compare(params, settle: float, window: float, dt: float = 5e-5, inner_solves: str = "one-step", **hb):
    from mwa_kernels.steady import harmonic_balance, steady_lines

    ref, sim_status = integrator_lines(params, settle, window, dt, inner_solves)
    lines = catalogue(params)
    started = time.perf_counter()
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order")], axis=1)
    asked = (
        np.isin(lines.peak_kind.values, ("natural", "extra"), invert=True)
        & (lines.peak_spin_order.values == 0)
        & np.isfinite(lines.line_frequency.values).any(axis=0)
    )
    state = harmonic_balance(params, lattice=lattice[asked], **hb)
    wall_hb = time.perf_counter() - started
    mine = steady_lines(state, lines, max_frequency_hz=1000.0)
    names = [str(x) for x in ref.peak.values]
    kinematic = np.isin(ref.peak.values, mine.peak.values)
    ref_k = ref.sel(peak=ref.peak.values[kinematic])
    strong = (
        (ref_k.peak_above_floor.values >= 10)
        & ref_k.peak_separable.values[..., None]
        & np.isfinite(mine.peak_amplitude.values)
    )
    ratio = mine.peak_amplitude.values / ref_k.peak_amplitude.values
    phase = np.angle(np.exp(1j * (mine.peak_phase.values - ref_k.peak_phase.values)))
    return dict(
        ref=ref_k,
        mine=mine,
        strong=strong,
        ratio=ratio,
        phase=phase,
        state=state,
        wall_hb=wall_hb,
        sim_status=sim_status,
        names=[n for n, k in zip(names, kinematic) if k],
    )


def summary(record: dict) -> None:
    """Print the share of the compared lines within 0.5 % of the integrator, by height above its floor."""
    compared = [line for case in record["cases"] for line in case["lines"] if line["deviation"] is not None]
    above = np.array([line["above_floor"] for line in compared])
    deviation = np.abs([line["deviation"] for line in compared])
    for low, high in ((10, 100), (100, 1000), (1000, 1e4), (1e4, np.inf), (10, np.inf), (1000, np.inf)):
        band = (above >= low) & (above < high)
        if band.any():
            print(
                f"lines {20 * np.log10(low):.0f}-{20 * np.log10(high):.0f} dB above the integrator's floor: "
                f"{band.sum()}, within 0.5 %: {np.mean(deviation[band] < 5e-3):.4f}, largest {deviation[band].max():.2e}"
            )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=8, help="random wheels (default 8)")
    ap.add_argument("--seed", type=int, default=2017)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--no-paper", action="store_true")
    ap.add_argument("--dt", type=float, default=5e-5, help="integrator step [s]")
    ap.add_argument("--inner-solves", default="one-step", choices=("one-step", "converged"))
    ap.add_argument("--harmonics", type=int, default=0, help="the harmonic balance's H (0: its default)")
    ap.add_argument("--output", default=None)
    args = ap.parse_args(argv)
    from mwa_kernels.system import CHANNELS

    params = ([] if args.no_paper else paper_cases()) + random_wheels(args.random, args.seed)
    r = compare(params, args.settle, args.window, args.dt, args.inner_solves, harmonics=args.harmonics or None)
    record = {
        "settle_s": args.settle,
        "window_s": args.window,
        "seed": args.seed,
        "dt_s": args.dt,
        "inner_solves": args.inner_solves,
        "cases": [],
    }
    print(
        f"harmonic balance: {r['wall_hb']:.1f} s for {len(params)} wheels; H = {r['state'].harmonics}, "
        f"N = {r['state'].grid}"
    )
    for c, p in enumerate(params):
        s = r["strong"][c]
        dev = np.abs(r["ratio"][c][s] - 1)
        label = (
            f"{'paper case' if c < 4 and not args.no_paper else 'random'} {p.model.formulation}/"
            f"{p.model.waviness_phase} {p.operation.speed_rpm:.0f} rpm"
        )
        worst = np.unravel_index(np.argmax(np.where(s, np.abs(r["ratio"][c] - 1), -1)), s.shape) if s.any() else None
        print(
            f"{label}: status sim {r['sim_status'][c]} hb {r['state'].status[c]} it {r['state'].iterations[c]}, "
            f"{s.sum()} line-channels >= 20 dB, max |HB/sim - 1| = {dev.max() if dev.size else np.nan:.2e}"
            + (f" ({r['names'][worst[0]]} {CHANNELS[worst[1]]})" if worst else "")
            + f", max |phase diff| = {np.abs(r['phase'][c][s]).max() if s.any() else np.nan:.2e} rad"
        )
        case = {
            "label": label,
            "formulation": p.model.formulation,
            "waviness_phase": p.model.waviness_phase,
            "speed_rpm": p.operation.speed_rpm,
            "max_deviation": float(dev.max()) if dev.size else None,
            "lines": [],
        }
        if c >= (0 if args.no_paper else 4):
            case["waviness"] = {
                sf: [[h.order, h.amplitude, h.phase] for h in getattr(p.waviness, sf)]
                for sf in ("inner_radial", "outer_radial")
            }
        for k, ch in zip(*np.nonzero(s)):
            case["lines"].append(
                {
                    "peak": r["names"][k],
                    "channel": CHANNELS[ch],
                    "integrator": float(r["ref"].peak_amplitude.values[c, k, ch]),
                    "integrator_phase": float(r["ref"].peak_phase.values[c, k, ch]),
                    "above_floor": float(r["ref"].peak_above_floor.values[c, k, ch]),
                    "hb": float(r["mine"].peak_amplitude.values[c, k, ch]),
                    "deviation": float(r["ratio"][c, k, ch] - 1),
                }
            )
        record["cases"].append(case)
    summary(record)
    if args.output:
        with open(args.output, "w") as fh:
            json.dump(record, fh, indent=1)
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()

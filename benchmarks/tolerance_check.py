"""An independent check of a tolerance answer: fresh wheels drawn at the reported tolerances, their lines
by the first-order study path and by the harmonic balance, and the exceedance counted again.

    python benchmarks/tolerance_check.py studies/tolerance_paper_wheel.toml datasets/tolerance_paper_wheel.nc \
        --wheels 2000 --seed 99 --hb-nearest 8 --hb-random 8 --output benchmarks/tolerance_check.json

Independent of the design (mwa_kernels.tolerance) in every step it can be: its own random draw (another
seed, numpy's default generator, not draw_units), one Parameters per wheel and speed, the lines through
``steady.first_order_study_lines`` on the wheel's own line catalogue (``spectra.wheel_line_catalogue``,
every order to 2 N_b + 7, no frequency cut: every line its sources can make), and the requirement's lines
taken from the catalogue by name (the result's coverage) or, for the harmonic balance, every catalogue
line of the wheel's sources but those the requirement excludes. The harmonic balance (all lines, the
second-order ones included, which the first order does not compute) runs on the wheels the first order
puts nearest the limit (those decide the exceedance) and on random wheels. Prints P(exceed) with its
Wilson interval against 1 - p, and the HB / first-order margin ratios.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import time

import numpy as np


def _draw(spec, tolerances: dict, n: int, seed: int):
    """Per wheel: surface -> [(order, amplitude [m], phase [rad])], drawn as the study says."""
    rng = np.random.default_rng(seed)
    wheels = []
    for _ in range(n):
        surfaces: dict = {}
        for v in spec.variables:
            orders = np.arange(v.orders[0], v.orders[1] + 1)
            if v.count is not None:
                orders = np.sort(rng.choice(orders, v.count, replace=False))
            unit = rng.uniform(0.0, 1.0, orders.size) if v.draw == "uniform" else np.ones(orders.size)
            phase = rng.uniform(0.0, 2 * np.pi, orders.size)
            surfaces.setdefault(v.surface, []).extend(
                (int(o), float(tolerances[v.name] * u), float(f)) for o, u, f in zip(orders, unit, phase)
            )
        wheels.append(surfaces)
    return wheels


def _params(base, surfaces, speed):
    import dataclasses

    from mwa_kernels._params import Harmonic

    waviness = dataclasses.replace(base.waviness, **{s: tuple(Harmonic(*h) for h in hs) for s, hs in surfaces.items()})
    return base.replace(waviness=waviness).with_values("operation", speed_rpm=float(speed))


def _requirement_amplitudes(lines_ds, requirement, covered, component):
    """(config,) the largest line of a requirement per configuration [N or N m] (NaN lines left out)."""
    from mwa_kernels.tolerance import COMBINED_CHANNELS, semi_major

    names = [str(p) for p in lines_ds.peak.values]
    if covered is None:  # every line the sources can make, but the excluded ones
        covered = [n for n in names if not any(fnmatch.fnmatch(n, x) for x in requirement["exclude"] or [])]
    take = [n for n in names if n in set(covered)]
    z = (lines_ds.peak_amplitude * np.exp(1j * lines_ds.peak_phase)).sel(peak=take)
    pair = COMBINED_CHANNELS.get(requirement["channel"])
    if pair:
        a = semi_major(z.sel(channel=pair[0]).values, z.sel(channel=pair[1]).values)
    else:
        a = np.abs(z.sel(channel=requirement["channel"]).values)
    if component is not None:
        f = lines_ds.line_frequency.sel(peak=take).transpose("config", "peak").values
        a = np.where((f >= component[0]) & (f <= component[1]), a, np.nan)
    return np.nanmax(np.where(np.isfinite(a), a, -np.inf), axis=1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study")
    ap.add_argument("result", help="the tolerance result (mwa tolerance -o OUT.nc)")
    ap.add_argument("--wheels", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=99)
    ap.add_argument("--hb-nearest", type=int, default=8, help="harmonic balance on the wheels nearest the limit")
    ap.add_argument("--hb-random", type=int, default=8, help="and on this many random wheels")
    ap.add_argument("--output", default=None, help="JSON file for the figures")
    ap.add_argument(
        "--at", default=None, help="check other tolerances than the answer: NAME=METRES,... (the result's variables)"
    )
    args = ap.parse_args(argv)

    from mwa_kernels.io import read_dataset
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import first_order_study_lines, harmonic_balance, steady_lines
    from mwa_kernels.study._sensitivity import tolerance_statistics
    from mwa_kernels.tolerance import ToleranceResult, load_tolerance_study

    spec = load_tolerance_study(args.study)
    result = ToleranceResult(read_dataset(args.result))
    tolerances = result.answer()
    if args.at:
        given = dict(item.split("=") for item in args.at.split(","))
        unknown = set(given) - set(tolerances)
        if unknown:
            raise SystemExit(f"--at names {sorted(unknown)}: the result's variables are {sorted(tolerances)}")
        tolerances.update({k: float(v) for k, v in given.items()})
    requirements = json.loads(result.dataset.attrs["requirement"])
    coverage = {c["requirement"]: c["lines"] for c in json.loads(result.dataset.attrs["coverage"])}
    base = spec.study.base
    top = 2 * base.bearing.n_balls + 7  # every first-order line of orders up to 30 and their neighbours
    wheels = _draw(spec, tolerances, args.wheels, args.seed)
    speeds = sorted({s for r in requirements for s in r["speeds_rpm"]})
    started = time.perf_counter()
    margin = np.zeros(args.wheels)
    for speed in speeds:
        params = [_params(base, w, speed) for w in wheels]
        lines = wheel_line_catalogue(params, inner_orders=top, outer_orders=top)
        out, status, _ = first_order_study_lines(params, lines)
        assert (status == 0).all()
        out = out.assign(line_frequency=lines.line_frequency)
        for k, r in enumerate(requirements):
            if speed in r["speeds_rpm"]:
                a = _requirement_amplitudes(out, r, coverage[k], r.get("frequency_hz"))
                margin = np.maximum(margin, a / r["limit"])
    first_order_s = time.perf_counter() - started
    count = int(np.count_nonzero(margin > 1.0))
    stats = tolerance_statistics(margin, percentiles=(50,), limit=1.0, confidence=spec.confidence)["exceedance"]
    allowed = 1 - spec.probability
    print(f"answer: {', '.join(f'{k} {v * 1e9:.4g} nm' for k, v in tolerances.items())}")
    print(
        f"first order, {args.wheels} fresh wheels (seed {args.seed}): {count} exceed, P(exceed) {count / args.wheels:.4g} "
        f"(Wilson {spec.confidence:.0%}: {stats['lower']:.4g} - {stats['upper']:.4g}) against 1 - p = {allowed:.3g} "
        f"({first_order_s:.1f} s)"
    )
    rng = np.random.default_rng(args.seed + 1)
    nearest = list(np.argsort(np.abs(margin - 1.0), kind="stable")[: args.hb_nearest])
    others = [w for w in rng.permutation(args.wheels) if w not in nearest][: args.hb_random]
    record = {
        "tolerances_m": tolerances,
        "wheels": args.wheels,
        "seed": args.seed,
        "first_order_exceed": count,
        "first_order_probability": count / args.wheels,
        "wilson": [stats["lower"], stats["upper"]],
        "allowed": allowed,
    }
    for label, chosen in (("nearest", nearest), ("random", others)):
        if not chosen:
            continue
        started = time.perf_counter()
        hb_margin, hb_every = np.zeros(len(chosen)), np.zeros(len(chosen))
        failed = np.zeros(len(chosen), bool)
        for speed in speeds:
            params = [_params(base, wheels[w], speed) for w in chosen]
            lines = wheel_line_catalogue(params, inner_orders=top, outer_orders=top)
            state = harmonic_balance(
                params, lattice=np.stack([lines[f"peak_{k}_order"].values for k in ("cage", "outer", "spin")], axis=1)
            )
            failed |= np.asarray(state.status) != 0
            out = steady_lines(state, lines).assign(line_frequency=lines.line_frequency)
            for k, r in enumerate(requirements):
                if speed in r["speeds_rpm"]:
                    a = _requirement_amplitudes(out, r, coverage[k], r.get("frequency_hz"))
                    hb_margin = np.maximum(hb_margin, a / r["limit"])
                    a = _requirement_amplitudes(out, r, None, r.get("frequency_hz"))
                    hb_every = np.maximum(hb_every, a / r["limit"])
        ratio = hb_margin[~failed] / margin[np.array(chosen)][~failed]
        print(
            f"harmonic balance, {len(chosen)} {label} wheels (every line of their sources, second order "
            f"included; {time.perf_counter() - started:.0f} s): HB / first-order margin median {np.median(ratio):.4f}, "
            f"range {ratio.min():.4f} - {ratio.max():.4f}; {int(np.count_nonzero(hb_margin[~failed] > 1))} exceed "
            f"under the HB, {int(np.count_nonzero(margin[np.array(chosen)] > 1))} under the first order"
            + (f"; {int(failed.sum())} did not converge" if failed.any() else "")
            + f"; over every line of their sources (second-order ones too) the largest margin is "
            f"{hb_every[~failed].max():.4g}, {int(np.count_nonzero(hb_every[~failed] > 1))} exceed"
        )
        record[f"hb_{label}"] = {
            "wheels": len(chosen),
            "failed": int(failed.sum()),
            "ratio_median": float(np.median(ratio)),
            "ratio_min": float(ratio.min()),
            "ratio_max": float(ratio.max()),
            "exceed_hb": int(np.count_nonzero(hb_margin[~failed] > 1)),
            "exceed_first_order": int(np.count_nonzero(margin[np.array(chosen)] > 1)),
            "every_line_margin_max": float(hb_every[~failed].max()),
            "every_line_exceed": int(np.count_nonzero(hb_every[~failed] > 1)),
        }
    if args.output:
        with open(args.output, "w") as fh:
            json.dump(record, fh, indent=1)


if __name__ == "__main__":
    main()

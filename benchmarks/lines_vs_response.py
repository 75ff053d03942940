"""Wall time per wheel: the study's ``response`` analysis against ``analysis = "lines"`` (harmonic balance and
first order) on the waviness Monte Carlo (studies/waviness_monte_carlo.toml: 1000 wheels at 5000 rpm, 1 s
each), end to end through ``run_study``; and the lines' agreement with the response on the wheels both ran.

    python benchmarks/lines_vs_response.py --response-n 64 --lines-n 1000 --first-order-n 10000

The response runs on --response-n wheels (its per-wheel time extrapolates to the 1000), each lines method on
its own N wheels for the timing and, for the agreement, on the response's wheels (a random design of
another size draws other wheels). Chunks of 64 configurations, FIRST_ORDER_CHUNK for the first order.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
#: Chunk size of the first-order runs (the study key chunk_size; 256 by default).
FIRST_ORDER_CHUNK = 1000


def _spec(analysis: str, n: int, method: str = "harmonic_balance", harmonics: int = 0):
    from mwa_kernels.study import parse_study

    text = (ROOT / "studies" / "waviness_monte_carlo.toml").read_text()
    if analysis == "lines":
        text = text.replace("seed = 2017", 'seed = 2017\nanalysis = "lines"')
        text += f'\n[harmonic_balance]\nmethod = "{method}"\nharmonics = {harmonics}\n'
    # a first-order chunk is array work over its wheels: large chunks keep the per-chunk overhead
    # (catalogue, datasets) small; the response and the harmonic balance fill the cores with 64
    chunk = FIRST_ORDER_CHUNK if method == "first_order" else 64
    return parse_study(text).with_settings(n=n, chunk_size=max(1, min(n, chunk)))


def timed(analysis: str, n: int, **kw):
    from mwa_kernels.study import run_study

    spec = _spec(analysis, n, **kw)
    started = time.perf_counter()
    ds = run_study(spec)
    return ds, time.perf_counter() - started


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--response-n", type=int, default=64)
    ap.add_argument("--lines-n", type=int, default=1000)
    ap.add_argument("--first-order-n", type=int, default=10000)
    ap.add_argument("--harmonics", type=int, default=0, help="[harmonic_balance] harmonics (0: automatic)")
    ap.add_argument("--output", default=None, help="JSON file for the figures")
    args = ap.parse_args(argv)
    from mwa_kernels._runtime import ensure_runtime

    ensure_runtime()
    _, _ = timed("lines", 1, harmonics=args.harmonics)  # compile the kernels outside the timings
    record = {}
    response, t_resp = timed("response", args.response_n)
    record["response"] = {"wheels": args.response_n, "wall_s": t_resp, "per_wheel_s": t_resp / args.response_n}
    print(
        f"response: {args.response_n} wheels in {t_resp:.1f} s, {t_resp / args.response_n:.3f} s per wheel "
        f"(1000 wheels: {1000 * t_resp / args.response_n:.0f} s extrapolated)"
    )
    for method, n in (("harmonic_balance", args.lines_n), ("first_order", args.first_order_n)):
        if n <= 0:
            continue
        from mwa_kernels.steady import _gains

        _gains._GAINS_CACHE.clear()  # end to end: the first-order gains table is part of the timing
        ds, t = timed("lines", n, method=method, harmonics=args.harmonics)
        per = t / n
        # the agreement on the response's own wheels: a random design of another size draws other wheels
        same = (
            ds if n == args.response_n else timed("lines", args.response_n, method=method, harmonics=args.harmonics)[0]
        )
        a = same.peak_amplitude
        r = response.peak_amplitude.sel(peak=a.peak)
        strong = (response.peak_above_floor.sel(peak=a.peak) >= 1000) & response.peak_separable.sel(peak=a.peak)
        dev = np.abs(a / r - 1).where(strong).values
        dev = dev[np.isfinite(dev)]
        record[method] = {
            "wheels": n,
            "wall_s": t,
            "per_wheel_s": per,
            "speedup": record["response"]["per_wheel_s"] / per,
            "wheels_per_s": n / t,
            "converged": int((ds.status.values == 0).sum()),
            "lines_60dB_compared": int(dev.size),
            "median_deviation": float(np.median(dev)) if dev.size else None,
            "p95_deviation": float(np.quantile(dev, 0.95)) if dev.size else None,
            "max_deviation": float(dev.max()) if dev.size else None,
        }
        print(
            f"lines ({method}): {n} wheels in {t:.1f} s ({n / t:.0f} wheels/s), {per:.4f} s per wheel, "
            f"{record[method]['speedup']:.2f}x "
            f"less than the response; {record[method]['converged']} converged; against the response on its "
            f"{args.response_n} wheels, {dev.size} line-channels >= 60 dB above its floor: median |dev| "
            f"{record[method]['median_deviation']:.2e}, 95 % {record[method]['p95_deviation']:.2e}, max "
            f"{record[method]['max_deviation']:.2e} (first order: 0 on the second-order lines)"
        )
    if args.output:
        Path(args.output).write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()

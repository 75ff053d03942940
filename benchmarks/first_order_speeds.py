"""First-order gains over many speeds: the paper's wheel (``Parameters.paper()``) at the 46 speeds of
studies/runup_disturbance.toml (500-5000 rpm), the race surfaces, waviness orders 1-30, in one
``first_order_gains`` call (every speed batched: steady/_first_order.py ``speed_responses``), end to end.

    python benchmarks/first_order_speeds.py [--speeds 500,5000,46] [--orders 30] [--surfaces ...] [--sampling grid]

Prints the wall and CPU time, the configurations (speed x surface x order) per second, and the speeds and
orders it used, and how many (speed, harmonic) pairs the check sent to the full grid; ``--sampling grid``
times the full-grid reference path. The kernels are compiled (a one-order, one-speed table) before the timing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None):
    from mwa_kernels.steady._first_order import RACE_SURFACES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="500,5000,46", help="START,STOP,COUNT [rpm] (numpy.linspace)")
    ap.add_argument("--orders", type=int, default=30, help="waviness orders 1..N")
    ap.add_argument("--surfaces", default=",".join(RACE_SURFACES), help="comma-separated gain surfaces")
    ap.add_argument("--sampling", default="selection", choices=("selection", "grid"), help="torus sampling")
    args = ap.parse_args(argv)
    from mwa_kernels import Parameters
    from mwa_kernels._runtime import ensure_runtime
    from mwa_kernels.steady import first_order_gains

    start, stop, count = args.speeds.split(",")
    speeds = np.linspace(float(start), float(stop), int(count))
    surfaces = tuple(args.surfaces.split(","))
    orders = range(1, args.orders + 1)
    ensure_runtime()
    p = Parameters.paper()
    first_order_gains(p, [speeds[0]], surfaces=surfaces[:1], orders=[2])  # compile outside the timing
    wall, cpu = time.perf_counter(), time.process_time()
    gains = first_order_gains(p, speeds, surfaces=surfaces, orders=orders, sampling=args.sampling)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    configs = speeds.size * len(surfaces) * len(orders)
    print(
        f"first-order gains: {speeds.size} speeds {speeds[0]:g}-{speeds[-1]:g} rpm x {len(surfaces)} surfaces "
        f"({', '.join(surfaces)}) x orders 1-{args.orders} = {configs} configurations, "
        f"{gains.sizes['peak']} lines, {gains.sizes['channel']} channels; sampling {args.sampling}, "
        f"{gains.attrs['harmonics_on_full_grid']} (speed, harmonic) pairs on the full grid"
    )
    print(
        f"wall {wall:.1f} s (CPU {cpu:.1f} s), {configs / wall:.0f} configurations/s, {wall / speeds.size:.2f} s per speed"
    )


if __name__ == "__main__":
    main()

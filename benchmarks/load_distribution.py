"""Benchmark of the batched load distribution (docs/model.md section 4): compile time and wall time of
one kernel launch for batches of configurations, each with its own speed, load, formulation and
waviness (the paper's 0.1 um, orders 1-12, frozen at its own time).

    python benchmarks/load_distribution.py [--sizes 1,100,1000,10000] [--repeat 3]

Prints a table; the compile time is that of the first launch in this process (Taichi's offline
cache makes later processes faster: run twice to see both).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import mwa_kernels as mk


def batch(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    params = [mk.Parameters.paper().with_values("model", formulation=f) for f in rng.choice(["consistent", "paper"], n)]
    loads = np.column_stack(
        [
            rng.uniform(-20, 20, n),
            rng.uniform(-20, 20, n),
            rng.uniform(20, 200, n),
            rng.uniform(-0.1, 0.1, n),
            rng.uniform(-0.1, 0.1, n),
        ]
    )
    return dict(params=params, load=loads, speed_rpm=rng.uniform(0, 5000, n), waviness_time=rng.uniform(0, 0.1, n))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,100,1000,10000")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    start = time.perf_counter()
    mk.solve_load_distribution(speed_rpm=0.0)
    first = time.perf_counter() - start
    info = mk.runtime_info()
    print(f"runtime: arch={info.arch}, precision={info.precision}")
    print(f"first call (Taichi init + kernel compile or cache load + one solve): {first:.2f} s")
    print()
    print("| configurations | solve wall time [s] | per configuration [ms] | converged | Newton iterations (max) |")
    print("|---:|---:|---:|---:|---:|")
    for n in sizes:
        inputs = batch(n)
        params = inputs.pop("params")
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            ds = mk.solve_load_distribution(params, **inputs)
            best = min(best, time.perf_counter() - t0)
        # host-side packing and labelling are part of the call; time the bare kernel too
        print(
            f"| {n} | {best:.4f} | {1e3 * best / n:.3f} | {int((ds.status == 0).sum())}/{n} | "
            f"{int(ds.iterations.max())} |"
        )
    print()
    print("The paper reports 0.577 s for one load-distribution solve (MATLAB, 1.8 GHz laptop).")


if __name__ == "__main__":
    main()

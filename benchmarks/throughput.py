"""Throughput of the batched nonlinear integrator (docs/model.md section 7): simulated configuration-seconds
per wall-clock second for batches of configurations of the full model (both bearings, every ball
re-solved at every right-hand side, f64, the paper's waviness, default step).

    python benchmarks/throughput.py [--sizes 1,64,256,1024,4096] [--t-end 0.05] [--no-ball-share]

The backend and precision are the runtime's (MWA_ARCH=cpu|cuda, MWA_PRECISION=f64|f32); the table says which.

Prints the compile time, a table with the throughput and the cost of one right-hand side, and the
share of the ball solves in it, from the cost's growth with the number of balls (runs with 6 and 12
balls per bearing: cost = fixed + per-ball x N_b).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import mwa_kernels as mk
from mwa_kernels.dynamics import DEFAULT_DT, simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,64,256,1024,4096")
    parser.add_argument("--t-end", type=float, default=0.05, help="simulated time per configuration [s]")
    parser.add_argument("--no-ball-share", action="store_true", help="skip the ball-solve share (two 256-batch runs)")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    start = time.perf_counter()
    simulate(mk.Parameters.paper(), t_end=2 * DEFAULT_DT * 5, sample_rate=1 / (2 * DEFAULT_DT))
    print(
        f"first call (Taichi init, compile or cache load of both kernels, a 10-step run): {time.perf_counter() - start:.2f} s"
    )
    info = mk.runtime_info()
    print(
        f"step {DEFAULT_DT:g} s, RK4 (4 right-hand sides a step), 2 bearings x 12 balls; "
        f"arch {info.arch}, precision {info.precision}"
    )
    print()
    print(
        "| configurations | wall [s] | start-up [s] | integration [s] | config-s / s, end to end "
        "| config-s / s, integration | right-hand side [us, per configuration] |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        speeds = np.linspace(1000.0, 5000.0, n)
        t0 = time.perf_counter()
        ds = simulate(mk.Parameters.paper(), speed_rpm=speeds, t_end=args.t_end, sample_rate=1000.0)
        wall = time.perf_counter() - t0
        integration = ds.attrs["wall_time_integration_s"]
        rhs = 4 * round(args.t_end / DEFAULT_DT) * n
        assert int(ds.status.max()) == 0
        print(
            f"| {n} | {wall:.2f} | {wall - integration:.2f} | {integration:.2f} | {n * args.t_end / wall:.2f} "
            f"| {n * args.t_end / integration:.2f} | {1e6 * integration / rhs:.2f} |"
        )
    print()
    if args.no_ball_share:
        return
    costs = {}
    for n_balls in (6, 12):
        params = mk.Parameters.paper().replace(
            bearing=dataclasses.replace(mk.Parameters.paper().bearing, n_balls=n_balls),
            waviness=mk.Waviness.paper_case(n_balls=n_balls),
        )
        ds = simulate([params] * 256, t_end=args.t_end, sample_rate=1000.0)
        costs[n_balls] = ds.attrs["wall_time_integration_s"] / (4 * round(args.t_end / DEFAULT_DT) * 256)
    per_ball = (costs[12] - costs[6]) / (2 * 6)  # per ball of the pair, per right-hand side
    share = per_ball * 24 / costs[12]
    share_text = f"{100 * share:.0f} %" if share < 0.95 else "all but the noise (>= 95 %)"
    print(
        f"ball solves: {1e9 * per_ball:.0f} ns per ball per right-hand side (both cores), "
        f"{share_text} of the right-hand side (256 configurations, 12 balls)"
    )
    print()
    print("The paper: 18,760 s of computing for 1 s of one wheel (MATLAB ODE45), i.e. 5.3e-5 config-s / s.")


if __name__ == "__main__":
    main()

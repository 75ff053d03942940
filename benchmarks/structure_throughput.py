"""Throughput of the integrator with the wheel on a modal mounting structure against the rigid mount
(docs/model.md section 17): simulated configuration-seconds per wall-clock second, the paper's case
(both bearings, every ball re-solved at every right-hand side, default step), the same batch on the
rigid base and on a grounded structure of ``--modes`` modes (23 coordinates with 10).

    python benchmarks/structure_throughput.py [--sizes 1,64] [--modes 10] [--t-end 0.05]

The structure's modes are spread from 20 Hz to 1 kHz, each moving the interface point in all five
directions (a seeded draw: the cost does not depend on the values; the coupled system's highest mode
stays within what the default step carries, dynamics.check_structure_step). The issue's goal is a ratio of at
least 0.7 with 10 modes. Prints one table row per batch size and model.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import mwa_kernels as mk
from mwa_kernels.dynamics import DEFAULT_DT, simulate


def modal_structure(n_modes: int, seed: int = 0) -> dict:
    """A grounded structure of ``n_modes`` modes, 20 Hz to 1 kHz, 2 % damping, 20-80 kg modal masses,
    shapes of order 1 (translations [m/m], rotations [rad/m])."""
    rng = np.random.default_rng(seed)
    freqs = np.geomspace(20.0, 1000.0, n_modes)
    modes = []
    for f in freqs:
        shape = rng.normal(size=5) * np.array([0.5, 0.5, 0.5, 1.0, 1.0])
        modes.append(
            {
                "frequency_hz": float(f),
                "damping_ratio": 0.02,
                "modal_mass": float(rng.uniform(20, 80)),
                "shape": list(shape),
            }
        )
    return {"kind": "modal", "mode": modes}


def run(params, n: int, t_end: float) -> tuple[float, float]:
    """(integration wall [s], simulated config-s per integration second) of ``n`` configurations."""
    ds = simulate([params] * n, t_end=t_end, sample_rate=1 / (2 * DEFAULT_DT))
    assert (ds.status.values == 0).all(), ds.status_message.values
    wall = float(ds.attrs["wall_time_integration_s"])
    return wall, n * t_end / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,64")
    parser.add_argument("--modes", type=int, default=10)
    parser.add_argument("--t-end", type=float, default=0.05, help="simulated time per configuration [s]")
    args = parser.parse_args()
    rigid = mk.Parameters.paper()
    coupled = rigid.with_overrides({"structure": modal_structure(args.modes)})
    for label, p in (("rigid", rigid), ("modal", coupled)):
        start = time.perf_counter()
        simulate(p, t_end=10 * DEFAULT_DT, sample_rate=1 / (2 * DEFAULT_DT))
        print(f"first call, {label} (compile or cache load, a 10-step run): {time.perf_counter() - start:.2f} s")
    info = mk.runtime_info()
    print(
        f"\nstep {DEFAULT_DT:g} s, {args.t_end:g} s simulated per configuration; arch {info.arch}, precision {info.precision}"
    )
    print(f"modal: {args.modes} modes, {13 + args.modes} coordinates\n")
    print("| configurations | rigid config-s / s | modal config-s / s | modal / rigid |")
    print("|---:|---:|---:|---:|")
    for n in [int(s) for s in args.sizes.split(",")]:
        _, rate_rigid = run(rigid, n, args.t_end)
        _, rate_modal = run(coupled, n, args.t_end)
        print(f"| {n} | {rate_rigid:.3g} | {rate_modal:.3g} | {rate_modal / rate_rigid:.2f} |")


if __name__ == "__main__":
    main()

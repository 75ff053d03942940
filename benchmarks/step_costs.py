"""What each piece of the contact physics costs the integrator per step: the batched integration of the
paper's wheel (f64, default step, speeds spread over 1000-5000 rpm) with one piece taken out at a time.

    python benchmarks/step_costs.py [--n 512] [--t-end 0.03] [--rounds 5]

The pieces are taken out of the kernels' parameter table (kernels/_layout.py) after it is packed, so the
kernels are the production ones and nothing is recompiled: ``film`` sets the film coefficient and its cap
to 0 (the contacts dry: no film iteration, docs/model.md section 2); ``traction limit`` sets the saturation
loads to 0 (every contact's friction taken as saturated, m = lambda M_g / d_b: the tanh never evaluated,
docs/model.md, Friction); ``waviness`` runs the wheel without its waviness. Each variant runs ``--rounds``
rounds interleaved with the others (the machine's load moves them together); the
cost of a piece is the share of a step that its removal saves. These are costs, not physics: a variant's
results are not the wheel's.

Each variant's figure is its best round (the least disturbed: on a shared virtual machine a round can lose a
third to a neighbour, which the median of a few rounds does not remove).
"""

from __future__ import annotations

import argparse

import numpy as np

import mwa_kernels as mk
import mwa_kernels.dynamics._simulate as simulate_module
from mwa_kernels.dynamics import DEFAULT_DT, simulate
from mwa_kernels.kernels import _layout as L

#: The table columns each variant zeroes.
COLUMNS = {
    "full model": (),
    "film": (L.FILM_INNER, L.FILM_OUTER, L.FILM_CAP_INNER, L.FILM_CAP_OUTER),
    "traction limit": (L.SATURATION_INNER, L.SATURATION_OUTER),
    "waviness": (),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=512, help="configurations per batch")
    parser.add_argument("--t-end", type=float, default=0.03, help="simulated time per configuration [s]")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()

    packed = simulate_module.pack_batch
    removed: list[int] = []

    def pack_without(*a, **k):
        batch = packed(*a, **k)
        batch.table[:, removed] = 0.0
        return batch

    simulate_module.pack_batch = pack_without
    wheel = mk.Parameters.paper()
    simulate(wheel, t_end=10 * DEFAULT_DT, sample_rate=1 / (2 * DEFAULT_DT))  # compile or load the kernels
    speeds = np.linspace(1000.0, 5000.0, args.n)
    rates: dict[str, list[float]] = {name: [] for name in COLUMNS}
    for _ in range(args.rounds):
        for name, columns in COLUMNS.items():
            removed[:] = columns
            params = wheel.replace(waviness=mk.Waviness()) if name == "waviness" else wheel
            ds = simulate(params, speed_rpm=speeds, t_end=args.t_end, sample_rate=1000.0)
            assert int(ds.status.max()) == 0, name
            rates[name].append(args.n * args.t_end / ds.attrs["wall_time_integration_s"])
    info = mk.runtime_info()
    print(
        f"{args.n} configurations x {args.t_end:g} s, arch {info.arch}, precision {info.precision}, {args.rounds} rounds"
    )
    print()
    print("| taken out | config-s / s (best round) | rounds | share of a step it costs |")
    print("|---|---:|---|---:|")
    full = max(rates["full model"])
    for name, values in rates.items():
        best = max(values)
        share = "" if name == "full model" else f"{100 * (1 - full / best):.0f} %"
        print(
            f"| {'nothing' if name == 'full model' else name} | {best:.2f} | {', '.join(f'{v:.2f}' for v in values)} | {share} |"
        )


if __name__ == "__main__":
    main()

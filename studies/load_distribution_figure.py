"""The README's figure: B7004C under 50 N preload and 60 N radial load, at rest and at 5000 rpm.

python studies/load_distribution_figure.py [-o docs/load_distribution.png]
"""

from __future__ import annotations

import argparse

import mwa_kernels as mk
from mwa_kernels.plotting import plot_load_distribution


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default="docs/load_distribution.png")
    args = parser.parse_args()
    ds = mk.solve_load_distribution(load=[60.0, 0.0, 50.0, 0.0, 0.0], speed_rpm=[0.0, 5000.0])
    plot_load_distribution(
        ds,
        labels=["0 rpm", "5000 rpm"],
        path=args.output,
        title="B7004C: 50 N preload + 60 N radial load (consistent formulation)",
    )
    print(f"wrote {args.output}; balls unloaded: {ds.balls_unloaded.values.tolist()}")


if __name__ == "__main__":
    main()

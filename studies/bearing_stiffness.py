"""B7004C under axial preload: Hertz constants, pre-deflection and stiffness (docs/model.md sections 2-4, 6).

    python studies/bearing_stiffness.py [--preloads 20,50,100,200] [--speeds 0,5000] [--formulation consistent]

Prints a Markdown table (the one in the README). All preloads and speeds are one batched solve.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

import mwa_kernels as mk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preloads", default="20,50,100,200", help="axial preloads [N]")
    parser.add_argument("--speeds", default="0,5000", help="wheel speeds [rpm]")
    parser.add_argument("--formulation", default="consistent", choices=["consistent", "paper"])
    args = parser.parse_args()
    preloads = [float(x) for x in args.preloads.split(",")]
    speeds = [float(x) for x in args.speeds.split(",")]
    cases = list(itertools.product(speeds, preloads))
    loads = np.array([[0.0, 0.0, f, 0.0, 0.0] for _, f in cases])
    ds = mk.solve_load_distribution(load=loads, speed_rpm=[s for s, _ in cases], formulation=args.formulation)
    if int(ds.status.max()) != 0:
        raise SystemExit(f"not converged: {ds.status_message.values}")
    print(
        f"B7004C, formulation {args.formulation}, smooth races and balls. K_i = {float(ds.K_inner[0]):.4e}, "
        f"K_o = {float(ds.K_outer[0]):.4e} N/m^1.5 (exact Hertz)."
    )
    print()
    print(
        "| speed [rpm] | preload [N] | w0 [um] | Q_i / Q_o [N] | beta_i / beta_o [deg] | film h_i / h_o [nm] "
        "| axial k_w [N/um] | radial k_u [N/um] | tilt k_theta [N m/mrad] |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for c, (speed, preload) in enumerate(cases):
        k = ds.linear_stiffness.values[c]
        b = ds.isel(config=c, ball=0)
        print(
            f"| {speed:g} | {preload:g} | {1e6 * float(ds.displacement[c, 2]):.3f} "
            f"| {float(b.Q_inner):.2f} / {float(b.Q_outer):.2f} "
            f"| {np.degrees(float(b.beta_inner)):.2f} / {np.degrees(float(b.beta_outer)):.2f} "
            f"| {1e9 * float(b.film_inner):.1f} / {1e9 * float(b.film_outer):.1f} "
            f"| {k[2, 2] * 1e-6:.2f} | {k[0, 0] * 1e-6:.2f} | {k[3, 3] * 1e-3:.3f} |"
        )


if __name__ == "__main__":
    main()

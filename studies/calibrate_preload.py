"""Calibrate the unknown bearing preload against the paper's Fig. 14 (docs/model.md section 8).

    python studies/calibrate_preload.py [--formulation consistent|paper|both] [--markdown]

Fig. 14 (linear model): at 0 rpm omega1 = omega2 = 100 Hz (flywheel rocking pair), omega3 = omega4 =
250 Hz, omega5 = 350 Hz; at 5000 rpm the backward omega1 falls to about 50 Hz and the forward omega2
rises to about 200 Hz, omega3, omega4 stay near 250 Hz and omega5 near 350 Hz. The fit minimises the
RMS of log(f_model / f_paper) over those ten values (modes 1-5 tracked from 0 to 5000 rpm) by a
scan of the preload on a log grid refined by a bounded scalar search.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import minimize_scalar

import mwa_kernels as mk
from mwa_kernels.linear import linearize, modal_analysis

PAPER_HZ = {0.0: [100.0, 100.0, 250.0, 250.0, 350.0], 5000.0: [50.0, 200.0, 250.0, 250.0, 350.0]}
SPEEDS = np.array([0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0])  # a grid, so MAC tracking is safe


def model_hz(preload: float, formulation: str) -> np.ndarray:
    """Frequencies [Hz] of modes 1-5 at 0 and 5000 rpm, shape (2, 5)."""
    campbell = modal_analysis(linearize(mk.Parameters.paper(), SPEEDS, preload=preload, formulation=formulation))
    f = campbell.dataset.frequency_hz.values
    return np.array([f[0, :5], f[-1, :5]])


def misfit(preload: float, formulation: str) -> float:
    target = np.array([PAPER_HZ[0.0], PAPER_HZ[5000.0]])
    return float(np.sqrt(np.mean(np.log(model_hz(preload, formulation) / target) ** 2)))


def calibrate(formulation: str) -> tuple[float, float]:
    grid = np.geomspace(5.0, 2000.0, 25)
    errors = [misfit(p, formulation) for p in grid]
    k = int(np.argmin(errors))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = minimize_scalar(
        lambda x: misfit(math.exp(x), formulation),
        bounds=(math.log(lo), math.log(hi)),
        method="bounded",
        options={"xatol": 1e-4},
    )
    return float(math.exp(best.x)), float(best.fun)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulation", default="both", choices=["consistent", "paper", "both"])
    args = parser.parse_args()
    formulations = ["consistent", "paper"] if args.formulation == "both" else [args.formulation]
    for formulation in formulations:
        preload, error = calibrate(formulation)
        f = model_hz(preload, formulation)
        print(
            f"formulation {formulation}: best preload F_a = {preload:.1f} N, RMS log error {error:.3f} "
            f"({100 * (math.exp(error) - 1):.1f} %)"
        )
        print()
        print("| mode | speed [rpm] | paper [Hz] | model [Hz] | error |")
        print("|---:|---:|---:|---:|---:|")
        for s, speed in enumerate((0.0, 5000.0)):
            for m in range(5):
                paper = PAPER_HZ[speed][m]
                print(f"| {m + 1} | {speed:g} | {paper:g} | {f[s, m]:.1f} | {100 * (f[s, m] / paper - 1):+.1f} % |")
        print()


if __name__ == "__main__":
    main()

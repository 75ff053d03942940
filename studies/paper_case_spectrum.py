"""The paper's 5000 rpm case (section 4.1; MODEL.md sections 1, 3, 8): defaults, 0.1 um radial waviness
of orders 1-12 on both races, paper phase convention. Integrates the wheel, takes the Y-force and
X-moment spectra of the settled window and lists the strongest lines with the excitation frequency
nearest to each (Omega, 2 Omega, IF_n, OF_m, Omega +- IF_n, Omega +- OF_m).

    python studies/paper_case_spectrum.py [--t-end 0.6] [--settle 0.1] [--formulation consistent]
"""

from __future__ import annotations

import argparse

import numpy as np

import mwa_kernels as mk
from mwa_kernels.bearing import ball_kinematics
from mwa_kernels.dynamics import simulate


def spectrum(signal: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum with a Hann window (amplitude-corrected: a bin-centred tone of
    amplitude A reads A)."""
    window = np.hanning(len(signal))
    values = np.fft.rfft((signal - signal.mean()) * window)
    return np.fft.rfftfreq(len(signal), 1 / rate), 2 * np.abs(values) / window.sum()


def candidate_lines(kin, orders=13) -> dict[str, float]:
    omega = kin.speed / (2 * np.pi)
    lines = {"Omega": omega, "2 Omega": 2 * omega}
    for n in range(1, orders + 1):
        lines[f"IF_{n}"] = float(kin.inner_frequency(n))
        lines[f"OF_{n}"] = float(kin.outer_frequency(n))
        lines[f"Omega+IF_{n}"] = omega + float(kin.inner_frequency(n))
        lines[f"Omega+OF_{n}"] = omega + float(kin.outer_frequency(n))
        lines[f"|Omega-IF_{n}|"] = abs(omega - float(kin.inner_frequency(n)))
        lines[f"|Omega-OF_{n}|"] = abs(omega - float(kin.outer_frequency(n)))
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=0.6)
    parser.add_argument("--settle", type=float, default=0.1)
    parser.add_argument("--formulation", default="consistent", choices=["consistent", "paper"])
    parser.add_argument("--peaks", type=int, default=20)
    args = parser.parse_args()
    params = mk.Parameters.paper().replace(model=mk.ModelOptions(formulation=args.formulation, waviness_phase="paper"))
    ds = simulate(params, speed_rpm=5000.0, t_end=args.t_end, sample_rate=10_000.0, progress=True)
    keep = ds.time.values >= args.settle
    kin = ball_kinematics(params.bearing, params.material, 5000.0)
    lines = candidate_lines(kin)
    for channel in ("bearing_Fy", "bearing_Mx"):
        f, a = spectrum(ds.channels.sel(channel=channel).values[0][keep], 10_000.0)
        band = (f > 5) & (f < 1000)
        floor = np.median(a[band])
        local = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]) & band[1:-1])[0] + 1
        top = local[np.argsort(a[local])[::-1][: args.peaks]]
        unit = str(ds.channel_unit.sel(channel=channel).values)
        print(f"{channel} ({args.formulation}, resolution {f[1]:.2f} Hz, median floor {floor:.3g} {unit}):")
        print("| f [Hz] | amplitude | x floor | nearest line | line [Hz] |")
        print("|---:|---:|---:|---|---:|")
        for k in sorted(top, key=lambda k: f[k]):
            name, value = min(lines.items(), key=lambda item: abs(item[1] - f[k]))
            near = abs(value - f[k]) <= 1.5 * f[1]
            print(f"| {f[k]:.2f} | {a[k]:.4g} | {a[k] / floor:.0f} | {name if near else '(none within 1.5 bins)'} | "
                  f"{value:.2f} |")
        print()


if __name__ == "__main__":
    main()

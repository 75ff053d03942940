"""Point-by-point comparison of the reproduced figures with the paper's descriptions (docs/validation.md),
from the datasets of the shipped studies:

    for s in fig14_campbell paper_5000rpm fig20_21_imbalance fig22_23_waviness; do mwa run studies/$s.toml; done
    python studies/paper_comparison.py [--datasets datasets]

Prints markdown tables (used in the README and the closing notes).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mwa_kernels.io import read_dataset
from mwa_kernels.spectra import PAPER_LINES


def campbell(folder: Path) -> None:
    ds = read_dataset(folder / "fig14_campbell.nc")
    f = ds.frequency_hz
    print("Fig. 14 (consistent formulation, calibrated preload): natural frequencies [Hz]")
    print("| speed | model, modes 1-5 | paper |")
    print("|---:|---|---|")
    for speed, paper in ((0.0, "100, 100, 250, 250, 350"), (5000.0, "50 (B), 200 (F), 250, 250, 350")):
        k = int(np.argmin(np.abs(ds.speed_rpm.values - speed)))
        print(f"| {speed:.0f} rpm | {', '.join(f'{x:.1f}' for x in f.values[k, :5])} | {paper} |")
    print()


def lines(folder: Path) -> None:
    ds = read_dataset(folder / "paper_5000rpm.nc")
    for channel in ("bearing_Fy", "bearing_Mx"):
        unit = str(ds.channel_unit.sel(channel=channel).values)
        print(
            f"Figs. 17-18, {channel} at 5000 rpm: the paper's lines (amplitude [{unit}], x local floor; "
            f"window {ds.spectrum.attrs['duration_s']:.1f} s, resolution {ds.spectrum.attrs['resolution_hz']:.2f} Hz)"
        )
        print("| line | f [Hz] | " + " | ".join(f"{f} | x floor" for f in ds.formulation.values) + " | resolved |")
        print("|---|---:|" + "---:|---:|" * ds.sizes["config"] + "---|")
        for name in PAPER_LINES:
            row = ds.sel(peak=name, channel=channel)
            cells = " | ".join(
                f"{a:.3g} | {r:.0f}" for a, r in zip(row.peak_amplitude.values, row.peak_above_floor.values)
            )
            partner = str(row.peak_unresolved_with.values[0])
            print(
                f"| {name} | {float(row.line_frequency.values[0]):.2f} | {cells} | {'yes' if not partner else 'with ' + partner} |"
            )
        print()


def interface(folder: Path, count: int = 10) -> None:
    """The paper case's strongest lines in the interface loads (what the spacecraft receives) next to the
    bearing-pair loads on the flywheel that the paper plots, consistent formulation."""
    ds = read_dataset(folder / "paper_5000rpm.nc").isel(config=0)
    for bearing, base in (("bearing_Fy", "interface_Fy"), ("bearing_Mx", "interface_Mx")):
        unit = str(ds.channel_unit.sel(channel=bearing).values)
        a_b = ds.peak_amplitude.sel(channel=bearing)
        a_i = ds.peak_amplitude.sel(channel=base)
        kinematic = ds.peak_kind.values != "natural"
        order = [k for k in np.argsort(-np.nan_to_num(a_i.values)) if kinematic[k]][:count]
        print(
            f"Paper case, 5000 rpm, {ds.formulation.values}: {base} against {bearing} [{unit}], the "
            f"{count} strongest lines at the interface"
        )
        print(f"| line | f [Hz] | {bearing} | {base} | ratio |")
        print("|---|---:|---:|---:|---:|")
        for k in order:
            name = str(ds.peak.values[k])
            print(
                f"| {name} | {float(ds.line_frequency.values[k]):.2f} | {float(a_b.values[k]):.4g} | "
                f"{float(a_i.values[k]):.4g} | {float(a_i.values[k] / a_b.values[k]):.2f} |"
            )
        print()


def effects(folder: Path) -> None:
    for study, inputs in (
        ("fig20_21_imbalance", ("static_imbalance", "dynamic_imbalance")),
        ("fig22_23_waviness", ("inner_amplitude", "outer_amplitude")),
    ):
        ds = read_dataset(folder / f"{study}.nc")
        for changed in inputs:
            fixed = [k for k in inputs if k != changed][0]
            base = ds.where(ds[fixed] == ds[fixed].min(), drop=True)
            lo, hi = (
                base.where(base[changed] == base[changed].min(), drop=True),
                base.where(base[changed] == base[changed].max(), drop=True),
            )
            print(
                f"{study}: {changed} {float(lo[changed][0]):.3g} -> {float(hi[changed][0]):.3g} "
                f"(ratio of the peak amplitudes, high / low)"
            )
            peaks = list(PAPER_LINES) + ["Omega+IF_1", "Omega+IF_3", "Omega+IF_4"]
            print("| channel | " + " | ".join(peaks) + " |")
            print("|---|" + "---:|" * len(peaks))
            for channel in ("bearing_Fy", "bearing_Mx"):
                ratio = (
                    hi.peak_amplitude.sel(channel=channel, peak=peaks).values[0]
                    / lo.peak_amplitude.sel(channel=channel, peak=peaks).values[0]
                )
                print(f"| {channel} | " + " | ".join(f"{r:.2f}" for r in ratio) + " |")
            print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", default="datasets")
    folder = Path(parser.parse_args().datasets)
    campbell(folder)
    lines(folder)
    interface(folder)
    effects(folder)


if __name__ == "__main__":
    main()

"""Make the shipped example campaign, datasets/campaign_example/ (docs/identification.md walks through it).

    python studies/make_campaign_example.py [--out datasets/campaign_example]

The built wheel of ``identify.example_wheels`` (the wheel of the issue's accuracy benchmark,
benchmarks/identify_campaign.py) run by the integrator at SPEEDS, 2 s records at 5 kHz, with the default
errors of ``identify.make_campaign`` (1 % noise, zero offsets, stated speeds up to 0.3 % off, moments in N mm),
the records in the four formats in turn (CSV, NetCDF, MATLAB v5, HDF5), seed SEED. Writes the campaign, the
drawing (wheel.toml), the truth (truth.toml, truth_records.csv) and README.md, which says what the folder
holds, how it was made and the truth, from the files themselves. Prints the wall time and the folder's size.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "datasets" / "campaign_example"
#: The stated speeds [rpm]: 6 of the accuracy campaign's 1500-4800 rpm.
SPEEDS = tuple(float(s) for s in np.linspace(1500.0, 4800.0, 6))
DURATION_S = 2.0
SAMPLE_RATE_HZ = 5000.0
FORMATS = ("csv", "netcdf", "mat", "hdf5")
SEED = 22


def _readme(folder: Path, truth, drawing, settle_s: float) -> str:
    from mwa_kernels.identify import TRUTH_RECORDS_FILE
    from mwa_kernels.io import read_table

    table = read_table(folder / TRUTH_RECORDS_FILE)
    files = sorted(p for p in folder.iterdir() if p.is_file())
    size = sum(p.stat().st_size for p in files)
    rows = "\n".join(
        f"| `{r.record}` | {r.format} | {r.speed_rpm_stated:g} | {r.speed_rpm_true:.2f} | "
        f"{100 * (r.speed_rpm_true / r.speed_rpm_stated - 1):+.3f} | {r.rotor_angle_rad:.3f} |"
        for r in table.itertuples()
    )
    harmonics = "\n".join(
        f"| {surface} | {h.order} | {h.amplitude * 1e6:.3g} | {h.phase:g} |"
        for surface in ("inner_radial", "outer_radial")
        for h in getattr(truth.waviness, surface)
    )
    w, d = truth.wheel, drawing.wheel
    return f"""# campaign_example: a synthetic force-platform test campaign with its truth

A small test campaign of the kind `mwa identify` reads (docs/campaign.md, docs/identification.md): the interface
forces and moments of a moment wheel hard-mounted on a six-component force platform, one record per steady
speed: {len(table)} speeds, {table.speed_rpm_stated.min():g}-{table.speed_rpm_stated.max():g} rpm, {DURATION_S:g} s at {SAMPLE_RATE_HZ:g} Hz each.
The records are not measured: the package's integrator (`dynamics.simulate`) ran the *built* wheel below,
and `identify.make_campaign` wrote them with the errors of real records. So the answer an identification
should find is known: it is in `truth.toml`.

Made by `python studies/make_campaign_example.py` (seed {SEED}), which writes this whole folder, this file
included: {len(files)} files besides this one, {size / 1e6:.1f} MB.

## Files

- `campaign.toml`: the campaign file (docs/campaign.md): the wheel as designed (`wheel.toml`), the channels
  (`t` [s]; `Fx`, `Fy`, `Fz` [N]; `Mx`, `My` [N mm]; moments about the mounting plane, `reference_height = 0`),
  one `[[record]]` per speed with its *stated* speed.
- the records, one per speed, in the four formats in turn: CSV, NetCDF, MATLAB v5 `.mat`, HDF5 `.h5` (each a
  column or variable per channel: `t`, `Fx`, `Fy`, `Fz`, `Mx`, `My`).
- `wheel.toml`: the drawing, the parameter file a designer would give (`mwa config --dump`): the default wheel
  (the paper's Tables 1-2), smooth races, preload {drawing.operation.preload:g} N, static imbalance {d.static_imbalance:g} kg m,
  dynamic imbalance {d.dynamic_imbalance:g} kg m^2.
- `truth.toml`: the built wheel that ran (a parameter file too: `--config truth.toml` in any command).
- `truth_records.csv`: per record its true speed, the simulated time and rotor angle of its first sample, and
  per channel the noise's standard deviation and the zero offset added (N, N m): what an identification is
  not told.

## The truth

The built wheel is the drawing with, in the geometric phase convention (12 balls):

| surface | order | amplitude [um] | phase [rad] |
|---|---|---|---|
{harmonics}

and the preload {truth.operation.preload:.4g} N (the drawing's + 15 %), the static imbalance {w.static_imbalance:.4g} kg m at
{w.static_imbalance_phase:g} rad (the drawing's x 1.5), the dynamic imbalance {w.dynamic_imbalance:.4g} kg m^2 at {w.dynamic_imbalance_phase:g} rad (x 0.7).
Inner order 12 makes IF_12 (mostly Fz), inner 23 and 24 IF_24 (radial and axial), outer 11 Omega-OF_12,
outer 24 OF_24 and outer 25 Omega+OF_24. Inner 23 shares IF_24 and its channels with inner 25: the geometric convention's N_b - 1 /
N_b + 1 pair, which the magnitudes alone cannot tell apart.

## The errors of the records

- white noise of 1 % of each channel's AC RMS;
- the wheel's weight on Fz (the platform measures it), and a zero offset of 2.5-5 % of the AC RMS on every
  channel;
- the stated speeds are the set points; the wheel ran up to 0.3 % off them:

| record | format | stated [rpm] | true [rpm] | error [%] | rotor angle at start [rad] |
|---|---|---|---|---|---|
{rows}

- each record starts {settle_s:.2f} s (4 decay times of the slowest mode, the flywheel's backward whirl, at the
  highest speed) plus a random fraction of a revolution after the integration's start: at a random rotor
  angle, the start transient died out;
- samples rounded to 7 significant digits of each channel's vibration (a 24-bit converter's resolution).

The 11-speed, 3 s campaign of the accuracy goals is made by `python benchmarks/identify_campaign.py --keep DIR`
(about 9 MB, not shipped).
"""


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="the folder (replaced)")
    args = ap.parse_args(argv)
    from mwa_kernels.identify import example_wheels, make_campaign, settling_time

    truth, drawing = example_wheels()
    started = time.perf_counter()
    if args.out.exists():
        shutil.rmtree(args.out)
    settle = settling_time(truth, SPEEDS)
    path = make_campaign(
        args.out,
        truth,
        drawing,
        SPEEDS,
        duration_s=DURATION_S,
        sample_rate_hz=SAMPLE_RATE_HZ,
        formats=FORMATS,
        seed=SEED,
        settle_s=settle,
        name="campaign_example: the built wheel of identify.example_wheels",
    )
    wall = time.perf_counter() - started
    (args.out / "README.md").write_text(_readme(args.out, truth, drawing, settle), encoding="utf-8")
    size = sum(p.stat().st_size for p in args.out.iterdir() if p.is_file())
    print(f"{path}: {len(SPEEDS)} records, {size / 1e6:.2f} MB, made in {wall:.1f} s")


if __name__ == "__main__":
    main()

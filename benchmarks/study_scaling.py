"""Scaling of whole studies (issue 6): end-to-end throughput (configurations per minute, I/O and
checkpoints included) against the number of Dask workers and the chunk size, and the peak memory of
a large study against a small one (time series off: memory is bounded by the chunk, not the study).

    python benchmarks/study_scaling.py [--part workers|memory|all] [--configs 512] [--big 10000]

Each run is a separate `mwa run` process, timed and measured (peak resident memory of the process
and its worker processes) from the outside.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STUDY = """
[study]
name = "scaling"
seed = 1
wheel = "paper"  # the paper's case with its inner race drawn, as docs/performance.md measured it
[base.operation]
speed_rpm = 5000.0
[simulation]
t_end = {t_end}
settle = 0.02
[spectrum]
max_frequency = 600.0
natural_frequencies = false
[design]
kind = "random"
n = {n}
[[design.input]]
path = "wheel.static_eccentricity"
distribution = {{kind = "uniform", low = 0.0, high = 2e-6}}
[[design.waviness]]
surface = "inner_radial"
count = 3
orders = [1, 24]
amplitude = {{kind = "lognormal", median = 5e-8, sigma = 0.5}}
"""


def _run(folder: Path, n: int, t_end: float, extra: list[str]) -> tuple[float, float]:
    """(wall [s], peak memory [MiB] of the process and its children) of one `mwa run`."""
    study = folder / f"s{n}.toml"
    study.write_text(STUDY.format(n=n, t_end=t_end))
    out = folder / "out.nc"
    if out.exists():
        out.unlink()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "mwa_kernels.cli", "run", str(study), "-o", str(out), "--no-progress", *extra],
        check=True,
        capture_output=True,
    )
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # the largest child so far [KiB]
    return wall, max(peak, before) / 1024


def workers(folder: Path, n: int) -> None:
    t_end = 0.2
    print(
        f"{n} wheels, {t_end} s simulated each (0.18 s settled window), 5000 rpm, end to end incl. NetCDF parts and final file"
    )
    print("| executor | chunk size | wall [s] | configurations / min | config-s / s |")
    print("|---|---:|---:|---:|---:|")
    for label, extra in (
        ("in process", []),
        ("Dask, 1 worker", ["--workers", "1"]),
        ("Dask, 2 workers", ["--workers", "2"]),
    ):
        for chunk in (64, 256):
            wall, _ = _run(folder, n, t_end, extra + ["--chunk-size", str(chunk)])
            print(f"| {label} | {chunk} | {wall:.1f} | {60 * n / wall:.0f} | {n * t_end / wall:.2f} |", flush=True)
    print()


def memory(folder: Path, big: int) -> None:
    t_end = 0.12
    print(f"peak memory (time series off, chunk size 256, {t_end} s simulated per wheel), separate processes:")
    print("| configurations | wall [s] | peak resident memory [MiB] |")
    print("|---:|---:|---:|")
    for n in (1000, big):
        wall, peak = _run(folder, n, t_end, ["--chunk-size", "256"])
        print(f"| {n} | {wall:.1f} | {peak:.0f} |", flush=True)
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=["workers", "memory", "all"], default="all")
    parser.add_argument("--configs", type=int, default=512)
    parser.add_argument("--big", type=int, default=10_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.part in ("workers", "all"):
            workers(Path(tmp), args.configs)
        if args.part in ("memory", "all"):
            memory(Path(tmp), args.big)


if __name__ == "__main__":
    main()

"""A first-order Monte Carlo end to end: a random lines study (``method = "first_order"``) of N wheels at one
speed, 4 random harmonics on each race (inner_radial, outer_radial, orders 1-30), default settings, written
to a study TOML in a temporary folder and run through the command line's own path (``mwa run STUDY.toml -o
OUT.nc``, in this process: the design, the physical screen, the chunks, the part store and the final file).

    python benchmarks/first_order_monte_carlo.py [--n 10000] [--chunk-size 0] [--speed 5000]

Prints wheels per second end to end and a stage breakdown (time.perf_counter around each stage: the design,
the screen, the gains table, the chunks' first order, the parts written, the final file assembled). The
kernels are compiled by a 2-wheel run first; the gains table is computed inside the timing (a cold cache).
``--chunk-size 0``: the study's default chunk size.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from collections import defaultdict
from pathlib import Path

STUDY = """
[study]
name = "first_order_monte_carlo"
analysis = "lines"
seed = 21
wheel = "default"
{chunk}
[base.operation]
speed_rpm = {speed}

[spectrum]
natural_frequencies = false

[design]
kind = "random"
n = {n}

[[design.waviness]]
surface = "inner_radial"
count = 4
orders = [1, 30]
amplitude = {{kind = "lognormal", median = 5e-8, sigma = 0.5}}

[[design.waviness]]
surface = "outer_radial"
count = 4
orders = [1, 30]
amplitude = {{kind = "lognormal", median = 5e-8, sigma = 0.5}}

[harmonic_balance]
method = "first_order"
"""

#: stage -> the (module, attribute) names by which the study path calls the function that is the whole of
#: that stage (each patched where found: a name imported into another module is patched there too).
STAGES = {
    "design": (("mwa_kernels.study._design", "build_design"), ("mwa_kernels.study._run", "build_design")),
    "physical screen": (("mwa_kernels.dynamics", "physical_screen"), ("mwa_kernels.study._screen", "physical_screen")),
    "gains table": (("mwa_kernels.steady._gains", "first_order_gains"), ("mwa_kernels.steady", "first_order_gains")),
    "first order (chunks, gains incl.)": (
        ("mwa_kernels.steady._gains", "first_order_study_lines"),
        ("mwa_kernels.steady", "first_order_study_lines"),
    ),
    "parts written": (("mwa_kernels.study._store:PartStore", "write"),),
    "final file assembled": (("mwa_kernels.study._store:PartStore", "assemble"),),
}


def _timed(spent: dict):
    """Wrap each STAGES function so that its wall time adds to ``spent[stage]``; returns the undo list."""
    import importlib

    undo = []
    for stage, names in STAGES.items():
        wrapped = {}
        for module, name in names:
            path, _, cls = module.partition(":")
            owner = importlib.import_module(path)
            owner = getattr(owner, cls) if cls else owner
            original = getattr(owner, name, None)
            if original is None:
                continue
            if id(original) not in wrapped:

                def wrapper(*args, _original=original, _stage=stage, **kw):
                    started = time.perf_counter()
                    try:
                        return _original(*args, **kw)
                    finally:
                        spent[_stage] += time.perf_counter() - started

                wrapped[id(original)] = wrapper
            setattr(owner, name, wrapped[id(original)])
            undo.append((owner, name, original))
    return undo


def run(folder: Path, n: int, chunk_size: int, speed: float) -> float:
    from mwa_kernels.cli import main as mwa

    chunk = f"chunk_size = {chunk_size}\n" if chunk_size else ""
    study = folder / f"mc_{n}.toml"
    study.write_text(STUDY.format(n=n, chunk=chunk, speed=speed))
    output = folder / f"mc_{n}.nc"
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # its "wrote <temporary file>" is not a figure
        code = mwa(["run", str(study), "-o", str(output), "--no-progress", "-q"])
    wall = time.perf_counter() - started
    if code != 0:
        raise SystemExit(f"mwa run exited {code}")
    output.unlink()
    return wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="wheels")
    ap.add_argument("--chunk-size", type=int, default=0, help="study.chunk_size (0: the default)")
    ap.add_argument("--speed", type=float, default=5000.0, help="the wheels' speed [rpm]")
    args = ap.parse_args(argv)
    from mwa_kernels.steady import _gains

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        run(folder, 2, args.chunk_size, args.speed)  # compile the kernels, load the offline cache
        _gains._GAINS_CACHE.clear()  # end to end: the gains table is part of the timing
        spent: dict = defaultdict(float)
        undo = _timed(spent)
        try:
            wall = run(folder, args.n, args.chunk_size, args.speed)
        finally:
            for owner, name, original in undo:
                setattr(owner, name, original)
    chunk = args.chunk_size or "default"
    print(
        f"first-order Monte Carlo: {args.n} wheels at {args.speed:g} rpm, 4 harmonics per race (inner_radial, "
        f"outer_radial, orders 1-30), chunk_size {chunk}: {wall:.2f} s end to end, {args.n / wall:.0f} wheels/s, "
        f"{1e3 * wall / args.n:.2f} ms per wheel"
    )
    for stage in STAGES:
        print(f"  {stage:<36} {spent[stage]:7.2f} s")


if __name__ == "__main__":
    main()

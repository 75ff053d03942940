"""Every figure and measured number of README.md and docs/*.md, from the commands that make them.

    python docs/make_figures.py --list              # the catalogue: name, minutes, figures, numbers, commands
    python docs/make_figures.py --only main_job     # one producer (and the producers whose datasets it reads)
    python docs/make_figures.py --fast              # the producers of under 3 minutes on the idle 2-core machine
    python docs/make_figures.py                     # all of them (about 2.5 hours on the idle 2-core machine)

Each producer runs the commands the documents quote (``mwa ...``, ``python studies/...``, ``python
benchmarks/...``) in the repository root, in order, with the interpreter that runs this script and the
``mwa`` beside it. Figures are written where the documents show them; the datasets go to datasets/ (ignored
by git, where the commands put them by default and where studies/paper_comparison.py reads them). What each
command printed (the tables and numbers the documents copy) and its wall time go to docs/figures/numbers.json,
one entry per producer, replaced when the producer runs again; the documents' numbers are read from there.
Timings are only comparable on a quiet machine: the README and docs/performance.md quote the idle 2-core one.

Not a test (tests/test_docs_figures.py checks only that the catalogue covers every image the documents show):
the slow producers run for minutes to an hour.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = ROOT / "docs" / "figures" / "numbers.json"
#: A producer of more than this many minutes on the idle 2-core machine is left out by ``--fast``.
FAST_MINUTES = 3.0


@dataclass(frozen=True)
class Producer:
    """One producer: the commands that make some of the documents' figures and numbers.

    ``figures``: the images it writes, relative to the repository root; ``numbers``: where the documents show
    what it prints; ``commands``: argument lists, ``{python}`` and ``{mwa}`` replaced by this interpreter and
    its ``mwa``; ``minutes``: its wall time on the idle 2-core machine (warm Taichi cache), roughly;
    ``needs``: producers whose datasets it reads (run first by ``--only``); ``cold_cache``: run with an empty
    Taichi offline cache of its own (a temporary folder), so that its wall times include compiling the kernels."""

    name: str
    figures: tuple[str, ...]
    numbers: str
    commands: tuple[tuple[str, ...], ...]
    minutes: float
    needs: tuple[str, ...] = field(default=())
    cold_cache: bool = False


def _study(name: str) -> tuple[str, ...]:
    return ("{mwa}", "run", f"studies/{name}.toml", "-o", f"datasets/{name}.nc")


def _plot(name: str, figure: str, *options: str) -> tuple[str, ...]:
    return ("{mwa}", "plot", f"datasets/{name}.nc", *options, "-o", figure)


_PAPER_LINES = "Omega,2Omega,IF_1,IF_2,IF_3,IF_4,IF_5,IF_6,IF_7,OF_3,OF_8"

CATALOGUE: tuple[Producer, ...] = (
    Producer(
        "model_schematic",
        ("docs/model_schematic.png",),
        "",
        (("{python}", "docs/figures/model_schematic.py"),),
        0.1,
    ),
    Producer(
        "load_distribution",
        ("docs/load_distribution.png",),
        "",
        (("{python}", "studies/load_distribution_figure.py", "-o", "docs/load_distribution.png"),),
        0.3,
    ),
    Producer(
        "bearing_stiffness",
        (),
        "docs/validation.md: the measured stiffness table of B7004C and the film's effect",
        (
            ("{python}", "studies/bearing_stiffness.py"),
            ("{python}", "studies/bearing_stiffness.py", "--formulation", "paper"),
        ),
        0.3,
    ),
    Producer(
        "campbell",
        ("docs/campbell.png",),
        "docs/validation.md: the Campbell diagram's modes at rest",
        (("{mwa}", "campbell", "--modes", "5", "--lines", _PAPER_LINES, "--plot", "docs/campbell.png"),),
        0.3,
    ),
    Producer(
        "main_job",
        ("docs/paper_5000rpm_spectrum.png",),
        "README.md quick start and docs/performance.md start-up: the main job's wall times (cold only with an "
        "empty Taichi cache)",
        (
            _study("paper_5000rpm"),
            _plot(
                "paper_5000rpm",
                "docs/paper_5000rpm_spectrum.png",
                "--kind",
                "spectrum",
                "--channel",
                "bearing_Fy",
                "--max-frequency",
                "600",
            ),
        ),
        0.3,
    ),
    Producer(
        "main_job_cold",
        (),
        "README.md quick start and docs/performance.md start-up: the main job with an empty Taichi cache, as the "
        "quick start runs it (its figure datasets/paper_5000rpm.spectrum.png, ignored by git)",
        (
            ("{mwa}", "run", "studies/paper_5000rpm.toml"),
            (
                "{mwa}",
                "plot",
                "datasets/paper_5000rpm.nc",
                "--kind",
                "spectrum",
                "--channel",
                "bearing_Fy",
                "--max-frequency",
                "600",
            ),
        ),
        1.3,
        cold_cache=True,
    ),
    Producer(
        "runup_waterfall",
        ("docs/runup_waterfall_Fy.png", "docs/runup_waterfall_Mx.png"),
        "docs/studies.md: the wall time of fig15_16_runup",
        (
            _study("fig15_16_runup"),
            _plot(
                "fig15_16_runup",
                "docs/runup_waterfall_Fy.png",
                "--kind",
                "waterfall",
                "--channel",
                "bearing_Fy",
                "--max-frequency",
                "600",
            ),
            _plot(
                "fig15_16_runup",
                "docs/runup_waterfall_Mx.png",
                "--kind",
                "waterfall",
                "--channel",
                "bearing_Mx",
                "--max-frequency",
                "600",
            ),
        ),
        0.5,
    ),
    Producer(
        "waviness_map",
        ("docs/waviness_map_IF4.png",),
        "docs/studies.md: the wall time of waviness_map",
        (
            _study("waviness_map"),
            _plot(
                "waviness_map",
                "docs/waviness_map_IF4.png",
                "--kind",
                "map",
                "--x",
                "inner_order",
                "--y",
                "inner_amplitude",
                "--peak",
                "IF_4",
            ),
        ),
        0.4,
    ),
    Producer(
        "paper_studies",
        (),
        "docs/studies.md: the wall times of the shipped studies of the paper's figures",
        tuple(_study(s) for s in ("fig14_campbell", "fig20_21_imbalance", "fig22_23_waviness", "eccentricity_sweep")),
        0.5,
    ),
    Producer(
        "paper_comparison",
        (),
        "docs/validation.md (against the paper) and README.md (against the paper, in short)",
        (("{python}", "studies/paper_comparison.py", "--datasets", "datasets"),),
        0.1,
        needs=("main_job", "paper_studies"),
    ),
    Producer(
        "calibrate_preload",
        (),
        "docs/validation.md: the preload calibrated against Fig. 14 (82.8 N)",
        (("{python}", "studies/calibrate_preload.py"),),
        1.0,
    ),
    Producer(
        "disturbance",
        ("docs/disturbance_radial_force.png", "docs/runup_5000rpm_psd_Fy.png"),
        "README.md and docs/disturbance.md: the disturbance table and the run-up's wall time; the PSD's RMS",
        (
            _study("runup_disturbance"),
            ("{mwa}", "disturbance", "datasets/runup_disturbance.nc", "--plot", "docs/disturbance_radial_force.png"),
            _plot(
                "runup_disturbance",
                "docs/runup_5000rpm_psd_Fy.png",
                "--kind",
                "psd",
                "--channel",
                "interface_Fy",
                "--config",
                "45",
            ),
        ),
        1.5,
    ),
    Producer(
        "report_example",
        ("docs/report_example.png",),
        "docs/report.md: the example report docs/report_example.html (mwa report of the disturbance producer's "
        "run-up) and its screenshot (headless Chromium: apt-get install -y chromium)",
        (
            ("{mwa}", "report", "datasets/runup_disturbance.nc", "-o", "docs/report_example.html"),
            ("{python}", "docs/figures/report_screenshot.py", "docs/report_example.html", "docs/report_example.png"),
        ),
        0.5,
        needs=("disturbance",),
    ),
    Producer(
        "sobol_tolerances",
        (),
        "docs/studies.md: the wall time of sobol_tolerances",
        (_study("sobol_tolerances"),),
        1.0,
    ),
    Producer(
        "monte_carlo_omega",
        ("docs/monte_carlo_Omega.png",),
        "docs/studies.md: the wall time of waviness_monte_carlo",
        (
            _study("waviness_monte_carlo"),
            _plot(
                "waviness_monte_carlo", "docs/monte_carlo_Omega.png", "--kind", "mc", "--peak", "Omega", "--limit", "2"
            ),
        ),
        4.0,
    ),
    Producer(
        "first_order_accuracy",
        ("docs/first_order_vs_balance.png",),
        "docs/validation.md: the first order against the harmonic balance (benchmarks/first_order_accuracy.json)",
        (
            (
                "{python}",
                "benchmarks/first_order_accuracy.py",
                "--wheels",
                "12",
                "--seed",
                "5",
                "--plot",
                "docs/first_order_vs_balance.png",
                "--output",
                "benchmarks/first_order_accuracy.json",
            ),
        ),
        4.5,
    ),
    Producer(
        "tolerance",
        ("docs/tolerance.png",),
        "README.md: the tolerance answer, its Pareto table, exceedances and verification",
        (
            (
                "{mwa}",
                "tolerance",
                "studies/tolerance_paper_wheel.toml",
                "-o",
                "datasets/tolerance_paper_wheel.nc",
                "--plot",
                "docs/tolerance.png",
            ),
        ),
        12.0,
    ),
    Producer(
        "tolerance_check",
        (),
        "README.md: the independent draw at the answer (benchmarks/tolerance_check.json)",
        (
            (
                "{python}",
                "benchmarks/tolerance_check.py",
                "studies/tolerance_paper_wheel.toml",
                "datasets/tolerance_paper_wheel.nc",
                "--wheels",
                "2000",
                "--seed",
                "99",
                "--hb-nearest",
                "8",
                "--hb-random",
                "8",
                "--output",
                "benchmarks/tolerance_check.json",
            ),
        ),
        10.0,
        needs=("tolerance",),
    ),
    Producer(
        "performance",
        (),
        "docs/performance.md: load distribution and study scaling",
        (
            ("{python}", "benchmarks/load_distribution.py"),
            ("{python}", "benchmarks/study_scaling.py"),
        ),
        12.0,
    ),
    Producer(
        "integrator_throughput",
        (),
        "README.md (the integrator's throughput) and docs/performance.md: time integration, step costs",
        (
            ("{python}", "benchmarks/throughput.py"),
            ("{python}", "benchmarks/throughput.py", "--sizes", "1024", "--t-end", "0.5"),
            ("{python}", "benchmarks/step_costs.py"),
        ),
        4.0,
    ),
    Producer(
        "first_order_speed",
        (),
        "docs/performance.md: first-order gains over speeds and the first-order Monte Carlo",
        (
            ("{python}", "benchmarks/first_order_speeds.py", "--speeds", "500,5000,46", "--orders", "30"),
            ("{python}", "benchmarks/first_order_monte_carlo.py", "--n", "10000"),
        ),
        1.0,
    ),
    Producer(
        "campaign_example",
        (),
        "datasets/campaign_example/ (its records, wheel, truth and README: the shipped synthetic campaign)",
        (("{python}", "studies/make_campaign_example.py"),),
        0.5,
    ),
    Producer(
        "identification",
        ("docs/identification.png",),
        "docs/identification.md: the output of mwa identify on the shipped campaign (paste it there); README.md",
        (
            (
                "{mwa}",
                "identify",
                "datasets/campaign_example/campaign.toml",
                "-o",
                "datasets/campaign_example_identified.toml",
                "--report",
                "datasets/campaign_example_report.nc",
                "--plot",
                "docs/identification.png",
            ),
        ),
        3.0,
        needs=("campaign_example",),
    ),
    Producer(
        "identify_campaign",
        (),
        "docs/identification.md and docs/performance.md: the identification's accuracy and wall time on the "
        "issue's 11-speed campaign, the model's own floor on it and the balance's couplings of its sources",
        (("{python}", "benchmarks/identify_campaign.py", "--model-floor", "--couplings"),),
        14.0,
    ),
    Producer(
        "panel_coupling",
        ("docs/panel_coupling.png",),
        "README.md and docs/validation.md: the paper's wheel on a three-mode panel against the rigid base (what "
        "studies/panel_coupling.py prints)",
        (
            _study("panel_runup"),
            _study("panel_runup_rigid"),
            ("{python}", "studies/panel_coupling.py", "--datasets", "datasets", "-o", "docs/panel_coupling.png"),
        ),
        2.0,
    ),
    Producer(
        "exports",
        (),
        "README.md and docs/export.md: what the exports of the paper wheel's rigid run-up hand over (the lines "
        "fitted across a resonance, s2e's structural resonance)",
        (("{python}", "studies/export_summary.py", "datasets/panel_runup_rigid.nc"),),
        0.2,
        needs=("panel_coupling",),
    ),
    Producer(
        "structure_throughput",
        (),
        "docs/performance.md: the integrator's throughput with the wheel on a 10-mode structure against the rigid base",
        (("{python}", "benchmarks/structure_throughput.py", "--sizes", "1,16,64"),),
        4.0,
    ),
    Producer(
        "lines_vs_response",
        (),
        "docs/performance.md: line amplitudes without time integration (benchmarks/lines_vs_response.json)",
        (("{python}", "benchmarks/lines_vs_response.py"),),
        25.0,
    ),
    Producer(
        "lines_monte_carlo",
        ("docs/lines_monte_carlo.png",),
        "README.md: a thousand wheels without time integration (its wall time, P99 and P(> 1 N))",
        (
            _study("lines_monte_carlo"),
            _plot(
                "lines_monte_carlo",
                "docs/lines_monte_carlo.png",
                "--kind",
                "mc",
                "--peak",
                "IF_12",
                "--channel",
                "interface_Fy",
                "--limit",
                "1.0",
            ),
        ),
        60.0,
    ),
    Producer(
        "steady_accuracy_long",
        (),
        "docs/validation.md: the harmonic balance against 12 s integrations (benchmarks/steady_accuracy_long.json)",
        (
            (
                "{python}",
                "benchmarks/steady_accuracy.py",
                "--random",
                "32",
                "--settle",
                "4",
                "--window",
                "8",
                "--dt",
                "2.5e-5",
                "--inner-solves",
                "converged",
                "--output",
                "benchmarks/steady_accuracy_long.json",
            ),
        ),
        28.0,
    ),
)

BY_NAME = {p.name: p for p in CATALOGUE}


def figures() -> set[str]:
    """Every figure the catalogue writes, as a path relative to the repository root.

    Returns
    -------
    set of str
        The figures' paths (``docs/NAME.png``).
    """
    return {f for p in CATALOGUE for f in p.figures}


def plan(names: list[str]) -> list[Producer]:
    """The producers to run for ``names``, each after the producers whose datasets it reads, each once.

    Parameters
    ----------
    names : list of str
        Producer names of the catalogue.

    Returns
    -------
    list of Producer
        In catalogue order.

    Raises
    ------
    ValueError
        A name that is not in the catalogue.
    """
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        raise ValueError(f"--only {','.join(unknown)}: not in the catalogue; valid: {', '.join(BY_NAME)}")
    wanted: set[str] = set()
    stack = list(names)
    while stack:
        name = stack.pop()
        if name not in wanted:
            wanted.add(name)
            stack.extend(BY_NAME[name].needs)
    return [p for p in CATALOGUE if p.name in wanted]


def _argv(command: tuple[str, ...]) -> list[str]:
    mwa = Path(sys.executable).with_name("mwa")
    tools = {"{python}": sys.executable, "{mwa}": str(mwa) if mwa.exists() else (shutil.which("mwa") or "mwa")}
    return [tools.get(token, token) for token in command]


def run(producer: Producer) -> dict:
    """Runs one producer's commands in the repository root, echoing what they print.

    Parameters
    ----------
    producer : Producer
        The catalogue entry.

    Returns
    -------
    dict
        Its entry of numbers.json: per command the command line, its wall time [s] and what it printed.

    Raises
    ------
    subprocess.CalledProcessError
        A command that fails (after its output is shown).
    """
    (ROOT / "datasets").mkdir(exist_ok=True)
    load = os.getloadavg()[0]  # timings are the idle machine's only where this is well below the cores
    with tempfile.TemporaryDirectory(prefix="taichi_cache_") as cache:
        env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": cache} if producer.cold_cache else None
        steps = [_step(command, env) for command in producer.commands]
    return {
        "figures": list(producer.figures),
        "numbers": producer.numbers,
        "steps": steps,
        "taichi_cache": "empty at the start" if producer.cold_cache else "the user's (warm after the first run)",
        "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, {platform.system()}, {os.cpu_count()} cores",
        "load_average_at_start": round(load, 2),
    }


def _step(command: tuple[str, ...], env: dict | None) -> dict:
    argv = _argv(command)
    print("$", " ".join(command), flush=True)
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    sys.stderr.write(done.stderr[-4000:])  # progress and notes, then the result
    sys.stdout.write(done.stdout)
    print(f"  ({wall:.1f} s)", flush=True)
    done.check_returncode()
    # the record names files relative to the repository, never where this checkout happens to be
    stdout = done.stdout.replace(f"{ROOT}{os.sep}", "")
    return {"command": " ".join(command), "wall_s": round(wall, 2), "stdout": stdout}


def _record(name: str, entry: dict) -> None:
    numbers = json.loads(NUMBERS.read_text(encoding="utf-8")) if NUMBERS.is_file() else {}
    numbers[name] = entry
    NUMBERS.write_text(json.dumps(dict(sorted(numbers.items())), indent=1) + "\n", encoding="utf-8")


def _list() -> None:
    for p in CATALOGUE:
        print(f"{p.name}  ({p.minutes:g} min{', slow' if p.minutes > FAST_MINUTES else ''})")
        for f in p.figures:
            print(f"    figure  {f}")
        if p.numbers:
            print(f"    numbers {p.numbers}")
        for c in p.commands:
            print(f"    $ {' '.join(c)}")


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default sys.argv[1:]).

    Returns
    -------
    int
        The exit code: 0 when every producer ran, 1 when one failed, 2 for a bad option.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print the catalogue and exit")
    parser.add_argument("--only", metavar="NAME[,NAME]", help="run these producers (and those they read from)")
    parser.add_argument("--fast", action="store_true", help=f"only the producers of under {FAST_MINUTES:g} minutes")
    args = parser.parse_args(argv)
    if args.list:
        _list()
        return 0
    try:
        todo = plan(args.only.split(",")) if args.only else list(CATALOGUE)
    except ValueError as error:
        print(error, file=sys.stderr)
        return 2
    if args.fast:
        todo = [p for p in todo if p.minutes <= FAST_MINUTES]
    for producer in todo:
        print(f"== {producer.name} (about {producer.minutes:g} min on the idle 2-core machine)", flush=True)
        try:
            entry = run(producer)
        except subprocess.CalledProcessError as error:
            print(
                f"{producer.name}: {' '.join(map(str, error.cmd))} failed with exit code {error.returncode}",
                file=sys.stderr,
            )
            return 1
        _record(producer.name, entry)
    return 0


if __name__ == "__main__":
    sys.exit(main())

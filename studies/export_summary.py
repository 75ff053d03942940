"""What the exports of a run-up hand over (docs/export.md; the figures the README quotes): the lines whose C_i
was fitted across a resonance, Basilisk's U_s and U_d, and s2e's structural resonance, read back from the
files ``mwa export`` writes.

    mwa run studies/panel_runup_rigid.toml -o datasets/panel_runup_rigid.nc
    python studies/export_summary.py datasets/panel_runup_rigid.nc
"""

from __future__ import annotations

import argparse
import configparser
import json
import tempfile
from pathlib import Path

import pandas as pd

import mwa_kernels as mk


def _ini_values(path: Path) -> dict[str, str]:
    """The keys of s2e's section, each value without its ``//`` comment (as s2e's inih reads it)."""
    text = "\n".join(line for line in path.read_text().splitlines() if not line.startswith("//"))
    parser = configparser.ConfigParser(inline_comment_prefixes=("//",))
    parser.read_string(text)
    (section,) = parser.sections()
    return dict(parser[section])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runup", help="a run-up result (mwa run of a speed sweep)")
    args = parser.parse_args()
    source = mk.export.export_source(args.runup)
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        mk.export.export(source, "csv", folder / "lines.csv")
        mk.export.export(source, "basilisk", folder / "wheel.json")
        mk.export.export(source, "s2e", folder / "s2e")
        table = pd.read_csv(folder / "lines.csv", comment="#")
        wheel = json.loads((folder / "wheel.json").read_text())["set_after_create"]
        ini = _ini_values(folder / "s2e" / "reaction_wheel_jitter.ini")
    flagged = int(table["fitted_across_resonance"].sum())
    print(f"{source.provenance['wheel']}, {source.provenance['speeds']}")
    print(f"lines fitted across a resonance: {flagged} of {len(table)}")
    print(f"basilisk: U_s = {wheel['U_s']:.4g} kg m, U_d = {wheel['U_d']:.4g} kg m^2")
    frequency, bandwidth = float(ini["structural_resonance_frequency_hz"]), float(ini["bandwidth"])
    print(
        f"s2e: structural resonance {frequency:.1f} Hz, damping ratio {bandwidth / 2:.4f} "
        f"(bandwidth {bandwidth:.4g}), {ini['considers_structural_resonance']}"
    )


if __name__ == "__main__":
    main()

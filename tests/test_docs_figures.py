"""The figures of the documentation that scripts draw (docs/figures/), and what the README's quick start leaves
in a clone: only files that git ignores."""

import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCHEMATIC = ROOT / "docs" / "figures" / "model_schematic.py"


def test_the_model_schematic_script_draws_the_figure_that_the_model_page_shows(tmp_path):
    spec = importlib.util.spec_from_file_location("model_schematic", SCHEMATIC)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    figure = module.draw(tmp_path / "schematic.png")
    data = figure.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    assert module.OUTPUT == ROOT / "docs" / "model_schematic.png" and module.OUTPUT.is_file()
    page = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    assert "](model_schematic.png)" in page and "docs/figures/model_schematic.py" in page


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_what_the_quick_start_and_a_docs_build_write_is_ignored_by_git():
    written = [
        "datasets/paper_5000rpm.nc",  # mwa run studies/paper_5000rpm.toml
        "datasets/paper_5000rpm.spectrum.png",  # mwa plot datasets/paper_5000rpm.nc --kind spectrum
        "datasets/paper_5000rpm.nc.parts/part_000000.nc",  # an interrupted run's checkpoints
        "datasets/paper_5000rpm.nc.lock",
        "site/index.html",  # mkdocs build
    ]
    done = subprocess.run(["git", "check-ignore", "--no-index", *written], cwd=ROOT, capture_output=True, text=True)
    assert sorted(done.stdout.split()) == sorted(written), done.stdout + done.stderr
    kept = subprocess.run(["git", "check-ignore", "--no-index", "datasets/.gitkeep"], cwd=ROOT, capture_output=True)
    assert kept.returncode == 1  # the folder itself stays in the clone

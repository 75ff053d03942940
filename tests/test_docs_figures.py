"""The figures of the documentation that scripts draw (docs/figures/), and what the README's quick start leaves
in a clone: only files that git ignores."""

import importlib.util
import re
import shutil
import subprocess
import sys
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


def _make_figures():
    spec = importlib.util.spec_from_file_location("make_figures", ROOT / "docs" / "make_figures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def _images_the_documents_show() -> dict[str, str]:
    """Every png that README.md and docs/*.md link or show, as a path from the root -> the page that does."""
    shown = {}
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s#]+\.png)\)", page.read_text(encoding="utf-8")):
            shown[(page.parent / target).resolve().relative_to(ROOT).as_posix()] = page.name
    return shown


def test_make_figures_has_a_producer_for_every_image_of_the_readme_and_the_docs():
    catalogue = _make_figures().figures()
    shown = _images_the_documents_show()
    assert {"docs/paper_5000rpm_spectrum.png", "docs/runup_waterfall_Mx.png", "docs/campbell.png"} <= set(shown)
    missing = {image: page for image, page in shown.items() if image not in catalogue}
    assert not missing, f"images without a producer in docs/make_figures.py: {missing}"
    unshown = catalogue - set(shown)
    assert not unshown, f"docs/make_figures.py draws figures no page shows: {sorted(unshown)}"
    stray = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.png")} - catalogue
    assert not stray, f"figures in docs/ that nothing regenerates: {sorted(stray)}"


def test_make_figures_runs_only_scripts_and_studies_that_exist_and_plans_what_a_producer_reads():
    module = _make_figures()
    for producer in module.CATALOGUE:
        assert producer.commands and producer.minutes > 0, producer.name
        for command in producer.commands:
            assert command[0] in ("{python}", "{mwa}"), command
            outputs = {command[k + 1] for k, t in enumerate(command[:-1]) if t in ("-o", "--output")}
            files = [
                t for t in command if (t.endswith((".py", ".toml")) or t.startswith("studies/")) and t not in outputs
            ]
            assert all((ROOT / f).is_file() for f in files), command
    names = [p.name for p in module.plan(["paper_comparison"])]
    assert names == ["main_job", "paper_studies", "paper_comparison"]
    with pytest.raises(ValueError, match="nonsense: not in the catalogue"):
        module.plan(["nonsense"])

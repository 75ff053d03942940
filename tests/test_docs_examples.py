"""Every code example of the README and the docs runs: each ```python block is executed in a temporary
folder, each ```bash block of `mwa ...` commands runs through mwa_kernels.cli.main (exit code 0), each
```toml study is validated (parser, designs and JSON Schema). A block that is not run says why in an HTML
comment on the line before it: <!-- docs-test: not run (REASON) -->. No example uses a private module,
and the public API imports without starting Taichi."""

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "studies" / "README.md"]
SHELL = ("bash", "sh", "shell", "console")
_FENCE = re.compile(r"^```(\w*)\s*$")
_MARKER = re.compile(r"^<!--\s*docs-test:\s*(.*?)\s*-->\s*$")
_PRIVATE = re.compile(r"\b(?:mwa_kernels|mk)(?:\.[A-Za-z]\w*)*\._[a-z]\w*")


def _blocks(path: Path):
    """(language, first line number, code, marker) of every fenced block of ``path``."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, k = [], 0
    while k < len(lines):
        fence = _FENCE.match(lines[k])
        if not fence:
            k += 1
            continue
        start = k
        k += 1
        body = []
        while k < len(lines) and not lines[k].startswith("```"):
            body.append(lines[k])
            k += 1
        previous = next((lines[j] for j in range(start - 1, -1, -1) if lines[j].strip()), "")
        marker = _MARKER.match(previous.strip())
        out.append((fence.group(1).lower(), start + 1, "\n".join(body) + "\n", marker.group(1) if marker else None))
        k += 1
    return out


def _cases(kinds):
    for path in DOCS:
        if not path.exists():
            continue
        for lang, line, code, marker in _blocks(path):
            if lang in kinds:
                # <!-- docs-test: slow (REASON) -->: run with the slow checks (-m slow), not in the quick loop
                marks = [pytest.mark.slow] if (marker or "").startswith("slow") else []
                yield pytest.param(path, line, lang, code, marker, id=f"{path.relative_to(ROOT)}:{line}", marks=marks)


def _skip_if_not_run(marker):
    if marker is not None and marker.startswith("not run"):
        reason = re.fullmatch(r"not run \((.+)\)", marker)
        assert reason, f"a block that is not run must say why: <!-- docs-test: not run (REASON) -->, got {marker!r}"
        pytest.skip(f"not run: {reason.group(1)}")


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A temporary current folder with the repository's studies/ beside it (read only) and a datasets/ with
    the shipped datasets/campaign_example/ in it (read only)."""
    (tmp_path / "studies").symlink_to(ROOT / "studies")
    (tmp_path / "datasets").mkdir()
    # the shipped campaign (docs/identification.md), read only like studies/
    (tmp_path / "datasets" / "campaign_example").symlink_to(ROOT / "datasets" / "campaign_example")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    return tmp_path


@pytest.mark.parametrize("path, line, lang, code, marker", list(_cases(("python",))))
def test_python_example_runs(path, line, lang, code, marker, workdir):
    _skip_if_not_run(marker)
    import matplotlib

    matplotlib.use("Agg")
    namespace = {"__name__": "__docs_example__"}
    exec(compile(code, f"{path.name}:{line}", "exec"), namespace)  # noqa: S102 - the example is ours
    import matplotlib.pyplot as plt

    plt.close("all")


def _commands(code: str):
    """The commands of a shell block, continuation lines joined, comments dropped."""
    joined = code.replace("\\\n", " ")
    for raw in joined.splitlines():
        words = shlex.split(raw, comments=True)
        if words:
            yield raw.strip(), words


@pytest.mark.parametrize("path, line, lang, code, marker", list(_cases(SHELL)))
def test_shell_example_runs(path, line, lang, code, marker, workdir, capsys):
    _skip_if_not_run(marker)
    from mwa_kernels.cli import main

    for text, words in _commands(code):
        program = os.path.basename(words[0])
        assert program == "mwa", (
            f"{path.name}:{line}: `{text}` is not an mwa command: mark the block <!-- docs-test: not run (REASON) -->"
        )
        code_ = main(words[1:])
        out, err = capsys.readouterr()
        assert code_ == 0, f"{path.name}:{line}: `{text}` exited {code_}: {err.strip()[-500:]}"


@pytest.mark.parametrize("path, line, lang, code, marker", list(_cases(("toml",))))
def test_toml_study_example_is_valid(path, line, lang, code, marker):
    _skip_if_not_run(marker)
    data = tomllib.loads(code)
    if "study" not in data:
        pytest.skip("not a study file (a parameter table)")
    from mwa_kernels.study import build_design, parse_study, study_json_schema

    spec = parse_study(code, f"{path.name}:{line}")
    assert len(build_design(spec).params) >= 1
    jsonschema = pytest.importorskip("jsonschema")
    errors = [e.message for e in jsonschema.Draft202012Validator(study_json_schema()).iter_errors(data)]
    assert not errors, errors


def test_every_shell_block_either_runs_or_says_why_not():
    # the parametrised test above enforces it block by block; this names them all at once
    bad = []
    for path in DOCS:
        if not path.exists():
            continue
        for lang, line, code, marker in _blocks(path):
            if lang in SHELL and not (marker or "").startswith("not run"):
                bad += [f"{path.name}:{line}: {t}" for t, w in _commands(code) if os.path.basename(w[0]) != "mwa"]
    assert not bad, bad


def test_no_private_module_in_the_readme_docs_or_studies():
    files = [*DOCS, *sorted((ROOT / "studies").glob("*.py")), *sorted((ROOT / "studies").glob("*.toml"))]
    found = [
        f"{p.relative_to(ROOT)}: {m.group(0)}"
        for p in files
        if p.exists()
        for m in _PRIVATE.finditer(p.read_text(encoding="utf-8"))
    ]
    assert not found, found


def test_the_public_api_imports_without_starting_taichi():
    code = (
        "import sys, mwa_kernels as mk\n"
        "for name in mk.SUBPACKAGES: getattr(mk, name)\n"
        "assert mk.linear.modal_analysis and mk.study.sobol_indices and mk.study.tolerance_summary\n"
        "assert mk.dynamics.simulate and mk.spectra.fit_lines and mk.io.read_dataset and mk.system.SystemModel\n"
        "assert mk.disturbance.fit_disturbance_model and mk.plotting.plot_spectrum\n"
        "assert 'taichi' not in sys.modules, 'taichi was imported'\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot was imported'\n"
        "missing = [n for n in mk.__all__ if not hasattr(mk, n)]\n"
        "assert not missing, missing\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr


def test_the_subpackages_export_what_they_list():
    import mwa_kernels as mk

    for name in mk.SUBPACKAGES:
        module = getattr(mk, name)
        missing = [n for n in getattr(module, "__all__", []) if not hasattr(module, n)]
        assert not missing, (name, missing)
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        mk.nonexistent  # noqa: B018

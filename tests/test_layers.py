"""The package's layers (pyproject.toml, [tool.importlinter]): no import runs back up a layer, the kernels
read no files and draw nothing, plotting imports no analysis layer, io no physics. Checked here too, so
that the README's test command catches a broken contract as CI's lint-imports (.ci/run) does."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: lint-imports, from this interpreter's import-linter (a test dependency)
LINT = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"


def _lint(config: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", LINT, "--config", str(config), "--no-logo", "--no-cache"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_import_contracts_are_kept():
    done = _lint(ROOT / "pyproject.toml")
    assert done.returncode == 0, f"an import contract is broken:\n{done.stdout}\n{done.stderr}"
    assert ", 0 broken." in done.stdout, done.stdout


def test_a_forbidden_import_breaks_a_contract(tmp_path):
    # the check sees external packages and indirect chains: the kernels do import numpy, through _runtime too
    config = tmp_path / "probe.toml"
    config.write_text(
        '[tool.importlinter]\nroot_package = "mwa_kernels"\ninclude_external_packages = true\n'
        '[[tool.importlinter.contracts]]\nname = "probe"\ntype = "forbidden"\n'
        'source_modules = ["mwa_kernels.kernels"]\nforbidden_modules = ["numpy"]\n',
        encoding="utf-8",
    )
    done = _lint(config)
    assert done.returncode == 1 and "probe BROKEN" in done.stdout, done.stdout
    assert "mwa_kernels._runtime -> numpy" in done.stdout, done.stdout

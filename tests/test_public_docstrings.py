"""Every public function has a numpy-style docstring the API reference (mkdocstrings) can render.

For each function in the ``__all__`` of the package and of its public subpackages: a ``Parameters``
section (unless it takes none) whose entries (``name : type`` lines) are exactly the signature's
parameters, in any order, and a ``Returns`` section. Importing the packages does not start Taichi.
"""

import importlib
import inspect
import re
import subprocess
import sys

import pytest

PACKAGES = (
    "mwa_kernels",
    "mwa_kernels.bearing",
    "mwa_kernels.system",
    "mwa_kernels.linear",
    "mwa_kernels.dynamics",
    "mwa_kernels.spectra",
    "mwa_kernels.study",
    "mwa_kernels.disturbance",
    "mwa_kernels.io",
    "mwa_kernels.plotting",
    "mwa_kernels.steady",
    "mwa_kernels.tolerance",
    "mwa_kernels.identify",
    "mwa_kernels.report",
    "mwa_kernels.export",
)


def _public_functions():
    out = []
    for name in PACKAGES:
        module = importlib.import_module(name)
        for attr in module.__all__:
            obj = getattr(module, attr)
            if inspect.isfunction(obj):
                out.append(pytest.param(obj, id=f"{name}.{attr}"))
    return out


FUNCTIONS = _public_functions()


def _sections(doc: str) -> dict[str, list[str]]:
    """The numpy-style sections of a (dedented) docstring: header -> its lines."""
    lines = doc.splitlines()
    out: dict[str, list[str]] = {}
    current = None
    k = 0
    while k < len(lines):
        line = lines[k]
        underline = lines[k + 1].strip() if k + 1 < len(lines) else ""
        if line.strip() and underline and set(underline) == {"-"} and len(underline) >= len(line.strip()):
            current = line.strip()
            out[current] = []
            k += 2
            continue
        if current is not None:
            out[current].append(line)
        k += 1
    return out


def _documented_parameters(lines: list[str]) -> list[str]:
    """The names of the entries (unindented ``name : type`` lines, ``a, b : type`` allowed)."""
    names = []
    for line in lines:
        if not line.strip() or line[0].isspace():
            continue
        if line.strip() == "None":
            continue
        match = re.match(r"^(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::|$)", line)
        assert match, f"unexpected line under Parameters: {line!r}"
        names += [n.strip() for n in match.group(1).split(",")]
    return names


def _signature_parameters(func) -> list[str]:
    names = []
    for p in inspect.signature(func).parameters.values():
        if p.name == "self":
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        names.append(prefix + p.name)
    return names


def test_functions_found():
    assert len(FUNCTIONS) > 50


@pytest.mark.parametrize("func", FUNCTIONS)
def test_numpy_docstring(func):
    doc = inspect.getdoc(func)
    assert doc, "no docstring"
    sections = _sections(doc)
    assert "Returns" in sections, "no Returns section"
    expected = _signature_parameters(func)
    if not expected:
        return
    assert "Parameters" in sections, "no Parameters section"
    documented = _documented_parameters(sections["Parameters"])
    assert len(documented) == len(set(documented)), f"a parameter documented twice: {documented}"
    assert sorted(documented) == sorted(expected), (
        f"documented {documented} != signature {expected}: "
        f"missing {sorted(set(expected) - set(documented))}, extra {sorted(set(documented) - set(expected))}"
    )


def test_imports_do_not_start_taichi():
    code = (
        "import importlib, mwa_kernels\n"
        f"for name in {PACKAGES!r}:\n"
        "    importlib.import_module(name)\n"
        "assert mwa_kernels.runtime_info() is None\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)

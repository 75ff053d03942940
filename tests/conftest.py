"""Fixtures shared by the test modules.

``mwa``: the command line in this process, ``mwa(*args)`` -> (exit code, stdout, stderr);
``small_study``: the text of the small three-speed grid study the fault tests run (test_faults.py,
test_faults_inputs.py); ``write_study``: a study file under the test's tmp_path; ``without_created``:
a result without its creation time, to compare two runs of one study.
"""

import pytest

from mwa_kernels.cli import main

SMALL_SPEEDS = (3000.0, 4000.0, 5000.0)

# 20 ms runs after 10 ms of settling, one configuration per chunk: each chunk is cheap and a run has
# several chunks to interrupt, damage or resume
_SMALL_STUDY = """
[study]
name = "{name}"
chunk_size = 1
wheel = "paper"
{seed}[simulation]
t_end = 0.02
settle = 0.01
[spectrum]
max_frequency = 600.0
natural_frequencies = false
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = {speeds}
"""


@pytest.fixture
def mwa(capsys):
    """``mwa(*args)``: runs ``mwa ARGS`` in this process (each argument as str), returns (exit code,
    stdout, stderr) and clears what it printed."""

    def run(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture(scope="session")
def small_study():
    """``small_study(name, seed=None, speeds=SMALL_SPEEDS)``: the TOML text of a grid study over
    ``speeds`` [rpm] (the paper's case, spectra to 600 Hz, no natural frequencies); without a
    ``seed`` the text has no seed line (the default seed)."""

    def text(name: str, seed: int | None = None, speeds=SMALL_SPEEDS) -> str:
        seed_line = "" if seed is None else f"seed = {seed}\n"
        return _SMALL_STUDY.format(name=name, seed=seed_line, speeds=[float(s) for s in speeds])

    return text


@pytest.fixture
def write_study(tmp_path):
    """``write_study(text, name="study.toml")``: writes ``text`` to tmp_path / name, returns the path."""

    def write(text: str, name: str = "study.toml"):
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(scope="session")
def without_created():
    """``without_created(ds)``: a copy of a result without its ``created`` attribute, the one thing two
    runs of one study differ in."""

    def strip(ds):
        ds = ds.copy()
        ds.attrs.pop("created", None)
        return ds

    return strip

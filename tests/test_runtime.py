"""The Taichi runtime: one init per process, arch and precision from arguments or the environment."""

import os
import subprocess
import sys
import textwrap

import pytest

import mwa_kernels as mk
from mwa_kernels._runtime import ensure_runtime


def test_import_does_not_start_taichi():
    code = "import mwa_kernels, sys; assert 'taichi' not in sys.modules; print(mwa_kernels.runtime_info())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "None"


def test_runtime_is_started_once_and_kept():
    mk.solve_load_distribution(speed_rpm=0.0)
    info = ensure_runtime()
    assert info.arch == "cpu" and info.precision == "f64"
    assert ensure_runtime() is info
    with pytest.raises(RuntimeError, match="already runs with arch=cpu"):
        ensure_runtime(arch="vulkan")


def test_bad_arch_from_the_environment_is_named(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(
        textwrap.dedent("""
        import mwa_kernels
        try:
            mwa_kernels.solve_load_distribution()
        except ValueError as exc:
            print(exc)
    """)
    )
    env = dict(os.environ, MWA_ARCH="tpu")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120)
    assert "arch = 'tpu' (from the environment variable MWA_ARCH) is invalid" in done.stdout


@pytest.mark.slow
def test_f32_runtime_solves_to_its_own_precision(tmp_path):
    script = tmp_path / "run32.py"
    script.write_text(
        textwrap.dedent("""
        import mwa_kernels, numpy as np
        paper = mwa_kernels.Parameters.paper()
        ds = mwa_kernels.solve_load_distribution(paper, speed_rpm=[0.0, 5000.0], waviness_time=0.01)
        print(int(ds.status.max()), float(ds.displacement[0, 2]), ds.displacement.dtype)
    """)
    )
    env = dict(os.environ, MWA_PRECISION="f32")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300)
    status, w, _ = done.stdout.split()
    assert done.returncode == 0 and status == "0"
    reference = float(
        mk.solve_load_distribution(mk.Parameters.paper(), speed_rpm=0.0, waviness_time=0.01).displacement[0, 2]
    )
    assert float(w) == pytest.approx(reference, rel=1e-4)

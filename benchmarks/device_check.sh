#!/usr/bin/env bash
# GPU check (docs/performance.md): on a machine with a CUDA device, run the GPU tests and the integrator
# throughput at 1024 to 65,536 configurations in f64 and f32, within 8 minutes, and print one table.
#
#     bash benchmarks/device_check.sh            # uses $PYTHON (default: .venv/bin/python, else python3)
#
# Each stage has its own time limit, so one slow stage cannot eat the others' time; a stage that fails
# or times out is reported in the table and the script goes on.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-$([ -x .venv/bin/python ] && echo .venv/bin/python || echo python3)}
if ! "$PY" -c "import mwa_kernels, pytest" 2>/dev/null; then
  echo "installing the package into a fresh virtual environment (.venv-device)"
  python3 -m venv .venv-device && .venv-device/bin/pip install --quiet -e '.[test]' || { echo "cannot install"; exit 2; }
  PY=.venv-device/bin/python
fi
if ! "$PY" -c "import taichi as ti; ti.init(arch=ti.cuda); assert ti.lang.impl.current_cfg().arch == ti.cuda" >/dev/null 2>&1; then
  echo "no CUDA device that Taichi can use: nothing to check"; exit 2
fi
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
out=$(mktemp -d)
echo "== GPU tests (f64 and f32 against the CPU)"
timeout 150 "$PY" -m pytest -q -p no:cacheprovider tests/test_scale.py -k "gpu" 2>&1 | tail -3
for precision in f64 f32; do
  echo "== throughput, cuda, $precision"
  MWA_ARCH=cuda MWA_PRECISION=$precision timeout 140 "$PY" benchmarks/throughput.py \
    --sizes 1024,4096,16384,65536 --t-end 0.01 --no-ball-share > "$out/$precision.txt" 2>&1 \
    || echo "(stage ended early: exit $?)" >> "$out/$precision.txt"
done
echo
echo "| precision | configurations | wall [s] | start-up [s] | integration [s] | config-s / s, end to end | config-s / s, integration | right-hand side [us, per configuration] |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
for precision in f64 f32; do
  grep -E '^\| [0-9]' "$out/$precision.txt" | sed "s/^|/| $precision |/"
  grep -E 'ended early|Error' "$out/$precision.txt" | sed "s/^/$precision: /"
done

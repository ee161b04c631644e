#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Creates a Python virtual environment with onnxruntime and OpenVINO from PyPI: the ONNX runtimes
# of the U-Net benchmark anchors (benchmarks/onnx_runtime_benchmark.py, run by
# scripts/bench_unet.sh) and of the ONNX export test (Debian 12 has no package that runs an ONNX
# graph; docs/engine.md, section on the ONNX export). About 200 MB.
# Usage: scripts/setup_onnx_venv.sh [VENV_DIR]   (default: build/onnx-venv). Idempotent.
set -euo pipefail
venv="${1:-$(cd "$(dirname "$0")/.." && pwd)/build/onnx-venv}"
check='import numpy, onnxruntime, openvino; print(f"onnxruntime {onnxruntime.__version__}, openvino {openvino.__version__}")'
if [[ -x "$venv/bin/python" ]] && versions=$("$venv/bin/python" -c "$check" 2>/dev/null); then
  echo "setup_onnx_venv: $venv ready ($versions)"
  exit 0
fi
/usr/bin/python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check onnxruntime openvino numpy
echo "setup_onnx_venv: $venv made ($("$venv/bin/python" -c "$check"))"

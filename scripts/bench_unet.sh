#!/usr/bin/env bash
# U-Net engine benchmark and the PyTorch CPU baselines in the same run (same machine, same
# moment): build/bin/unet_benchmark, then benchmarks/unet_torch_benchmark.py with Debian's
# python3-torch and, when present, the newest PyTorch of build/torch-venv
# (scripts/setup_torch_venv.sh), each with 2 threads and the glibc malloc tuning of docs/engine.md
# section 1.3 (without it PyTorch is several times slower); then, when build/onnx-venv exists
# (scripts/setup_onnx_venv.sh), the ONNX runtime anchors of docs/engine.md section 8: the shipped
# model exported to build/ness-st.onnx, its forward timed by onnxruntime and OpenVINO
# (benchmarks/onnx_runtime_benchmark.py, 2 threads, f32).
# Usage: scripts/bench_unet.sh [benchmark filter regex]   (needs a built build/)
# Env: NESS_TORCH_CASES (e.g. "fwd640x480 train560x1"; the ONNX runtimes take its fwd cases),
# NESS_TORCH_VENV, NESS_ONNX_VENV, NESS_BENCH_REPS.
set -euo pipefail
cd "$(dirname "$0")/.."
filter=${1:-.}
echo "== ness U-Net engine ($(date -u +%FT%TZ))"
NESS_CL_CACHE_DIR=${NESS_CL_CACHE_DIR:-off} build/bin/unet_benchmark --benchmark_filter="$filter" \
  --benchmark_repetitions=${NESS_BENCH_REPS:-1}
venv=${NESS_TORCH_VENV:-build/torch-venv}
pythons=(/usr/bin/python3)
[[ -x "$venv/bin/python" ]] && pythons+=("$venv/bin/python")
for py in "${pythons[@]}"; do
  echo "== PyTorch CPU baseline ($py)"
  MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_TOP_PAD_=536870912 \
    OMP_NUM_THREADS=2 NESS_TORCH_THREADS=2 "$py" benchmarks/unet_torch_benchmark.py \
    ${NESS_TORCH_CASES:-}
done
onnx_venv=${NESS_ONNX_VENV:-build/onnx-venv}
if [[ ! -x "$onnx_venv/bin/python" ]]; then
  echo "== ONNX runtimes: skipped, no $onnx_venv (make it with scripts/setup_onnx_venv.sh)"
  exit 0
fi
onnx_cases=()
for c in ${NESS_TORCH_CASES:-fwd640x480 fwd1920x1080}; do [[ $c == fwd* ]] && onnx_cases+=("$c"); done
if [[ ${#onnx_cases[@]} -eq 0 ]]; then
  echo "== ONNX runtimes: skipped, no fwd case in NESS_TORCH_CASES (they time inference only)"
  exit 0
fi
echo "== ONNX export of models/ness-st.safetensors (/usr/bin/python3)"
/usr/bin/python3 scripts/export_onnx.py models/ness-st.safetensors build/ness-st.onnx \
  --check-python "$onnx_venv/bin/python"
echo "== ONNX runtimes ($onnx_venv/bin/python)"
MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_TOP_PAD_=536870912 \
  OMP_NUM_THREADS=2 NESS_ONNX_THREADS=2 "$onnx_venv/bin/python" benchmarks/onnx_runtime_benchmark.py \
  build/ness-st.onnx "${onnx_cases[@]}"

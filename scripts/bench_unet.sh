#!/usr/bin/env bash
# U-Net engine benchmark and the PyTorch CPU baselines in the same run (same machine, same
# moment): build/bin/unet_benchmark, then benchmarks/unet_torch_benchmark.py with Debian's
# python3-torch and, when present, the newest PyTorch of build/torch-venv
# (scripts/setup_torch_venv.sh), each with 2 threads and the glibc malloc tuning of docs/engine.md
# section 1.3 (without it PyTorch is several times slower).
# Usage: scripts/bench_unet.sh [benchmark filter regex]   (needs a built build/)
# Env: NESS_TORCH_CASES (e.g. "fwd640x480 train560x1"), NESS_TORCH_VENV, NESS_BENCH_REPS.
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

#!/usr/bin/env bash
# U-Net engine benchmark and the PyTorch CPU baseline in the same run (same machine, same
# moment): build/bin/unet_benchmark, then benchmarks/unet_torch_benchmark.py with 2 threads and
# the glibc malloc tuning of engine.md section 1.7 (without it PyTorch is several times slower).
# Usage: scripts/bench_unet.sh [benchmark filter regex]   (needs a built build/ and python3-torch)
set -euo pipefail
cd "$(dirname "$0")/.."
filter=${1:-.}
echo "== ness U-Net engine ($(date -u +%FT%TZ))"
NESS_CL_CACHE_DIR=${NESS_CL_CACHE_DIR:-off} build/bin/unet_benchmark --benchmark_filter="$filter" \
  --benchmark_repetitions=${NESS_BENCH_REPS:-1}
echo "== PyTorch CPU baseline"
MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_TOP_PAD_=536870912 \
  OMP_NUM_THREADS=2 NESS_TORCH_THREADS=2 "${NESS_TORCH_PYTHON:-/usr/bin/python3}" \
  benchmarks/unet_torch_benchmark.py ${NESS_TORCH_CASES:-}

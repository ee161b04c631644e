#!/usr/bin/env bash
# The README's test command: installs missing dependencies, builds with warnings as errors and
# runs the whole test suite (every test, device tests on the PoCL CPU device included).
#   scripts/run_tests.sh               Release build in build/
#   scripts/run_tests.sh --sanitizers  Debug + AddressSanitizer + UBSan build in build-asan/
# The release run also makes build/python-venv with the Python package (scripts/setup_python_venv.sh)
# for python/package_test; the sanitizer build has NESS_PYTHON OFF (its default with
# NESS_ENABLE_ASAN: no Python module is built or loaded under ASan, the test is not registered).
# Extra arguments after -- go to ctest (for example: -- -L device, -- -R host/).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=release
if [[ "${1:-}" == "--sanitizers" ]]; then mode=sanitizers; shift; fi
[[ "${1:-}" == "--" ]] && shift

scripts/install_deps.sh
# The onnxruntime venv of tests/python/onnx_export_test (from PyPI: Debian 12 has no ONNX runtime).
scripts/setup_onnx_venv.sh
# Test data from Debian packages (graf1 -> graf3 of opencv-doc) for tests/eval.
[[ -f data/debian/root/usr/share/doc/opencv-doc/examples/data/graf1.png ]] ||
  scripts/fetch_photos.sh --opencv-doc-only
jobs=$(nproc)
retry=()
if [[ $mode == release ]]; then
  build=build
  # The Python package (docs/python.md): build/python-venv with `pip install .` (its build in
  # build-python/), for tests/python/package_tests.cmake's python/package_test.
  scripts/setup_python_venv.sh
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DNESS_WERROR=ON -DNESS_PYTHON=ON
else
  build=build-asan
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DNESS_WERROR=ON -DNESS_ENABLE_ASAN=ON \
    -DNESS_ENABLE_UBSAN=ON -DNESS_BUILD_BENCHMARKS=OFF -DNESS_MPI=OFF
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan_suppressions.txt}
  # LeakSanitizer's tracer sometimes crashes at the exit-time scan of a process that ran PoCL
  # kernels ("Tracer caught signal 11" on a bogus dynamic-TLS entry), after all its tests passed:
  # a test that fails is run once more. The tests are deterministic, so a real failure fails
  # both runs, and ctest's output shows both. (nn/elementwise_test, which hits it 9 times in 10,
  # runs without leak checks: tests/nn/CMakeLists.txt.)
  retry=(--repeat until-pass:2)
  # Without MPI here (Open MPI's own allocations would fill LeakSanitizer's report): the engine's
  # data-parallel exchange is covered by host/nn/unet_data_parallel_test (ranks as threads), and
  # libness/training/no_mpi_cli_test checks the refusal of a build without MPI.
fi
cmake --build "$build" -j"$jobs"
# Tests never depend on a program cache left by an earlier run.
export NESS_CL_CACHE_DIR=off
cd "$build" && ctest --output-on-failure -j"$jobs" "${retry[@]}" "$@"

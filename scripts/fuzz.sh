#!/usr/bin/env bash
# Builds the libFuzzer targets of the parsers (fuzz/, clang with ASan + UBSan) in build-fuzz/ and
# runs each on its seed corpus (docs/reliability.md, section Fuzzing).
#   scripts/fuzz.sh [--time SECONDS | --runs N] [--seed S] [TARGET...]
# --time: seconds per target (default 10); --runs: executions per target instead; --seed:
# libFuzzer's random seed (default: a new one each run; CI fixes it so that a landing does not
# depend on luck, long runs explore). No TARGET: all but hdf5 (see below).
# New inputs go to build-fuzz/corpus/<target> (the seeds in fuzz/corpus/ are only read), a
# failing input to build-fuzz/artifacts/. Exits non-zero at the first target that fails; the last
# lines of each run (executions, time) are printed.
set -euo pipefail
cd "$(dirname "$0")/.."
limit=(-max_total_time=10)
seed=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --time) limit=(-max_total_time="$2"); shift 2 ;;
    --runs) limit=(-runs="$2"); shift 2 ;;
    --seed) seed=(-seed="$2"); shift 2 ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    *) break ;;
  esac
done
cxx=$(command -v clang++-14 || command -v clang++ || true)
cc=$(command -v clang-14 || command -v clang || true)
if [[ -z $cxx || -z $cc ]]; then
  echo "fuzz.sh: needs clang (Debian clang-14 and libclang-rt-14-dev)" >&2
  exit 1
fi
build=build-fuzz
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_CXX_COMPILER="$cxx" -DNESS_FUZZ=ON -DNESS_WERROR=ON -DNESS_BUILD_TESTS=OFF \
  -DNESS_BUILD_BENCHMARKS=OFF "${launcher[@]}" >/dev/null
cmake --build "$build" -j"$(nproc)"
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  for f in fuzz/*_fuzzer.cpp; do
    t=$(basename "$f" _fuzzer.cpp)
    # hdf5 finds memory errors inside libhdf5 1.10.8 within minutes (docs/reliability.md,
    # section Fuzzing), which ness cannot fix: run it by name.
    [[ $t == hdf5 ]] && continue
    targets+=("$t")
  done
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan_suppressions.txt}
mkdir -p "$build/artifacts"
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t"
  echo "== fuzz_$t ${limit[*]} ${seed[*]}"
  log="$build/fuzz_$t.log"
  start=$(date +%s)
  extra=()
  asan=$ASAN_OPTIONS
  if [[ $t == hdf5 ]]; then
    # libhdf5 (not instrumented, not ness) asks malloc for sizes read from a damaged file, up
    # to petabytes: malloc returns NULL as it would without ASan, and libhdf5 reports an error
    # (docs/reliability.md, section Fuzzing). The 2 GiB RSS limit still holds.
    extra=(-malloc_limit_mb=1048576)
    asan=$asan:allocator_may_return_null=1
  fi
  if ! ASAN_OPTIONS=$asan "$build/bin/fuzz_$t" "${limit[@]}" "${seed[@]}" -timeout=20 -rss_limit_mb=2048 \
      -max_len=16384 -print_final_stats=1 -print_funcs=0 "${extra[@]}" \
      -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "fuzz/corpus/$t" >"$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz.sh: fuzz_$t failed (log $log, input in $build/artifacts/)" >&2
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  echo "ok fuzz_$t: $runs executions in $(( $(date +%s) - start )) s"
done

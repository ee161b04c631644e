// SPDX-License-Identifier: MIT
// Host runtime overheads: kernel launch + finish round trip, and a program-cache memory hit.
#include <benchmark/benchmark.h>

#include "benchmarks/benchmark_util.hpp"
#include "host/buffer.hpp"
#include "host/launch/launch_util.hpp"
#include "host/runtime.hpp"

namespace {

ness::host::Runtime& Rt() { return ness::bench::BenchRuntime(); }

void BM_LaunchAndFinish(benchmark::State& state) {
  auto& rt = Rt();
  const int n = static_cast<int>(state.range(0));
  ness::host::DeviceBuffer<float> x(rt.context(), n);
  ness::host::DeviceBuffer<float> y(rt.context(), n);
  x.Fill(rt.queue(), 1.0f);
  cl::Kernel kernel = rt.GetKernel("common/selfcheck.cl", "selfcheck_axpb");
  ness::host::SetArgs(kernel, x, y, 2.0f, 1.0f, n);
  for (auto _ : state) {
    ness::host::Launch(
        rt.queue(), kernel, cl::NDRange(ness::host::RoundUp(n, 64)), cl::NDRange(64));
    rt.Finish();
  }
  state.SetBytesProcessed(state.iterations() * int64_t(n) * 8);
}
BENCHMARK(BM_LaunchAndFinish)->Arg(1)->Arg(1 << 20)->UseRealTime();

void BM_ProgramCacheMemoryHit(benchmark::State& state) {
  auto& rt = Rt();
  rt.GetProgram("common/selfcheck.cl");
  for (auto _ : state) benchmark::DoNotOptimize(rt.GetProgram("common/selfcheck.cl"));
}
BENCHMARK(BM_ProgramCacheMemoryHit);

}  // namespace

BENCHMARK_MAIN();

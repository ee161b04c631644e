// SPDX-License-Identifier: MIT
// The NeSS U-Net engine on the selected OpenCL device (the paper's network, docs/algorithm.md
// section 6): inference forward at 640x480 and 1920x1080 (padded to 1088 rows), one training step
// (forward, loss on 1024 keypoints per image, backward, Adam) at 256x256 and 560x560 crops, batch 1
// and 7. Counters: GFLOP/s (2 FLOP per multiply-add of the convolutions), peak device memory (MiB).
// The PyTorch CPU baseline of the same cases: benchmarks/unet_torch_benchmark.py
// (scripts/bench_unet.sh runs both in one go).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>

#include "benchmarks/benchmark_util.hpp"
#include "host/nn/unet.hpp"
#include "host/runtime.hpp"

namespace {

using ness::host::nn::UNetArch;
using ness::host::nn::UNetEngine;

ness::host::Runtime& Rt() { return ness::bench::BenchRuntime(); }

// Multiply-adds per forward pass of the convolutions (3x3 and transposed 2x2) at h x w.
double ForwardMacs(const UNetArch& a, int h, int w) {
  double macs = 0;
  const auto& d = a.down_channels;
  auto px = [&](int level) { return double(h >> level) * double(w >> level); };
  macs += px(0) * 9.0 * (a.in_channels * d[0] + d[0] * d[0]);
  for (int l = 1; l < a.levels(); ++l) macs += px(l) * 9.0 * (d[l - 1] * d[l] + d[l] * d[l]);
  for (int i = 0; i + 1 < a.levels(); ++i) {
    const int lv = a.levels() - 2 - i, in = a.UpIn(i), cat = in + a.UpSkip(i);
    macs += px(lv + 1) * 4.0 * in * in;
    macs += px(lv) * 9.0 * (cat * cat + cat * a.UpOut(i));
  }
  return macs;
}

std::vector<float> RandomImage(int n, int h, int w) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> x(size_t(n) * 3 * h * w);
  for (auto& v : x) v = u(rng);
  return x;
}

void BM_UNetForward(benchmark::State& state) {
  // As NessModel::ComputeMap does: zero-pad to a multiple of 16 (1920x1080 runs as 1920x1088).
  const int w = (static_cast<int>(state.range(0)) + 15) / 16 * 16;
  const int h = (static_cast<int>(state.range(1)) + 15) / 16 * 16;
  const UNetArch arch = UNetArch::Paper();
  UNetEngine<float> engine(Rt(), arch, 1);
  ness::host::nn::Tensor<float> input(Rt().context(), Rt().queue(), 1, 3, h, w);
  input.Upload(Rt().queue(), RandomImage(1, h, w));
  engine.Forward(input.view(), false);  // warm-up: kernel builds, allocation
  Rt().Finish();
  for (auto _ : state) {
    engine.Forward(input.view(), false);
    Rt().Finish();
  }
  const double flop = 2.0 * ForwardMacs(arch, h, w);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flop * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_MiB"] = double(engine.memory().peak) / (1 << 20);
  // Per-kernel device times of one pass (to stderr; GFLOP/s per layer type).
  ness::host::KernelTimer timer;
  engine.context().set_timer(&timer);
  engine.Forward(input.view(), false);
  Rt().Finish();
  engine.context().set_timer(nullptr);
  std::fprintf(stderr, "forward %dx%d per kernel:\n%s", w, h, timer.Report().c_str());
}

void BM_UNetTrainStep(benchmark::State& state) {
  const int s = static_cast<int>(state.range(0)), n = static_cast<int>(state.range(1));
  const int k = 1024;
  const UNetArch arch = UNetArch::Paper();
  UNetEngine<float> engine(Rt(), arch, 1);
  const std::vector<float> x = RandomImage(n, s, s);
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> pos(0.5f, s - 0.5f), t(0, 4);
  std::vector<float> kp, target, mask;
  for (int i = 0; i < n * k; ++i) {
    kp.push_back(pos(rng));
    kp.push_back(pos(rng));
    target.push_back(t(rng));
    mask.push_back(1.0f);
  }
  ness::host::nn::AdamOptions adam;
  engine.TrainStep(x, n, s, s, kp, target, mask, k, adam);  // warm-up
  for (auto _ : state) engine.TrainStep(x, n, s, s, kp, target, mask, k, adam);
  ness::host::KernelTimer timer;  // per-kernel device times of one step (stderr)
  engine.context().set_timer(&timer);
  engine.TrainStep(x, n, s, s, kp, target, mask, k, adam);
  Rt().Finish();
  engine.context().set_timer(nullptr);
  std::fprintf(
      stderr, "train step %dx%d batch %d per kernel:\n%s", s, s, n, timer.Report().c_str());
  // Forward + backward-data + backward-weights: 3 x the forward's multiply-adds.
  const double flop = 3.0 * 2.0 * ForwardMacs(arch, s, s) * n;
  state.counters["GFLOP/s"] =
      benchmark::Counter(flop * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_MiB"] = double(engine.memory().peak) / (1 << 20);
}

BENCHMARK(BM_UNetForward)->Apply([](benchmark::internal::Benchmark* b) {
  ness::bench::AtImageSizes(b);
});
BENCHMARK(BM_UNetTrainStep)->Apply([](benchmark::internal::Benchmark* b) {
  for (int batch : {1, 7})
    for (int crop : {256, 560}) b->Args({crop, batch});
  ness::bench::WallTimeMs(b);
});

}  // namespace

BENCHMARK_MAIN();

// SPDX-License-Identifier: MIT
// Stability score engine (docs/algorithm.md section 5): lambda for 1024 keypoints x 100
// homographies on one 560 x 560 image (goal <= 50 ms on the 2-core PoCL CPU), per lane width, with
// device time per kernel (KernelTimer) and the arithmetic rate of the displacement kernel.
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "ness/detector.hpp"
#include "ness/stability.hpp"

#include "benchmarks/benchmark_util.hpp"
#include "host/launch/stability.hpp"
#include "host/runtime.hpp"

namespace {

ness::host::Runtime& Rt() { return ness::bench::BenchRuntime(); }

cv::Mat RandomImage(int rows, int cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  cv::Mat noise(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) noise.at<float>(r, c) = u(rng);
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), 1.5);
  cv::normalize(smooth, smooth, 0, 1, cv::NORM_MINMAX);
  return smooth;
}

// Floating-point operations per (keypoint, homography) pair of stability_displacements, FMA = 2:
// stage 1 100 x 7, stage 2 90 x 3 + 81 x 3, derivatives and products 49 x 15, window
// 105 x 4 + 75 x 4, eigenvalue 25 x 9, accumulation 6.
constexpr double kFlopsPerPair = 700 + 270 + 243 + 735 + 420 + 300 + 225 + 6;

// Args: keypoints, homographies, lanes per work-item (VEC).
void BM_StabilityLambda(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int m = static_cast<int>(state.range(1));
  const int vec = static_cast<int>(state.range(2));
  auto& rt = Rt();
  const cv::Mat image = RandomImage(560, 560, 1);
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> u(0, 559);
  std::vector<ness::host::StabilityKeypoint> keys(n);
  for (auto& k : keys) k = {0, u(rng), u(rng)};
  ness::StabilityOptions options;
  options.num_homographies = m;
  ness::HomographySampler sampler(options);
  const ness::host::StabilityGeometry geo{5, 2, 19};
  ness::host::StabilityLaunchConfig config;
  config.vec = vec;
  ness::host::StabilityLauncher launcher(rt, geo, config);
  const auto homs = sampler.Sample();
  launcher.Run({image}, keys, ness::host::BuildStabilityTables(homs, geo, 0.5));  // warm-up
  ness::host::KernelTimer timer;
  for (auto _ : state) {
    // Per call: tables on the host, upload, the three kernels, read-back.
    const auto tables = ness::host::BuildStabilityTables(homs, geo, 0.5);
    benchmark::DoNotOptimize(launcher.Run({image}, keys, tables, &timer));
  }
  const auto ms = timer.Collect();
  const double iters = static_cast<double>(state.iterations());
  for (const auto& [name, total] : ms) state.counters[name + "_ms"] = total / iters;
  const double disp_ms = ms.count("stability_displacements") ? ms.at("stability_displacements") : 0;
  if (disp_ms > 0)
    state.counters["GFLOP/s"] = kFlopsPerPair * n * m * iters / (disp_ms * 1e-3) / 1e9;
}
BENCHMARK(BM_StabilityLambda)->Apply([](benchmark::internal::Benchmark* b) {
  for (int lanes : {16, 8, 4, 1}) b->Args({1024, 100, lanes});
  ness::bench::WallTimeMs(b);
});

// The public API path (sampling the homographies included).
void BM_StabilityScorer(benchmark::State& state) {
  ness::StabilityOptions options;
  auto scorer = ness::StabilityScorer::Create(options);
  const cv::Mat image = RandomImage(560, 560, 1);
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> u(0, 559);
  std::vector<cv::Point> pts(1024);
  for (auto& p : pts) p = {u(rng), u(rng)};
  scorer->Compute(image, pts);
  for (auto _ : state) benchmark::DoNotOptimize(scorer->Compute(image, pts));
}
BENCHMARK(BM_StabilityScorer)->Apply(ness::bench::WallTimeMs);

// SS-ST end to end at 640 x 480 (goal <= 1 s; paper: 403.9 ms on a 2080 Ti) on the
// repository's photo data/images/building.jpg, resized: Detect() wall time, k = 2048, with
// the stage times of DetectTimings and the candidate counts.
void BM_SsStEndToEnd(benchmark::State& state) {
  cv::Mat image;
  try {
    image = ness::bench::BuildingPhoto(640, 480);
  } catch (const ness::IoError& e) {
    state.SkipWithError(e.what());
    return;
  }
  ness::DetectorOptions options;
  options.kind = state.range(0) ? ness::DetectorKind::kRsSt : ness::DetectorKind::kSsSt;
  options.num_keypoints = 2048;
  auto detector = ness::Detector::Create(options);
  detector->Detect(image);  // warm-up: program builds
  ness::DetectTimings sum;
  for (auto _ : state) {
    benchmark::DoNotOptimize(detector->Detect(image));
    ness::bench::AddTimings(detector->last_timings(), &sum);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["maps_upload_ms"] = sum.upload_ms / n;
  state.counters["grey_ms"] = sum.grey_ms / n;
  state.counters["score_ms"] = sum.score_ms / n;
  state.counters["nms_ms"] = sum.nms_ms / n;
  state.counters["stability_ms"] = sum.stability_ms / n;
  state.counters["select_ms"] = sum.select_ms / n;
  state.counters["candidates"] = sum.num_candidates;
  state.counters["salient"] = sum.num_salient;  // S above the saliency threshold
  state.counters["scored"] = sum.num_scored;    // all candidates when fewer than k are salient
}
BENCHMARK(BM_SsStEndToEnd)->Arg(0)->Arg(1)->Apply(ness::bench::WallTimeMs);

}  // namespace

BENCHMARK_MAIN();

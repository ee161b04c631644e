// SPDX-License-Identifier: MIT
// Full Shi-Tomasi detection (upload, grey, score, NMS, top 2048, sub-pixel) on the selected
// device vs cv::goodFeaturesToTrack (min-eigenvalue mode, 2048 corners, minDistance 3: the
// spacing 5x5 NMS guarantees, qualityLevel 1e-6 so that the threshold does not limit it), on the
// same images (data/images/building.jpg resized to 640x480 and 1920x1080) in the same run.
// Per-stage device times of ness are reported as counters.
#include <benchmark/benchmark.h>

#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ness/detector.hpp"
#include "ness/error.hpp"

#include "benchmarks/benchmark_util.hpp"
#include "libness/src/subpixel_tensor.hpp"

namespace {

cv::Mat Image(int width, int height) { return ness::bench::BuildingPhoto(width, height); }

// method 0: SubpixelMethod::kNewton (docs/algorithm.md section 4), 1: kTensor (the default).
// device_select: DetectorOptions::select_on_device.
ness::Detector& Det(int method, int device_select) {
  static std::unique_ptr<ness::Detector> det[2][2];
  auto& d = det[method][device_select];
  if (!d) {
    ness::DetectorOptions o;
    o.num_keypoints = 2048;
    o.subpixel_method = method == 0 ? ness::SubpixelMethod::kNewton : ness::SubpixelMethod::kTensor;
    o.select_on_device = device_select != 0;
    d = ness::Detector::Create(o);
  }
  return *d;
}

void BM_NessShiTomasi(benchmark::State& state) {
  const cv::Mat image = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  auto& det = Det(static_cast<int>(state.range(2)), static_cast<int>(state.range(3)));
  det.Detect(image);  // build programs, allocate buffers
  ness::DetectTimings sum;
  size_t n = 0;
  for (auto _ : state) {
    auto d = det.Detect(image);
    benchmark::DoNotOptimize(d.keypoints.data());
    n = d.keypoints.size();
    ness::bench::AddTimings(det.last_timings(), &sum);
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["keypoints"] = static_cast<double>(n);
  state.counters["candidates"] = sum.num_candidates;
  state.counters["upload_ms"] = sum.upload_ms / it;
  state.counters["grey_ms"] = sum.grey_ms / it;
  state.counters["score_ms"] = sum.score_ms / it;
  state.counters["nms_ms"] = sum.nms_ms / it;
  state.counters["select_ms"] = sum.select_ms / it;
  state.counters["subpixel_ms"] = sum.subpixel_ms / it;
  state.counters["sort_ms"] = sum.sort_ms / it;
}

void BM_OpenCvGoodFeaturesToTrack(benchmark::State& state) {
  const cv::Mat image = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<cv::Point2f> corners;
  for (auto _ : state) {
    // The same work as ness: colour conversion included.
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    cv::goodFeaturesToTrack(grey, corners, 2048, 1e-6, 3.0, cv::noArray(), 3, false);
    benchmark::DoNotOptimize(corners.data());
  }
  state.counters["keypoints"] = static_cast<double>(corners.size());
}

// A batch of 8 images (building.jpg resized, every other one flipped): DetectBatch (two queues,
// overlapped) vs 8 Detect calls, per image. range(2): 0 = Detect loop, 1 = DetectBatch.
void BM_NessBatch(benchmark::State& state) {
  const cv::Mat base = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<cv::Mat> images;
  for (int i = 0; i < 8; ++i) {
    cv::Mat m;
    cv::flip(base, m, i % 3 - 1);
    images.push_back(m);
  }
  auto& det = Det(1, 0);
  det.DetectBatch(images);
  for (auto _ : state) {
    if (state.range(2) == 1) {
      auto out = det.DetectBatch(images);
      benchmark::DoNotOptimize(out.data());
    } else {
      for (const auto& m : images) {
        auto d = det.Detect(m);
        benchmark::DoNotOptimize(d.keypoints.data());
      }
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(images.size()));
}

// The kTensor refinement alone, single thread, at the 2048 keypoints of a 640x480 image: CPU
// time per 2048 keypoints (the host cost DetectTimings::subpixel_ms spreads over threads).
void BM_TensorOffsets2048(benchmark::State& state) {
  const cv::Mat image = Image(640, 480);
  ness::DetectorOptions o;
  o.subpixel = false;
  const auto kps = ness::Detector::Create(o)->Detect(image).keypoints;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 1.0 / 255.0);
  for (auto _ : state) {
    float sum = 0;
    for (const auto& k : kps) {
      const auto off =
          ness::internal::TensorSubpixelOffset(grey, static_cast<int>(k.x), static_cast<int>(k.y));
      sum += off.x + off.y;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["keypoints"] = static_cast<double>(kps.size());
}
BENCHMARK(BM_TensorOffsets2048)->Unit(benchmark::kMillisecond);

BENCHMARK(BM_NessBatch)
    ->ArgNames({"w", "h", "batch"})
    ->Apply([](benchmark::internal::Benchmark* b) {
      ness::bench::AtImageSizes(b, {{0}, {1}});
    });
BENCHMARK(BM_NessShiTomasi)
    ->ArgNames({"w", "h", "tensor", "device_select"})
    ->Apply([](benchmark::internal::Benchmark* b) {
      ness::bench::AtImageSizes(b, {{0, 0}, {0, 1}, {1, 0}});
    });
BENCHMARK(BM_OpenCvGoodFeaturesToTrack)->Apply([](benchmark::internal::Benchmark* b) {
  ness::bench::AtImageSizes(b);
});

}  // namespace

BENCHMARK_MAIN();

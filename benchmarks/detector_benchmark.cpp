// SPDX-License-Identifier: MIT
// Full Shi-Tomasi detection (upload, grey, score, NMS, top 2048, sub-pixel) on the selected
// device vs cv::goodFeaturesToTrack (min-eigenvalue mode, 2048 corners, minDistance 3: the
// spacing 5x5 NMS guarantees, qualityLevel 1e-6 so that the threshold does not limit it), on the
// same images (data/images/building.jpg resized to 640x480 and 1920x1080) in the same run.
// Per-stage device times of ness are reported as counters.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ness/detector.hpp"
#include "ness/error.hpp"

namespace {

cv::Mat Image(int width, int height) {
  const char* dir = std::getenv("NESS_SOURCE_DIR");
  const std::string path =
      std::string(dir ? dir : NESS_SOURCE_DIR_DEFAULT) + "/data/images/building.jpg";
  cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
  if (m.empty()) throw ness::IoError("cannot read " + path);
  cv::Mat out;
  cv::resize(m, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return out;
}

ness::Detector& Det() {
  static auto det = [] {
    ness::DetectorOptions o;
    o.num_keypoints = 2048;
    return ness::Detector::Create(o);
  }();
  return *det;
}

void BM_NessShiTomasi(benchmark::State& state) {
  const cv::Mat image = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  auto& det = Det();
  det.Detect(image);  // build programs, allocate buffers
  ness::DetectTimings sum;
  size_t n = 0;
  for (auto _ : state) {
    auto d = det.Detect(image);
    benchmark::DoNotOptimize(d.keypoints.data());
    n = d.keypoints.size();
    const auto t = det.last_timings();
    sum.upload_ms += t.upload_ms;
    sum.grey_ms += t.grey_ms;
    sum.score_ms += t.score_ms;
    sum.nms_ms += t.nms_ms;
    sum.select_ms += t.select_ms;
    sum.num_candidates = t.num_candidates;
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["keypoints"] = static_cast<double>(n);
  state.counters["candidates"] = sum.num_candidates;
  state.counters["upload_ms"] = sum.upload_ms / it;
  state.counters["grey_ms"] = sum.grey_ms / it;
  state.counters["score_ms"] = sum.score_ms / it;
  state.counters["nms_ms"] = sum.nms_ms / it;
  state.counters["select_ms"] = sum.select_ms / it;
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

BENCHMARK(BM_NessShiTomasi)
    ->Args({640, 480})
    ->Args({1920, 1080})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_OpenCvGoodFeaturesToTrack)
    ->Args({640, 480})
    ->Args({1920, 1080})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

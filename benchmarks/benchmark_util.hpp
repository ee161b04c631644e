// SPDX-License-Identifier: MIT
// Setup shared by the benchmark programs: the runtime of the default device, the repository's
// photo at a given size, sums of DetectTimings, and the registration of the image sizes and the
// wall-time milliseconds the device benchmarks report in.
#pragma once

#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <initializer_list>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "ness/detector.hpp"
#include "ness/error.hpp"

#include "host/runtime.hpp"

namespace ness::bench {

// The runtime of the default device, shared by every benchmark of the program.
inline host::Runtime& BenchRuntime() {
  static auto runtime = host::Runtime::Create(DeviceOptions{});
  return *runtime;
}

// data/images/building.jpg of $NESS_SOURCE_DIR (default: this source tree), resized to
// width x height. Throws IoError when it cannot be read.
inline cv::Mat BuildingPhoto(int width, int height) {
  const char* dir = std::getenv("NESS_SOURCE_DIR");
  const std::string path =
      std::string(dir ? dir : NESS_SOURCE_DIR_DEFAULT) + "/data/images/building.jpg";
  const cv::Mat photo = cv::imread(path, cv::IMREAD_COLOR);
  if (photo.empty()) throw IoError("cannot read " + path);
  cv::Mat out;
  cv::resize(photo, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return out;
}

// Adds the stage times of `t` to *sum and keeps its (latest) counts.
inline void AddTimings(const DetectTimings& t, DetectTimings* sum) {
  sum->upload_ms += t.upload_ms;
  sum->grey_ms += t.grey_ms;
  sum->score_ms += t.score_ms;
  sum->nms_ms += t.nms_ms;
  sum->select_ms += t.select_ms;
  sum->sort_ms += t.sort_ms;
  sum->subpixel_ms += t.subpixel_ms;
  sum->total_ms += t.total_ms;
  sum->stability_ms += t.stability_ms;
  sum->num_candidates = t.num_candidates;
  sum->num_salient = t.num_salient;
  sum->num_scored = t.num_scored;
}

// Reports milliseconds of wall time (device work is not the thread's CPU time).
inline void WallTimeMs(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

// Registers each benchmark image size (640 x 480, 1920 x 1080) followed by each of `extra`
// as an argument set, in wall-time milliseconds.
inline void AtImageSizes(benchmark::internal::Benchmark* b,
                         std::initializer_list<std::vector<int64_t>> extra = {{}}) {
  for (const auto& [w, h] : {std::pair<int64_t, int64_t>{640, 480}, {1920, 1080}}) {
    for (const auto& e : extra) {
      std::vector<int64_t> args = {w, h};
      args.insert(args.end(), e.begin(), e.end());
      b->Args(args);
    }
  }
  WallTimeMs(b);
}

}  // namespace ness::bench

// SPDX-License-Identifier: MIT
// The base detectors (Shi-Tomasi, Harris, DoH, LoG) on one device: grey, score map, NMS and
// sub-pixel offsets on the device (host/launch/shi_tomasi), exact top-k on the host.
#include "libness/src/base_detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "host/launch/shi_tomasi.hpp"
#include "host/runtime.hpp"

namespace ness::internal {
namespace {

double MsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

class BaseDetector : public Detector {
 public:
  explicit BaseDetector(const DetectorOptions& options)
      : options_(options), runtime_(host::Runtime::Create(options.device)) {
    host::ShiTomasiConfig config;
    config.kind = options.kind;
    config.nms_size = options.nms_size;
    config.harris_k = options.harris_k;
    config.subpixel_min_det = options.subpixel_min_det;
    pipeline_ = std::make_unique<host::ShiTomasiPipeline>(runtime_, config);
  }

  Detection Detect(const cv::Mat& image, const DetectOptions& detect_options) override {
    const auto start = std::chrono::steady_clock::now();
    host::KernelTimer timer;
    pipeline_->ComputeMaps(image, &timer);
    const double upload_ms = MsSince(start);
    auto records = pipeline_->NmsRecords(options_.border, options_.score_threshold, &timer);
    const auto select_start = std::chrono::steady_clock::now();
    timings_ = {};
    timings_.upload_ms = upload_ms;
    timings_.num_candidates = static_cast<int>(records.size());
    host::SelectTopK(&records, options_.num_keypoints);
    Detection out;
    out.width = image.cols;
    out.height = image.rows;
    out.keypoints.reserve(records.size());
    for (const auto& r : records) {
      Keypoint k;
      float s, dx, dy;
      std::memcpy(&s, &r.score_bits, sizeof(float));
      std::memcpy(&dx, &r.dx_bits, sizeof(float));
      std::memcpy(&dy, &r.dy_bits, sizeof(float));
      if (!options_.subpixel) dx = dy = 0.0f;
      ApplySubpixelPolicy(options_.subpixel_outlier, &dx, &dy);
      k.x = static_cast<float>(r.index % static_cast<uint32_t>(image.cols)) + 0.5f + dx;
      k.y = static_cast<float>(r.index / static_cast<uint32_t>(image.cols)) + 0.5f + dy;
      k.score = s;
      k.base_score = s;
      out.keypoints.push_back(k);
    }
    timings_.select_ms = MsSince(select_start);
    if (detect_options.keep_maps) out.score_map = pipeline_->ScoreToHost();
    const auto ms = timer.Collect();
    auto get = [&ms](const char* name) {
      auto it = ms.find(name);
      return it == ms.end() ? 0.0 : it->second;
    };
    timings_.grey_ms = get("detector_grey");
    timings_.score_ms = get("detector_score");
    timings_.nms_ms = get("detector_nms");
    timings_.total_ms = MsSince(start);
    return out;
  }

  const DetectorOptions& options() const override { return options_; }
  const DeviceInfo& device() const override { return runtime_->info(); }
  DetectTimings last_timings() const override { return timings_; }

 private:
  DetectorOptions options_;
  std::shared_ptr<host::Runtime> runtime_;
  std::unique_ptr<host::ShiTomasiPipeline> pipeline_;
  DetectTimings timings_;
};

}  // namespace

void ApplySubpixelPolicy(SubpixelOutlier policy, float* dx, float* dy) {
  const bool outlier = !(std::abs(*dx) <= 0.5f && std::abs(*dy) <= 0.5f);
  if (!outlier) return;
  switch (policy) {
    case SubpixelOutlier::kKeep:
      if (std::isfinite(*dx) && std::isfinite(*dy)) return;
      *dx = *dy = 0.0f;  // never report a non-finite coordinate
      return;
    case SubpixelOutlier::kClamp:
      *dx = std::isfinite(*dx) ? std::clamp(*dx, -0.5f, 0.5f) : 0.0f;
      *dy = std::isfinite(*dy) ? std::clamp(*dy, -0.5f, 0.5f) : 0.0f;
      return;
    case SubpixelOutlier::kDiscard:
      *dx = *dy = 0.0f;
      return;
  }
}

std::unique_ptr<Detector> CreateBaseDetector(const DetectorOptions& options) {
  return std::make_unique<BaseDetector>(options);
}

}  // namespace ness::internal

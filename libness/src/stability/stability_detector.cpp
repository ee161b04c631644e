// SPDX-License-Identifier: MIT
// SS-ST / RS-ST: the Shi-Tomasi pipeline's NMS candidates (host/launch/shi_tomasi), lambda and
// RS on the device (host/launch/stability) of the salient ones, and of the others only when the
// salient ones are fewer than k, host selection (salient first) and the sub-pixel step.
#include "libness/src/stability/stability_detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "host/launch/shi_tomasi.hpp"
#include "host/launch/stability.hpp"
#include "libness/src/base_detector.hpp"

namespace ness::internal {
namespace {

class StabilityDetector : public Detector {
 public:
  explicit StabilityDetector(const DetectorOptions& options)
      : options_(options),
        runtime_(host::Runtime::Create(options.device)),
        geometry_{options.stability.nms_size,
                  options.stability.border,
                  options.stability.scaled_patch_size()},
        launcher_(*runtime_, geometry_) {
    pipeline_ = std::make_unique<host::ShiTomasiPipeline>(
        runtime_, PipelineConfig(options, host::BaseScore::kShiTomasi));
    homographies_ = HomographySampler(options.stability).Sample();
    tables_ =
        host::BuildStabilityTables(homographies_, geometry_, options.stability.repeat_epsilon);
  }

  Detection Detect(const cv::Mat& image, const DetectOptions& detect_options) override {
    const std::string bad = host::CheckDetectorImage(image);
    if (!bad.empty()) throw InvalidArgument(bad);
    const auto start = std::chrono::steady_clock::now();
    timings_ = {};
    host::KernelTimer timer;
    pipeline_->ComputeMaps(image, &timer);
    const auto candidates =
        pipeline_->Candidates(options_.border, options_.score_threshold, &timer);
    const cv::Mat grey = pipeline_->GreyToHost();
    timings_.upload_ms = MsSince(start);
    timings_.num_candidates = static_cast<int>(candidates.size());

    // Candidates arrive sorted by S descending (then raster order): the salient ones are a
    // prefix. The others are scored (in the same launch) only when the salient ones are too few.
    const float salient_floor =
        std::max(options_.score_threshold, options_.stability_saliency_threshold);
    const size_t salient =
        std::partition_point(candidates.begin(),
                             candidates.end(),
                             [&](const host::Candidate& c) { return c.score > salient_floor; }) -
        candidates.begin();
    const size_t k = static_cast<size_t>(options_.num_keypoints);
    const size_t scored = salient >= k ? salient : candidates.size();
    timings_.num_salient = static_cast<int>(salient);
    timings_.num_scored = static_cast<int>(scored);

    const auto stability_start = std::chrono::steady_clock::now();
    std::vector<host::StabilityKeypoint> keys;
    keys.reserve(scored);
    for (size_t i = 0; i < scored; ++i) keys.push_back({0, candidates[i].x, candidates[i].y});
    const auto scores = launcher_.Run({grey}, keys, tables_, &timer);
    timings_.stability_ms = MsSince(stability_start);

    const auto select_start = std::chrono::steady_clock::now();
    std::vector<int> order(scored);
    std::iota(order.begin(), order.end(), 0);
    Rank(scores, order.begin(), order.begin() + static_cast<std::ptrdiff_t>(salient));
    Rank(scores, order.begin() + static_cast<std::ptrdiff_t>(salient), order.end());
    if (order.size() > k) order.resize(k);
    Detection out;
    out.width = image.cols;
    out.height = image.rows;
    out.keypoints.reserve(order.size());
    for (int i : order) {
      const auto& c = candidates[i];
      float dx = options_.subpixel ? c.dx : 0.0f;
      float dy = options_.subpixel ? c.dy : 0.0f;
      ApplySubpixelPolicy(options_.subpixel_outlier, &dx, &dy);
      Keypoint k;
      k.x = static_cast<float>(c.x) + 0.5f + dx;
      k.y = static_cast<float>(c.y) + 0.5f + dy;
      k.base_score = c.score;
      k.stability = scores.lambda[i];
      k.score = options_.kind == DetectorKind::kSsSt ? std::exp(-scores.lambda[i])
                                                     : scores.repeatability[i];
      out.keypoints.push_back(k);
    }
    timings_.select_ms = MsSince(select_start);
    if (detect_options.keep_maps) out.score_map = pipeline_->ScoreToHost();
    const auto ms = timer.Collect();
    SetKernelTimings(ms, &timings_);
    timings_.total_ms = MsSince(start);
    return out;
  }

  const DetectorOptions& options() const override { return options_; }
  const DeviceInfo& device() const override { return runtime_->info(); }
  DetectTimings last_timings() const override { return timings_; }

 private:
  // Sorts candidate indices [first, last) into stability order. They arrive in the candidates'
  // order (S descending, then raster order): a stable sort on the stability key keeps exactly
  // those tie-breaks.
  void Rank(const host::StabilityOutput& scores,
            std::vector<int>::iterator first,
            std::vector<int>::iterator last) const {
    if (options_.kind == DetectorKind::kSsSt) {
      std::stable_sort(
          first, last, [&](int a, int b) { return scores.lambda[a] < scores.lambda[b]; });
    } else {
      std::stable_sort(first, last, [&](int a, int b) {
        if (scores.repeatability[a] != scores.repeatability[b])
          return scores.repeatability[a] > scores.repeatability[b];
        return scores.lambda[a] < scores.lambda[b];
      });
    }
  }

  DetectorOptions options_;
  std::shared_ptr<host::Runtime> runtime_;
  host::StabilityGeometry geometry_;
  host::StabilityLauncher launcher_;
  std::unique_ptr<host::ShiTomasiPipeline> pipeline_;
  std::vector<Homography> homographies_;
  host::StabilityTables tables_;
  DetectTimings timings_;
};

}  // namespace

std::unique_ptr<Detector> CreateStabilityDetector(const DetectorOptions& options) {
  if (options.kind != DetectorKind::kSsSt && options.kind != DetectorKind::kRsSt)
    throw InvalidArgument("CreateStabilityDetector: kind must be ss-st or rs-st");
  return std::make_unique<StabilityDetector>(options);
}

}  // namespace ness::internal

// SPDX-License-Identifier: MIT
// NeSS-ST (docs/algorithm.md section 3): Shi-Tomasi NMS candidates (S > threshold, border) from the
// detector pipeline, ranked by exp(-NeSS) at their pixel, top k (ties: raster order), then the
// sub-pixel offset of S. The NeSS map comes from the U-Net on the same device.
#include "libness/src/ness_st_detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "host/launch/shi_tomasi.hpp"
#include "host/runtime.hpp"
#include "libness/src/base_detector.hpp"
#include "libness/src/ness_model_internal.hpp"

namespace ness::internal {
namespace {

class NessStDetector : public Detector {
 public:
  explicit NessStDetector(const DetectorOptions& options)
      : options_(options), runtime_(host::Runtime::Create(options.device)) {
    pipeline_ = std::make_unique<host::ShiTomasiPipeline>(
        runtime_, PipelineConfig(options, host::BaseScore::kShiTomasi));
    model_ = LoadNessModel(options.model_path, runtime_);
  }

  Detection Detect(const cv::Mat& image, const DetectOptions& detect_options) override {
    const auto start = std::chrono::steady_clock::now();
    pipeline_->ComputeMaps(image);
    std::vector<host::Candidate> candidates =
        pipeline_->Candidates(options_.border, options_.score_threshold);
    const cv::Mat ness = model_->ComputeMap(image);
    struct Ranked {
      int tier;  // 0: S above the saliency threshold, 1: the others
      float score;
      float ness;
      size_t index;  // raster index, the tie-break
      const host::Candidate* c;
    };
    std::vector<Ranked> ranked;
    ranked.reserve(candidates.size());
    for (const auto& c : candidates) {
      const float v = ness.at<float>(c.y, c.x);
      const int tier = c.score > options_.ness_saliency_threshold ? 0 : 1;
      ranked.push_back({tier, std::exp(-v), v, size_t(c.y) * image.cols + c.x, &c});
    }
    auto better = [](const Ranked& a, const Ranked& b) {
      if (a.tier != b.tier) return a.tier < b.tier;
      return a.score != b.score ? a.score > b.score : a.index < b.index;
    };
    const size_t k = std::min<size_t>(ranked.size(), size_t(options_.num_keypoints));
    std::partial_sort(ranked.begin(), ranked.begin() + k, ranked.end(), better);
    Detection out;
    out.width = image.cols;
    out.height = image.rows;
    for (size_t i = 0; i < k; ++i) {
      const Ranked& r = ranked[i];
      float dx = options_.subpixel ? r.c->dx : 0.0f, dy = options_.subpixel ? r.c->dy : 0.0f;
      ApplySubpixelPolicy(options_.subpixel_outlier, &dx, &dy);
      Keypoint kp;
      kp.x = r.c->x + 0.5f + dx;
      kp.y = r.c->y + 0.5f + dy;
      kp.score = r.score;
      kp.base_score = r.c->score;
      kp.ness = r.ness;
      out.keypoints.push_back(kp);
    }
    if (detect_options.keep_maps) {
      out.score_map = pipeline_->ScoreToHost();
      out.ness_map = ness.clone();
    }
    timings_ = {};
    timings_.num_candidates = static_cast<int>(candidates.size());
    timings_.num_salient = static_cast<int>(
        std::count_if(ranked.begin(), ranked.end(), [](const Ranked& r) { return r.tier == 0; }));
    timings_.total_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    last_ness_ = ness;
    return out;
  }

  const DetectorOptions& options() const override { return options_; }
  const DeviceInfo& device() const override { return runtime_->info(); }
  DetectTimings last_timings() const override { return timings_; }

 private:
  DetectorOptions options_;
  std::shared_ptr<host::Runtime> runtime_;
  std::unique_ptr<host::ShiTomasiPipeline> pipeline_;
  std::unique_ptr<NessModel> model_;
  DetectTimings timings_;
  cv::Mat last_ness_;
};

}  // namespace

std::unique_ptr<Detector> CreateNessStDetector(const DetectorOptions& options) {
  return std::make_unique<NessStDetector>(options);
}

}  // namespace ness::internal

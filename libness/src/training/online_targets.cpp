// SPDX-License-Identifier: MIT
// Online ground truth for training: candidates, selection by the current NeSS, lambda / RS
// targets and the t_Shi mask (see online_targets.hpp).
#include "libness/src/training/online_targets.hpp"

#include <algorithm>
#include <cmath>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "libness/src/base_detector.hpp"

namespace ness::training {
namespace {

host::ShiTomasiConfig PipelineConfig(const TrainingOptions& o) {
  host::ShiTomasiConfig c;
  c.kind = internal::BaseScoreOf(o.base_detector);
  c.nms_size = o.nms_size;
  return c;
}

}  // namespace

std::vector<host::Candidate> SelectByNess(const std::vector<host::Candidate>& candidates,
                                          const cv::Mat& ness,
                                          int k) {
  struct Keyed {
    float score;
    long long raster;
    size_t index;
  };
  std::vector<Keyed> keyed;
  keyed.reserve(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) {
    const host::Candidate& c = candidates[i];
    if (c.x < 0 || c.y < 0 || c.x >= ness.cols || c.y >= ness.rows) {
      throw InvalidArgument("SelectByNess: candidate outside the NeSS map");
    }
    keyed.push_back({std::exp(-ness.at<float>(c.y, c.x)), (long long)c.y * ness.cols + c.x, i});
  }
  const size_t keep = std::min(keyed.size(), static_cast<size_t>(std::max(k, 0)));
  std::partial_sort(
      keyed.begin(), keyed.begin() + keep, keyed.end(), [](const Keyed& a, const Keyed& b) {
        return a.score != b.score ? a.score > b.score : a.raster < b.raster;
      });
  std::vector<host::Candidate> out;
  out.reserve(keep);
  for (size_t i = 0; i < keep; ++i) out.push_back(candidates[keyed[i].index]);
  return out;
}

OnlineTargets::OnlineTargets(std::shared_ptr<host::Runtime> runtime, const TrainingOptions& options)
    : options_(options), pipeline_(runtime, PipelineConfig(options)) {
  util::ThrowIfInvalid(options_);
  stability_.nms_size = options.nms_size;
  stability_.border = options.stability_border;
  stability_.scale_factor = options.scale_factor;
  stability_.num_homographies = options.num_homographies;
  stability_.shi_threshold = options.shi_threshold;
  scorer_ = StabilityScorer::Create(stability_, options.device);
}

BatchTargets OnlineTargets::Compute(const TrainingBatch& batch,
                                    const std::vector<float>& ness,
                                    uint64_t homography_seed) {
  const int n = batch.batch_size, h = batch.height, w = batch.width;
  const int k = options_.num_keypoints;
  const size_t plane = static_cast<size_t>(h) * w;
  if (ness.size() != plane * n) {
    throw InvalidArgument("OnlineTargets::Compute: NeSS map has " + std::to_string(ness.size()) +
                          " values, expected " + std::to_string(plane * n));
  }
  BatchTargets t;
  t.images = n;
  t.keypoints_per_image = k;
  t.keypoints.assign(static_cast<size_t>(n) * k * 2, 0.5f);
  t.targets.assign(static_cast<size_t>(n) * k, 0.0f);
  t.mask.assign(static_cast<size_t>(n) * k, 0.0f);
  t.base_scores.assign(static_cast<size_t>(n) * k, 0.0f);
  t.selected.assign(n, 0);

  std::vector<cv::Mat> greys(n);
  std::vector<std::vector<cv::Point>> pixels(n);
  std::vector<std::vector<host::Candidate>> chosen(n);
  for (int i = 0; i < n; ++i) {
    // The grey image of the batch (the same [0, 1] conversion), not a re-conversion on device.
    cv::Mat grey(h, w, CV_32FC1, const_cast<float*>(batch.grey.data() + plane * i));
    greys[i] = grey.clone();
    pipeline_.ComputeMaps(greys[i]);
    std::vector<host::Candidate> all = pipeline_.Candidates(options_.EffectiveBorder(), 0.0f);
    cv::Mat map(h, w, CV_32FC1, const_cast<float*>(ness.data() + plane * i));
    chosen[i] = SelectByNess(all, map, k);
    for (const host::Candidate& c : chosen[i]) pixels[i].emplace_back(c.x, c.y);
    t.selected[i] = static_cast<int>(chosen[i].size());
  }
  StabilityOptions so = stability_;
  so.seed = homography_seed;
  HomographySampler sampler(so);
  const std::vector<Homography> homographies = sampler.Sample();
  const std::vector<StabilityResult> results = scorer_->ComputeBatch(greys, pixels, homographies);
  for (int i = 0; i < n; ++i) {
    for (size_t j = 0; j < chosen[i].size(); ++j) {
      const size_t o = static_cast<size_t>(i) * k + j;
      const host::Candidate& c = chosen[i][j];
      t.keypoints[2 * o] = c.x + 0.5f;
      t.keypoints[2 * o + 1] = c.y + 0.5f;
      t.targets[o] = options_.target == TrainingTarget::kStability
                         ? results[i].lambda[j]
                         : 1.0f - results[i].repeatability[j];
      t.base_scores[o] = c.score;
      t.mask[o] = c.score > options_.shi_threshold ? 1.0f : options_.weak_weight;
      t.masked += c.score > options_.shi_threshold;
    }
  }
  return t;
}

}  // namespace ness::training

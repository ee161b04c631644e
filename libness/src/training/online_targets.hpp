// SPDX-License-Identifier: MIT
// The online ground truth of one training iteration (docs/algorithm.md section 7, steps 2-4): for
// each image of a batch, the base-detector NMS candidates (5 x 5 NMS on S, S > 0, border 27), the n
// with the largest exp(-NeSS) under the CURRENT network output (ties: raster order; no sub-pixel
// step), their target (lambda with the iteration's fresh homographies, one set shared by the batch)
// and the mask s_i > t_Shi. Uses the detector's ShiTomasiPipeline and the StabilityScorer. NeRS-ST
// target (documented choice): 1 - RS, so that small still means good and keypoints are selected by
// exp(-NeRS) exactly as NeSS-ST selects by exp(-NeSS).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "ness/stability.hpp"
#include "ness/training.hpp"

#include "host/launch/shi_tomasi.hpp"
#include "libness/src/training/batch_scheduler.hpp"

namespace ness::training {

// Fixed-size arrays for the loss (K = num_keypoints per image; images with fewer candidates
// get padding entries with mask 0, which the loss ignores: no fake keypoint is ever counted).
struct BatchTargets {
  int images = 0;
  int keypoints_per_image = 0;     // K
  std::vector<float> keypoints;    // [n][k][{x, y}], pixel centres (i + 0.5, j + 0.5)
  std::vector<float> targets;      // [n][k]
  std::vector<float> mask;         // [n][k], 1 where selected and s_i > t_Shi
  std::vector<float> base_scores;  // [n][k], s_i (0 for padding)
  std::vector<int> selected;       // per image: real keypoints (<= K)
  long long masked = 0;            // sum of mask
};

// Selects up to k candidates by exp(-ness(x, y)) descending, ties by raster index (y * width +
// x) ascending. ness: CV_32FC1 map of the image. Candidates must lie inside the map.
std::vector<host::Candidate> SelectByNess(const std::vector<host::Candidate>& candidates,
                                          const cv::Mat& ness,
                                          int k);

class OnlineTargets {
 public:
  // options: the training options (num_keypoints, nms_size, border, t_Shi, m, d, base
  // detector, target). Throws InvalidArgument when they fail Check.
  OnlineTargets(std::shared_ptr<host::Runtime> runtime, const TrainingOptions& options);

  // ness: the network output of the batch, [n][y][x] (N x H x W floats, host). Draws the
  // iteration's m homographies from homography_seed.
  BatchTargets Compute(const TrainingBatch& batch,
                       const std::vector<float>& ness,
                       uint64_t homography_seed);

 private:
  TrainingOptions options_;
  StabilityOptions stability_;
  host::ShiTomasiPipeline pipeline_;
  std::unique_ptr<StabilityScorer> scorer_;
};

}  // namespace ness::training

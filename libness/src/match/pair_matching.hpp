// SPDX-License-Identifier: MIT
// One pair of ness::MatchFeatures (ness/match_features.hpp): descriptor matching, optional
// geometric verification, and the hloc arrays `matches0` / `matching_scores0`. Thread-safe (no
// shared state). Internal to libness.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "ness/match_features.hpp"

#include "libness/src/io/feature_source.hpp"

namespace ness::match_internal {

struct PairResult {
  std::vector<int32_t> matches0;  // N0: index into image 1's keypoints, -1 unmatched
  std::vector<float> scores0;     // N0: cosine similarity of the matched descriptors, else 0
  int num_matches = 0;            // after verification
  // Every descriptor match before verification: (index in image 0, index in image 1).
  std::vector<std::pair<int, int>> candidates;
  // The verified model, 3 x 3 CV_64F (F maps image-0 points to image-1 lines; H maps image-0
  // points to image 1); empty without verification or when none was found.
  cv::Mat model;
};

// The minimal number of matches geometric verification needs: 4 (homography), 8 (fundamental),
// 0 (none).
int MinimalSample(GeometricVerification verification);

// Indices into `points0` / `points1` (matched pairs, pixels) of the inliers of the model of
// `options.verify` (all of them for kNone); none below MinimalSample or without a model.
// *model (optional) receives the model (empty when none).
std::vector<int> VerifyMatches(const std::vector<cv::Point2f>& points0,
                               const std::vector<cv::Point2f>& points1,
                               const MatchFeaturesOptions& options,
                               cv::Mat* model = nullptr);

// Matches image 0 against image 1 (descriptors of the same length).
PairResult MatchPair(const io::StoredFeatures& f0,
                     const io::StoredFeatures& f1,
                     const MatchFeaturesOptions& options);

}  // namespace ness::match_internal

// SPDX-License-Identifier: MIT
// Internal helpers shared by the two pose estimators: option and input checks, normalised
// coordinates, failure messages and the final validation of (R, t).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/error.hpp"
#include "ness/eval/pose.hpp"

#include "base/util/check_options.hpp"

namespace ness::pose_internal {

// Throws InvalidArgument when the lists differ in length or a K is not invertible / finite.
void CheckInputs(const std::vector<cv::Point2d>& p0,
                 const std::vector<cv::Point2d>& p1,
                 const cv::Matx33d& K0,
                 const cv::Matx33d& K1);

// dehomog(K_inv [x, y, 1]^T).
cv::Point2d Normalize(const cv::Matx33d& K_inv, const cv::Point2d& p);

// "5 matches < 8".
std::string TooFew(const char* what, int have, int need);

// Copies R (3x3) and t (3x1) into est.pose, normalises t and marks success, or marks a failure
// when they are not finite / not a rotation.
PoseEstimate Finish(PoseEstimate est, const cv::Mat& R, const cv::Mat& t);

// The start of both estimators: throws InvalidArgument when `options` (FundamentalOptions or
// EssentialOptions) or the inputs are invalid; the estimate holds num_matches and, with fewer
// than options.min_matches, a failure.
template <typename Options>
PoseEstimate StartEstimate(const std::vector<cv::Point2d>& p0,
                           const std::vector<cv::Point2d>& p1,
                           const cv::Matx33d& K0,
                           const cv::Matx33d& K1,
                           const Options& options) {
  util::ThrowIfInvalid(options);
  CheckInputs(p0, p1, K0, K1);
  PoseEstimate est;
  est.num_matches = static_cast<int>(p0.size());
  if (est.num_matches < options.min_matches) {
    est.failure = TooFew("matches", est.num_matches, options.min_matches);
  }
  return est;
}

}  // namespace ness::pose_internal

// SPDX-License-Identifier: MIT
// Internal helpers shared by the two pose estimators (see pose_util.hpp).
#include "libness/src/eval/pose/pose_util.hpp"

#include <cmath>

#include "ness/error.hpp"

namespace ness::pose_internal {

void CheckInputs(const std::vector<cv::Point2d>& p0,
                 const std::vector<cv::Point2d>& p1,
                 const cv::Matx33d& K0,
                 const cv::Matx33d& K1) {
  if (p0.size() != p1.size()) {
    throw InvalidArgument("pose estimation: " + std::to_string(p0.size()) +
                          " points in image 0 but " + std::to_string(p1.size()) + " in image 1");
  }
  for (const cv::Matx33d* K : {&K0, &K1}) {
    const double det = cv::determinant(*K);
    if (!std::isfinite(det) || std::abs(det) < 1e-12) {
      throw InvalidArgument("pose estimation: intrinsics matrix is singular or not finite");
    }
  }
}

cv::Point2d Normalize(const cv::Matx33d& K_inv, const cv::Point2d& p) {
  const cv::Vec3d v = K_inv * cv::Vec3d(p.x, p.y, 1.0);
  return {v[0] / v[2], v[1] / v[2]};
}

std::string TooFew(const char* what, int have, int need) {
  return std::to_string(have) + " " + what + " < " + std::to_string(need);
}

PoseEstimate Finish(PoseEstimate est, const cv::Mat& R, const cv::Mat& t) {
  if (R.rows != 3 || R.cols != 3 || t.total() != 3) {
    est.failure = "estimator returned no pose";
    return est;
  }
  cv::Mat R64, t64;
  R.convertTo(R64, CV_64F);
  t.convertTo(t64, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) est.pose.R(r, c) = R64.at<double>(r, c);
    est.pose.t[r] = t64.at<double>(r);
  }
  const double norm = cv::norm(est.pose.t);
  const double det = cv::determinant(est.pose.R);
  if (!std::isfinite(norm) || norm < 1e-12 || !std::isfinite(det) || std::abs(det - 1.0) > 1e-3) {
    est.failure = "estimator returned an invalid pose";
    est.pose = RelativePose{};
    return est;
  }
  est.pose.t /= norm;
  est.success = true;
  return est;
}

}  // namespace ness::pose_internal

// SPDX-License-Identifier: MIT
// Rotation / translation angular errors, accuracy curves and mAA (docs/evaluation.md sections 4.2
// and 4.3).
#include "ness/eval/pose_metrics.hpp"

#include <algorithm>
#include <cmath>

namespace ness {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

}  // namespace

double RotationErrorDeg(const cv::Matx33d& R_est, const cv::Matx33d& R_gt) {
  const cv::Matx33d D = R_est.t() * R_gt;
  const double c = (cv::trace(D) - 1.0) / 2.0;
  if (!std::isfinite(c)) return kPoseFailureDeg;
  return std::acos(std::clamp(c, -1.0, 1.0)) * kRadToDeg;
}

double TranslationErrorDeg(const cv::Vec3d& t_est, const cv::Vec3d& t_gt) {
  const double n_est = std::max(cv::norm(t_est), 1e-8);
  const double n_gt = std::max(cv::norm(t_gt), 1e-8);
  const double c = t_est.dot(t_gt) / (n_est * n_gt);
  if (!std::isfinite(c)) return kPoseFailureDeg;
  return std::acos(std::clamp(c, -1.0, 1.0)) * kRadToDeg;
}

PoseError ComputePoseError(const PoseEstimate& estimate, const RelativePose& ground_truth) {
  PoseError e;
  if (!estimate.success) return e;
  e.rotation_deg = RotationErrorDeg(estimate.pose.R, ground_truth.R);
  e.translation_deg = TranslationErrorDeg(estimate.pose.t, ground_truth.t);
  return e;
}

std::vector<double> PoseThresholdsDeg(int max_threshold_deg) {
  std::vector<double> t;
  for (int k = 1; k <= max_threshold_deg; ++k) t.push_back(k);
  return t;
}

}  // namespace ness

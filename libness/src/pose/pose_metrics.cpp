// SPDX-License-Identifier: MIT
// Rotation / translation angular errors, accuracy curves and mAA (spec evaluation.md 4.2, 4.3).
#include "ness/pose_metrics.hpp"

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

std::vector<double> AccuracyCurve(const std::vector<double>& errors_deg, int max_threshold_deg) {
  std::vector<double> acc(static_cast<size_t>(std::max(max_threshold_deg, 0)), 0.0);
  if (errors_deg.empty()) return acc;
  for (size_t k = 0; k < acc.size(); ++k) {
    const double threshold = static_cast<double>(k + 1);
    const auto n = std::count_if(
        errors_deg.begin(), errors_deg.end(), [&](double e) { return e <= threshold; });
    acc[k] = static_cast<double>(n) / static_cast<double>(errors_deg.size());
  }
  return acc;
}

double MeanAverageAccuracy(const std::vector<double>& accuracy_curve) {
  if (accuracy_curve.empty()) return 0.0;
  double sum = 0;
  for (double a : accuracy_curve) sum += a;
  return sum / static_cast<double>(accuracy_curve.size());
}

}  // namespace ness

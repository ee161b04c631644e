// SPDX-License-Identifier: MIT
// Relative-pose error metrics (docs/evaluation.md section 4): rotation angle of R_est^T R_gt and
// the angle between translation directions (signed: a flipped t is 180 degrees, no abs), both in
// degrees; a failed estimate counts as 180 degrees for both. Accuracy at integer thresholds
// 1..N degrees (inclusive) and mAA = their plain mean.
#pragma once

#include <vector>

#include "ness/eval/pose.hpp"

namespace ness {

// The failure value of both errors, degrees.
inline constexpr double kPoseFailureDeg = 180.0;

// arccos(clip((tr(R_est^T R_gt) - 1) / 2, -1, 1)), degrees in [0, 180].
double RotationErrorDeg(const cv::Matx33d& R_est, const cv::Matx33d& R_gt);
// arccos(clip(t_est . t_gt / (max(|t_est|, 1e-8) max(|t_gt|, 1e-8)), -1, 1)), degrees in [0, 180].
double TranslationErrorDeg(const cv::Vec3d& t_est, const cv::Vec3d& t_gt);

struct PoseError {
  double rotation_deg = kPoseFailureDeg;
  double translation_deg = kPoseFailureDeg;
};

// Both errors of an estimate, or 180/180 when !estimate.success.
PoseError ComputePoseError(const PoseEstimate& estimate, const RelativePose& ground_truth);

// The pose accuracy thresholds 1, 2, ..., max_threshold_deg degrees (docs/evaluation.md
// section 4.3), at which the protocol takes acc(k) and mAA.
std::vector<double> PoseThresholdsDeg(int max_threshold_deg = 10);

}  // namespace ness

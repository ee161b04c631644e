// SPDX-License-Identifier: MIT
// Relative pose from point correspondences (docs/evaluation.md sections 4, 5.2 and 7.2):
// the fundamental-matrix path (OpenCV USAC, E = K1^T F K0, cv::recoverPose on the inliers) used
// for IMC-PT / MegaDepth, and the essential-matrix path (OpenGV Stewenius RANSAC on bearing
// vectors, nonlinear refinement, per-view inlier test) used for ScanNet.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness {

// A rigid motion from camera 0 to camera 1: x1 = R * x0 + t (camera coordinates).
struct RelativePose {
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t = cv::Vec3d(0, 0, 0);
};

// Which OpenCV USAC preset runs the fundamental-matrix RANSAC (all have the DEGENSAC-style
// degeneracy handler of docs/evaluation.md section 5.2).
enum class UsacPreset { kDefault, kAccurate, kMagsac };

// "default", "accurate", "magsac" and the inverse (throws InvalidArgument on other names).
std::string ToString(UsacPreset preset);
UsacPreset ParseUsacPreset(const std::string& name);

struct FundamentalOptions {
  // Sampson-distance inlier threshold in pixels. IMC-PT NeSS-ST tuned value: 0.6 px.
  double threshold_px = 0.6;
  double confidence = 0.9999;
  int max_iterations = 200000;
  int min_matches = 8;  // fewer matches: failure (before RANSAC)
  int min_inliers = 7;  // fewer RANSAC inliers: failure
  // MAGSAC++: the preset closest to pydegensac on dominant-plane scenes
  // (pose/degensac_compare_test: mean t error 0.99 vs 0.86 deg; USAC_DEFAULT 1.56,
  // USAC_ACCURATE 1.45).
  UsacPreset preset = UsacPreset::kMagsac;

  bool Check(std::string* error) const;
};

struct EssentialOptions {
  // Inlier threshold in pixels, turned into the angle theta = min over atan2(px, f) of both
  // cameras' fx, fy; OpenGV's RANSAC uses 1 - cos(theta). ScanNet NeSS-ST tuned value: 2.2 px.
  double threshold_px = 2.2;
  double confidence = 0.99999;
  int max_iterations =
      10000;  // the authors' release configuration (docs/evaluation.md section 7.2)
  int min_matches = 8;
  int min_inliers = 7;  // per-view inlier test, before refinement
  bool refine = true;   // OpenGV optimize_nonlinear on the inliers

  bool Check(std::string* error) const;
};

struct PoseEstimate {
  bool success = false;
  std::string failure;  // why it failed ("12 matches < 8", "estimator threw: ..."); "" on success
  RelativePose pose;    // x1 = R x0 + t, |t| = 1 on success
  int num_matches = 0;
  int num_inliers = 0;
};

// Both estimators take matched points in pixels of image 0 and image 1 (p0[i] <-> p1[i], same
// length) in the coordinate frame that K0 / K1 are expressed in, and 3x3 intrinsics
// [fx 0 cx; 0 fy cy; 0 0 1]. They never throw on degenerate data: a failure is reported in
// PoseEstimate::failure. They throw InvalidArgument when the options are invalid or the point
// lists differ in length.
PoseEstimate EstimatePoseFundamental(const std::vector<cv::Point2d>& p0,
                                     const std::vector<cv::Point2d>& p1,
                                     const cv::Matx33d& K0,
                                     const cv::Matx33d& K1,
                                     const FundamentalOptions& options);

PoseEstimate EstimatePoseEssential(const std::vector<cv::Point2d>& p0,
                                   const std::vector<cv::Point2d>& p1,
                                   const cv::Matx33d& K0,
                                   const cv::Matx33d& K1,
                                   const EssentialOptions& options);

}  // namespace ness

// SPDX-License-Identifier: MIT
// Internal: the similarity that maps an estimated reconstruction onto reference cameras, and the
// per-camera errors after it. The rotation comes from the cameras' orientations (the chordal L2
// mean of R_ref_i^T R_est_i), then scale and shift from the centres by least squares; so the
// alignment stays well-posed when the centres are (nearly) collinear, where a centres-only
// (Umeyama) fit leaves the rotation about the line free.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ness::sfm {

struct Camera {
  cv::Matx33d R;  // world-to-camera
  cv::Vec3d centre;
};

struct Similarity {
  double scale = 1;
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t;  // X_ref = scale R X_est + t
};

// Aligns est[i] to ref[i]. Needs >= 2 cameras whose estimated centres are not all equal; throws
// InvalidArgument otherwise.
Similarity AlignCameras(const std::vector<Camera>& ref, const std::vector<Camera>& est);

struct CameraErrors {
  std::vector<double> rotation_deg;  // angle between R_ref and the aligned R_est
  std::vector<double> centre;        // |C_ref - (s R C_est + t)|, reference units
};
CameraErrors AlignmentErrors(const std::vector<Camera>& ref,
                             const std::vector<Camera>& est,
                             const Similarity& sim);

// The angle of a rotation matrix, degrees.
double RotationAngleDeg(const cv::Matx33d& R);

}  // namespace ness::sfm

// SPDX-License-Identifier: MIT
// Internal: similarity alignment of camera sets (pose_alignment.hpp).
// With X_ref = s Q X_est + t, a camera satisfies R_est = R_ref Q, so Q_i = R_ref_i^T R_est_i;
// Q is the rotation nearest (Frobenius) to sum_i Q_i, projected by SVD. Centres map as
// C_ref = s Q C_est + t, solved for s and t with Q fixed.
#include "libness/src/eval/sfm/pose_alignment.hpp"

#include <algorithm>
#include <cmath>

#include "ness/error.hpp"

namespace ness::sfm {

double RotationAngleDeg(const cv::Matx33d& R) {
  const double c = std::clamp((cv::trace(R) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / CV_PI;
}

Similarity AlignCameras(const std::vector<Camera>& ref, const std::vector<Camera>& est) {
  if (ref.size() != est.size() || ref.size() < 2)
    throw InvalidArgument("AlignCameras: need >= 2 matching cameras");
  cv::Matx33d sum = cv::Matx33d::zeros();
  for (size_t i = 0; i < ref.size(); ++i) sum += ref[i].R.t() * est[i].R;
  // Nearest rotation: U V^T with the sign fixed so that det = +1.
  cv::Mat w, u, vt;
  cv::SVD::compute(cv::Mat(sum), w, u, vt);
  cv::Matx33d U(u), Vt(vt);
  cv::Matx33d D = cv::Matx33d::eye();
  if (cv::determinant(U * Vt) < 0) D(2, 2) = -1;
  Similarity sim;
  sim.R = U * D * Vt;
  cv::Vec3d mean_ref(0, 0, 0), mean_est(0, 0, 0);
  for (size_t i = 0; i < ref.size(); ++i) {
    mean_ref += ref[i].centre;
    mean_est += est[i].centre;
  }
  mean_ref *= 1.0 / ref.size();
  mean_est *= 1.0 / est.size();
  double num = 0, den = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const cv::Vec3d a = sim.R * (est[i].centre - mean_est);
    num += a.dot(ref[i].centre - mean_ref);
    den += a.dot(a);
  }
  if (!(den > 1e-18)) throw InvalidArgument("AlignCameras: the estimated centres coincide");
  sim.scale = num / den;
  if (!(sim.scale > 0)) {
    // Anti-correlated centres: no positive scale fits; keep the magnitude so errors stay large
    // and finite rather than failing.
    sim.scale = std::abs(sim.scale) > 0 ? std::abs(sim.scale) : 1;
  }
  sim.t = mean_ref - sim.scale * (sim.R * mean_est);
  return sim;
}

CameraErrors AlignmentErrors(const std::vector<Camera>& ref,
                             const std::vector<Camera>& est,
                             const Similarity& sim) {
  CameraErrors e;
  for (size_t i = 0; i < ref.size(); ++i) {
    // Aligned world-to-camera rotation: R_est Q^T.
    e.rotation_deg.push_back(RotationAngleDeg(ref[i].R * (est[i].R * sim.R.t()).t()));
    const cv::Vec3d c = sim.scale * (sim.R * est[i].centre) + sim.t;
    e.centre.push_back(cv::norm(c - ref[i].centre));
  }
  return e;
}

}  // namespace ness::sfm

// SPDX-License-Identifier: MIT
// Similarity alignment of camera sets: exact recovery of a known similarity (also with collinear
// centres, where a centres-only fit is ill-posed), and errors that equal known perturbations.
#include "libness/src/eval/sfm/pose_alignment.hpp"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness::sfm {
namespace {

cv::Matx33d RandomRotation(std::mt19937& rng, double max_angle = CV_PI) {
  std::uniform_real_distribution<double> u(-1, 1);
  cv::Vec3d axis(u(rng), u(rng), u(rng));
  axis /= cv::norm(axis);
  cv::Mat R;
  cv::Rodrigues(cv::Mat(axis * (max_angle * 0.5 * (1 + u(rng)))), R);
  return cv::Matx33d(R);
}

// est = ref mapped by the inverse of (s, Q, t): C_est = Q^T (C_ref - t) / s, R_est = R_ref Q.
std::vector<Camera> Transform(const std::vector<Camera>& ref,
                              double s,
                              const cv::Matx33d& Q,
                              const cv::Vec3d& t) {
  std::vector<Camera> est;
  for (const auto& c : ref) est.push_back({c.R * Q, Q.t() * (c.centre - t) * (1 / s)});
  return est;
}

TEST(PoseAlignment, RecoversAKnownSimilarity) {
  auto rng = test::TestRng();
  std::uniform_real_distribution<double> u(-3, 3);
  for (bool collinear : {false, true}) {
    std::vector<Camera> ref;
    for (int i = 0; i < 12; ++i) {
      const cv::Vec3d c =
          collinear ? cv::Vec3d(u(rng), 0.5, -2) : cv::Vec3d(u(rng), u(rng), u(rng));
      ref.push_back({RandomRotation(rng), c});
    }
    const double s = 0.37;
    const cv::Matx33d Q = RandomRotation(rng);
    const cv::Vec3d t(1.5, -2, 0.25);
    const auto est = Transform(ref, s, Q, t);
    const Similarity sim = AlignCameras(ref, est);
    EXPECT_NEAR(sim.scale, s, 1e-9) << "collinear " << collinear;
    EXPECT_LT(RotationAngleDeg(sim.R.t() * Q), 1e-6);
    EXPECT_LT(cv::norm(sim.t - t), 1e-9);
    const CameraErrors e = AlignmentErrors(ref, est, sim);
    for (size_t i = 0; i < ref.size(); ++i) {
      EXPECT_LT(e.rotation_deg[i], 1e-5);  // acos near 1: ~1e-6 degrees of rounding
      EXPECT_LT(e.centre[i], 1e-9);
    }
  }
}

TEST(PoseAlignment, ErrorsMeasureAPerturbedCamera) {
  auto rng = test::TestRng();
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<Camera> ref;
  for (int i = 0; i < 20; ++i)
    ref.push_back({RandomRotation(rng), cv::Vec3d(u(rng), u(rng), u(rng))});
  auto est = Transform(ref, 2.0, RandomRotation(rng), cv::Vec3d(0, 1, 2));
  // Camera 3 turned by 2 degrees; camera 7 moved by 0.05 estimated units, 0.1 reference units
  // at the scale of 2.
  cv::Mat d;
  cv::Rodrigues(cv::Mat(cv::Vec3d(0, 0, 2 * CV_PI / 180)), d);
  est[3].R = cv::Matx33d(d) * est[3].R;
  est[7].centre += cv::Vec3d(0.05, 0, 0);
  const Similarity sim = AlignCameras(ref, est);
  const CameraErrors e = AlignmentErrors(ref, est, sim);
  // One camera of 20 moves the fit only a little: the perturbed ones stand out.
  EXPECT_NEAR(e.rotation_deg[3], 2.0, 0.15);
  EXPECT_NEAR(e.centre[7], 0.1, 0.01);
  for (size_t i = 0; i < ref.size(); ++i) {
    if (i == 3 || i == 7) continue;
    EXPECT_LT(e.rotation_deg[i], 0.15);
    EXPECT_LT(e.centre[i], 0.01);
  }
}

TEST(PoseAlignment, RefusesDegenerateInput) {
  std::vector<Camera> one = {{cv::Matx33d::eye(), cv::Vec3d(0, 0, 0)}};
  EXPECT_THROW(AlignCameras(one, one), InvalidArgument);
  std::vector<Camera> same = {{cv::Matx33d::eye(), cv::Vec3d(1, 0, 0)},
                              {cv::Matx33d::eye(), cv::Vec3d(1, 0, 0)}};
  std::vector<Camera> apart = {{cv::Matx33d::eye(), cv::Vec3d(0, 0, 0)},
                               {cv::Matx33d::eye(), cv::Vec3d(1, 0, 0)}};
  EXPECT_THROW(AlignCameras(apart, same), InvalidArgument);
}

}  // namespace
}  // namespace ness::sfm

// SPDX-License-Identifier: MIT
// Test helper: a random two-view scene with known relative pose (x1 = R x0 + t), 3-D points in
// front of both cameras and inside both images, projected with pixel noise and optional
// outliers; optionally most points on one dominant plane (the DEGENSAC case).
#pragma once

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "ness/eval/pose.hpp"

namespace ness::test {

struct SyntheticScene {
  cv::Matx33d K0, K1;
  RelativePose gt;
  std::vector<cv::Point2d> p0, p1;
  std::vector<bool> is_outlier;
};

struct SceneSpec {
  int num_points = 400;
  double noise_px = 0.0;
  double outlier_fraction = 0.0;
  // Fraction of inliers on the plane z = plane_depth (in camera 0); the rest are off-plane.
  double plane_fraction = 0.0;
  double plane_depth = 6.0;
  double rotation_deg = 15.0;
  int width = 640, height = 480;
};

inline cv::Matx33d RotationFromAxisAngle(cv::Vec3d axis, double angle_rad) {
  axis /= cv::norm(axis);
  cv::Mat R;
  cv::Rodrigues(cv::Mat(axis * angle_rad), R);
  return cv::Matx33d(R);
}

inline SyntheticScene MakeScene(const SceneSpec& spec, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  SyntheticScene s;
  s.K0 = cv::Matx33d(800, 0, 320, 0, 810, 240, 0, 0, 1);
  s.K1 = cv::Matx33d(760, 0, 330, 0, 765, 235, 0, 0, 1);
  s.gt.R = RotationFromAxisAngle({u(rng), u(rng), u(rng)}, spec.rotation_deg * CV_PI / 180.0);
  s.gt.t = cv::Vec3d(1.0 + 0.2 * u(rng), 0.3 * u(rng), 0.2 * u(rng));
  auto project = [](const cv::Matx33d& K, const cv::Vec3d& X) {
    const cv::Vec3d x = K * X;
    return cv::Point2d(x[0] / x[2], x[1] / x[2]);
  };
  auto inside = [&](const cv::Point2d& p) {
    return p.x >= 0 && p.y >= 0 && p.x < spec.width && p.y < spec.height;
  };
  const int num_outliers = static_cast<int>(std::lround(spec.num_points * spec.outlier_fraction));
  const int num_inliers = spec.num_points - num_outliers;
  const int num_plane = static_cast<int>(std::lround(num_inliers * spec.plane_fraction));
  int made = 0;
  while (made < num_inliers) {
    // A pixel of image 0 at a depth, on the plane or off it.
    const cv::Point2d q(spec.width * 0.5 * (1 + u(rng)), spec.height * 0.5 * (1 + u(rng)));
    const double depth = made < num_plane ? spec.plane_depth : 4.0 + 4.0 * (1 + u(rng));
    const cv::Vec3d ray = s.K0.inv() * cv::Vec3d(q.x, q.y, 1.0);
    const cv::Vec3d X0 = ray * (depth / ray[2]);
    const cv::Vec3d X1 = s.gt.R * X0 + s.gt.t;
    if (X1[2] <= 0.1) continue;
    const cv::Point2d a = project(s.K0, X0), b = project(s.K1, X1);
    if (!inside(b)) continue;
    s.p0.emplace_back(a.x + spec.noise_px * noise(rng), a.y + spec.noise_px * noise(rng));
    s.p1.emplace_back(b.x + spec.noise_px * noise(rng), b.y + spec.noise_px * noise(rng));
    s.is_outlier.push_back(false);
    ++made;
  }
  for (int i = 0; i < num_outliers; ++i) {
    s.p0.emplace_back(spec.width * 0.5 * (1 + u(rng)), spec.height * 0.5 * (1 + u(rng)));
    s.p1.emplace_back(spec.width * 0.5 * (1 + u(rng)), spec.height * 0.5 * (1 + u(rng)));
    s.is_outlier.push_back(true);
  }
  // Shuffle so outliers and plane points are not grouped.
  std::vector<size_t> order(s.p0.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  SyntheticScene out = s;
  for (size_t i = 0; i < order.size(); ++i) {
    out.p0[i] = s.p0[order[i]];
    out.p1[i] = s.p1[order[i]];
    out.is_outlier[i] = s.is_outlier[order[i]];
  }
  return out;
}

}  // namespace ness::test

// SPDX-License-Identifier: MIT
// The homography sampler of docs/algorithm.md section 5 (authors: sample_homography with
// scale_factor d) and the 8-unknown DLT that turns four corner correspondences into H, solved with
// Eigen in double.
#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "base/util/check_options.hpp"

namespace ness {

Homography HomographyFromCorners(const std::vector<cv::Point2d>& src,
                                 const std::vector<cv::Point2d>& dst) {
  if (src.size() != 4 || dst.size() != 4)
    throw InvalidArgument("HomographyFromCorners: needs exactly 4 source and 4 target points");
  // u = (h0 x + h1 y + h2) / (h6 x + h7 y + 1), v = (h3 x + h4 y + h5) / (h6 x + h7 y + 1).
  Eigen::Matrix<double, 8, 8> a;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double x = src[i].x, y = src[i].y, u = dst[i].x, v = dst[i].y;
    a.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    a.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  Eigen::FullPivLU<Eigen::Matrix<double, 8, 8>> lu(a);
  if (!lu.isInvertible())
    throw InvalidArgument("HomographyFromCorners: degenerate corners (three are collinear)");
  const Eigen::Matrix<double, 8, 1> h = lu.solve(b);
  return Homography(h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0);
}

HomographySampler::HomographySampler(const StabilityOptions& options)
    : options_(options), rng_(options.seed) {
  util::ThrowIfInvalid(options);
}

// 53 random bits in [0, 1): the same sequence on every standard library (mt19937_64 is fully
// specified; std::uniform_real_distribution is not).
double HomographySampler::Uniform01() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

Homography HomographySampler::SampleOne(std::vector<cv::Point2d>* target_corners) {
  const double d = options_.scale_factor;
  const double ps = options_.scaled_patch_size();
  const double h = d / 2 + 0.5;
  const double outer = 0.5 - 0.5 / h;
  const double inner = 0.5 / h - 0.5 / (h * h);
  // Unit-square corners c0 = (0,0), c1 = (0,1), c2 = (1,1), c3 = (1,0), as (x, y).
  const std::vector<cv::Point2d> unit = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  std::vector<cv::Point2d> target = {
      {outer, outer}, {outer, 1 - outer}, {1 - outer, 1 - outer}, {1 - outer, outer}};
  const double l = inner * Uniform01();
  const double r = -inner * Uniform01();
  const double q = inner * (2 * Uniform01() - 1);
  target[0] += cv::Point2d(l, q);
  target[1] += cv::Point2d(l, -q);
  target[2] += cv::Point2d(r, q);
  target[3] += cv::Point2d(r, -q);
  std::vector<cv::Point2d> src(4);
  for (int i = 0; i < 4; ++i) {
    src[i] = unit[i] * ps;
    target[i] *= ps;
  }
  if (target_corners != nullptr) *target_corners = target;
  return HomographyFromCorners(src, target);
}

std::vector<Homography> HomographySampler::Sample() {
  std::vector<Homography> out;
  out.reserve(options_.num_homographies);
  for (int j = 0; j < options_.num_homographies; ++j) out.push_back(SampleOne());
  return out;
}

}  // namespace ness

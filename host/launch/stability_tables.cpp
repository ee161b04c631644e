// SPDX-License-Identifier: MIT
// Host-side, keypoint-independent geometry of each homography for the stability kernels
// (docs/algorithm.md section 5 steps 1-3 and 5), in double, rounded to float once at the end.
#include <cmath>
#include <string>

#include "ness/error.hpp"

#include "host/launch/stability.hpp"

namespace ness::host {

namespace {

constexpr int kMaxRadius = 64;

cv::Point2d Project(const cv::Matx33d& h, const cv::Point2d& p) {
  const double x = h(0, 0) * p.x + h(0, 1) * p.y + h(0, 2);
  const double y = h(1, 0) * p.x + h(1, 1) * p.y + h(1, 2);
  const double z = h(2, 0) * p.x + h(2, 1) * p.y + h(2, 2);
  if (!(z > 1e-12)) throw InvalidArgument("stability: a homography maps the patch to infinity");
  return {x / z, y / z};
}

}  // namespace

StabilityTables BuildStabilityTables(const std::vector<cv::Matx33d>& homographies,
                                     const StabilityGeometry& geometry,
                                     double repeat_epsilon) {
  const int m = static_cast<int>(homographies.size());
  if (m < 1) throw InvalidArgument("stability: at least one homography is required");
  const int p = geometry.patch();
  const int q = p + 1;
  const int nms = geometry.nms;
  const int half = geometry.ps / 2;  // ps // 2
  const cv::Point2d c(static_cast<double>(half) + 0.5, static_cast<double>(half) + 0.5);

  std::vector<cv::Matx33d> inverse(m);
  std::vector<cv::Point2d> warped(m);
  std::vector<cv::Point2d> rel((size_t)m * q * q);  // back-projected grid minus c, pixels
  double max_abs = 0;
  for (int j = 0; j < m; ++j) {
    const cv::Matx33d& h = homographies[j];
    const double det = cv::determinant(h);
    if (!std::isfinite(det) || std::abs(det) < 1e-12)
      throw InvalidArgument("stability: homography " + std::to_string(j) +
                            " is singular or not finite");
    inverse[j] = h.inv();
    const cv::Point2d w = Project(h, c);
    warped[j] = w;
    const cv::Point2d w0(std::floor(w.x) + 0.5, std::floor(w.y) + 0.5);
    const cv::Point2d f = w - w0;  // in [-0.5, 0.5)
    // Stage 2 reads grid columns a0 .. a0 + p of the (p + 2)-grid, a0 = floor(1 + f.x).
    const int a0 = static_cast<int>(std::floor(1 + f.x));
    const int b0 = static_cast<int>(std::floor(1 + f.y));
    const int centre = (p + 1) / 2;  // index of w0 in the (p + 2)-grid
    for (int r = 0; r < q; ++r) {
      for (int s = 0; s < q; ++s) {
        const cv::Point2d g = w0 + cv::Point2d(a0 + s - centre, b0 + r - centre);
        const cv::Point2d d = Project(inverse[j], g) - c;
        rel[((size_t)j * q + r) * q + s] = d;
        max_abs = std::max({max_abs, std::abs(d.x), std::abs(d.y)});
      }
    }
  }
  if (!(max_abs < kMaxRadius - 1))
    throw InvalidArgument("stability: the homographies move the sampled patch " +
                          std::to_string(max_abs) + " pixels from the keypoint (limit " +
                          std::to_string(kMaxRadius - 1) + ")");

  StabilityTables t;
  t.num_homographies = m;
  t.radius = static_cast<int>(std::floor(max_abs)) + 1;
  const int win = 2 * t.radius + 1;
  t.offsets.resize((size_t)m * q * q);
  t.weights.resize((size_t)m * q * q);
  t.fractions.resize(m);
  t.displacements.resize((size_t)m * nms * nms);
  for (int j = 0; j < m; ++j) {
    const cv::Point2d w = warped[j];
    const cv::Point2d f(w.x - std::floor(w.x) - 0.5, w.y - std::floor(w.y) - 0.5);
    const double fx = 1 + f.x - std::floor(1 + f.x);
    const double fy = 1 + f.y - std::floor(1 + f.y);
    t.fractions[j] = {{static_cast<float>(fx), static_cast<float>(fy)}};
    for (int i = 0; i < q * q; ++i) {
      const cv::Point2d d = rel[(size_t)j * q * q + i];
      // Window index coordinates: the keypoint pixel is window pixel (R, R), and a continuous
      // point k + d lies at index R + d (pixel centres at integer index + 0.5).
      const double ix = t.radius + d.x;
      const double iy = t.radius + d.y;
      const double x0 = std::floor(ix);
      const double y0 = std::floor(iy);
      const double wx = ix - x0;
      const double wy = iy - y0;
      t.offsets[(size_t)j * q * q + i] = static_cast<int32_t>(y0) * win + static_cast<int32_t>(x0);
      t.weights[(size_t)j * q * q + i] = {{static_cast<float>((1 - wx) * (1 - wy)),
                                           static_cast<float>(wx * (1 - wy)),
                                           static_cast<float>((1 - wx) * wy),
                                           static_cast<float>(wx * wy)}};
    }
    const int half = (nms - 1) / 2;
    for (int a = 0; a < nms; ++a) {
      for (int b = 0; b < nms; ++b) {
        const cv::Point2d l = w + cv::Point2d(b - half, a - half);
        const cv::Point2d e = Project(inverse[j], l) - c;
        const bool repeated = std::max(std::abs(e.x), std::abs(e.y)) <= repeat_epsilon;
        t.displacements[(size_t)j * nms * nms + a * nms + b] = {
            {static_cast<float>(e.x), static_cast<float>(e.y), repeated ? 1.0f : 0.0f, 0.0f}};
      }
    }
  }
  return t;
}

}  // namespace ness::host

// SPDX-License-Identifier: MIT
// Naive double-precision detector references (see the header).
#include "tests/reference/detector_reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ness::reference {
namespace {

double Pixel(const cv::Mat& image, int x, int y, int c) {
  switch (image.depth()) {
    case CV_8U:
      return image.ptr<uint8_t>(y)[x * image.channels() + c] / 255.0;
    case CV_16U:
      return image.ptr<uint16_t>(y)[x * image.channels() + c] / 65535.0;
    default:
      return image.ptr<float>(y)[x * image.channels() + c];
  }
}

// Dx of the spec; Dy = transpose.
const double kDx[3][3] = {{-0.5, 0, 0.5}, {-1, 0, 1}, {-0.5, 0, 0.5}};

Map Correlate(const Map& in, bool transpose) {
  Map out{in.width, in.height, std::vector<double>(in.v.size())};
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      double s = 0;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
          const double w = transpose ? kDx[i + 1][j + 1] : kDx[j + 1][i + 1];
          s += w * in.at0(x + i, y + j);
        }
      out.v[static_cast<size_t>(y) * in.width + x] = s;
    }
  return out;
}

Map Window(const Map& a, const Map& b) {
  double w[3][3];
  double z = 0;
  for (int j = -1; j <= 1; ++j)
    for (int i = -1; i <= 1; ++i) z += w[j + 1][i + 1] = std::exp(-0.5 * (i * i + j * j) / 2.0);
  Map out{a.width, a.height, std::vector<double>(a.v.size())};
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      double s = 0;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i)
          s += w[j + 1][i + 1] / z * a.at0(x + i, y + j) * b.at0(x + i, y + j);
      out.v[static_cast<size_t>(y) * a.width + x] = s;
    }
  return out;
}

}  // namespace

Map Grey(const cv::Mat& image) {
  Map out{image.cols, image.rows, std::vector<double>(image.total())};
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      double g;
      if (image.channels() == 1) {
        g = Pixel(image, x, y, 0);
      } else {
        g = 0.299 * Pixel(image, x, y, 2) + 0.587 * Pixel(image, x, y, 1) +
            0.114 * Pixel(image, x, y, 0);
      }
      out.v[static_cast<size_t>(y) * image.cols + x] = g;
    }
  return out;
}

Map FromMat(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  Map out{m.cols, m.rows, std::vector<double>(m.total())};
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      out.v[static_cast<size_t>(y) * m.cols + x] = d.at<double>(y, x);
  return out;
}

Map Score(const Map& grey, DetectorKind kind, double harris_k) {
  const Map ix = Correlate(grey, false);
  const Map iy = Correlate(grey, true);
  Map out{grey.width, grey.height, std::vector<double>(grey.v.size())};
  if (kind == DetectorKind::kShiTomasi || kind == DetectorKind::kHarris) {
    const Map a = Window(ix, ix);
    const Map b = Window(ix, iy);
    const Map c = Window(iy, iy);
    for (size_t i = 0; i < out.v.size(); ++i) {
      const double tr = a.v[i] + c.v[i];
      const double det = a.v[i] * c.v[i] - b.v[i] * b.v[i];
      if (kind == DetectorKind::kShiTomasi) {
        double d = tr * tr - 4 * det;
        if (d < 0) d = 0;
        out.v[i] = (tr - std::sqrt(d)) / 2;
      } else {
        out.v[i] = det - harris_k * tr * tr;
      }
    }
  } else {
    const Map ixx = Correlate(ix, false);
    const Map iyy = Correlate(iy, true);
    const Map ixy = Correlate(ix, true);
    for (size_t i = 0; i < out.v.size(); ++i) {
      out.v[i] = kind == DetectorKind::kDoH ? ixx.v[i] * iyy.v[i] - ixy.v[i] * ixy.v[i]
                                            : std::abs(ixx.v[i] + iyy.v[i]);
    }
  }
  return out;
}

std::vector<RefCandidate> Nms(const Map& score, int radius, int border, double threshold) {
  std::vector<RefCandidate> out;
  const double kNegInf = -std::numeric_limits<double>::infinity();
  for (int y = border; y < score.height - border; ++y)
    for (int x = border; x < score.width - border; ++x) {
      const double s = score.at(x, y);
      if (!(s > threshold)) continue;
      // max-pool with indices: the first maximum in raster order of the window.
      double best = kNegInf;
      int bx = -1;
      int by = -1;
      for (int j = y - radius; j <= y + radius; ++j)
        for (int i = x - radius; i <= x + radius; ++i) {
          const bool inside = i >= 0 && j >= 0 && i < score.width && j < score.height;
          const double v = inside ? score.at(i, j) : kNegInf;
          if (v > best) {
            best = v;
            bx = i;
            by = j;
          }
        }
      if (bx == x && by == y) out.push_back({x, y, s});
    }
  return out;
}

std::vector<RefCandidate> TopK(std::vector<RefCandidate> c, int k) {
  std::stable_sort(c.begin(), c.end(), [](const RefCandidate& a, const RefCandidate& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  if (k >= 0 && static_cast<size_t>(k) < c.size()) c.resize(k);
  return c;
}

cv::Point2d SubpixelOffset(const Map& s, int x, int y) {
  const double gx = 0.5 * (s.at0(x + 1, y) - s.at0(x - 1, y));
  const double gy = 0.5 * (s.at0(x, y + 1) - s.at0(x, y - 1));
  const double dxx = s.at0(x + 1, y) - 2 * s.at0(x, y) + s.at0(x - 1, y);
  const double dyy = s.at0(x, y + 1) - 2 * s.at0(x, y) + s.at0(x, y - 1);
  // 0.25 [[1, 0, -1], [0, 0, 0], [-1, 0, 1]] as a cross-correlation.
  const double dxy = 0.25 * (s.at0(x - 1, y - 1) - s.at0(x + 1, y - 1) - s.at0(x - 1, y + 1) +
                             s.at0(x + 1, y + 1));
  const double det = std::max(dxx * dyy - dxy * dxy, 1e-8);
  if (!(det > 1e-3)) return {0, 0};
  // -H^-1 g with H = [[dxx, dxy], [dxy, dyy]].
  return {-(dyy * gx - dxy * gy) / det, -(dxx * gy - dxy * gx) / det};
}

}  // namespace ness::reference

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

// Dx of docs/algorithm.md section 2; Dy = transpose.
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

cv::Point2d SubpixelOffset(const Map& s, int x, int y, double min_det, double min_rel_det) {
  const double gx = 0.5 * (s.at0(x + 1, y) - s.at0(x - 1, y));
  const double gy = 0.5 * (s.at0(x, y + 1) - s.at0(x, y - 1));
  const double dxx = s.at0(x + 1, y) - 2 * s.at0(x, y) + s.at0(x - 1, y);
  const double dyy = s.at0(x, y + 1) - 2 * s.at0(x, y) + s.at0(x, y - 1);
  // 0.25 [[1, 0, -1], [0, 0, 0], [-1, 0, 1]] as a cross-correlation.
  const double dxy = 0.25 * (s.at0(x - 1, y - 1) - s.at0(x + 1, y - 1) - s.at0(x - 1, y + 1) +
                             s.at0(x + 1, y + 1));
  const double det = dxx * dyy - dxy * dxy;
  const double c = s.at0(x, y);
  if (!(dxx < 0 && det > 0 && det > min_det && det > min_rel_det * c * c)) return {0, 0};
  // -H^-1 g with H = [[dxx, dxy], [dxy, dyy]].
  return {-(dyy * gx - dxy * gy) / det, -(dxx * gy - dxy * gx) / det};
}

namespace {
double LanczosRef(double t) {
  t = std::abs(t);
  if (t == 0) return 1;
  if (t >= 3) return 0;
  const double pi = std::acos(-1.0);
  return 3 * std::sin(pi * t) * std::sin(pi * t / 3) / (pi * pi * t * t);
}
// A, B, C (index 0, 1, 2) at integer position (px, py), from the definition.
double TensorAt(const Map& g, int px, int py, int which) {
  const double e = std::exp(-0.25);
  double sum = 0;
  for (int v = -1; v <= 1; ++v)
    for (int u = -1; u <= 1; ++u) {
      const int qx = px + u, qy = py + v;
      if (qx < 0 || qy < 0 || qx >= g.width || qy >= g.height) continue;
      const double w = std::exp(-(u * u + v * v) / 4.0) / ((1 + 2 * e) * (1 + 2 * e));
      double ix = 0, iy = 0;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
          const double dx = i * (j == 0 ? 1.0 : 0.5);  // Dx[j][i]
          const double dy = j * (i == 0 ? 1.0 : 0.5);  // Dy = Dx^T
          ix += dx * g.at0(qx + i, qy + j);
          iy += dy * g.at0(qx + i, qy + j);
        }
      sum += w * (which == 0 ? ix * ix : which == 1 ? ix * iy : iy * iy);
    }
  return sum;
}
}  // namespace

namespace {
// The score of the Lanczos-interpolated tensor at offset (ox, oy) from a pixel; tensor(dx, dy, w)
// is component w of the tensor at pixel offset (dx, dy).
template <typename TensorFn>
double InterpolatedScore(const TensorFn& tensor, double ox, double oy, double harris_k) {
  const int fx = static_cast<int>(std::floor(ox)) - 2, fy = static_cast<int>(std::floor(oy)) - 2;
  double wx[6], wy[6], sx = 0, sy = 0;
  for (int k = 0; k < 6; ++k) {
    sx += wx[k] = LanczosRef(ox - (fx + k));
    sy += wy[k] = LanczosRef(oy - (fy + k));
  }
  double abc[3] = {0, 0, 0};
  for (int w = 0; w < 3; ++w)
    for (int v = 0; v < 6; ++v)
      for (int u = 0; u < 6; ++u) abc[w] += wx[u] / sx * wy[v] / sy * tensor(fx + u, fy + v, w);
  const double a = abc[0], b = abc[1], c = abc[2];
  return harris_k < 0 ? 0.5 * (a + c - std::sqrt((a - c) * (a - c) + 4 * b * b))
                      : (a * c - b * b) - harris_k * (a + c) * (a + c);
}
}  // namespace

double TensorScoreAt(const Map& grey, int x, int y, double ox, double oy, double harris_k) {
  return InterpolatedScore(
      [&](int dx, int dy, int w) { return TensorAt(grey, x + dx, y + dy, w); }, ox, oy, harris_k);
}

cv::Point2d TensorSubpixelOffset(const Map& grey, int x, int y, double harris_k) {
  // Tensor values at offsets -3..3 (every tap any grid point can reach).
  double t[3][7][7];
  for (int w = 0; w < 3; ++w)
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) t[w][j][i] = TensorAt(grey, x + i - 3, y + j - 3, w);
  const auto cached = [&](int dx, int dy, int w) { return t[w][dy + 3][dx + 3]; };
  double best = -std::numeric_limits<double>::infinity();
  cv::Point2d at(0, 0);
  for (int gj = 0; gj <= 100; ++gj)
    for (int gi = 0; gi <= 100; ++gi) {
      const double ox = -0.5 + 0.01 * gi, oy = -0.5 + 0.01 * gj;
      const double s = InterpolatedScore(cached, ox, oy, harris_k);
      if (s > best) {
        best = s;
        at = {ox, oy};
      }
    }
  return at;
}

}  // namespace ness::reference

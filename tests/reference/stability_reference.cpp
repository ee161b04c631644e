// SPDX-License-Identifier: MIT
// The naive stability reference (see the header): literal loops in double.
#include "tests/reference/stability_reference.hpp"

#include <algorithm>
#include <cmath>

namespace ness::reference {

namespace {

cv::Point2d Apply(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d v = h * cv::Vec3d(p.x, p.y, 1.0);
  return {v[0] / v[2], v[1] / v[2]};
}

// Bilinear sample between pixel centres at the continuous point (x, y); 0 outside.
double Sample(const std::vector<double>& img, int rows, int cols, double x, double y) {
  const double ix = x - 0.5, iy = y - 0.5;
  const double x0 = std::floor(ix), y0 = std::floor(iy);
  const double fx = ix - x0, fy = iy - y0;
  double sum = 0;
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      const double cx = x0 + dx, cy = y0 + dy;
      if (cx < 0 || cy < 0 || cx >= cols || cy >= rows) continue;
      sum += w * img[static_cast<size_t>(cy) * cols + static_cast<size_t>(cx)];
    }
  }
  return sum;
}

std::vector<double> Correlate3x3(const std::vector<double>& in,
                                 int rows,
                                 int cols,
                                 const double k[3][3]) {
  std::vector<double> out(in.size(), 0.0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      double sum = 0;
      for (int v = -1; v <= 1; ++v) {
        for (int u = -1; u <= 1; ++u) {
          const int rr = r + v, cc = c + u;
          if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
          sum += k[v + 1][u + 1] * in[static_cast<size_t>(rr) * cols + cc];
        }
      }
      out[static_cast<size_t>(r) * cols + c] = sum;
    }
  }
  return out;
}

}  // namespace

std::vector<double> ShiTomasiReference(const std::vector<double>& image, int rows, int cols) {
  const double dx[3][3] = {{-0.5, 0, 0.5}, {-1, 0, 1}, {-0.5, 0, 0.5}};
  const double dy[3][3] = {{-0.5, -1, -0.5}, {0, 0, 0}, {0.5, 1, 0.5}};
  double g[3][3];
  double total = 0;
  for (int v = -1; v <= 1; ++v) {
    for (int u = -1; u <= 1; ++u) {
      g[v + 1][u + 1] = std::exp(-0.5 * (u * u + v * v) / 2.0);
      total += g[v + 1][u + 1];
    }
  }
  for (auto& row : g)
    for (double& x : row) x /= total;
  const auto ix = Correlate3x3(image, rows, cols, dx);
  const auto iy = Correlate3x3(image, rows, cols, dy);
  std::vector<double> xx(image.size()), yy(image.size()), xy(image.size());
  for (size_t i = 0; i < image.size(); ++i) {
    xx[i] = ix[i] * ix[i];
    yy[i] = iy[i] * iy[i];
    xy[i] = ix[i] * iy[i];
  }
  const auto a = Correlate3x3(xx, rows, cols, g);
  const auto c = Correlate3x3(yy, rows, cols, g);
  const auto b = Correlate3x3(xy, rows, cols, g);
  std::vector<double> s(image.size());
  for (size_t i = 0; i < image.size(); ++i) {
    const double tr = a[i] + c[i];
    double d = tr * tr - 4 * (a[i] * c[i] - b[i] * b[i]);
    if (d < 0) d = 0;
    s[i] = (tr - std::sqrt(d)) / 2;
  }
  return s;
}

StabilityReferenceOutput StabilityReference(const cv::Mat& gray,
                                            const std::vector<cv::Point>& pixels,
                                            const std::vector<cv::Matx33d>& homographies,
                                            int nms,
                                            int border,
                                            int ps,
                                            double repeat_epsilon,
                                            const std::vector<int>* forced_argmax) {
  const int rows = gray.rows, cols = gray.cols;
  std::vector<double> img(static_cast<size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) img[static_cast<size_t>(r) * cols + c] = gray.at<float>(r, c);
  const int p = nms + 2 * border;
  const int g = p + 2;
  const int m = static_cast<int>(homographies.size());
  const int n = static_cast<int>(pixels.size());
  // Integer halves (Python's //) of the odd sizes.
  const int ps_half = ps / 2, g_half = (p + 2) / 2, p_half = p / 2, nms_half = nms / 2;
  const cv::Point2d centre(ps_half + 0.5, ps_half + 0.5);

  StabilityReferenceOutput out;
  out.lambda.resize(n);
  out.repeatability.resize(n);
  out.argmax.resize(static_cast<size_t>(n) * m);
  out.central_scores.resize(static_cast<size_t>(n) * m * nms * nms);
  out.patches.resize(static_cast<size_t>(n) * m * p * p);
  for (int k = 0; k < n; ++k) {
    const cv::Point2d key(pixels[k].x + 0.5, pixels[k].y + 0.5);
    double sxx = 0, syy = 0, sxy = 0, rep = 0;
    for (int j = 0; j < m; ++j) {
      const cv::Matx33d& h = homographies[j];
      const cv::Matx33d hinv = h.inv();
      // 1. Warped centre and its pixel centre.
      const cv::Point2d w = Apply(h, centre);
      const cv::Point2d w0(std::floor(w.x) + 0.5, std::floor(w.y) + 0.5);
      // 2. The (p + 2) x (p + 2) grid around w0, back through H^-1, translated to k, sampled.
      std::vector<double> grid(static_cast<size_t>(g) * g);
      for (int r = 0; r < g; ++r) {
        for (int c = 0; c < g; ++c) {
          const cv::Point2d pt = w0 + cv::Point2d(c - g_half, r - g_half);
          const cv::Point2d src = Apply(hinv, pt) + (key - centre);
          grid[static_cast<size_t>(r) * g + c] = Sample(img, rows, cols, src.x, src.y);
        }
      }
      // 3. The p x p patch at (g/2, g/2) + (w - w0) in the grid's continuous frame.
      const double mid = g_half + 0.5;
      std::vector<double> patch(static_cast<size_t>(p) * p);
      for (int t = 0; t < p; ++t) {
        for (int s = 0; s < p; ++s) {
          const double x = mid + (w.x - w0.x) + (s - p_half);
          const double y = mid + (w.y - w0.y) + (t - p_half);
          patch[static_cast<size_t>(t) * p + s] = Sample(grid, g, g, x, y);
        }
      }
      const size_t pair = static_cast<size_t>(k) * m + j;
      std::copy(patch.begin(), patch.end(), out.patches.begin() + pair * p * p);
      // 4. Shi-Tomasi on the patch, masked argmax of the central window (first maximum).
      const auto score = ShiTomasiReference(patch, p, p);
      int best = 0;
      double best_score = -INFINITY;
      for (int a = 0; a < nms; ++a) {
        for (int b = 0; b < nms; ++b) {
          const double v = score[static_cast<size_t>(border + a) * p + border + b];
          out.central_scores[pair * nms * nms + a * nms + b] = v;
          if (v > best_score) {
            best_score = v;
            best = a * nms + b;
          }
        }
      }
      if (forced_argmax != nullptr) best = (*forced_argmax)[pair];
      out.argmax[pair] = best;
      const int best_row = best / nms, best_col = best % nms;
      const cv::Point2d l = w + cv::Point2d(best_col - nms_half, best_row - nms_half);
      // 5. Back to the reference frame.
      const cv::Point2d e = Apply(hinv, l) - centre;
      sxx += e.x * e.x;
      syy += e.y * e.y;
      sxy += e.x * e.y;
      rep += std::max(std::abs(e.x), std::abs(e.y)) <= repeat_epsilon ? 1 : 0;
    }
    sxx /= m;
    syy /= m;
    sxy /= m;
    const double half_tr = 0.5 * (sxx + syy);
    const double det = sxx * syy - sxy * sxy;
    out.lambda[k] = half_tr + std::sqrt(std::max(0.0, half_tr * half_tr - det));
    out.repeatability[k] = rep / m;
  }
  return out;
}

}  // namespace ness::reference

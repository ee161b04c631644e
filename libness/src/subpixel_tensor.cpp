// SPDX-License-Identifier: MIT
// Interpolated-structure-tensor sub-pixel refinement (see subpixel_tensor.hpp). Why: the
// Shi-Tomasi score min-eig = (A + C - sqrt((A - C)^2 + 4 B^2)) / 2 has a kink (a cone-like,
// often asymmetric peak narrower than a pixel) where A = C and B = 0, which is where corners
// are; a quadratic through 3 x 3 samples of S cannot locate it (0.2-0.25 px median error on
// shifted real content, tests/detector/subpixel_test.cpp), while A, B, C are smooth and
// interpolate well: the kink is recomputed at its true position.
#include "libness/src/subpixel_tensor.hpp"

#include <algorithm>
#include <cmath>

namespace ness::internal {
namespace {

constexpr int kTaps = 3;                  // Lanczos-3: taps floor(t) - 2 .. floor(t) + 3
constexpr int kReach = kTaps;             // A, B, C needed at offsets -3..3
constexpr int kTensorN = 2 * kReach + 1;  // 7
constexpr int kProdN = kTensorN + 2;      // products at -4..4
constexpr int kGreyN = kProdN + 2;        // grey at -5..5
constexpr double kPi = 3.14159265358979323846;

double Lanczos(double t) {
  t = std::abs(t);
  if (t < 1e-12) return 1.0;
  if (t >= kTaps) return 0.0;
  const double pt = kPi * t;
  return kTaps * std::sin(pt) * std::sin(pt / kTaps) / (pt * pt);
}

// Normalised weights of the 2 kTaps samples at offsets first .. first + 5 for position t
// (relative to the keypoint pixel, in [-0.5, 0.5]); returns the first offset.
int Weights(double t, double* w) {
  const int first = static_cast<int>(std::floor(t)) - kTaps + 1;
  double sum = 0;
  for (int i = 0; i < 2 * kTaps; ++i) sum += w[i] = Lanczos(t - (first + i));
  for (int i = 0; i < 2 * kTaps; ++i) w[i] /= sum;
  return first;
}

struct Tensor {
  float a[kTensorN][kTensorN];
  float b[kTensorN][kTensorN];
  float c[kTensorN][kTensorN];
};

// A, B, C at offsets -3..3 around (x, y), exactly as the score kernel defines them.
void LocalTensor(const cv::Mat& grey, int x, int y, Tensor* t) {
  float g[kGreyN][kGreyN];
  const int r = kGreyN / 2;
  for (int j = 0; j < kGreyN; ++j)
    for (int i = 0; i < kGreyN; ++i) {
      const int xx = x + i - r, yy = y + j - r;
      g[j][i] =
          (xx >= 0 && yy >= 0 && xx < grey.cols && yy < grey.rows) ? grey.at<float>(yy, xx) : 0.0f;
    }
  float xx_[kProdN][kProdN], xy_[kProdN][kProdN], yy_[kProdN][kProdN];
  const int rp = kProdN / 2;
  for (int j = 0; j < kProdN; ++j)
    for (int i = 0; i < kProdN; ++i) {
      const int px = x + i - rp, py = y + j - rp;
      if (px < 0 || py < 0 || px >= grey.cols || py >= grey.rows) {
        xx_[j][i] = xy_[j][i] = yy_[j][i] = 0.0f;  // products are 0 outside the image
        continue;
      }
      const int gi = i + 1, gj = j + 1;  // grey index of the product pixel
      // Dx = [[-.5, 0, .5], [-1, 0, 1], [-.5, 0, .5]], Dy = Dx^T (cross-correlation).
      const float ix = 0.5f * (g[gj - 1][gi + 1] - g[gj - 1][gi - 1]) +
                       (g[gj][gi + 1] - g[gj][gi - 1]) +
                       0.5f * (g[gj + 1][gi + 1] - g[gj + 1][gi - 1]);
      const float iy = 0.5f * (g[gj + 1][gi - 1] - g[gj - 1][gi - 1]) +
                       (g[gj + 1][gi] - g[gj - 1][gi]) +
                       0.5f * (g[gj + 1][gi + 1] - g[gj - 1][gi + 1]);
      xx_[j][i] = ix * ix;
      xy_[j][i] = ix * iy;
      yy_[j][i] = iy * iy;
    }
  // 3 x 3 Gaussian window, covariance 2 (the score kernel's weights).
  const double e = std::exp(-0.25);
  const float w[3] = {static_cast<float>(e / (1 + 2 * e)),
                      static_cast<float>(1 / (1 + 2 * e)),
                      static_cast<float>(e / (1 + 2 * e))};
  for (int j = 0; j < kTensorN; ++j)
    for (int i = 0; i < kTensorN; ++i) {
      float sa = 0, sb = 0, sc = 0;
      for (int v = 0; v < 3; ++v)
        for (int u = 0; u < 3; ++u) {
          const float k = w[v] * w[u];
          sa += k * xx_[j + v][i + u];
          sb += k * xy_[j + v][i + u];
          sc += k * yy_[j + v][i + u];
        }
      t->a[j][i] = sa;
      t->b[j][i] = sb;
      t->c[j][i] = sc;
    }
}

// The search lattice: offsets -0.5 + 0.01 m, m = 0..100, with their normalised weights.
constexpr int kLattice = 101;
struct WeightTable {
  float w[kLattice][2 * kTaps];
  int first[kLattice];  // index into the tensor arrays (offset + kReach) of tap 0
  WeightTable() {
    for (int m = 0; m < kLattice; ++m) {
      double d[2 * kTaps];
      first[m] = Weights(-0.5 + 0.01 * m, d) + kReach;
      for (int k = 0; k < 2 * kTaps; ++k) w[m][k] = static_cast<float>(d[k]);
    }
  }
};
const WeightTable& Table() {
  static const WeightTable table;
  return table;
}

// Lattice points per search row, rounded up to whole SIMD vectors. The loops always run all 24
// (also for the 11 of the fine search): that measured faster than n rounded up to 4 (4.4 against
// 5.6 ms in BM_TensorOffsets2048, same run).
constexpr int kMaxGrid = 24;

// Best score on the n x n sub-lattice {m0x + i stride, m0y + j stride} (n <= kMaxGrid); updates
// *best, *mx, *my with the first maximum in raster order (row j, then column i). Written so that
// the compiler vectorises across the lattice columns: the horizontal weights of every column are
// spread over the 7 tensor columns (zeros outside its 6 taps), so each column's sum is a dot
// product over the same 7 values, in the order of the taps (adding the zeros changes nothing).
void SearchGrid(const Tensor& t,
                float harris_k,
                int m0x,
                int m0y,
                int stride,
                int n,
                float* best,
                int* mx,
                int* my) {
  const WeightTable& tab = Table();
  float wc[kTensorN][kMaxGrid] = {};
  for (int i = 0; i < n; ++i) {
    const int m = m0x + i * stride;
    for (int k = 0; k < 2 * kTaps; ++k) wc[tab.first[m] + k][i] = tab.w[m][k];
  }
  for (int j = 0; j < n; ++j) {
    const int myj = m0y + j * stride;
    const float* wy = tab.w[myj];
    const int fy = tab.first[myj];
    // Vertical pass for lattice row j: rows fy .. fy + 5 of every tensor column.
    float ca[kTensorN] = {}, cb[kTensorN] = {}, cc[kTensorN] = {};
    for (int k = 0; k < 2 * kTaps; ++k)
      for (int col = 0; col < kTensorN; ++col) {
        ca[col] += wy[k] * t.a[fy + k][col];
        cb[col] += wy[k] * t.b[fy + k][col];
        cc[col] += wy[k] * t.c[fy + k][col];
      }
    float a[kMaxGrid] = {}, b[kMaxGrid] = {}, c[kMaxGrid] = {}, s[kMaxGrid];
    for (int col = 0; col < kTensorN; ++col)
      for (int i = 0; i < kMaxGrid; ++i) {
        a[i] += wc[col][i] * ca[col];
        b[i] += wc[col][i] * cb[col];
        c[i] += wc[col][i] * cc[col];
      }
    if (harris_k < 0) {
      for (int i = 0; i < kMaxGrid; ++i)
        s[i] = 0.5f * (a[i] + c[i] - std::sqrt((a[i] - c[i]) * (a[i] - c[i]) + 4 * b[i] * b[i]));
    } else {
      for (int i = 0; i < kMaxGrid; ++i)
        s[i] = (a[i] * c[i] - b[i] * b[i]) - harris_k * (a[i] + c[i]) * (a[i] + c[i]);
    }
    for (int i = 0; i < n; ++i) {
      if (s[i] > *best) {
        *best = s[i];
        *mx = m0x + i * stride;
        *my = myj;
      }
    }
  }
}

}  // namespace

cv::Point2f TensorSubpixelOffset(const cv::Mat& grey, int x, int y, float harris_k) {
  Tensor t;
  LocalTensor(grey, x, y, &t);
  float best = -INFINITY;
  int mx = 50, my = 50;  // lattice index of the best point (50: offset 0)
  SearchGrid(t, harris_k, 0, 0, 5, 21, &best, &mx, &my);  // step 0.05
  const int x0 = std::clamp(mx - 5, 0, kLattice - 11), y0 = std::clamp(my - 5, 0, kLattice - 11);
  SearchGrid(t, harris_k, x0, y0, 1, 11, &best, &mx, &my);  // step 0.01, +-0.05 around it
  if (!std::isfinite(best)) return {0.0f, 0.0f};
  return {static_cast<float>(-0.5 + 0.01 * mx), static_cast<float>(-0.5 + 0.01 * my)};
}

}  // namespace ness::internal

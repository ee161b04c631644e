// SPDX-License-Identifier: MIT
// Naive double references of the U-Net operations: loops straight from the definitions.
#include "tests/reference/nn_reference.hpp"

#include <cmath>

namespace ness::reference {

namespace {
inline size_t I4(int n, int c, int y, int x, int cc, int h, int w) {
  return ((size_t(n) * cc + c) * h + y) * w + x;
}
}  // namespace

Vec Conv3x3Forward(const Vec& x, const Vec& w, const Vec& b, int n, int c, int oc, int h, int wd) {
  Vec y(size_t(n) * oc * h * wd);
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < wd; ++xx) {
          double s = b[o];
          for (int ic = 0; ic < c; ++ic)
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int sy = yy + ky - 1, sx = xx + kx - 1;
                if (sy < 0 || sy >= h || sx < 0 || sx >= wd) continue;
                s += x[I4(in, ic, sy, sx, c, h, wd)] * w[((size_t(o) * c + ic) * 3 + ky) * 3 + kx];
              }
          y[I4(in, o, yy, xx, oc, h, wd)] = s;
        }
  return y;
}

Vec Conv3x3BackwardData(const Vec& dy, const Vec& w, int n, int c, int oc, int h, int wd) {
  Vec dx(size_t(n) * c * h * wd, 0.0);
  // Scatter form (the adjoint of the gather in the forward), independent of the kernel's
  // flipped-weight gather.
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < wd; ++xx) {
          const double g = dy[I4(in, o, yy, xx, oc, h, wd)];
          for (int ic = 0; ic < c; ++ic)
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int sy = yy + ky - 1, sx = xx + kx - 1;
                if (sy < 0 || sy >= h || sx < 0 || sx >= wd) continue;
                dx[I4(in, ic, sy, sx, c, h, wd)] += g * w[((size_t(o) * c + ic) * 3 + ky) * 3 + kx];
              }
        }
  return dx;
}

void Conv3x3BackwardWeights(
    const Vec& x, const Vec& dy, int n, int c, int oc, int h, int wd, Vec* dw, Vec* db) {
  dw->assign(size_t(oc) * c * 9, 0.0);
  db->assign(oc, 0.0);
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < h; ++yy)
        for (int xx = 0; xx < wd; ++xx) {
          const double g = dy[I4(in, o, yy, xx, oc, h, wd)];
          (*db)[o] += g;
          for (int ic = 0; ic < c; ++ic)
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int sy = yy + ky - 1, sx = xx + kx - 1;
                if (sy < 0 || sy >= h || sx < 0 || sx >= wd) continue;
                (*dw)[((size_t(o) * c + ic) * 3 + ky) * 3 + kx] +=
                    g * x[I4(in, ic, sy, sx, c, h, wd)];
              }
        }
}

Vec ConvT2x2Forward(const Vec& x, const Vec& w, const Vec& b, int n, int c, int oc, int h, int wd) {
  const int ho = 2 * h, wo = 2 * wd;
  Vec y(size_t(n) * oc * ho * wo);
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < ho; ++yy)
        for (int xx = 0; xx < wo; ++xx) {
          double s = b[o];
          for (int ic = 0; ic < c; ++ic)
            s += x[I4(in, ic, yy / 2, xx / 2, c, h, wd)] *
                 w[((size_t(ic) * oc + o) * 2 + yy % 2) * 2 + xx % 2];
          y[I4(in, o, yy, xx, oc, ho, wo)] = s;
        }
  return y;
}

Vec ConvT2x2BackwardData(const Vec& dy, const Vec& w, int n, int c, int oc, int h, int wd) {
  const int ho = 2 * h, wo = 2 * wd;
  Vec dx(size_t(n) * c * h * wd, 0.0);
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < ho; ++yy)
        for (int xx = 0; xx < wo; ++xx)
          for (int ic = 0; ic < c; ++ic)
            dx[I4(in, ic, yy / 2, xx / 2, c, h, wd)] +=
                dy[I4(in, o, yy, xx, oc, ho, wo)] *
                w[((size_t(ic) * oc + o) * 2 + yy % 2) * 2 + xx % 2];
  return dx;
}

void ConvT2x2BackwardWeights(
    const Vec& x, const Vec& dy, int n, int c, int oc, int h, int wd, Vec* dw, Vec* db) {
  const int ho = 2 * h, wo = 2 * wd;
  dw->assign(size_t(c) * oc * 4, 0.0);
  db->assign(oc, 0.0);
  for (int in = 0; in < n; ++in)
    for (int o = 0; o < oc; ++o)
      for (int yy = 0; yy < ho; ++yy)
        for (int xx = 0; xx < wo; ++xx) {
          const double g = dy[I4(in, o, yy, xx, oc, ho, wo)];
          (*db)[o] += g;
          for (int ic = 0; ic < c; ++ic)
            (*dw)[((size_t(ic) * oc + o) * 2 + yy % 2) * 2 + xx % 2] +=
                g * x[I4(in, ic, yy / 2, xx / 2, c, h, wd)];
        }
}

namespace {
void Moments(const Vec& x, int n, int c, int h, int wd, int ch, double* mean, double* var) {
  double s = 0;
  const double m = double(n) * h * wd;
  for (int in = 0; in < n; ++in)
    for (int i = 0; i < h * wd; ++i) s += x[I4(in, ch, 0, 0, c, h, wd) + i];
  *mean = s / m;
  double q = 0;
  for (int in = 0; in < n; ++in)
    for (int i = 0; i < h * wd; ++i) {
      const double d = x[I4(in, ch, 0, 0, c, h, wd) + i] - *mean;
      q += d * d;
    }
  *var = q / m;
}
}  // namespace

Vec BatchNormTrain(const Vec& x,
                   const Vec& gamma,
                   const Vec& beta,
                   int n,
                   int c,
                   int h,
                   int wd,
                   double momentum,
                   double eps,
                   bool relu,
                   Vec* running_mean,
                   Vec* running_var,
                   Vec* mean,
                   Vec* invstd) {
  Vec y(x.size());
  mean->assign(c, 0.0);
  invstd->assign(c, 0.0);
  const double m = double(n) * h * wd;
  for (int ch = 0; ch < c; ++ch) {
    double mu, var;
    Moments(x, n, c, h, wd, ch, &mu, &var);
    (*mean)[ch] = mu;
    (*invstd)[ch] = 1.0 / std::sqrt(var + eps);
    (*running_mean)[ch] = (1 - momentum) * (*running_mean)[ch] + momentum * mu;
    (*running_var)[ch] = (1 - momentum) * (*running_var)[ch] + momentum * var * m / (m - 1);
    for (int in = 0; in < n; ++in)
      for (int i = 0; i < h * wd; ++i) {
        const size_t e = I4(in, ch, 0, 0, c, h, wd) + i;
        double v = gamma[ch] * (x[e] - mu) * (*invstd)[ch] + beta[ch];
        y[e] = relu && v < 0 ? 0.0 : v;
      }
  }
  return y;
}

Vec BatchNormInference(const Vec& x,
                       const Vec& gamma,
                       const Vec& beta,
                       const Vec& running_mean,
                       const Vec& running_var,
                       int n,
                       int c,
                       int h,
                       int wd,
                       double eps,
                       bool relu) {
  Vec y(x.size());
  for (int in = 0; in < n; ++in)
    for (int ch = 0; ch < c; ++ch)
      for (int i = 0; i < h * wd; ++i) {
        const size_t e = I4(in, ch, 0, 0, c, h, wd) + i;
        const double v =
            gamma[ch] * (x[e] - running_mean[ch]) / std::sqrt(running_var[ch] + eps) + beta[ch];
        y[e] = relu && v < 0 ? 0.0 : v;
      }
  return y;
}

Vec BatchNormBackward(const Vec& x,
                      const Vec& dy,
                      const Vec& gamma,
                      const Vec& beta,
                      int n,
                      int c,
                      int h,
                      int wd,
                      double eps,
                      bool relu,
                      Vec* dgamma,
                      Vec* dbeta) {
  Vec dx(x.size());
  dgamma->assign(c, 0.0);
  dbeta->assign(c, 0.0);
  const double m = double(n) * h * wd;
  for (int ch = 0; ch < c; ++ch) {
    double mu, var;
    Moments(x, n, c, h, wd, ch, &mu, &var);
    const double is = 1.0 / std::sqrt(var + eps);
    auto g_of = [&](size_t e) {
      const double xh = (x[e] - mu) * is;
      return relu && gamma[ch] * xh + beta[ch] <= 0 ? 0.0 : dy[e];
    };
    double sg = 0, sgx = 0;
    for (int in = 0; in < n; ++in)
      for (int i = 0; i < h * wd; ++i) {
        const size_t e = I4(in, ch, 0, 0, c, h, wd) + i;
        sg += g_of(e);
        sgx += g_of(e) * (x[e] - mu) * is;
      }
    (*dbeta)[ch] = sg;
    (*dgamma)[ch] = sgx;
    for (int in = 0; in < n; ++in)
      for (int i = 0; i < h * wd; ++i) {
        const size_t e = I4(in, ch, 0, 0, c, h, wd) + i;
        const double xh = (x[e] - mu) * is;
        dx[e] = gamma[ch] * is / m * (m * g_of(e) - sg - xh * sgx);
      }
  }
  return dx;
}

Vec MaxPoolForward(const Vec& x, int n, int c, int h, int wd, std::vector<int>* argmax) {
  const int ho = h / 2, wo = wd / 2;
  Vec y(size_t(n) * c * ho * wo);
  argmax->assign(y.size(), 0);
  for (int in = 0; in < n; ++in)
    for (int ch = 0; ch < c; ++ch)
      for (int yy = 0; yy < ho; ++yy)
        for (int xx = 0; xx < wo; ++xx) {
          int best = 0;
          double bv = x[I4(in, ch, 2 * yy, 2 * xx, c, h, wd)];
          for (int k = 1; k < 4; ++k) {
            const double v = x[I4(in, ch, 2 * yy + k / 2, 2 * xx + k % 2, c, h, wd)];
            if (v > bv) {
              bv = v;
              best = k;
            }
          }
          y[I4(in, ch, yy, xx, c, ho, wo)] = bv;
          (*argmax)[I4(in, ch, yy, xx, c, ho, wo)] = best;
        }
  return y;
}

Vec MaxPoolBackward(const Vec& dy, const std::vector<int>& argmax, int n, int c, int h, int wd) {
  const int ho = h / 2, wo = wd / 2;
  Vec dx(size_t(n) * c * h * wd, 0.0);
  for (int in = 0; in < n; ++in)
    for (int ch = 0; ch < c; ++ch)
      for (int yy = 0; yy < ho; ++yy)
        for (int xx = 0; xx < wo; ++xx) {
          const size_t o = I4(in, ch, yy, xx, c, ho, wo);
          const int k = argmax[o];
          dx[I4(in, ch, 2 * yy + k / 2, 2 * xx + k % 2, c, h, wd)] += dy[o];
        }
  return dx;
}

namespace {
// The four (pixel index, weight) pairs of a bilinear sample at (x, y), pixel centres at +0.5.
template <typename F>
void ForEachTap(double x, double y, int h, int wd, F f) {
  const double u = x - 0.5, v = y - 0.5;
  const double fx0 = std::floor(u), fy0 = std::floor(v);
  const double ax = u - fx0, ay = v - fy0;
  const int x0 = int(fx0), y0 = int(fy0);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int xx = x0 + dx, yy = y0 + dy;
      if (xx < 0 || xx >= wd || yy < 0 || yy >= h) continue;
      f(size_t(yy) * wd + xx, (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay));
    }
}
}  // namespace

Vec SampleBilinear(const Vec& map, const Vec& kp, int n, int k, int h, int wd) {
  Vec v(size_t(n) * k, 0.0);
  for (int in = 0; in < n; ++in)
    for (int i = 0; i < k; ++i) {
      const size_t e = size_t(in) * k + i;
      ForEachTap(kp[2 * e], kp[2 * e + 1], h, wd, [&](size_t p, double wt) {
        v[e] += wt * map[size_t(in) * h * wd + p];
      });
    }
  return v;
}

Vec SampleBilinearTranspose(const Vec& dv, const Vec& kp, int n, int k, int h, int wd) {
  Vec d(size_t(n) * h * wd, 0.0);
  for (int in = 0; in < n; ++in)
    for (int i = 0; i < k; ++i) {
      const size_t e = size_t(in) * k + i;
      ForEachTap(kp[2 * e], kp[2 * e + 1], h, wd, [&](size_t p, double wt) {
        d[size_t(in) * h * wd + p] += wt * dv[e];
      });
    }
  return d;
}

double MaskedLoss(
    const Vec& v, const Vec& t, const Vec& m, int n, int k, Vec* dv, Vec* per_image, int* counted) {
  dv->assign(size_t(n) * k, 0.0);
  per_image->assign(n, 0.0);
  *counted = 0;
  for (int in = 0; in < n; ++in) {
    double sm = 0;
    for (int i = 0; i < k; ++i) sm += m[size_t(in) * k + i];
    if (sm > 0) ++*counted;
  }
  double total = 0;
  for (int in = 0; in < n; ++in) {
    double sm = 0, se = 0;
    for (int i = 0; i < k; ++i) {
      const size_t e = size_t(in) * k + i;
      sm += m[e];
      se += m[e] * (v[e] - t[e]) * (v[e] - t[e]);
    }
    if (sm <= 0) continue;
    (*per_image)[in] = 0.5 * se / sm;
    total += (*per_image)[in];
    for (int i = 0; i < k; ++i) {
      const size_t e = size_t(in) * k + i;
      (*dv)[e] = m[e] * (v[e] - t[e]) / sm / *counted;
    }
  }
  return *counted ? total / *counted : 0.0;
}

void AdamStep(Vec* p,
              const Vec& g,
              Vec* m,
              Vec* v,
              long long t,
              double lr,
              double b1,
              double b2,
              double eps,
              double wd) {
  const double bc1 = 1 - std::pow(b1, double(t));
  const double bc2 = 1 - std::pow(b2, double(t));
  for (size_t i = 0; i < p->size(); ++i) {
    const double gi = g[i] + wd * (*p)[i];
    (*m)[i] = b1 * (*m)[i] + (1 - b1) * gi;
    (*v)[i] = b2 * (*v)[i] + (1 - b2) * gi * gi;
    (*p)[i] -= lr / bc1 * (*m)[i] / (std::sqrt((*v)[i]) / std::sqrt(bc2) + eps);
  }
}

}  // namespace ness::reference

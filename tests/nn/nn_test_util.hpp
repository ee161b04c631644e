// SPDX-License-Identifier: MIT
// Helpers of the nn kernel tests: guarded device tensors (NaN-filled channel blocks before and
// after the tensor's own blocks, and a check that halo/padding stay 0), device arrays from host
// vectors, NMSE, and the tolerances of docs/engine.md section 7.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "host/launch/nn/nn_context.hpp"
#include "host/nn/tensor.hpp"
#include "tests/reference/nn_reference.hpp"
#include "tests/test_util.hpp"

namespace ness::test {

// The (n, c, h, w) shape the parameterised layer tests run over.
struct NchwShape {
  int n, c, h, w;
};

// Forward kernels vs the double reference (ggml max_nmse_err).
constexpr double kNmseForward = 1e-7;
// Backward kernels vs the reference backward: accumulation order differs (ggml per-op).
constexpr double kNmseBackward = 1e-6;
// Winograd conv3x3 fwd / bwd-data vs the double reference, per output: |error| / (sum of the
// absolute values of its terms). Measured on the shapes of conv3x3_test (PoCL, AVX2): at most
// 2.7e-6 (fwd) and 3.1e-6 (bwd-data) for F(4x4, 3x3), 1.6e-7 and 1.3e-7 for F(2x2, 3x3); the
// bounds leave 2.5-4x for other devices' rounding.
constexpr double kWinogradF4Bound = 8e-6;
constexpr double kWinogradF2Bound = 5e-7;
// Finite differences in double (central, h = 1e-6): mean abs asymmetry (docs/engine.md section 7).
constexpr double kFiniteDifference = 1e-4;

// |CentralDifference of f at `point` along coordinate i (step h) - analytic|; average these
// errors and compare with kFiniteDifference.
template <typename F>
double CentralDifferenceError(
    F&& f, const std::vector<double>& point, size_t i, double analytic, double h = 1e-6) {
  return std::abs(CentralDifference(f, point, i, h) - analytic);
}

// One tensor of a gradient check: the loss as a function of that tensor alone, the tensor's
// value, the analytic gradient and the coordinates to probe.
struct GradientProbe {
  std::function<double(const std::vector<double>&)> loss;
  const std::vector<double>& point;
  const std::vector<double>& analytic;
  std::vector<size_t> coordinates;
};

// The mean CentralDifferenceError over every probed coordinate of every probe (compare with
// kFiniteDifference).
inline double MeanDifferenceError(const std::vector<GradientProbe>& probes) {
  double sum = 0;
  size_t count = 0;
  for (const auto& probe : probes) {
    for (size_t i : probe.coordinates) {
      sum += CentralDifferenceError(probe.loss, probe.point, i, probe.analytic[i]);
      ++count;
    }
  }
  return count ? sum / count : 0.0;
}

// 0, 1, ..., count-1 (every coordinate).
inline std::vector<size_t> AllCoordinates(size_t count) {
  std::vector<size_t> all(count);
  for (size_t i = 0; i < count; ++i) all[i] = i;
  return all;
}

inline double Nmse(const std::vector<double>& got, const std::vector<double>& want) {
  double num = 0, den = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    num += (got[i] - want[i]) * (got[i] - want[i]);
    den += want[i] * want[i];
  }
  if (got.size() != want.size()) return std::numeric_limits<double>::infinity();
  return den > 0 ? num / den : num;
}

template <typename T>
std::vector<double> ToDouble(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}
template <typename T>
std::vector<T> FromDouble(const std::vector<double>& v) {
  return std::vector<T>(v.begin(), v.end());
}

inline std::vector<double> RandomVec(size_t n, std::mt19937& rng, double lo = -1, double hi = 1) {
  std::uniform_real_distribution<double> d(lo, hi);
  std::vector<double> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

// A tensor of c channels living in channel blocks [1, 1 + blocks) of a larger tensor whose
// first and last blocks are guards filled with NaN.
template <typename T>
class GuardedTensor {
 public:
  GuardedTensor(host::Runtime& rt, int n, int c, int h, int w)
      : n_(n), c_(c), h_(h), w_(w), full_(rt.context(), rt.queue(), n, Total(c), h, w) {
    view_ = full_.Channels(host::nn::kChannelBlock, c);
    std::vector<T> raw(full_.elements(), T(0));
    ForEachGuard([&](size_t e) { raw[e] = std::numeric_limits<T>::quiet_NaN(); });
    full_.UploadRaw(rt.queue(), raw);
  }
  GuardedTensor(host::Runtime& rt, int n, int c, int h, int w, const std::vector<double>& nchw)
      : GuardedTensor(rt, n, c, h, w) {
    Set(rt, nchw);
  }

  const host::nn::TensorView& view() const { return view_; }

  void Set(host::Runtime& rt, const std::vector<double>& nchw) {
    std::vector<T> raw = full_.DownloadRaw(rt.queue());
    for (int in = 0; in < n_; ++in)
      for (int ic = 0; ic < c_; ++ic)
        for (int y = 0; y < h_; ++y)
          for (int x = 0; x < w_; ++x)
            raw[Index(in, ic, y, x)] = T(nchw[((size_t(in) * c_ + ic) * h_ + y) * w_ + x]);
    full_.UploadRaw(rt.queue(), raw);
  }

  std::vector<double> Get(host::Runtime& rt) const {
    std::vector<T> raw = full_.DownloadRaw(rt.queue());
    std::vector<double> out(size_t(n_) * c_ * h_ * w_);
    for (int in = 0; in < n_; ++in)
      for (int ic = 0; ic < c_; ++ic)
        for (int y = 0; y < h_; ++y)
          for (int x = 0; x < w_; ++x)
            out[((size_t(in) * c_ + ic) * h_ + y) * w_ + x] = raw[Index(in, ic, y, x)];
    return out;
  }

  // Number of elements that break the layout: a guard that is no longer NaN, or a halo /
  // pitch / padded-channel element of this tensor that is not 0.
  size_t CountViolations(host::Runtime& rt) const {
    std::vector<T> raw = full_.DownloadRaw(rt.queue());
    std::vector<char> interior(raw.size(), 0);
    for (int in = 0; in < n_; ++in)
      for (int ic = 0; ic < c_; ++ic)
        for (int y = 0; y < h_; ++y)
          for (int x = 0; x < w_; ++x) interior[Index(in, ic, y, x)] = 1;
    std::vector<char> guard(raw.size(), 0);
    ForEachGuard([&](size_t e) { guard[e] = 1; });
    size_t bad = 0;
    for (size_t e = 0; e < raw.size(); ++e) {
      if (guard[e]) {
        bad += !std::isnan(raw[e]);
      } else if (!interior[e]) {
        bad += raw[e] != T(0);
      }
    }
    return bad;
  }

 private:
  static int Total(int c) {
    return (c + host::nn::kChannelBlock - 1) / host::nn::kChannelBlock * host::nn::kChannelBlock +
           2 * host::nn::kChannelBlock;
  }
  size_t Index(int in, int ic, int y, int x) const {
    const auto& v = view_;
    return v.offset + in * v.image_stride + (ic / 16) * v.block_stride() +
           ((y + 1) * size_t(v.pitch()) + (x + 1)) * 16 + ic % 16;
  }
  template <typename F>
  void ForEachGuard(F f) const {
    const auto& full = full_.view();
    const int blocks = full.blocks();
    for (int in = 0; in < n_; ++in)
      for (int b : {0, blocks - 1})
        for (size_t e = 0; e < full.block_stride(); ++e)
          f(in * full.image_stride + b * full.block_stride() + e);
  }

  int n_, c_, h_, w_;
  host::nn::Tensor<T> full_;
  host::nn::TensorView view_;
};

// A device array from host values, with NaN guards of 16 elements on either side; span()
// covers the values only.
template <typename T>
class GuardedArray {
 public:
  GuardedArray(host::Runtime& rt, const std::vector<double>& values)
      : count_(values.size()), array_(rt.context(), values.size() + 32) {
    std::vector<T> raw(values.size() + 32, std::numeric_limits<T>::quiet_NaN());
    for (size_t i = 0; i < values.size(); ++i) raw[16 + i] = T(values[i]);
    array_.buffer().Write(rt.queue(), raw);
  }
  GuardedArray(host::Runtime& rt, size_t count)
      : GuardedArray(rt, std::vector<double>(count, 0.0)) {}
  host::nn::SpanView span() const { return array_.Span(16, count_); }
  std::vector<double> Get(host::Runtime& rt) const {
    std::vector<T> raw = array_.buffer().ToHost(rt.queue());
    return std::vector<double>(raw.begin() + 16, raw.begin() + 16 + count_);
  }
  bool GuardsIntact(host::Runtime& rt) const {
    std::vector<T> raw = array_.buffer().ToHost(rt.queue());
    for (size_t i = 0; i < 16; ++i)
      if (!std::isnan(raw[i]) || !std::isnan(raw[16 + count_ + i])) return false;
    return true;
  }

 private:
  size_t count_;
  host::nn::DeviceArray<T> array_;
};

inline double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace ness::test

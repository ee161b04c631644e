// SPDX-License-Identifier: MIT
// Fixtures shared by the conv3x3 and transposed-conv 2x2 tests: one layer's random data and
// device weights, and the finite-difference check of its backward kernels (REAL=double).
#pragma once

#include <string>
#include <vector>

#include "host/launch/nn/conv3x3.hpp"
#include "host/launch/nn/conv_transpose2x2.hpp"
#include "tests/nn/nn_test_util.hpp"

namespace ness::test {

struct ConvShape {
  int n, c, oc, h, w;
};

// The two layer kinds: taps per channel pair, output size factor, and their launchers
// (host::nn::<Layer>PackedForwardCount, <Layer>Forward, ...).
#define NESS_TEST_CONV_KIND(Kind, Layer, taps, scale)                                  \
  struct Kind {                                                                        \
    static constexpr int kTaps = taps, kScale = scale;                                 \
    static size_t PackedForwardCount(int c, int oc) {                                  \
      return host::nn::Layer##PackedForwardCount(c, oc);                               \
    }                                                                                  \
    static size_t PackedBackwardCount(int c, int oc) {                                 \
      return host::nn::Layer##PackedBackwardCount(c, oc);                              \
    }                                                                                  \
    static constexpr auto PackForward = host::nn::Layer##PackForwardWeights;           \
    static constexpr auto PackBackward = host::nn::Layer##PackBackwardWeights;         \
    static void Forward(host::nn::NnContext& ctx,                                      \
                        const host::nn::TensorView& x,                                 \
                        const host::nn::SpanView& w,                                   \
                        const host::nn::SpanView& b,                                   \
                        const host::nn::TensorView& y) {                               \
      host::nn::Layer##Forward(ctx, x, w, b, y);                                       \
    }                                                                                  \
    static constexpr auto BackwardData = host::nn::Layer##BackwardData;                \
    static constexpr auto BackwardWeights = host::nn::Layer##BackwardWeights;          \
    static constexpr auto ScratchCount = host::nn::Layer##BackwardWeightsScratchCount; \
  }
NESS_TEST_CONV_KIND(Conv3x3Kind, Conv3x3, 9, 1);
NESS_TEST_CONV_KIND(ConvTranspose2x2Kind, ConvTranspose2x2, 4, 2);
#undef NESS_TEST_CONV_KIND

// Everything one layer needs, on the device, in type T: random x, canonical weights w, bias b
// and output gradient g (drawn in that order), the weights on the device and packed.
template <typename T, typename Kind>
struct ConvLayer {
  ConvShape s;
  std::vector<double> x, w, b, g;
  GuardedArray<T> wd, bd, wf, wb;
  ConvLayer(host::Runtime& rt, const ConvShape& shape, std::mt19937& rng)
      : s(shape),
        x(RandomVec(size_t(s.n) * s.c * s.h * s.w, rng)),
        w(RandomVec(size_t(s.oc) * s.c * Kind::kTaps, rng)),
        b(RandomVec(s.oc, rng)),
        g(RandomVec(size_t(s.n) * s.oc * Kind::kScale * Kind::kScale * s.h * s.w, rng)),
        wd(rt, w),
        bd(rt, b),
        wf(rt, Kind::PackedForwardCount(s.c, s.oc)),
        wb(rt, Kind::PackedBackwardCount(s.c, s.oc)) {}
  int out_h() const { return Kind::kScale * s.h; }
  int out_w() const { return Kind::kScale * s.w; }
  void Pack(host::nn::NnContext& ctx) {
    Kind::PackForward(ctx, wd.span(), s.c, s.oc, wf.span());
    Kind::PackBackward(ctx, wd.span(), s.c, s.oc, wb.span());
  }
};

// Which coordinates of x, w and b a gradient check probes.
struct ConvProbes {
  std::vector<size_t> x, w, b;
};

// L = <layer(x, w) + b, g>: dL/dx, dL/dw, dL/db from the backward kernels (REAL=double)
// against central differences of the forward kernel at the probed coordinates; returns the
// mean error (compare with kFiniteDifference). The layer must be packed.
template <typename Kind>
double ConvGradientError(host::nn::NnContext& ctx,
                         ConvLayer<double, Kind>& layer,
                         const ConvProbes& probes) {
  auto& rt = TestRuntime();
  const ConvShape s = layer.s;
  GuardedTensor<double> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<double> g(rt, s.n, s.oc, layer.out_h(), layer.out_w(), layer.g);
  GuardedTensor<double> y(rt, s.n, s.oc, layer.out_h(), layer.out_w());
  GuardedTensor<double> dx(rt, s.n, s.c, s.h, s.w);
  GuardedArray<double> dw(rt, size_t(s.oc) * s.c * Kind::kTaps), db(rt, s.oc);
  GuardedArray<double> scratch(rt, Kind::ScratchCount(ctx, x.view(), s.oc));
  Kind::BackwardData(ctx, g.view(), layer.wb.span(), dx.view(), false);
  Kind::BackwardWeights(ctx, x.view(), g.view(), {dw.span(), db.span(), scratch.span()});
  const auto gx = dx.Get(rt), gw = dw.Get(rt), gb = db.Get(rt);
  auto loss = [&](const std::vector<double>& xv,
                  const std::vector<double>& wv,
                  const std::vector<double>& bv) {
    GuardedArray<double> w(rt, wv), b(rt, bv);
    GuardedArray<double> wf(rt, Kind::PackedForwardCount(s.c, s.oc));
    Kind::PackForward(ctx, w.span(), s.c, s.oc, wf.span());
    x.Set(rt, xv);
    Kind::Forward(ctx, x.view(), wf.span(), b.span(), y.view());
    return Dot(y.Get(rt), layer.g);
  };
  auto of_x = [&](const std::vector<double>& v) { return loss(v, layer.w, layer.b); };
  auto of_w = [&](const std::vector<double>& v) { return loss(layer.x, v, layer.b); };
  auto of_b = [&](const std::vector<double>& v) { return loss(layer.x, layer.w, v); };
  return MeanDifferenceError({{of_x, layer.x, gx, probes.x},
                              {of_w, layer.w, gw, probes.w},
                              {of_b, layer.b, gb, probes.b}});
}

}  // namespace ness::test

// SPDX-License-Identifier: MIT
// kernels/nn/conv3x3.cl through host/launch/nn/conv3x3.hpp: forward, backward-data and
// backward-weights vs the double reference on odd shapes and tile tails, guard bands, the
// adjoint identity, finite differences in double and bitwise determinism, for tile variants of
// both kernel profiles (CPU register tiles; GPU __local work-group tiles, forced on PoCL), and
// the per-output error bound of Winograd F(2x2, 3x3) and F(4x4, 3x3) over their work splits.
#include "host/launch/nn/conv3x3.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <utility>

#include "tests/nn/conv_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using host::nn::NnTiles;
using test::GuardedArray;
using test::GuardedTensor;

using Shape = test::ConvShape;
template <typename T>
using Layer = test::ConvLayer<T, test::Conv3x3Kind>;
std::string Name(const Shape& s) {
  return "n" + std::to_string(s.n) + "_c" + std::to_string(s.c) + "_oc" + std::to_string(s.oc) +
         "_" + std::to_string(s.h) + "x" + std::to_string(s.w);
}
const Shape kShapes[] = {{1, 1, 1, 1, 1},
                         {1, 3, 16, 5, 7},
                         {3, 15, 17, 9, 13},
                         {1, 16, 16, 16, 16},
                         {3, 17, 33, 7, 19},
                         {1, 33, 15, 3, 33},
                         {1, 16, 1, 6, 20},
                         {3, 1, 3, 2, 1},
                         {3, 20, 1, 5, 11},
                         {2, 48, 32, 4, 34}};

// Tile variants of both kernel profiles (the GPU profile is forced: it runs on PoCL too).
// cpu0 / gpu0: the profile defaults; the others exercise every -D parameter's tails. cpu1 is
// the direct fwd / bwd-data kernel everywhere, wino3 / wino16 Winograd F(2x2, 3x3) everywhere
// (3 and 16 tiles per work-item, one and two output blocks per fwd work-item), wino4x3 /
// wino4x16 the same with F(4x4, 3x3); cpu0 and cpu2 use Winograd from 16 input channels on (the
// defaults: F(4x4, 3x3) forward, F(2x2, 3x3) backward-data).
enum Variant { kCpu0, kCpu1, kCpu2, kWino3, kWino16, kWino4x3, kWino4x16, kGpu0, kGpu1, kGpu2 };
std::string VariantName(int v) {
  static const char* kNames[] = {
      "cpu0", "cpu1", "cpu2", "wino3", "wino16", "wino4x3", "wino4x16", "gpu0", "gpu1", "gpu2"};
  return kNames[v];
}
NnTiles VariantTiles(int variant) {
  NnTiles tiles =
      NnTiles::ForProfile(variant >= kGpu0 ? host::nn::NnProfile::kGpu : host::nn::NnProfile::kCpu);
  switch (variant) {
    case kCpu1:
      tiles.wino_min_channels = 0;
      tiles.conv_owb = 5;
      tiles.bwdw_icb = 1;
      tiles.bwdw_min_items = 1;
      break;
    case kCpu2:
      tiles.conv_owb = 8;
      tiles.bwdw_icb = 4;
      tiles.bwdw_min_items = 1000;
      break;
    case kWino3:
    case kWino4x3:
      tiles.wino_min_channels = 1;
      tiles.wino_m = tiles.wino_train_m = variant == kWino3 ? 2 : 4;
      tiles.wino_tiles = 3;
      tiles.wino_pairs = 0;
      tiles.wino_bwdw_tiles = 3;
      tiles.bwdw_min_items = 1;
      break;
    case kWino16:
    case kWino4x16:
      tiles.wino_min_channels = 1;
      tiles.wino_m = tiles.wino_train_m = variant == kWino16 ? 2 : 4;
      tiles.wino_tiles = 16;
      tiles.wino_pairs = 1;
      tiles.wino_bwdw_tiles = 16;
      tiles.bwdw_min_items = 1000;
      break;
    case kGpu1:  // odd tiles, 8-wide channel vectors, one channel per stage / per group
      tiles.gpu_tile_w = 6;
      tiles.gpu_wpx = 3;
      tiles.gpu_tile_h = 3;
      tiles.gpu_woc = 8;
      tiles.gpu_kc = 1;
      tiles.gpu_bwdw_pxg = 3;
      tiles.gpu_bwdw_spx = 2;
      tiles.gpu_bwdw_kc = 1;
      tiles.bwdw_min_items = 1;
      break;
    case kGpu2:  // whole 16-channel vectors and stages, one row per tile, few lanes
      tiles.gpu_tile_w = 8;
      tiles.gpu_wpx = 8;
      tiles.gpu_tile_h = 1;
      tiles.gpu_woc = 16;
      tiles.gpu_kc = 16;
      tiles.gpu_bwdw_pxg = 1;
      tiles.gpu_bwdw_spx = 5;
      tiles.gpu_bwdw_kc = 16;
      tiles.bwdw_min_items = 7;
      break;
    default:
      break;
  }
  return tiles;
}

class Conv3x3 : public ::testing::TestWithParam<std::tuple<Shape, int>> {
 protected:
  NnContext Ctx() {
    NnContext ctx(test::TestRuntime());
    ctx.set_tiles(VariantTiles(std::get<1>(GetParam())));
    return ctx;
  }
  // The setup every parameterised test shares: a random layer of shape s.
  host::Runtime& rt = test::TestRuntime();
  NnContext ctx = Ctx();
  Shape s = std::get<0>(GetParam());
  std::mt19937 rng = test::TestRng();
  Layer<float> layer{rt, s, rng};
};

TEST_P(Conv3x3, ForwardMatchesReference) {
  layer.Pack(ctx);
  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<float> y(rt, s.n, s.oc, s.h, s.w);
  host::nn::Conv3x3Forward(ctx, x.view(), layer.wf.span(), layer.bd.span(), y.view());
  const auto want = reference::Conv3x3Forward(layer.x, layer.w, layer.b, s.n, s.c, s.oc, s.h, s.w);
  EXPECT_LT(test::Nmse(y.Get(rt), want), test::kNmseForward);
  EXPECT_EQ(y.CountViolations(rt), 0u);
  EXPECT_EQ(x.CountViolations(rt), 0u);
  EXPECT_TRUE(layer.wf.GuardsIntact(rt) && layer.wb.GuardsIntact(rt));
}

TEST_P(Conv3x3, BackwardDataMatchesReference) {
  layer.Pack(ctx);
  GuardedTensor<float> dy(rt, s.n, s.oc, s.h, s.w, layer.g);
  const auto prior = test::RandomVec(size_t(s.n) * s.c * s.h * s.w, rng);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w, prior);
  GuardedTensor<float> dx_acc(rt, s.n, s.c, s.h, s.w, prior);
  host::nn::Conv3x3BackwardData(ctx, dy.view(), layer.wb.span(), dx.view());
  host::nn::Conv3x3BackwardData(ctx, dy.view(), layer.wb.span(), dx_acc.view(), true);
  auto want = reference::Conv3x3BackwardData(layer.g, layer.w, s.n, s.c, s.oc, s.h, s.w);
  EXPECT_LT(test::Nmse(dx.Get(rt), want), test::kNmseBackward);
  for (size_t i = 0; i < want.size(); ++i) want[i] += double(float(prior[i]));
  EXPECT_LT(test::Nmse(dx_acc.Get(rt), want), test::kNmseBackward);
  EXPECT_EQ(dx.CountViolations(rt), 0u);
  EXPECT_EQ(dx_acc.CountViolations(rt), 0u);
}

TEST_P(Conv3x3, BackwardWeightsMatchesReferenceAndIsDeterministic) {
  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<float> dy(rt, s.n, s.oc, s.h, s.w, layer.g);
  GuardedArray<float> dw(rt, size_t(s.oc) * s.c * 9), db(rt, s.oc);
  GuardedArray<float> scratch(rt,
                              host::nn::Conv3x3BackwardWeightsScratchCount(ctx, x.view(), s.oc));
  host::nn::Conv3x3BackwardWeights(
      ctx, x.view(), dy.view(), {dw.span(), db.span(), scratch.span()});
  std::vector<double> want_w, want_b;
  reference::Conv3x3BackwardWeights(layer.x, layer.g, s.n, s.c, s.oc, s.h, s.w, &want_w, &want_b);
  const auto got_w = dw.Get(rt);
  const auto got_b = db.Get(rt);
  EXPECT_LT(test::Nmse(got_w, want_w), test::kNmseBackward);
  EXPECT_LT(test::Nmse(got_b, want_b), test::kNmseBackward);
  EXPECT_TRUE(dw.GuardsIntact(rt) && db.GuardsIntact(rt) && scratch.GuardsIntact(rt));
  // A second identical run gives bitwise the same result.
  host::nn::Conv3x3BackwardWeights(
      ctx, x.view(), dy.view(), {dw.span(), db.span(), scratch.span()});
  const auto again_w = dw.Get(rt);
  EXPECT_EQ(std::memcmp(again_w.data(), got_w.data(), got_w.size() * sizeof(double)), 0);
  EXPECT_EQ(db.Get(rt), got_b);
}

TEST_P(Conv3x3, AdjointIdentity) {
  layer.Pack(ctx);
  GuardedArray<float> zero_bias(rt, s.oc);
  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<float> y(rt, s.n, s.oc, s.h, s.w);
  GuardedTensor<float> g(rt, s.n, s.oc, s.h, s.w, layer.g);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w);
  host::nn::Conv3x3Forward(ctx, x.view(), layer.wf.span(), zero_bias.span(), y.view());
  host::nn::Conv3x3BackwardData(ctx, g.view(), layer.wb.span(), dx.view());
  const double lhs = test::Dot(y.Get(rt), layer.g);
  const double rhs = test::Dot(layer.x, dx.Get(rt));
  const double scale = std::sqrt(double(layer.x.size()) * layer.g.size());
  EXPECT_NEAR(lhs, rhs, 1e-5 * scale) << lhs << " vs " << rhs;
}

INSTANTIATE_TEST_SUITE_P(
    Shapes,
    Conv3x3,
    ::testing::Combine(
        ::testing::ValuesIn(kShapes),
        ::testing::Values(
            kCpu0, kCpu1, kCpu2, kWino3, kWino16, kWino4x3, kWino4x16, kGpu0, kGpu1, kGpu2)),
    [](const auto& info) {
      return Name(std::get<0>(info.param)) + "_" + VariantName(std::get<1>(info.param));
    });

// Finite differences in double: L = <conv(x, w) + b, g>; dL/dx, dL/dw, dL/db from the
// backward kernels (REAL=double) against central differences of the forward kernel.
class Conv3x3Gradient : public ::testing::TestWithParam<std::tuple<Shape, int>> {};

TEST_P(Conv3x3Gradient, FiniteDifferencesInDouble) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  ctx.set_tiles(VariantTiles(std::get<1>(GetParam())));
  const Shape s = std::get<0>(GetParam());
  auto rng = test::TestRng();
  Layer<double> layer(rt, s, rng);
  layer.Pack(ctx);
  test::ConvProbes probes;
  std::uniform_int_distribution<size_t> pick_x(0, layer.x.size() - 1),
      pick_w(0, layer.w.size() - 1);
  for (int k = 0; k < 6; ++k) {
    probes.x.push_back(pick_x(rng));
    probes.w.push_back(pick_w(rng));
    probes.b.push_back(k % s.oc);
  }
  EXPECT_LT(test::ConvGradientError(ctx, layer, probes), test::kFiniteDifference);
}

// OC = 17: the general kernels; OC = 1: the last-layer kernels (lanes over input channels);
// cpu0 computes the bwd-data of OC = 17 by Winograd (17 >= 16 channels of dy).
INSTANTIATE_TEST_SUITE_P(
    Shapes,
    Conv3x3Gradient,
    ::testing::Combine(::testing::Values(Shape{2, 5, 17, 4, 6}, Shape{2, 18, 1, 3, 5}),
                       ::testing::Values(kCpu0, kCpu1, kWino3, kWino4x3, kGpu0)),
    [](const auto& info) {
      return Name(std::get<0>(info.param)) + "_" + VariantName(std::get<1>(info.param));
    });

// Winograd F(4x4, 3x3) and F(2x2, 3x3) element by element: |got - want| <= bound * S, where S is
// the sum of the absolute values of the terms of that output (bias, the 9*C products and, with
// accumulate, the prior value: the same reference on |x|, |w|, |b|). This is what the fp32
// rounding of the transforms scales with; NMSE (above) would hide one wrong output among many.
// The bounds are test::kWinogradF4Bound and kWinogradF2Bound.

// The work split of one run: output tile, tiles per work-item, output-block pairs.
struct WinoTiles {
  int m, wr, pairs;
};
std::string WinoName(const WinoTiles& t) {
  return "f" + std::to_string(t.m) + "_wr" + std::to_string(t.wr) + "_wob" +
         std::to_string(t.pairs + 1);
}

class Conv3x3WinogradBound : public ::testing::TestWithParam<std::tuple<Shape, WinoTiles>> {};

std::vector<double> Abs(std::vector<double> v) {
  for (double& e : v) e = std::abs(e);
  return v;
}
// max_i |got_i - want_i| / scale_i (scale_i > 0: every output has a nonzero bias or prior term).
double MaxScaledError(const std::vector<double>& got,
                      const std::vector<double>& want,
                      const std::vector<double>& scale) {
  double worst = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    const double e = std::abs(got[i] - want[i]) / scale[i];
    worst = std::isnan(e) ? std::numeric_limits<double>::infinity() : std::max(worst, e);
  }
  return got.size() == want.size() ? worst : std::numeric_limits<double>::infinity();
}

TEST_P(Conv3x3WinogradBound, ForwardAndBackwardDataWithinTheBound) {
  auto& rt = test::TestRuntime();
  const Shape s = std::get<0>(GetParam());
  const WinoTiles wt = std::get<1>(GetParam());
  NnTiles tiles = NnTiles::ForProfile(host::nn::NnProfile::kCpu);
  tiles.wino_min_channels = 1;
  tiles.wino_m = tiles.wino_train_m = wt.m;
  tiles.wino_tiles = wt.wr;
  tiles.wino_pairs = wt.pairs;
  NnContext ctx(rt, tiles);
  auto rng = test::TestRng();
  Layer<float> layer(rt, s, rng);
  layer.Pack(ctx);
  const double bound = wt.m == 4 ? test::kWinogradF4Bound : test::kWinogradF2Bound;

  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<float> y(rt, s.n, s.oc, s.h, s.w);
  host::nn::Conv3x3Forward(ctx, x.view(), layer.wf.span(), layer.bd.span(), y.view());
  const auto want = reference::Conv3x3Forward(layer.x, layer.w, layer.b, s.n, s.c, s.oc, s.h, s.w);
  const auto terms =
      reference::Conv3x3Forward(Abs(layer.x), Abs(layer.w), Abs(layer.b), s.n, s.c, s.oc, s.h, s.w);
  const double fwd = MaxScaledError(y.Get(rt), want, terms);
  EXPECT_LE(fwd, bound);
  EXPECT_EQ(y.CountViolations(rt), 0u);
  EXPECT_EQ(x.CountViolations(rt), 0u);

  // Backward-data (dx = conv(dy, flipped weights), Winograd over dy's channels), overwriting
  // and accumulating onto a prior value.
  GuardedTensor<float> dy(rt, s.n, s.oc, s.h, s.w, layer.g);
  const auto prior = test::RandomVec(size_t(s.n) * s.c * s.h * s.w, rng);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w, prior);
  GuardedTensor<float> dx_acc(rt, s.n, s.c, s.h, s.w, prior);
  host::nn::Conv3x3BackwardData(ctx, dy.view(), layer.wb.span(), dx.view());
  host::nn::Conv3x3BackwardData(ctx, dy.view(), layer.wb.span(), dx_acc.view(), true);
  auto want_dx = reference::Conv3x3BackwardData(layer.g, layer.w, s.n, s.c, s.oc, s.h, s.w);
  auto terms_dx =
      reference::Conv3x3BackwardData(Abs(layer.g), Abs(layer.w), s.n, s.c, s.oc, s.h, s.w);
  // No bias here: an output whose terms are all 0 (none at these sizes) would divide by 0.
  for (double& t : terms_dx) t = std::max(t, 1e-30);
  const double bwd = MaxScaledError(dx.Get(rt), want_dx, terms_dx);
  EXPECT_LE(bwd, bound);
  for (size_t i = 0; i < want_dx.size(); ++i) {
    const double p = double(float(prior[i]));
    want_dx[i] += p;
    terms_dx[i] += std::abs(p);
  }
  const double acc = MaxScaledError(dx_acc.Get(rt), want_dx, terms_dx);
  EXPECT_LE(acc, bound);
  EXPECT_EQ(dx.CountViolations(rt), 0u);
  EXPECT_EQ(dx_acc.CountViolations(rt), 0u);
  EXPECT_EQ(dy.CountViolations(rt), 0u);
  EXPECT_TRUE(layer.wf.GuardsIntact(rt) && layer.wb.GuardsIntact(rt));
  char text[64];
  std::snprintf(text, sizeof text, "%.3g / %.3g", fwd, std::max(bwd, acc));
  RecordProperty("error_fwd_bwd_data", text);
}

// H, W of 1, 2, 3, 5, 7 and other sizes that are not multiples of 4 (and some that are), more
// tiles than one work-item holds, C (and OC, the channels of dy) of 16, 17, 32, 33, 40, 48; one,
// two and three output blocks (an odd count with pairs: a WOB = 2 launch and a WOB = 1 one).
const Shape kWinoShapes[] = {{1, 16, 16, 1, 1},
                             {1, 17, 16, 2, 3},
                             {2, 16, 33, 3, 5},
                             {1, 32, 32, 5, 7},
                             {1, 48, 17, 7, 9},
                             {1, 17, 48, 9, 13},
                             {2, 32, 32, 8, 16},
                             {1, 48, 48, 13, 2},
                             {1, 16, 16, 4, 45},
                             {1, 33, 40, 11, 6}};
const WinoTiles kWinoTiles[] = {
    {4, 1, 0}, {4, 2, 1}, {4, 3, 0}, {4, 5, 1}, {4, 16, 1}, {2, 3, 0}, {2, 6, 1}};

INSTANTIATE_TEST_SUITE_P(Shapes,
                         Conv3x3WinogradBound,
                         ::testing::Combine(::testing::ValuesIn(kWinoShapes),
                                            ::testing::ValuesIn(kWinoTiles)),
                         [](const auto& info) {
                           return Name(std::get<0>(info.param)) + "_" +
                                  WinoName(std::get<1>(info.param));
                         });

// The forward of a training pass and the backward-data use wino_train_m, an inference forward
// wino_m: each gives, bit for bit, what a context with that tile for both gives.
TEST(Conv3x3WinogradTile, TrainingPassesUseTheirOwnTile) {
  auto& rt = test::TestRuntime();
  const Shape s{1, 32, 32, 9, 13};
  auto rng = test::TestRng();
  Layer<float> layer(rt, s, rng);
  NnTiles tiles = NnTiles::ForProfile(host::nn::NnProfile::kCpu);
  tiles.wino_min_channels = 1;
  auto run = [&](int m, int train_m, bool training) {
    NnTiles t = tiles;
    t.wino_m = m;
    t.wino_train_m = train_m;
    NnContext ctx(rt, t);
    layer.Pack(ctx);
    GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x), y(rt, s.n, s.oc, s.h, s.w);
    GuardedTensor<float> dy(rt, s.n, s.oc, s.h, s.w, layer.g), dx(rt, s.n, s.c, s.h, s.w);
    host::nn::Conv3x3Forward(ctx, x.view(), layer.wf.span(), layer.bd.span(), y.view(), training);
    host::nn::Conv3x3BackwardData(ctx, dy.view(), layer.wb.span(), dx.view());
    return std::make_pair(y.Get(rt), dx.Get(rt));
  };
  const auto f2 = run(2, 2, false), f4 = run(4, 4, false);
  ASSERT_NE(f2.first, f4.first);  // the two tiles round differently here
  ASSERT_NE(f2.second, f4.second);
  for (const auto& [m, train_m] : {std::pair<int, int>{4, 2}, std::pair<int, int>{2, 4}}) {
    const auto& inference = m == 4 ? f4 : f2;
    const auto& training = train_m == 4 ? f4 : f2;
    EXPECT_EQ(run(m, train_m, false).first, inference.first) << m << " " << train_m;
    const auto train = run(m, train_m, true);
    EXPECT_EQ(train.first, training.first) << m << " " << train_m;
    EXPECT_EQ(train.second, training.second) << m << " " << train_m;
  }
}

}  // namespace
}  // namespace ness

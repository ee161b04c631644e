// SPDX-License-Identifier: MIT
// kernels/nn/conv_transpose2x2.cl: forward, backward-data and backward-weights vs the double
// reference, writing into a channel slice (concatenation), guards, adjoint, finite differences
// in double and determinism.
#include "host/launch/nn/conv_transpose2x2.hpp"

#include <gtest/gtest.h>

#include "tests/nn/conv_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedArray;
using test::GuardedTensor;

using Shape = test::ConvShape;
template <typename T>
using Layer = test::ConvLayer<T, test::ConvTranspose2x2Kind>;
const Shape kShapes[] = {{1, 1, 1, 1, 1},
                         {1, 3, 16, 3, 5},
                         {3, 15, 17, 5, 7},
                         {1, 16, 16, 8, 16},
                         {3, 17, 33, 4, 9},
                         {1, 64, 15, 2, 3}};

class ConvT : public ::testing::TestWithParam<std::tuple<Shape, int>> {
 protected:
  NnContext Ctx() {
    NnContext ctx(test::TestRuntime());
    auto tiles = ctx.tiles();
    if (std::get<1>(GetParam()) == 1) {
      tiles.convt_owb = 3;
      tiles.convt_bwd_owb = 5;
      tiles.bwdw_min_items = 1;
    }
    ctx.set_tiles(tiles);
    return ctx;
  }
  // The setup every parameterised test shares: a random layer of shape s.
  host::Runtime& rt = test::TestRuntime();
  NnContext ctx = Ctx();
  Shape s = std::get<0>(GetParam());
  std::mt19937 rng = test::TestRng();
  Layer<float> layer{rt, s, rng};
};

TEST_P(ConvT, ForwardIntoConcatSliceMatchesReference) {
  layer.Pack(ctx);
  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  // The up-sampled half of a concatenation [up (oc) | skip (5)]: the skip must survive.
  const int oc_padded = (s.oc + 15) / 16 * 16;
  const auto skip = test::RandomVec(size_t(s.n) * 5 * 4 * s.h * s.w, rng);
  GuardedTensor<float> cat(rt, s.n, oc_padded + 5, 2 * s.h, 2 * s.w);
  std::vector<double> init(size_t(s.n) * (oc_padded + 5) * 4 * s.h * s.w, 0.0);
  const size_t plane = size_t(4) * s.h * s.w;
  for (int n = 0; n < s.n; ++n)
    for (size_t i = 0; i < 5 * plane; ++i)
      init[(size_t(n) * (oc_padded + 5) + oc_padded) * plane + i] = skip[n * 5 * plane + i];
  cat.Set(rt, init);
  const auto up = cat.view().Channels(0, s.oc);
  host::nn::ConvTranspose2x2Forward(ctx, x.view(), layer.wf.span(), layer.bd.span(), up);
  const auto want = reference::ConvT2x2Forward(layer.x, layer.w, layer.b, s.n, s.c, s.oc, s.h, s.w);
  const auto got_all = cat.Get(rt);
  std::vector<double> got(want.size()), got_skip(skip.size()), pad;
  for (int n = 0; n < s.n; ++n) {
    for (size_t i = 0; i < s.oc * plane; ++i)
      got[n * s.oc * plane + i] = got_all[size_t(n) * (oc_padded + 5) * plane + i];
    for (size_t i = 0; i < 5 * plane; ++i)
      got_skip[n * 5 * plane + i] = got_all[(size_t(n) * (oc_padded + 5) + oc_padded) * plane + i];
    for (size_t i = s.oc * plane; i < oc_padded * plane; ++i)
      pad.push_back(got_all[size_t(n) * (oc_padded + 5) * plane + i]);
  }
  EXPECT_LT(test::Nmse(got, want), test::kNmseForward);
  EXPECT_EQ(got_skip, test::ToDouble(test::FromDouble<float>(skip)));
  for (double v : pad) ASSERT_EQ(v, 0.0);  // channels between OC and the block end stay 0
  EXPECT_EQ(cat.CountViolations(rt), 0u);
}

TEST_P(ConvT, BackwardMatchesReferenceAdjointAndDeterminism) {
  layer.Pack(ctx);
  GuardedTensor<float> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<float> dy(rt, s.n, s.oc, 2 * s.h, 2 * s.w, layer.g);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w);
  host::nn::ConvTranspose2x2BackwardData(ctx, dy.view(), layer.wb.span(), dx.view());
  const auto want_dx = reference::ConvT2x2BackwardData(layer.g, layer.w, s.n, s.c, s.oc, s.h, s.w);
  const auto got_dx = dx.Get(rt);
  EXPECT_LT(test::Nmse(got_dx, want_dx), test::kNmseBackward);
  EXPECT_EQ(dx.CountViolations(rt), 0u);

  GuardedArray<float> dw(rt, size_t(s.c) * s.oc * 4), db(rt, s.oc);
  GuardedArray<float> scratch(
      rt, host::nn::ConvTranspose2x2BackwardWeightsScratchCount(ctx, x.view(), s.oc));
  host::nn::ConvTranspose2x2BackwardWeights(
      ctx, x.view(), dy.view(), {dw.span(), db.span(), scratch.span()});
  std::vector<double> want_w, want_b;
  reference::ConvT2x2BackwardWeights(layer.x, layer.g, s.n, s.c, s.oc, s.h, s.w, &want_w, &want_b);
  const auto got_w = dw.Get(rt);
  EXPECT_LT(test::Nmse(got_w, want_w), test::kNmseBackward);
  EXPECT_LT(test::Nmse(db.Get(rt), want_b), test::kNmseBackward);
  EXPECT_TRUE(dw.GuardsIntact(rt) && db.GuardsIntact(rt) && scratch.GuardsIntact(rt));
  host::nn::ConvTranspose2x2BackwardWeights(
      ctx, x.view(), dy.view(), {dw.span(), db.span(), scratch.span()});
  EXPECT_EQ(dw.Get(rt), got_w);

  // Adjoint: <convT(x) without bias, g> = <x, convT^T(g)>.
  GuardedArray<float> zero(rt, s.oc);
  GuardedTensor<float> y(rt, s.n, s.oc, 2 * s.h, 2 * s.w);
  host::nn::ConvTranspose2x2Forward(ctx, x.view(), layer.wf.span(), zero.span(), y.view());
  const double lhs = test::Dot(y.Get(rt), layer.g);
  const double rhs = test::Dot(layer.x, got_dx);
  EXPECT_NEAR(lhs, rhs, 1e-5 * std::sqrt(double(layer.x.size()) * layer.g.size()));
}

INSTANTIATE_TEST_SUITE_P(Shapes,
                         ConvT,
                         ::testing::Combine(::testing::ValuesIn(kShapes), ::testing::Values(0, 1)),
                         [](const auto& info) {
                           const Shape& s = std::get<0>(info.param);
                           return "n" + std::to_string(s.n) + "_c" + std::to_string(s.c) + "_oc" +
                                  std::to_string(s.oc) + "_" + std::to_string(s.h) + "x" +
                                  std::to_string(s.w) + "_tiles" +
                                  std::to_string(std::get<1>(info.param));
                         });

// Finite differences in double: L = <convT(x, w) + b, g> (see test::ConvGradientError).
TEST(ConvTGradient, FiniteDifferencesInDouble) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  const Shape s{2, 5, 17, 3, 4};
  auto rng = test::TestRng();
  Layer<double> layer(rt, s, rng);
  layer.Pack(ctx);
  test::ConvProbes probes;
  for (size_t k = 0; k < 6; ++k) {
    probes.x.push_back((k * 37) % layer.x.size());
    probes.w.push_back((k * 53) % layer.w.size());
    probes.b.push_back(k);
  }
  EXPECT_LT(test::ConvGradientError(ctx, layer, probes), test::kFiniteDifference);
}

}  // namespace
}  // namespace ness

// SPDX-License-Identifier: MIT
// kernels/nn/conv_transpose2x2.cl: forward, backward-data and backward-weights vs the double
// reference, writing into a channel slice (concatenation), guards, adjoint, finite differences
// in double and determinism.
#include "host/launch/nn/conv_transpose2x2.hpp"

#include <gtest/gtest.h>

#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedArray;
using test::GuardedTensor;

struct Shape {
  int n, c, oc, h, w;
};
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
};

template <typename T>
struct Layer {
  Shape s;
  std::vector<double> x, w, b, g;
  GuardedArray<T> wd, bd, wf, wb;
  Layer(host::Runtime& rt, const Shape& shape, std::mt19937& rng)
      : s(shape),
        x(test::RandomVec(size_t(s.n) * s.c * s.h * s.w, rng)),
        w(test::RandomVec(size_t(s.c) * s.oc * 4, rng)),
        b(test::RandomVec(s.oc, rng)),
        g(test::RandomVec(size_t(s.n) * s.oc * 4 * s.h * s.w, rng)),
        wd(rt, w),
        bd(rt, b),
        wf(rt, host::nn::ConvTranspose2x2PackedForwardCount(s.c, s.oc)),
        wb(rt, host::nn::ConvTranspose2x2PackedBackwardCount(s.c, s.oc)) {}
  void Pack(NnContext& ctx) {
    host::nn::ConvTranspose2x2PackForwardWeights(ctx, wd.span(), s.c, s.oc, wf.span());
    host::nn::ConvTranspose2x2PackBackwardWeights(ctx, wd.span(), s.c, s.oc, wb.span());
  }
};

TEST_P(ConvT, ForwardIntoConcatSliceMatchesReference) {
  auto& rt = test::TestRuntime();
  NnContext ctx = Ctx();
  const Shape s = std::get<0>(GetParam());
  auto rng = test::TestRng();
  Layer<float> layer(rt, s, rng);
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
  auto& rt = test::TestRuntime();
  NnContext ctx = Ctx();
  const Shape s = std::get<0>(GetParam());
  auto rng = test::TestRng();
  Layer<float> layer(rt, s, rng);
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
      ctx, x.view(), dy.view(), dw.span(), db.span(), scratch.span());
  std::vector<double> want_w, want_b;
  reference::ConvT2x2BackwardWeights(layer.x, layer.g, s.n, s.c, s.oc, s.h, s.w, &want_w, &want_b);
  const auto got_w = dw.Get(rt);
  EXPECT_LT(test::Nmse(got_w, want_w), test::kNmseBackward);
  EXPECT_LT(test::Nmse(db.Get(rt), want_b), test::kNmseBackward);
  EXPECT_TRUE(dw.GuardsIntact(rt) && db.GuardsIntact(rt) && scratch.GuardsIntact(rt));
  host::nn::ConvTranspose2x2BackwardWeights(
      ctx, x.view(), dy.view(), dw.span(), db.span(), scratch.span());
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

TEST(ConvTGradient, FiniteDifferencesInDouble) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  const Shape s{2, 5, 17, 3, 4};
  auto rng = test::TestRng();
  Layer<double> layer(rt, s, rng);
  layer.Pack(ctx);
  GuardedTensor<double> x(rt, s.n, s.c, s.h, s.w, layer.x);
  GuardedTensor<double> g(rt, s.n, s.oc, 2 * s.h, 2 * s.w, layer.g);
  GuardedTensor<double> y(rt, s.n, s.oc, 2 * s.h, 2 * s.w);
  GuardedTensor<double> dx(rt, s.n, s.c, s.h, s.w);
  GuardedArray<double> dw(rt, size_t(s.c) * s.oc * 4), db(rt, s.oc);
  GuardedArray<double> scratch(
      rt, host::nn::ConvTranspose2x2BackwardWeightsScratchCount(ctx, x.view(), s.oc));
  host::nn::ConvTranspose2x2BackwardData(ctx, g.view(), layer.wb.span(), dx.view());
  host::nn::ConvTranspose2x2BackwardWeights(
      ctx, x.view(), g.view(), dw.span(), db.span(), scratch.span());
  const auto gx = dx.Get(rt), gw = dw.Get(rt), gb = db.Get(rt);
  auto loss = [&](const std::vector<double>& xv,
                  const std::vector<double>& wv,
                  const std::vector<double>& bv) {
    GuardedArray<double> w(rt, wv), b(rt, bv);
    GuardedArray<double> wf(rt, host::nn::ConvTranspose2x2PackedForwardCount(s.c, s.oc));
    host::nn::ConvTranspose2x2PackForwardWeights(ctx, w.span(), s.c, s.oc, wf.span());
    x.Set(rt, xv);
    host::nn::ConvTranspose2x2Forward(ctx, x.view(), wf.span(), b.span(), y.view());
    return test::Dot(y.Get(rt), layer.g);
  };
  auto of_x = [&](const std::vector<double>& v) { return loss(v, layer.w, layer.b); };
  auto of_w = [&](const std::vector<double>& v) { return loss(layer.x, v, layer.b); };
  auto of_b = [&](const std::vector<double>& v) { return loss(layer.x, layer.w, v); };
  double asym = 0;
  int count = 0;
  for (int k = 0; k < 6; ++k) {
    const size_t i = (k * 37) % layer.x.size(), j = (k * 53) % layer.w.size();
    asym += test::CentralDifferenceError(of_x, layer.x, i, gx[i]);
    asym += test::CentralDifferenceError(of_w, layer.w, j, gw[j]);
    asym += test::CentralDifferenceError(of_b, layer.b, k, gb[k]);
    count += 3;
  }
  EXPECT_LT(asym / count, test::kFiniteDifference);
}

}  // namespace
}  // namespace ness

// SPDX-License-Identifier: MIT
// kernels/nn/maxpool.cl: forward (values and first-maximum argmax on ties, floor for odd
// sizes) and backward vs the double reference, guards, and the adjoint identity for a fixed
// argmax.
#include "host/launch/nn/maxpool.hpp"

#include <gtest/gtest.h>

#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedTensor;

using Shape = test::NchwShape;
const Shape kShapes[] = {
    {1, 1, 2, 2}, {1, 3, 5, 7}, {3, 17, 4, 9}, {1, 16, 16, 32}, {3, 33, 3, 2}, {1, 15, 7, 35}};

class MaxPool : public ::testing::TestWithParam<Shape> {};

TEST_P(MaxPool, ForwardBackwardMatchReferenceWithTies) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  const Shape s = GetParam();
  auto rng = test::TestRng();
  // Values on a coarse grid so that windows contain ties.
  std::vector<double> x = test::RandomVec(size_t(s.n) * s.c * s.h * s.w, rng);
  for (auto& v : x) v = std::round(v * 2) / 2;
  GuardedTensor<float> xd(rt, s.n, s.c, s.h, s.w, x);
  GuardedTensor<float> y(rt, s.n, s.c, s.h / 2, s.w / 2);
  GuardedTensor<float> ybig(rt, s.n, s.c, s.h / 2, s.w / 2);
  const size_t am_count = host::nn::MaxPoolArgmaxCount(y.view());
  host::DeviceBuffer<uint8_t> am_buf(rt.context(), am_count + 64);
  am_buf.Fill(rt.queue(), 0xEE);
  host::nn::SpanView am_span{am_buf.buffer(), 32, am_count, host::nn::Real::kFloat};
  host::nn::MaxPool2x2Forward(ctx, xd.view(), y.view(), am_span);
  std::vector<int> want_am;
  const auto want = reference::MaxPoolForward(x, s.n, s.c, s.h, s.w, &want_am);
  EXPECT_EQ(test::Nmse(y.Get(rt), want), 0.0);
  EXPECT_EQ(y.CountViolations(rt), 0u);
  const auto raw_am = am_buf.ToHost(rt.queue());
  for (int i = 0; i < 32; ++i) ASSERT_EQ(raw_am[i], 0xEE);
  for (size_t i = 32 + am_count; i < raw_am.size(); ++i) ASSERT_EQ(raw_am[i], 0xEE);
  // Argmax in the dense blocked layout [n][cb][yo][xo][16].
  const int ho = s.h / 2, wo = s.w / 2, cbs = (s.c + 15) / 16;
  int mismatches = 0;
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c)
      for (int yo = 0; yo < ho; ++yo)
        for (int xo = 0; xo < wo; ++xo) {
          const size_t e = 32 + (((size_t(n) * cbs + c / 16) * ho + yo) * wo + xo) * 16 + c % 16;
          mismatches += raw_am[e] != want_am[((size_t(n) * s.c + c) * ho + yo) * wo + xo];
        }
  EXPECT_EQ(mismatches, 0);

  const auto g = test::RandomVec(want.size(), rng);
  GuardedTensor<float> dy(rt, s.n, s.c, ho, wo, g);
  const auto prior = test::RandomVec(x.size(), rng);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w, prior), dx_acc(rt, s.n, s.c, s.h, s.w, prior);
  host::nn::MaxPool2x2Backward(ctx, dy.view(), am_span, dx.view());
  host::nn::MaxPool2x2Backward(ctx, dy.view(), am_span, dx_acc.view(), true);
  auto want_dx = reference::MaxPoolBackward(
      test::ToDouble(test::FromDouble<float>(g)), want_am, s.n, s.c, s.h, s.w);
  const auto got_dx = dx.Get(rt);
  EXPECT_EQ(got_dx, want_dx);
  for (size_t i = 0; i < want_dx.size(); ++i) want_dx[i] += double(float(prior[i]));
  EXPECT_LT(test::Nmse(dx_acc.Get(rt), want_dx), test::kNmseForward);
  EXPECT_EQ(dx.CountViolations(rt), 0u);
  EXPECT_EQ(dx_acc.CountViolations(rt), 0u);
  // Adjoint with the argmax fixed: <pool(x), g> = <x, pool^T(g)>.
  EXPECT_NEAR(
      test::Dot(y.Get(rt), g), test::Dot(xd.Get(rt), got_dx), 1e-4 * std::sqrt(double(x.size())));
}

INSTANTIATE_TEST_SUITE_P(Shapes, MaxPool, ::testing::ValuesIn(kShapes), [](const auto& info) {
  const Shape& s = info.param;
  return "n" + std::to_string(s.n) + "_c" + std::to_string(s.c) + "_" + std::to_string(s.h) + "x" +
         std::to_string(s.w);
});

}  // namespace
}  // namespace ness

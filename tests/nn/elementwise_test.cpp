// SPDX-License-Identifier: MIT
// kernels/nn/elementwise.cl: ReLU, clamp [0, 32] (values at and beyond the bounds) and their
// gradients, accumulation and zeroing, against direct formulas, with guards.
#include "host/launch/nn/elementwise.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedTensor;

using Shape = test::NchwShape;
const Shape kShapes[] = {{1, 1, 1, 1}, {3, 17, 5, 19}, {1, 16, 4, 16}, {3, 3, 2, 33}};

class Elementwise : public ::testing::TestWithParam<Shape> {};

TEST_P(Elementwise, AllOpsMatchFormulas) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  const Shape s = GetParam();
  auto rng = test::TestRng();
  const size_t count = size_t(s.n) * s.c * s.h * s.w;
  auto a = test::RandomVec(count, rng, -10, 45);
  for (size_t i = 0; i < count; i += 7) a[i] = (i % 3 == 0) ? 0.0 : (i % 3 == 1 ? 32.0 : a[i]);
  const auto b = test::RandomVec(count, rng);
  GuardedTensor<float> ad(rt, s.n, s.c, s.h, s.w, a), bd(rt, s.n, s.c, s.h, s.w, b);
  GuardedTensor<float> out(rt, s.n, s.c, s.h, s.w);
  const auto af = test::ToDouble(test::FromDouble<float>(a));
  const auto bf = test::ToDouble(test::FromDouble<float>(b));
  std::vector<double> want(count);

  host::nn::ReluForward(ctx, ad.view(), out.view());
  for (size_t i = 0; i < count; ++i) want[i] = std::max(af[i], 0.0);
  EXPECT_EQ(out.Get(rt), want);
  host::nn::ReluBackward(ctx, ad.view(), bd.view(), out.view());
  for (size_t i = 0; i < count; ++i) want[i] = af[i] > 0 ? bf[i] : 0.0;
  EXPECT_EQ(out.Get(rt), want);
  host::nn::ClampForward(ctx, ad.view(), out.view(), 0.0, 32.0);
  for (size_t i = 0; i < count; ++i) want[i] = std::clamp(af[i], 0.0, 32.0);
  EXPECT_EQ(out.Get(rt), want);
  host::nn::ClampBackward(ctx, ad.view(), bd.view(), out.view(), 0.0, 32.0);
  for (size_t i = 0; i < count; ++i) want[i] = (af[i] >= 0 && af[i] <= 32) ? bf[i] : 0.0;
  EXPECT_EQ(out.Get(rt), want);
  host::nn::TensorAccumulate(ctx, bd.view(), out.view());
  for (size_t i = 0; i < count; ++i) want[i] = double(float(want[i] + bf[i]));
  EXPECT_EQ(out.Get(rt), want);
  EXPECT_EQ(out.CountViolations(rt), 0u);
  host::nn::TensorZero(ctx, out.view());
  EXPECT_EQ(out.Get(rt), std::vector<double>(count, 0.0));
  EXPECT_EQ(out.CountViolations(rt), 0u);
  // In place: y = clamp(y).
  host::nn::ClampForward(ctx, ad.view(), ad.view(), 0.0, 32.0);
  for (size_t i = 0; i < count; ++i) want[i] = std::clamp(af[i], 0.0, 32.0);
  EXPECT_EQ(ad.Get(rt), want);
  EXPECT_EQ(ad.CountViolations(rt), 0u);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Elementwise, ::testing::ValuesIn(kShapes), [](const auto& info) {
  const Shape& s = info.param;
  return "n" + std::to_string(s.n) + "_c" + std::to_string(s.c) + "_" + std::to_string(s.h) + "x" +
         std::to_string(s.w);
});

}  // namespace
}  // namespace ness

// SPDX-License-Identifier: MIT
// kernels/nn/sampling.cl: bilinear sampling at keypoints (pixel centres at +0.5, zero outside)
// and its transpose vs the double reference, exact values at pixel centres, the adjoint
// identity, guards and determinism of the scatter.
#include "host/launch/nn/sampling.hpp"

#include <gtest/gtest.h>

#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedArray;
using test::GuardedTensor;

struct Shape {
  int n, h, w, k;
};
const Shape kShapes[] = {{1, 1, 1, 5}, {3, 7, 9, 33}, {1, 16, 20, 1}, {3, 5, 33, 64}};

class Sampling : public ::testing::TestWithParam<Shape> {};

TEST_P(Sampling, SampleAndTransposeMatchReference) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  const Shape s = GetParam();
  auto rng = test::TestRng();
  const auto map = test::RandomVec(size_t(s.n) * s.h * s.w, rng);
  // Keypoints inside, on the border, and up to 1.5 pixels outside the image.
  std::vector<double> kp(size_t(s.n) * s.k * 2);
  std::uniform_real_distribution<double> ux(-1.5, s.w + 1.5), uy(-1.5, s.h + 1.5);
  for (size_t i = 0; i < kp.size() / 2; ++i) {
    kp[2 * i] = std::round(ux(rng) * 64) / 64;  // exactly representable in float
    kp[2 * i + 1] = std::round(uy(rng) * 64) / 64;
  }
  kp[0] = 0.5;  // the centre of pixel (0, 0): exactly the map value
  kp[1] = 0.5;
  GuardedTensor<float> md(rt, s.n, 1, s.h, s.w, map);
  GuardedArray<float> kd(rt, kp), vd(rt, size_t(s.n) * s.k);
  host::nn::SampleBilinear(ctx, md.view(), kd.span(), s.k, vd.span());
  const auto mapf = test::ToDouble(test::FromDouble<float>(map));
  const auto want = reference::SampleBilinear(mapf, kp, s.n, s.k, s.h, s.w);
  const auto got = vd.Get(rt);
  EXPECT_LT(test::Nmse(got, want), test::kNmseForward);
  EXPECT_EQ(got[0], mapf[0]);
  EXPECT_TRUE(vd.GuardsIntact(rt));

  const auto dv = test::RandomVec(size_t(s.n) * s.k, rng);
  GuardedArray<float> dvd(rt, dv);
  GuardedTensor<float> dmap(rt, s.n, 1, s.h, s.w, test::RandomVec(map.size(), rng));
  host::nn::SampleBilinearTranspose(ctx, dvd.span(), kd.span(), s.k, dmap.view());
  const auto dvf = test::ToDouble(test::FromDouble<float>(dv));
  const auto want_t = reference::SampleBilinearTranspose(dvf, kp, s.n, s.k, s.h, s.w);
  const auto got_t = dmap.Get(rt);
  EXPECT_LT(test::Nmse(got_t, want_t), test::kNmseBackward);
  EXPECT_EQ(dmap.CountViolations(rt), 0u);
  // Adjoint: <S m, dv> = <m, S^T dv>.
  EXPECT_NEAR(
      test::Dot(got, dvf), test::Dot(mapf, got_t), 1e-5 * (1 + std::sqrt(double(dv.size()))));
  // Deterministic scatter.
  host::nn::SampleBilinearTranspose(ctx, dvd.span(), kd.span(), s.k, dmap.view());
  EXPECT_EQ(dmap.Get(rt), got_t);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Sampling, ::testing::ValuesIn(kShapes), [](const auto& info) {
  const Shape& s = info.param;
  return "n" + std::to_string(s.n) + "_" + std::to_string(s.h) + "x" + std::to_string(s.w) + "_k" +
         std::to_string(s.k);
});

}  // namespace
}  // namespace ness

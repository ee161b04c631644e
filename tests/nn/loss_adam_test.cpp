// SPDX-License-Identifier: MIT
// kernels/nn/loss.cl and kernels/nn/adam.cl: the masked regression loss (an image without
// masked keypoints is left out of the mean) and its gradient vs the reference and finite
// differences in double; three Adam steps vs the PyTorch formulas in double.
#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "host/launch/nn/adam.hpp"
#include "host/launch/nn/loss.hpp"
#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using test::GuardedArray;

template <typename T>
void CheckLoss(int n, int k, bool check_fd) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  auto rng = test::TestRng();
  auto v = test::RandomVec(size_t(n) * k, rng, 0, 32);
  const auto t = test::RandomVec(v.size(), rng, 0, 32);
  std::vector<double> m(v.size());
  std::bernoulli_distribution keep(0.6);
  for (auto& x : m) x = keep(rng) ? 1.0 : 0.0;
  if (n > 1)
    for (int i = 0; i < k; ++i) m[k + i] = 0.0;  // image 1 has no masked keypoint
  GuardedArray<T> vd(rt, v), td(rt, t), md(rt, m), loss(rt, size_t(n) + 2), dv(rt, v.size());
  host::nn::MaskedRegressionLoss(
      ctx, {vd.span(), td.span(), md.span(), loss.span(), dv.span()}, n, k);
  std::vector<double> want_dv, per_image;
  int counted = 0;
  const auto vf = test::ToDouble(test::FromDouble<T>(v)),
             tf = test::ToDouble(test::FromDouble<T>(t));
  const double want = reference::MaskedLoss(vf, tf, m, n, k, &want_dv, &per_image, &counted);
  const auto got = loss.Get(rt);
  EXPECT_NEAR(got[0], want, 1e-6 * std::abs(want));
  EXPECT_EQ(got[1], counted);
  for (int i = 0; i < n; ++i)
    EXPECT_NEAR(got[2 + i], per_image[i], 1e-6 * std::abs(per_image[i]) + 1e-12);
  EXPECT_LT(test::Nmse(dv.Get(rt), want_dv), test::kNmseForward);
  EXPECT_TRUE(loss.GuardsIntact(rt) && dv.GuardsIntact(rt));
  if (check_fd) {
    const auto g = dv.Get(rt);
    auto of_v = [&](const std::vector<double>& values) {
      GuardedArray<T> a(rt, values);
      host::nn::MaskedRegressionLoss(
          ctx, {a.span(), td.span(), md.span(), loss.span(), dv.span()}, n, k);
      return static_cast<double>(loss.Get(rt)[0]);
    };
    EXPECT_LT(test::MeanDifferenceError({{of_v, v, g, test::AllCoordinates(v.size())}}),
              test::kFiniteDifference);
  }
}

TEST(MaskedLoss, MatchesReferenceFloat) { CheckLoss<float>(3, 37, false); }
TEST(MaskedLoss, MatchesReferenceBatchOne) { CheckLoss<float>(1, 1024, false); }
TEST(MaskedLoss, FiniteDifferencesInDouble) { CheckLoss<double>(3, 9, true); }

TEST(MaskedLoss, NoMaskedKeypointGivesZero) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  GuardedArray<float> v(rt, std::vector<double>(8, 3.0)), t(rt, std::vector<double>(8, 1.0));
  GuardedArray<float> m(rt, 8), loss(rt, 4), dv(rt, std::vector<double>(8, 7.0));
  host::nn::MaskedRegressionLoss(ctx, {v.span(), t.span(), m.span(), loss.span(), dv.span()}, 2, 4);
  EXPECT_EQ(loss.Get(rt), std::vector<double>(4, 0.0));
  EXPECT_EQ(dv.Get(rt), std::vector<double>(8, 0.0));
}

template <typename T>
void CheckAdam(double weight_decay, double tolerance) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  auto rng = test::TestRng();
  const size_t count = 1000;
  auto p = test::RandomVec(count, rng);
  p = test::ToDouble(test::FromDouble<T>(p));
  std::vector<double> m(count, 0.0), v(count, 0.0);
  GuardedArray<T> pd(rt, p), md(rt, count), vd(rt, count);
  host::nn::AdamOptions options;
  options.weight_decay = weight_decay;
  for (int step = 1; step <= 3; ++step) {
    auto g = test::RandomVec(count, rng, -2, 2);
    g = test::ToDouble(test::FromDouble<T>(g));
    if (step == 2) g[0] = 0.0;  // v stays tiny: eps after the square root matters
    GuardedArray<T> gd(rt, g);
    host::nn::AdamStep(ctx, {pd.span(), gd.span(), md.span(), vd.span()}, step, options);
    reference::AdamStep(&p, g, &m, &v, step, options.lr, 0.9, 0.999, 1e-8, weight_decay);
  }
  const auto got = pd.Get(rt);
  double worst = 0;
  for (size_t i = 0; i < count; ++i) worst = std::max(worst, std::abs(got[i] - p[i]));
  EXPECT_LT(worst, tolerance);
  EXPECT_LT(test::Nmse(md.Get(rt), m), 1e-10);
  EXPECT_LT(test::Nmse(vd.Get(rt), v), 1e-10);
  EXPECT_TRUE(pd.GuardsIntact(rt) && md.GuardsIntact(rt) && vd.GuardsIntact(rt));
}

// fp32: |p| <= 1, so 1 ulp is 6e-8; the update itself is ~3e-4.
TEST(Adam, ThreeStepsMatchPyTorchFormulasFloat) { CheckAdam<float>(0.0, 2e-7); }
TEST(Adam, ThreeStepsMatchPyTorchFormulasDouble) { CheckAdam<double>(0.0, 1e-14); }
TEST(Adam, WeightDecayDouble) { CheckAdam<double>(0.01, 1e-14); }

TEST(Adam, RejectsBadOptions) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  GuardedArray<float> a(rt, 4), b(rt, 4), c(rt, 4), d(rt, 4);
  host::nn::AdamOptions bad;
  bad.lr = 0;
  const host::nn::AdamSpans spans{a.span(), b.span(), c.span(), d.span()};
  EXPECT_THROW(host::nn::AdamStep(ctx, spans, 1, bad), InvalidArgument);
  EXPECT_THROW(host::nn::AdamStep(ctx, spans, 0), InvalidArgument);
}

}  // namespace
}  // namespace ness

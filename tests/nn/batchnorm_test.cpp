// SPDX-License-Identifier: MIT
// kernels/nn/batchnorm.cl: training forward (output, saved statistics, running statistics),
// inference forward and backward, with and without the fused ReLU, vs the double reference;
// guards, finite differences in double, determinism, and the N*H*W >= 2 precondition.
#include "host/launch/nn/batchnorm.hpp"

#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::BatchNormOptions;
using host::nn::NnContext;
using test::GuardedArray;
using test::GuardedTensor;

using Shape = test::NchwShape;
const Shape kShapes[] = {
    {1, 1, 1, 2}, {2, 3, 3, 5}, {3, 17, 4, 7}, {1, 33, 5, 19}, {3, 1, 2, 1}, {1, 16, 16, 16}};

template <typename T>
struct Bn {
  Shape s;
  std::vector<double> x, gamma, beta, rmean, rvar, g;
  GuardedArray<T> gd, bd, rmd, rvd, saved, dgamma, dbeta, scratch;
  Bn(host::Runtime& rt, const Shape& sh, std::mt19937& rng)
      : s(sh),
        x(test::RandomVec(size_t(s.n) * s.c * s.h * s.w, rng, 2.0, 5.0)),  // offset: cancellation
        gamma(test::RandomVec(s.c, rng, 0.5, 1.5)),
        beta(test::RandomVec(s.c, rng, -0.5, 0.5)),
        rmean(test::RandomVec(s.c, rng)),
        rvar(test::RandomVec(s.c, rng, 0.5, 2.0)),
        g(test::RandomVec(x.size(), rng)),
        gd(rt, gamma),
        bd(rt, beta),
        rmd(rt, rmean),
        rvd(rt, rvar),
        saved(rt, 2 * size_t(s.c)),
        dgamma(rt, s.c),
        dbeta(rt, s.c),
        scratch(rt, size_t(s.n) * ((s.c + 15) / 16) * s.h * 32) {}
  // The launchers' spans, with other gamma / beta when given.
  host::nn::BatchNormSpans Spans(const GuardedArray<T>* other_gamma = nullptr,
                                 const GuardedArray<T>* other_beta = nullptr) const {
    host::nn::BatchNormSpans spans;
    spans.gamma = (other_gamma ? *other_gamma : gd).span();
    spans.beta = (other_beta ? *other_beta : bd).span();
    spans.running_mean = rmd.span();
    spans.running_var = rvd.span();
    spans.saved = saved.span();
    spans.scratch = scratch.span();
    spans.dgamma = dgamma.span();
    spans.dbeta = dbeta.span();
    return spans;
  }
};

// The setup every parameterised test shares: a layer of shape s, its input x and output y.
class BatchNorm : public ::testing::TestWithParam<std::tuple<Shape, bool>> {
 protected:
  host::Runtime& rt = test::TestRuntime();
  NnContext ctx{rt};
  Shape s = std::get<0>(GetParam());
  bool relu = std::get<1>(GetParam());
  std::mt19937 rng = test::TestRng();
  Bn<float> bn{rt, s, rng};
  GuardedTensor<float> x{rt, s.n, s.c, s.h, s.w, bn.x};
  GuardedTensor<float> y{rt, s.n, s.c, s.h, s.w};
  BatchNormOptions options = WithRelu(relu);

  static BatchNormOptions WithRelu(bool relu) {
    BatchNormOptions o;
    o.relu = relu;
    return o;
  }
};

TEST_P(BatchNorm, TrainForwardMatchesReference) {
  host::nn::BatchNormTrainForward(ctx, x.view(), bn.Spans(), y.view(), options);
  auto rm = bn.rmean, rv = bn.rvar;
  std::vector<double> mean, invstd;
  const auto want = reference::BatchNormTrain(
      bn.x, bn.gamma, bn.beta, s.n, s.c, s.h, s.w, 0.1, 1e-5, relu, &rm, &rv, &mean, &invstd);
  EXPECT_LT(test::Nmse(y.Get(rt), want), test::kNmseForward);
  EXPECT_LT(test::Nmse(bn.rmd.Get(rt), rm), test::kNmseForward);
  EXPECT_LT(test::Nmse(bn.rvd.Get(rt), rv), test::kNmseForward);
  std::vector<double> saved_want = mean;
  saved_want.insert(saved_want.end(), invstd.begin(), invstd.end());
  EXPECT_LT(test::Nmse(bn.saved.Get(rt), saved_want), test::kNmseForward);
  EXPECT_EQ(y.CountViolations(rt), 0u);
  EXPECT_TRUE(bn.saved.GuardsIntact(rt) && bn.rmd.GuardsIntact(rt) && bn.rvd.GuardsIntact(rt) &&
              bn.scratch.GuardsIntact(rt));

  // Inference with the updated running statistics.
  GuardedTensor<float> yi(rt, s.n, s.c, s.h, s.w);
  host::nn::BatchNormInferenceForward(ctx, x.view(), bn.Spans(), yi.view(), options);
  const auto want_i = reference::BatchNormInference(
      bn.x, bn.gamma, bn.beta, rm, rv, s.n, s.c, s.h, s.w, 1e-5, relu);
  EXPECT_LT(test::Nmse(yi.Get(rt), want_i), test::kNmseForward);
  EXPECT_EQ(yi.CountViolations(rt), 0u);
}

TEST_P(BatchNorm, BackwardMatchesReferenceAndIsDeterministic) {
  GuardedTensor<float> dy(rt, s.n, s.c, s.h, s.w, bn.g);
  const auto prior = test::RandomVec(bn.x.size(), rng);
  GuardedTensor<float> dx(rt, s.n, s.c, s.h, s.w, prior);
  host::nn::BatchNormTrainForward(ctx, x.view(), bn.Spans(), y.view(), options);
  host::nn::BatchNormBackward(ctx, x.view(), dy.view(), bn.Spans(), dx.view(), options, true);
  std::vector<double> dg, db;
  auto want = reference::BatchNormBackward(
      bn.x, bn.g, bn.gamma, bn.beta, s.n, s.c, s.h, s.w, 1e-5, relu, &dg, &db);
  for (size_t i = 0; i < want.size(); ++i) want[i] += double(float(prior[i]));
  const auto got = dx.Get(rt);
  EXPECT_LT(test::Nmse(got, want), test::kNmseBackward);
  EXPECT_LT(test::Nmse(bn.dgamma.Get(rt), dg), test::kNmseBackward);
  EXPECT_LT(test::Nmse(bn.dbeta.Get(rt), db), test::kNmseBackward);
  EXPECT_EQ(dx.CountViolations(rt), 0u);
  EXPECT_TRUE(bn.dgamma.GuardsIntact(rt) && bn.dbeta.GuardsIntact(rt));
  // Same inputs again (overwrite mode from the same prior): bitwise the same.
  dx.Set(rt, prior);
  host::nn::BatchNormBackward(ctx, x.view(), dy.view(), bn.Spans(), dx.view(), options, true);
  EXPECT_EQ(dx.Get(rt), got);
}

INSTANTIATE_TEST_SUITE_P(Shapes,
                         BatchNorm,
                         ::testing::Combine(::testing::ValuesIn(kShapes), ::testing::Bool()),
                         [](const auto& info) {
                           const Shape& s = std::get<0>(info.param);
                           return "n" + std::to_string(s.n) + "_c" + std::to_string(s.c) + "_" +
                                  std::to_string(s.h) + "x" + std::to_string(s.w) +
                                  (std::get<1>(info.param) ? "_relu" : "");
                         });

TEST(BatchNormPreconditions, OneValuePerChannelIsRejected) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  auto rng = test::TestRng();
  Bn<float> bn(rt, Shape{1, 3, 1, 1}, rng);
  GuardedTensor<float> x(rt, 1, 3, 1, 1, bn.x), y(rt, 1, 3, 1, 1);
  EXPECT_THROW(host::nn::BatchNormTrainForward(ctx, x.view(), bn.Spans(), y.view()),
               InvalidArgument);
  GuardedArray<float> short_gamma(rt, 2);
  EXPECT_THROW(host::nn::BatchNormInferenceForward(ctx, x.view(), bn.Spans(&short_gamma), y.view()),
               InvalidArgument);
}

// L = <[relu](BN(x)), g>: the backward kernels (REAL=double) against central differences of
// the training forward, for x, gamma and beta; ReLU kinks avoided by construction (skip
// coordinates whose pre-activations come within 1e-4 of 0 under the perturbation).
TEST(BatchNormGradient, FiniteDifferencesInDouble) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  for (bool relu : {false, true}) {
    const Shape s{2, 3, 3, 4};
    auto rng = test::TestRng();
    Bn<double> bn(rt, s, rng);
    GuardedTensor<double> x(rt, s.n, s.c, s.h, s.w, bn.x), y(rt, s.n, s.c, s.h, s.w);
    GuardedTensor<double> dy(rt, s.n, s.c, s.h, s.w, bn.g), dx(rt, s.n, s.c, s.h, s.w);
    BatchNormOptions options;
    options.relu = relu;
    auto forward = [&](const std::vector<double>& xv,
                       const std::vector<double>& gv,
                       const std::vector<double>& bv) {
      GuardedArray<double> gm(rt, gv), bt(rt, bv);
      x.Set(rt, xv);
      host::nn::BatchNormTrainForward(ctx, x.view(), bn.Spans(&gm, &bt), y.view(), options);
      return test::Dot(y.Get(rt), bn.g);
    };
    forward(bn.x, bn.gamma, bn.beta);
    host::nn::BatchNormBackward(ctx, x.view(), dy.view(), bn.Spans(), dx.view(), options);
    const auto gx = dx.Get(rt), gg = bn.dgamma.Get(rt), gb = bn.dbeta.Get(rt);
    std::vector<double> mean, invstd;
    auto rm = bn.rmean, rv = bn.rvar;
    const auto pre = reference::BatchNormTrain(
        bn.x, bn.gamma, bn.beta, s.n, s.c, s.h, s.w, 0.1, 1e-5, false, &rm, &rv, &mean, &invstd);
    double min_pre = 1e9;
    for (double v : pre) min_pre = std::min(min_pre, std::abs(v));
    ASSERT_TRUE(!relu || min_pre > 1e-4) << "random data sits on a ReLU kink; change the seed";
    auto of_x = [&](const std::vector<double>& v) { return forward(v, bn.gamma, bn.beta); };
    auto of_gamma = [&](const std::vector<double>& v) { return forward(bn.x, v, bn.beta); };
    auto of_beta = [&](const std::vector<double>& v) { return forward(bn.x, bn.gamma, v); };
    std::vector<size_t> x_coordinates;
    for (int k = 0; k < 8; ++k) x_coordinates.push_back((k * 41 + 3) % bn.x.size());
    const auto channels = test::AllCoordinates(s.c);
    const double error = test::MeanDifferenceError({{of_x, bn.x, gx, x_coordinates},
                                                    {of_gamma, bn.gamma, gg, channels},
                                                    {of_beta, bn.beta, gb, channels}});
    EXPECT_LT(error, test::kFiniteDifference) << (relu ? "with ReLU" : "without ReLU");
  }
}

}  // namespace
}  // namespace ness

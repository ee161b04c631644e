// SPDX-License-Identifier: MIT
// The U-Net engine (host/nn/unet) against the double-precision whole-network reference
// (tests/reference/unet_reference): inference and training forward, every parameter gradient
// through the masked keypoint loss, running statistics, Adam steps; finite differences of the
// engine itself compiled with REAL=double; bitwise determinism; buffer reuse; bad input.
#include "host/nn/unet.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "tests/host/nn/unet_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::host::nn {
namespace {

using reference::Nchw;
using reference::UNetReference;
using test::MakeTrainProblem;
using test::RelativeError;
using test::TrainProblem;

template <typename T>
std::vector<T> ReadSpan(const SpanView& s, size_t count) {
  std::vector<T> out(count);
  NESS_CL_CHECK(test::TestRuntime().queue().enqueueReadBuffer(
                    s.buffer, CL_TRUE, s.offset * sizeof(T), count * sizeof(T), out.data()),
                "clEnqueueReadBuffer",
                "test");
  return out;
}

// Reference loss + gradients for one training step.
double ReferenceStep(UNetReference* ref, const TrainProblem& p, Nchw* out) {
  *out = ref->Forward(p.XRef(), true);
  Nchw dmap;
  const double loss = UNetReference::Loss(*out, p.kp, p.target, p.mask, p.k, &dmap);
  ref->Backward(dmap);
  return loss;
}

// Per-tensor gradient comparison, with a floor for tensors whose exact gradient is 0 (a bias
// feeding a BatchNorm): 1e-3 of the largest tensor gradient norm.
void ExpectGradientsMatch(const TensorFile& got,
                          const std::map<std::string, std::vector<double>>& want,
                          double tolerance) {
  double largest = 0;
  for (const auto& [name, g] : want) largest = std::max(largest, test::Norm(g));
  ASSERT_GT(largest, 0.0);
  ASSERT_EQ(got.tensors.size(), want.size());
  for (const auto& [name, g] : want) {
    const auto& e = got.tensors.at(name).f32;
    EXPECT_LE(RelativeError(e, g, 1e-3 * largest), tolerance) << name;
  }
}

TEST(UNetEngineTest, InferenceForwardMatchesReference) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  for (auto [n, h, wd] : {std::tuple{2, 12, 20}, std::tuple{1, 4, 4}, std::tuple{3, 8, 36}}) {
    const TrainProblem p = MakeTrainProblem(n, h, wd, 1, test::TestSeed() + h);
    UNetReference ref(arch, w);
    const Nchw want = ref.Forward(p.XRef(), false);
    const std::vector<float> got = engine.Run(p.As<float>(p.x), n, h, wd, false);
    EXPECT_LE(RelativeError(got, want.v), 1e-5) << n << "x" << h << "x" << wd;
  }
}

TEST(UNetEngineTest, TrainingStepMatchesReference) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(2, 12, 20, 9, test::TestSeed());
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  const std::vector<float> out = engine.Run(p.As<float>(p.x), p.n, p.h, p.w, true);
  const SpanView loss =
      engine.LossAndBackward(p.As<float>(p.kp), p.As<float>(p.target), p.As<float>(p.mask), p.k);
  const std::vector<float> loss_host = ReadSpan<float>(loss, p.n + 2);
  UNetReference ref(arch, w);
  Nchw want_out;
  const double want_loss = ReferenceStep(&ref, p, &want_out);
  EXPECT_LE(RelativeError(out, want_out.v), 1e-5);
  EXPECT_NEAR(loss_host[0], want_loss, 1e-5 * want_loss);
  EXPECT_EQ(loss_host[1], 2.0f);
  ExpectGradientsMatch(engine.GetGradients(), ref.grads, 1e-4);
  // Running statistics and batch counters after one training forward.
  const TensorFile after = engine.GetWeights();
  for (const auto& [name, v] : ref.params) {
    if (name.find("running") == std::string::npos) continue;
    EXPECT_LE(RelativeError(after.tensors.at(name).f32, v), 1e-5) << name;
  }
  for (const auto& [name, b] : ref.batches) EXPECT_EQ(after.tensors.at(name).i64[0], b) << name;
}

TEST(UNetEngineTest, PaperNetworkGradientsMatchReference) {
  const UNetArch arch = UNetArch::Paper();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(2, 32, 32, 12, test::TestSeed());
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  const std::vector<float> out = engine.Run(p.As<float>(p.x), p.n, p.h, p.w, true);
  engine.LossAndBackward(p.As<float>(p.kp), p.As<float>(p.target), p.As<float>(p.mask), p.k);
  UNetReference ref(arch, w);
  Nchw want_out;
  ReferenceStep(&ref, p, &want_out);
  EXPECT_LE(RelativeError(out, want_out.v), 1e-5);
  ExpectGradientsMatch(engine.GetGradients(), ref.grads, 1e-4);
}

TEST(UNetEngineTest, AdamStepsMatchReference) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(2, 8, 12, 6, test::TestSeed());
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  UNetReference ref(arch, w);
  AdamOptions adam;
  adam.lr = 1e-3;
  std::map<std::string, double> grad_norm;
  double largest = 0;
  for (int step = 0; step < 3; ++step) {
    const auto r = p.Step(&engine, adam);
    Nchw out;
    const double want = ReferenceStep(&ref, p, &out);
    if (step == 0)
      for (const auto& [name, g] : ref.grads) {
        grad_norm[name] = test::Norm(g);
        largest = std::max(largest, grad_norm[name]);
      }
    ref.AdamStep(adam.lr);
    EXPECT_NEAR(r.loss, want, 1e-4 * want) << "step " << step;
    EXPECT_EQ(r.images_counted, 2);
  }
  EXPECT_EQ(engine.adam_steps(), 3);
  const TensorFile got = engine.GetWeights();
  for (const auto& spec : ParamSpecs(arch)) {
    if (!spec.trainable()) continue;
    const auto& p0 = w.tensors.at(spec.name).f32;
    const auto& p3 = got.tensors.at(spec.name).f32;
    const auto& r3 = ref.params.at(spec.name);
    std::vector<double> d_got(p0.size()), d_want(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) {
      d_got[i] = double(p3[i]) - p0[i];
      d_want[i] = r3[i] - p0[i];
    }
    if (grad_norm.at(spec.name) < 1e-7 * largest) {
      // The exact gradient is 0 (a bias feeding a BatchNorm): Adam normalises rounding noise in
      // any implementation, so only its bound |update| <= lr per step is checked.
      for (double d : d_got) EXPECT_LE(std::abs(d), 3 * adam.lr * 1.001) << spec.name;
      continue;
    }
    // The update of 3 steps, per tensor (|update| ~ 3 lr per element: well above float eps).
    EXPECT_LE(RelativeError(d_got, d_want, 1e-3 * std::sqrt(double(p0.size())) * adam.lr), 1e-3)
        << spec.name;
  }
}

TEST(UNetEngineTest, DoubleEngineGradientsMatchFiniteDifferences) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(2, 8, 12, 7, test::TestSeed());
  UNetEngine<double> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  auto loss_at = [&](const std::vector<double>& params) {
    engine.SetParameterArray(params);
    engine.Run(p.x, p.n, p.h, p.w, true);
    const SpanView s = engine.LossAndBackward(p.kp, p.target, p.mask, p.k);
    return ReadSpan<double>(s, 1)[0];
  };
  const std::vector<double> base = engine.GetParameterArray();
  loss_at(base);
  const TensorFile grads = engine.GetGradients();  // rounded to float: compare at 1e-6
  std::mt19937 rng(test::TestSeed());
  const double h = 1e-6;
  int checked = 0;
  for (const auto& spec : ParamSpecs(arch)) {
    if (!spec.trainable()) continue;
    const auto& g = grads.tensors.at(spec.name).f32;
    const size_t off = engine.ParameterOffset(spec.name);
    for (int s = 0; s < 2; ++s) {
      const size_t i = rng() % g.size();
      const double fd = test::CentralDifference(loss_at, base, off + i, h);
      EXPECT_LT(test::RelativeGradientError(fd, g[i]), 1e-5)
          << spec.name << "[" << i << "] fd " << fd << " engine " << g[i];
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2 * 32);  // 2 samples of each of the 32 trainable tensors
}

TEST(UNetEngineTest, TwoIdenticalRunsAreBitwiseEqual) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(2, 16, 24, 8, test::TestSeed());
  auto run = [&](std::vector<float>* infer) {
    UNetEngine<float> engine(test::TestRuntime(), arch);
    engine.SetWeights(w);
    AdamOptions adam;
    for (int i = 0; i < 2; ++i) p.Step(&engine, adam);
    *infer = engine.Run(p.As<float>(p.x), p.n, p.h, p.w, false);
    return engine.GetWeights();
  };
  std::vector<float> out1, out2;
  const TensorFile a = run(&out1), b = run(&out2);
  EXPECT_EQ(out1, out2);
  for (const auto& [name, t] : a.tensors) {
    EXPECT_EQ(t.f32, b.tensors.at(name).f32) << name;
    EXPECT_EQ(t.i64, b.tensors.at(name).i64) << name;
  }
}

TEST(UNetEngineTest, InferenceReusesBuffers) {
  const UNetArch arch = UNetArch::Paper();
  UNetEngine<float> engine(test::TestRuntime(), arch, 7);
  const TrainProblem p = MakeTrainProblem(1, 64, 96, 4, test::TestSeed());
  engine.Run(p.As<float>(p.x), 1, 64, 96, false);
  const size_t inference = engine.memory().activations;
  engine.Run(p.As<float>(p.x), 1, 64, 96, false);
  EXPECT_EQ(engine.memory().activations, inference);  // a second run allocates nothing
  engine.Run(p.As<float>(p.x), 1, 64, 96, true);
  const UNetMemory train = engine.memory();
  EXPECT_LT(inference, train.activations);  // training keeps what the backward needs
  EXPECT_GE(train.peak, train.total());
  EXPECT_GT(train.parameters, size_t(TrainableParameterCount(arch)) * 4);
}

TEST(UNetEngineTest, BadInputsAreRejected) {
  UNetEngine<float> engine(test::TestRuntime(), test::TinyEngineArch());
  std::vector<float> x(3 * 6 * 8);
  EXPECT_THROW(engine.Run(x, 1, 6, 8, false), InvalidArgument);  // 6 not a multiple of 4
  EXPECT_THROW(engine.Run(x, 1, 8, 8, false), InvalidArgument);  // wrong value count
  std::vector<float> one(3 * 4 * 4);
  EXPECT_THROW(engine.Run(one, 1, 4, 4, true), InvalidArgument);  // 1 value per BN channel
  EXPECT_THROW(engine.LossAndBackward({}, {}, {}, 1), InvalidArgument);
  UNetArch odd;
  odd.down_channels = {4, 8};
  odd.up_channels = {1};  // up input 8: not a multiple of 16
  EXPECT_THROW(UNetEngine<float>(test::TestRuntime(), odd), InvalidArgument);
  TensorFile wrong = InitialWeights(UNetArch::Paper(), 1);
  EXPECT_THROW(engine.SetWeights(wrong, "paper.safetensors"), IoError);
}

}  // namespace
}  // namespace ness::host::nn

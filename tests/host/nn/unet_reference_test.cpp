// SPDX-License-Identifier: MIT
// Checks of the double-precision U-Net reference itself (tests/reference/unet_reference):
// central finite differences of the masked keypoint loss w.r.t. every parameter tensor and
// the input, in training mode (batch statistics), on a tiny 3-level network; and the running
// statistics update rule.
#include "tests/reference/unet_reference.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/test_util.hpp"

namespace ness::reference {
namespace {

using host::nn::TensorFile;
using host::nn::UNetArch;

UNetArch TinyArch() {
  UNetArch a;
  a.in_channels = 3;
  a.down_channels = {3, 4, 5};
  a.up_channels = {4, 1};
  return a;
}

// Weights with non-trivial BatchNorm parameters and an output bias inside the clamp range.
TensorFile RandomWeights(const UNetArch& arch, std::mt19937& rng) {
  TensorFile w = host::nn::InitialWeights(arch, rng());
  std::uniform_real_distribution<float> u(0.5f, 1.5f), s(-0.3f, 0.3f);
  for (const auto& spec : host::nn::ParamSpecs(arch)) {
    auto& t = w.tensors.at(spec.name);
    switch (spec.kind) {
      case host::nn::ParamKind::kBnWeight:
      case host::nn::ParamKind::kBnVar:
        for (float& v : t.f32) v = u(rng);
        break;
      case host::nn::ParamKind::kBnBias:
      case host::nn::ParamKind::kBnMean:
        for (float& v : t.f32) v = s(rng);
        break;
      default:
        break;
    }
  }
  const std::string last = "unet.up_layers." + std::to_string(arch.levels() - 2) + ".conv.1.0.bias";
  for (float& v : w.tensors.at(last).f32) v = 3.0f;
  return w;
}

struct Problem {
  Nchw x;
  std::vector<double> kp, target, mask;
  int k = 0;
};

Problem MakeProblem(int n, int h, int w, int k, std::mt19937& rng) {
  Problem p;
  p.x = Nchw(n, 3, h, w);
  std::uniform_real_distribution<double> u01(0, 1);
  for (double& v : p.x.v) v = u01(rng);
  p.k = k;
  for (int i = 0; i < n * k; ++i) {
    p.kp.push_back(0.2 + u01(rng) * (w - 0.4));
    p.kp.push_back(0.2 + u01(rng) * (h - 0.4));
    p.target.push_back(u01(rng) * 4);
    p.mask.push_back(i % 5 == 3 ? 0.0 : 1.0);
  }
  return p;
}

double LossOf(UNetReference& ref, const Problem& p, Nchw* dmap) {
  const Nchw y = ref.Forward(p.x, true);
  return UNetReference::Loss(y, p.kp, p.target, p.mask, p.k, dmap);
}

TEST(UNetReferenceTest, GradientsMatchFiniteDifferences) {
  auto rng = test::TestRng();
  const UNetArch arch = TinyArch();
  const TensorFile w = RandomWeights(arch, rng);
  const Problem prob = MakeProblem(2, 8, 12, 7, rng);
  UNetReference ref(arch, w);
  Nchw dmap;
  LossOf(ref, prob, &dmap);
  ref.Backward(dmap);
  const auto grads = ref.grads;
  const double h = 1e-6;
  int checked = 0;
  std::uniform_int_distribution<int> any(0, 1 << 30);
  for (const auto& [name, g] : grads) {
    for (int s = 0; s < 3; ++s) {
      const size_t i = static_cast<size_t>(any(rng)) % g.size();
      auto loss_of = [&, name = name](const std::vector<double>& tensor) {
        UNetReference r(arch, w);
        r.params[name] = tensor;
        Nchw unused;
        return LossOf(r, prob, &unused);
      };
      const double fd = test::CentralDifference(loss_of, ref.params.at(name), i, h);
      EXPECT_LT(test::RelativeGradientError(fd, g[i]), 1e-5)
          << name << "[" << i << "] fd " << fd << " analytic " << g[i];
      ++checked;
    }
  }
  EXPECT_EQ(checked, 3 * 2 * (2 + 2 * 3 + 4 * 2));  // 3 samples of every trainable tensor
}

TEST(UNetReferenceTest, RunningStatisticsFollowPyTorch) {
  auto rng = test::TestRng();
  UNetArch arch;
  arch.down_channels = {2, 3};
  arch.up_channels = {1};
  TensorFile w = host::nn::InitialWeights(arch, 5);
  UNetReference ref(arch, w);
  const Problem prob = MakeProblem(3, 4, 6, 1, rng);
  ref.Forward(prob.x, true);
  EXPECT_EQ(ref.batches.at("unet.down_layers.1.0.num_batches_tracked"), 1);
  // With one training step from mean 0 / var 1: running = 0.1 * batch (+0.9 for the variance).
  const auto& rm = ref.params.at("unet.down_layers.1.0.running_mean");
  const auto& rv = ref.params.at("unet.down_layers.1.0.running_var");
  for (size_t c = 0; c < rm.size(); ++c) {
    EXPECT_NE(rm[c], 0.0);
    EXPECT_GT(rv[c], 0.9 - 1e-12);
  }
  // Inference mode does not change them.
  const auto before = ref.params;
  ref.Forward(prob.x, false);
  EXPECT_EQ(before, ref.params);
  EXPECT_EQ(ref.batches.at("unet.down_layers.1.0.num_batches_tracked"), 1);
}

}  // namespace
}  // namespace ness::reference

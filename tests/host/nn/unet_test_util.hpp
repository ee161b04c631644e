// SPDX-License-Identifier: MIT
// Shared helpers of the U-Net engine tests: tiny architectures, weights with non-trivial
// BatchNorm parameters, random training problems, and norm-wise comparisons.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "host/nn/unet.hpp"
#include "host/nn/unet_arch.hpp"
#include "tests/reference/unet_reference.hpp"

namespace ness::test {

// 3 levels; up-block inputs of 16 channels (the engine's concatenation needs multiples of 16);
// 4, 8, 24 and 20 channels exercise partial channel blocks.
inline host::nn::UNetArch TinyEngineArch() {
  host::nn::UNetArch a;
  a.down_channels = {4, 8, 16};
  a.up_channels = {16, 1};
  return a;
}

// InitialWeights plus random BatchNorm gamma/beta/running statistics, and an output bias that
// puts the output well inside the clamp range (so that gradients flow).
inline host::nn::TensorFile RandomUNetWeights(const host::nn::UNetArch& arch,
                                              uint32_t seed,
                                              float out_bias = 3.0f) {
  std::mt19937 rng(seed);
  host::nn::TensorFile w = host::nn::InitialWeights(arch, seed);
  std::uniform_real_distribution<float> u(0.5f, 1.5f), s(-0.3f, 0.3f);
  for (const auto& spec : host::nn::ParamSpecs(arch)) {
    auto& t = w.tensors.at(spec.name);
    if (spec.kind == host::nn::ParamKind::kBnWeight || spec.kind == host::nn::ParamKind::kBnVar)
      for (float& v : t.f32) v = u(rng);
    if (spec.kind == host::nn::ParamKind::kBnBias || spec.kind == host::nn::ParamKind::kBnMean)
      for (float& v : t.f32) v = s(rng);
  }
  const std::string last = "unet.up_layers." + std::to_string(arch.levels() - 2) + ".conv.1.0.bias";
  for (float& v : w.tensors.at(last).f32) v = out_bias;
  return w;
}

struct TrainProblem {
  int n = 0, h = 0, w = 0, k = 0;
  std::vector<double> x, kp, target, mask;  // x: NCHW RGB in [0, 1]
  template <typename T>
  std::vector<T> As(const std::vector<double>& v) const {
    return std::vector<T>(v.begin(), v.end());
  }
  // One engine training step on this problem.
  template <typename T>
  auto Step(host::nn::UNetEngine<T>* engine, const host::nn::AdamOptions& adam) const {
    return engine->TrainStep(As<T>(x), n, h, w, As<T>(kp), As<T>(target), As<T>(mask), k, adam);
  }
  reference::Nchw XRef() const {
    reference::Nchw r(n, 3, h, w);
    r.v = x;
    return r;
  }
};

inline TrainProblem MakeTrainProblem(int n, int h, int w, int k, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1);
  TrainProblem p;
  p.n = n;
  p.h = h;
  p.w = w;
  p.k = k;
  p.x.resize(size_t(n) * 3 * h * w);
  // Values representable in float, so the float engine and the double reference see one input.
  for (double& v : p.x) v = static_cast<float>(u01(rng));
  for (int i = 0; i < n * k; ++i) {
    p.kp.push_back(static_cast<float>(0.3 + u01(rng) * (w - 0.6)));
    p.kp.push_back(static_cast<float>(0.3 + u01(rng) * (h - 0.6)));
    p.target.push_back(static_cast<float>(u01(rng) * 4));
    p.mask.push_back(i % 4 == 1 ? 0.0 : 1.0);
  }
  return p;
}

// ||a - b|| / max(||b||, floor).
template <typename A, typename B>
double RelativeError(const std::vector<A>& a, const std::vector<B>& b, double floor = 0) {
  EXPECT_EQ(a.size(), b.size());
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    const double d = double(a[i]) - double(b[i]);
    num += d * d;
    den += double(b[i]) * double(b[i]);
  }
  return std::sqrt(num) / std::max(std::sqrt(den), floor);
}

template <typename A>
double Norm(const std::vector<A>& a) {
  double s = 0;
  for (const auto& v : a) s += double(v) * double(v);
  return std::sqrt(s);
}

}  // namespace ness::test

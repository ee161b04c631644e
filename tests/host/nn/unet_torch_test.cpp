// SPDX-License-Identifier: MIT
// Cross-check of the U-Net engine against PyTorch (tests/python/unet_torch_check.py builds the
// same network with the authors' module names and loads the same safetensors weights): forward
// in inference and training mode (relative error <= 1e-4), the gradients of step 1 and the
// parameters / running statistics after 3 Adam steps (<= 1e-3). PyTorch must be installed
// (scripts/install_deps.sh installs Debian's python3-torch): without it this test FAILS.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "host/nn/unet.hpp"
#include "tests/host/nn/unet_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::host::nn {
namespace {

using test::RelativeError;

std::string TorchPython() {
  const char* p = std::getenv("NESS_TORCH_PYTHON");
  return p && *p ? p : "/usr/bin/python3";
}

TEST(UNetTorchTest, EngineMatchesPyTorch) {
  const UNetArch arch = UNetArch::Paper();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed(), 2.0f);
  const test::TrainProblem p = test::MakeTrainProblem(2, 48, 64, 24, test::TestSeed());
  const double lr = 1e-3;
  const auto dir = test::ScratchDir();
  WriteSafetensors((dir / "weights.safetensors").string(), w);
  TensorFile inputs;
  inputs.tensors["x"] = HostTensor::F32({p.n, 3, p.h, p.w}, p.As<float>(p.x));
  inputs.tensors["keypoints"] = HostTensor::F32({p.n, p.k, 2}, p.As<float>(p.kp));
  inputs.tensors["targets"] = HostTensor::F32({p.n, p.k}, p.As<float>(p.target));
  inputs.tensors["mask"] = HostTensor::F32({p.n, p.k}, p.As<float>(p.mask));
  inputs.tensors["lr"] = HostTensor::F32({1}, {static_cast<float>(lr)});
  WriteSafetensors((dir / "inputs.safetensors").string(), inputs);
  const std::string script = test::SourceDir() + "/tests/python/unet_torch_check.py";
  const std::string command = TorchPython() + " " + script + " " + dir.string() + " > " +
                              (dir / "torch.log").string() + " 2>&1";
  const int rc = std::system(command.c_str());
  if (rc != 0) {
    std::ifstream log(dir / "torch.log");
    std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    FAIL() << "PyTorch cross-check could not run (exit " << rc << "): " << command << "\n"
           << text << "\nInstall PyTorch with scripts/install_deps.sh (Debian python3-torch) or "
           << "point NESS_TORCH_PYTHON at a Python with torch.";
  }
  const TensorFile torch = ReadSafetensors((dir / "torch.safetensors").string());

  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  const auto eval = engine.Run(p.As<float>(p.x), p.n, p.h, p.w, false);
  EXPECT_LE(RelativeError(eval, torch.tensors.at("eval_out").f32), 1e-4);
  AdamOptions adam;
  adam.lr = lr;
  const auto train_out = engine.Run(p.As<float>(p.x), p.n, p.h, p.w, true);
  EXPECT_LE(RelativeError(train_out, torch.tensors.at("train_out").f32), 1e-4);
  const SpanView loss_span =
      engine.LossAndBackward(p.As<float>(p.kp), p.As<float>(p.target), p.As<float>(p.mask), p.k);
  (void)loss_span;
  const TensorFile grads = engine.GetGradients();
  engine.AdamUpdate(adam);
  std::vector<double> losses;
  losses.push_back(0);
  {
    float l = 0;
    NESS_CL_CHECK(
        test::TestRuntime().queue().enqueueReadBuffer(
            loss_span.buffer, CL_TRUE, loss_span.offset * sizeof(float), sizeof(float), &l),
        "clEnqueueReadBuffer",
        "loss");
    losses[0] = l;
  }
  for (int step = 1; step < 3; ++step) losses.push_back(p.Step(&engine, adam).loss);
  const auto& torch_loss = torch.tensors.at("loss").f32;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(losses[i], torch_loss[i], 1e-4 * torch_loss[i]) << i;

  // Gradients of step 1, per tensor; the floor (1e-3 of the largest tensor norm) covers the
  // tensors whose exact gradient is 0 (biases feeding a BatchNorm).
  double largest = 0;
  for (const auto& [name, g] : grads.tensors)
    largest = std::max(largest, test::Norm(torch.tensors.at("grad." + name).f32));
  std::map<std::string, double> grad_norm;
  for (const auto& [name, g] : grads.tensors) {
    const auto& want = torch.tensors.at("grad." + name).f32;
    grad_norm[name] = test::Norm(want);
    EXPECT_LE(RelativeError(g.f32, want, 1e-3 * largest), 1e-3) << name;
  }
  // Parameters after 3 Adam steps: the update p3 - p0 per tensor; running statistics directly.
  const TensorFile after = engine.GetWeights();
  for (const auto& spec : ParamSpecs(arch)) {
    const HostTensor& got = after.tensors.at(spec.name);
    const HostTensor& want = torch.tensors.at("param." + spec.name);
    if (!spec.is_float()) {
      EXPECT_EQ(got.i64, want.i64) << spec.name;
      continue;
    }
    if (!spec.trainable()) {
      // Running statistics of steps 2 and 3 depend on the Adam-updated weights: 1e-3 class.
      EXPECT_LE(RelativeError(got.f32, want.f32), 1e-3) << spec.name;
      continue;
    }
    const auto& p0 = w.tensors.at(spec.name).f32;
    std::vector<double> d_got(p0.size()), d_want(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) {
      d_got[i] = double(got.f32[i]) - p0[i];
      d_want[i] = double(want.f32[i]) - p0[i];
    }
    if (grad_norm.at(spec.name) < 1e-6 * largest) {
      // Exact gradient 0: both sides apply Adam to rounding noise; only the bound holds.
      for (double d : d_got) EXPECT_LE(std::abs(d), 3 * lr * 1.001) << spec.name;
      continue;
    }
    EXPECT_LE(RelativeError(d_got, d_want, 1e-3 * std::sqrt(double(p0.size())) * lr), 1e-3)
        << spec.name;
  }
}

}  // namespace
}  // namespace ness::host::nn

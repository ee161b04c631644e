// SPDX-License-Identifier: MIT
// Finite-difference check of the WHOLE training loss: the double-precision engine
// (kernels with REAL=double) runs the real train step (training forward, selection by the
// current NeSS, lambda targets, mask, masked loss, backward) on a tiny U-Net and a 96 x 96
// batch; its gradient w.r.t. a few weights of different layers matches central differences of
// the same loss. The selection must not change under the perturbation (checked), so the loss is
// differentiable there.
#include <gtest/gtest.h>

#include <cmath>

#include "libness/src/training/unet_trainer.hpp"
#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

TEST(UNetTrainerGradient, TrainingLossMatchesFiniteDifferences) {
  auto images = test::ScratchSyntheticImages(3, 110);
  BatchSchedulerOptions so;
  so.crop_size = 96;
  so.batch_size = 2;
  so.num_workers = 1;
  so.seed = 21;
  so.end_iteration = 1;
  BatchScheduler scheduler(images, so);
  const TrainingBatch batch = scheduler.Next();

  TrainingOptions o = test::SmallTrainingOptions(40, 8);
  o.network_width = 4;
  o.seed = 3;
  UNetTrainer<double> trainer(host::Runtime::Create(DeviceOptions{}, ""), o);
  // Move the output inside the clamp range, so that every selected sample carries gradient.
  host::nn::TensorFile w = trainer.engine().GetWeights();
  const std::string last_bias = "unet.up_layers.3.conv.1.0.bias";
  w.tensors.at(last_bias).f32.assign(1, 2.5f);
  trainer.engine().SetWeights(w);

  const uint64_t seed = 17;
  BatchTargets base_targets;
  const StepStats base = trainer.ComputeGradients(batch, seed, &base_targets);
  ASSERT_GT(base.masked_keypoints, 10);
  const host::nn::TensorFile grads = trainer.engine().GetGradients();
  const std::vector<double> params = trainer.engine().GetParameterArray();

  struct Probe {
    std::string name;
    size_t index;
  };
  const std::vector<Probe> probes = {{last_bias, 0},
                                     {"unet.up_layers.3.conv.1.0.weight", 7},
                                     {"unet.up_layers.0.up_conv.2.weight", 11},
                                     {"unet.down_layers.2.0.weight", 1},  // BatchNorm gamma
                                     {"unet.down_layers.0.0.0.weight", 5},
                                     {"unet.down_layers.0.0.0.bias", 2}};
  const double h = 1e-5;
  for (const Probe& p : probes) {
    const size_t at = trainer.engine().ParameterOffset(p.name) + p.index;
    auto loss_at = [&](const std::vector<double>& q) {
      trainer.engine().SetParameterArray(q);
      BatchTargets t;
      const double loss = trainer.ComputeGradients(batch, seed, &t).loss;
      EXPECT_EQ(t.keypoints, base_targets.keypoints) << p.name << ": selection changed";
      EXPECT_EQ(t.mask, base_targets.mask);
      return loss;
    };
    const double fd = test::CentralDifference(loss_at, params, at, h);
    const double g = grads.tensors.at(p.name).f32.at(p.index);  // float copy of a double
    EXPECT_LE(test::RelativeGradientError(fd, g), 2e-3)
        << p.name << "[" << p.index << "] fd " << fd << " engine " << g;
  }
  // The gradient is not trivially zero.
  EXPECT_GT(std::abs(grads.tensors.at(last_bias).f32.at(0)), 1e-6);
  trainer.engine().SetParameterArray(params);
}

}  // namespace
}  // namespace ness::training

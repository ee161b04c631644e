// SPDX-License-Identifier: MIT
// Tests of the U-Net train step (libness/src/training/unet_trainer) on the PoCL device, small
// configs (width 4, 96 x 96 crops, batch 2, few keypoints and homographies): same seed => bitwise
// the same loss curve and weights (another seed differs); stop + resume == uninterrupted, bitwise
// (weights, BatchNorm statistics, Adam state, loss curve); the loss falls on a fixed batch; the
// loss is the masked loss (docs/algorithm.md section 7) of the NeSS map at the selected pixels;
// Load rejects foreign tensors.
#include "libness/src/training/unet_trainer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ness/error.hpp"

#include "host/nn/safetensors.hpp"
#include "libness/src/training/counter_rng.hpp"
#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

TrainingOptions SmallOptions() {
  TrainingOptions o = test::SmallTrainingOptions(48, 10);
  o.network_width = 4;
  o.learning_rate = 1e-3;
  o.seed = 5;
  return o;
}

std::shared_ptr<host::Runtime> SharedRuntime() {
  static std::shared_ptr<host::Runtime> rt = host::Runtime::Create(DeviceOptions{}, "");
  return rt;
}

class UNetTrainerTest : public test::SyntheticImagesTest<5, 110> {
 protected:
  std::vector<TrainingBatch> Batches(int count, uint64_t seed) {
    BatchSchedulerOptions so;
    so.crop_size = 96;
    so.batch_size = 2;
    so.num_workers = 1;
    so.seed = seed;
    so.end_iteration = count;
    BatchScheduler s(images_, so);
    std::vector<TrainingBatch> out;
    for (int i = 0; i < count; ++i) out.push_back(s.Next());
    return out;
  }
  LoopOptions Loop(const std::string& dir, const TrainingOptions& t, long long iterations) {
    LoopOptions o;
    o.iterations = iterations;
    o.checkpoint_every = 2;
    o.validate_every = 0;
    o.output_dir = dir;
    o.seed = t.seed;
    o.config = t.TrajectoryConfig();
    o.scheduler.crop_size = t.crop_size;
    o.scheduler.batch_size = t.batch_size;
    o.scheduler.num_workers = 2;
    return o;
  }
};

std::vector<double> Curve(UNetTrainer<float>& trainer,
                          const std::vector<TrainingBatch>& batches,
                          uint64_t seed) {
  std::vector<double> losses;
  for (size_t i = 0; i < batches.size(); ++i) {
    const StepStats s = trainer.Step(batches[i], DeriveSeed(seed, RngStream::kHomography, i));
    EXPECT_TRUE(std::isfinite(s.loss));
    EXPECT_GT(s.masked_keypoints, 0);
    losses.push_back(s.loss);
  }
  return losses;
}

TEST_F(UNetTrainerTest, SameSeedGivesBitwiseTheSameLossCurve) {
  const auto batches = Batches(4, 11);
  const TrainingOptions o = SmallOptions();
  UNetTrainer<float> a(SharedRuntime(), o), b(SharedRuntime(), o);
  const std::vector<double> la = Curve(a, batches, o.seed), lb = Curve(b, batches, o.seed);
  EXPECT_EQ(la, lb);
  EXPECT_EQ(a.engine().GetParameterArray(), b.engine().GetParameterArray());
  EXPECT_GT(la[0], 0.0);
  // The check can fail: another weight seed gives another curve.
  TrainingOptions o2 = o;
  o2.seed = 6;
  UNetTrainer<float> c(SharedRuntime(), o2);
  EXPECT_NE(Curve(c, batches, o.seed), la);
}

bool SameTensors(const std::map<std::string, host::nn::HostTensor>& a,
                 const std::map<std::string, host::nn::HostTensor>& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [name, t] : a) {
    auto it = b.find(name);
    if (it == b.end() || it->second.shape != t.shape || it->second.f32 != t.f32 ||
        it->second.i64 != t.i64) {
      ADD_FAILURE() << "tensor differs: " << name;
      return false;
    }
  }
  return true;
}

TEST_F(UNetTrainerTest, InterruptedAndResumedRunEqualsUninterruptedBitwise) {
  const TrainingOptions o = SmallOptions();
  const std::string full = (dir_ / "full").string(), split = (dir_ / "split").string();
  LoopSummary whole;
  {
    UNetTrainer<float> t(SharedRuntime(), o);
    whole = RunTrainingLoop(t, images_, Loop(full, o, 5));
  }
  ASSERT_EQ(whole.losses.size(), 5u);
  std::vector<double> resumed;
  {
    UNetTrainer<float> t(SharedRuntime(), o);
    int steps = 0;
    LoopSummary first = RunTrainingLoop(t, images_, Loop(split, o, 5), nullptr, [&] {
      return ++steps == 3;  // stop after 3 iterations (checkpoint at exit)
    });
    EXPECT_TRUE(first.interrupted);
    EXPECT_EQ(first.iteration, 3);
    resumed = first.losses;
  }
  {
    UNetTrainer<float> t(SharedRuntime(), o);  // a fresh process would start here
    LoopOptions lo = Loop(split, o, 5);
    lo.resume = true;
    LoopSummary second = RunTrainingLoop(t, images_, lo);
    EXPECT_EQ(second.first_iteration, 3);
    resumed.insert(resumed.end(), second.losses.begin(), second.losses.end());
  }
  EXPECT_EQ(resumed, whole.losses);
  const TrainingState a = ReadCheckpoint(CheckpointPath(full)),
                      b = ReadCheckpoint(CheckpointPath(split));
  EXPECT_EQ(a.iteration, 5);
  EXPECT_EQ(b.iteration, 5);
  EXPECT_EQ(a.adam_step, 5);
  EXPECT_EQ(b.adam_step, 5);
  EXPECT_TRUE(SameTensors(a.model, b.model));          // weights, BN statistics and counts
  EXPECT_TRUE(SameTensors(a.optimizer, b.optimizer));  // Adam m and v
  EXPECT_EQ(a.model.at("unet.down_layers.1.0.num_batches_tracked").i64.at(0), 5);
  const auto specs = host::nn::ParamSpecs(TrainingArch(o));
  const size_t trainable = std::count_if(
      specs.begin(), specs.end(), [](const host::nn::ParamSpec& p) { return p.trainable(); });
  EXPECT_EQ(a.optimizer.size(), 2 * trainable);
}

TEST_F(UNetTrainerTest, LossFallsOnAFixedBatch) {
  const auto batches = Batches(1, 12);
  TrainingOptions o = SmallOptions();
  o.learning_rate = 3e-3;
  UNetTrainer<float> t(SharedRuntime(), o);
  std::vector<double> losses;
  for (int i = 0; i < 25; ++i) losses.push_back(t.Step(batches[0], 99).loss);
  double first = 0, last = 0;
  for (int i = 0; i < 3; ++i) first += losses[i] / 3;
  for (int i = 22; i < 25; ++i) last += losses[i] / 3;
  EXPECT_LT(last, 0.5 * first) << "first " << losses.front() << " last " << losses.back();
}

TEST_F(UNetTrainerTest, LossIsTheMaskedLossAtTheSelectedPixels) {
  // The device loss of a training step (batch statistics) against the host formula of
  // docs/algorithm.md section 7 on the downloaded map at the selected keypoints, and the
  // inference-mode loss of EvaluateLoss differs from it (running statistics) but is also finite and
  // positive.
  const auto batches = Batches(1, 13);
  const TrainingOptions o = SmallOptions();
  UNetTrainer<float> t(SharedRuntime(), o);
  BatchTargets targets;
  const StepStats s = t.ComputeGradients(batches[0], 7, &targets);
  const std::vector<float> map = t.engine().DownloadOutput();
  double total = 0;
  int counted = 0;
  for (int i = 0; i < targets.images; ++i) {
    double num = 0, den = 0;
    for (int j = 0; j < targets.keypoints_per_image; ++j) {
      const size_t k = size_t(i) * targets.keypoints_per_image + j;
      const int x = int(targets.keypoints[2 * k]), y = int(targets.keypoints[2 * k + 1]);
      ASSERT_EQ(targets.keypoints[2 * k], x + 0.5f);
      if (j < targets.selected[i]) {
        ASSERT_GE(x, 27);  // the widened border
        ASSERT_LT(x, 96 - 27);
        ASSERT_GE(y, 27);
        ASSERT_LT(y, 96 - 27);
        EXPECT_EQ(targets.mask[k], targets.base_scores[k] > o.shi_threshold ? 1.0f : 0.0f);
      } else {
        EXPECT_EQ(targets.mask[k], 0.0f);  // padding never counts
      }
      const double d = double(map[(size_t(i) * 96 + y) * 96 + x]) - targets.targets[k];
      num += targets.mask[k] * d * d;
      den += targets.mask[k];
    }
    if (den > 0) {
      total += 0.5 * num / den;
      ++counted;
    }
  }
  ASSERT_GT(counted, 0);
  EXPECT_EQ(s.images_counted, counted);
  EXPECT_NEAR(s.loss, total / counted, 1e-5 * std::max(1.0, total / counted));
  const StepStats e = t.EvaluateLoss(batches[0], 7);
  EXPECT_TRUE(std::isfinite(e.loss));
  EXPECT_GT(e.loss, 0);
  // EvaluateLoss changes nothing: the same call gives the same value.
  EXPECT_EQ(t.EvaluateLoss(batches[0], 7).loss, e.loss);
}

// --init-model: the trainer starts from the model file's weights (not the seeded ones), the
// trajectory records the file's sha256, and a model of another width is refused.
TEST_F(UNetTrainerTest, InitModelStartsFromTheFilesWeights) {
  TrainingOptions donor_options = SmallOptions();
  donor_options.seed = 41;
  UNetTrainer<float> donor(SharedRuntime(), donor_options);
  const std::string path = (dir_ / "donor.safetensors").string();
  host::nn::WriteSafetensors(path, donor.engine().GetWeights());

  TrainingOptions o = SmallOptions();
  UNetTrainer<float> seeded(SharedRuntime(), o);
  o.init_model = path;
  UNetTrainer<float> tuned(SharedRuntime(), o);
  EXPECT_EQ(tuned.engine().GetParameterArray(), donor.engine().GetParameterArray());
  EXPECT_NE(tuned.engine().GetParameterArray(), seeded.engine().GetParameterArray());
  EXPECT_NE(o.TrajectoryConfig().find("init_model_sha256"), std::string::npos);
  EXPECT_EQ(SmallOptions().TrajectoryConfig().find("init_model"), std::string::npos);
  o.network_width = 8;
  EXPECT_THROW(UNetTrainer<float>(SharedRuntime(), o), IoError);
}

TEST_F(UNetTrainerTest, LoadRejectsAnotherArchitecture) {
  TrainingOptions o = SmallOptions();
  UNetTrainer<float> small(SharedRuntime(), o);
  TrainingState state;
  small.Save(&state);
  o.network_width = 8;
  UNetTrainer<float> wide(SharedRuntime(), o);
  EXPECT_THROW(wide.Load(state), IoError);
  state.optimizer.erase(state.optimizer.begin());
  o.network_width = 4;
  UNetTrainer<float> again(SharedRuntime(), o);
  EXPECT_THROW(again.Load(state), IoError);
}

}  // namespace
}  // namespace ness::training

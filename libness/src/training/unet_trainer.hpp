// SPDX-License-Identifier: MIT
// The TrainModel of `ness train` for the NeSS U-Net (docs/algorithm.md section 7): per iteration a
// forward in training mode (batch statistics), online targets selected with that CURRENT NeSS map
// (no gradient through the selection), the masked loss sampled at the keypoints, backward through
// those samples and the clamp, and one Adam step. Save / Load carry the weights, BatchNorm
// statistics, Adam moments and step bit for bit (float engine), so a resumed run equals an
// uninterrupted one. T = double (kernels built with REAL=double) serves gradient checks.
// Synchronisations per step: the NeSS map download (the selection runs on the host), the
// online targets' own, and the loss read-back after Adam.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "ness/training.hpp"

#include "host/nn/unet.hpp"
#include "host/runtime.hpp"
#include "libness/src/training/online_targets.hpp"
#include "libness/src/training/training_loop.hpp"

namespace ness::training {

// Wall time of the parts of the last step, seconds.
struct StepTimings {
  double forward = 0;   // upload + training forward + NeSS map download
  double targets = 0;   // candidates, selection, lambda, mask
  double backward = 0;  // loss, backward, Adam and the loss read-back
};

// The network of `options`: UNetArch::Scaled(network_width) with the clamp [min_ness, max_ness].
host::nn::UNetArch TrainingArch(const TrainingOptions& options);

template <typename T>
class UNetTrainer : public TrainModel {
 public:
  // Weights start at InitialWeights(TrainingArch(options), DeriveSeed(seed, kInit, 0)).
  // Throws InvalidArgument for bad options.
  UNetTrainer(std::shared_ptr<host::Runtime> runtime, const TrainingOptions& options);
  ~UNetTrainer() override;

  StepStats Step(const TrainingBatch& batch, uint64_t homography_seed) override;
  void Save(TrainingState* state) const override;
  void Load(const TrainingState& state) override;

  // Step without the Adam update: training forward, targets, loss, backward (the gradients are
  // then in engine().GetGradients()). *targets (optional) receives the selection.
  StepStats ComputeGradients(const TrainingBatch& batch,
                             uint64_t homography_seed,
                             BatchTargets* targets = nullptr);
  // The same loss in inference mode (running statistics), computed on the host in double from
  // the NeSS map at the selected pixels. Changes no state: the validation loss.
  StepStats EvaluateLoss(const TrainingBatch& batch, uint64_t homography_seed);

  // Data-parallel training: this rank's share of every step (UNetEngine::SetCollective); the
  // StepStats are then the whole batch's.
  void SetCollective(host::nn::Collective* ranks) { engine_->SetCollective(ranks); }

  host::nn::UNetEngine<T>& engine() { return *engine_; }
  const StepTimings& last_timings() const { return timings_; }

 private:
  std::vector<T> Input(const TrainingBatch& batch) const;
  // Forward, NeSS map download and targets.
  BatchTargets ForwardAndTargets(const TrainingBatch& batch, uint64_t seed, bool training);
  // Masked loss, backward through the samples and (adam_update) the Adam step; reads the loss.
  StepStats Backward(const BatchTargets& t, bool adam_update);

  TrainingOptions options_;
  std::shared_ptr<host::Runtime> runtime_;
  std::unique_ptr<host::nn::UNetEngine<T>> engine_;
  std::unique_ptr<OnlineTargets> targets_;
  host::nn::AdamOptions adam_;
  StepTimings timings_;
  std::vector<T> last_map_;  // NeSS map of the last forward, plain NCHW
};

extern template class UNetTrainer<float>;
extern template class UNetTrainer<double>;

}  // namespace ness::training

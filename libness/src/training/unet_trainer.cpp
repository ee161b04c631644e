// SPDX-License-Identifier: MIT
// UNetTrainer: the U-Net train step of `ness train` on the device engine, and its checkpoint
// state (see unet_trainer.hpp).
#include "libness/src/training/unet_trainer.hpp"

#include <chrono>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "host/cl/opencl.hpp"
#include "host/nn/safetensors.hpp"
#include "libness/src/training/counter_rng.hpp"

namespace ness::training {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

const char kAdamM[] = "adam.m.";
const char kAdamV[] = "adam.v.";

}  // namespace

host::nn::UNetArch TrainingArch(const TrainingOptions& options) {
  host::nn::UNetArch arch = host::nn::UNetArch::Scaled(options.network_width);
  arch.min_output = options.min_ness;
  arch.max_output = options.max_ness;
  return arch;
}

template <typename T>
UNetTrainer<T>::UNetTrainer(std::shared_ptr<host::Runtime> runtime, const TrainingOptions& options)
    : options_(options), runtime_(std::move(runtime)) {
  util::ThrowIfInvalid(options_);
  engine_ = std::make_unique<host::nn::UNetEngine<T>>(
      *runtime_, TrainingArch(options_), DeriveSeed(options_.seed, RngStream::kInit, 0));
  if (!options_.init_model.empty()) {
    engine_->SetWeights(host::nn::ReadSafetensors(options_.init_model), options_.init_model);
  }
  targets_ = std::make_unique<OnlineTargets>(runtime_, options_);
  adam_.lr = options_.learning_rate;
  util::ThrowIfInvalid(adam_);
}

template <typename T>
UNetTrainer<T>::~UNetTrainer() = default;

template <typename T>
std::vector<T> UNetTrainer<T>::Input(const TrainingBatch& batch) const {
  const size_t want = size_t(batch.batch_size) * 3 * batch.height * batch.width;
  if (batch.rgb.size() != want || batch.grey.size() * 3 != want)
    throw InvalidArgument("UNetTrainer: batch of " + std::to_string(batch.rgb.size()) +
                          " RGB values, expected " + std::to_string(want));
  return std::vector<T>(batch.rgb.begin(), batch.rgb.end());
}

template <typename T>
BatchTargets UNetTrainer<T>::ForwardAndTargets(const TrainingBatch& batch,
                                               uint64_t seed,
                                               bool training) {
  auto t0 = Clock::now();
  const std::vector<T> input = Input(batch);
  host::nn::Tensor<T> x(runtime_->context(),
                        engine_->context().queue(),
                        batch.batch_size,
                        3,
                        batch.height,
                        batch.width);
  x.Upload(engine_->context().queue(), input);
  engine_->Forward(x.view(), training);
  // The selection uses the current output (no gradient flows through it).
  const std::vector<T> map = engine_->DownloadOutput();
  timings_.forward = Since(t0);
  t0 = Clock::now();
  BatchTargets t = targets_->Compute(batch, std::vector<float>(map.begin(), map.end()), seed);
  timings_.targets = Since(t0);
  last_map_ = map;  // for EvaluateLoss
  return t;
}

template <typename T>
StepStats UNetTrainer<T>::Backward(const BatchTargets& t, bool adam_update) {
  const auto t0 = Clock::now();
  const std::vector<T> kp(t.keypoints.begin(), t.keypoints.end());
  const std::vector<T> target(t.targets.begin(), t.targets.end());
  const std::vector<T> mask(t.mask.begin(), t.mask.end());
  const host::nn::SpanView loss = engine_->LossAndBackward(kp, target, mask, t.keypoints_per_image);
  if (adam_update) engine_->AdamUpdate(adam_);
  T result[2];
  // The step's last synchronisation: the loss (after Adam when it runs).
  NESS_CL_CHECK(engine_->context().queue().enqueueReadBuffer(
                    loss.buffer, CL_TRUE, loss.offset * sizeof(T), sizeof result, result),
                "clEnqueueReadBuffer",
                "UNetTrainer loss");
  timings_.backward = Since(t0);
  StepStats s;
  s.loss = static_cast<double>(result[0]);
  s.images_counted = static_cast<int>(result[1]);
  s.masked_keypoints = t.masked;
  if (host::nn::Collective* ranks = engine_->collective()) {
    // This rank's L is its share of the whole batch's (see UNetEngine::SetCollective).
    s.loss = host::nn::SumOverRanks(*ranks, s.loss);
    s.masked_keypoints = host::nn::SumOverRanks(*ranks, s.masked_keypoints);
  }
  return s;
}

template <typename T>
StepStats UNetTrainer<T>::ComputeGradients(const TrainingBatch& batch,
                                           uint64_t homography_seed,
                                           BatchTargets* targets_out) {
  BatchTargets t = ForwardAndTargets(batch, homography_seed, true);
  const StepStats s = Backward(t, false);
  if (targets_out) *targets_out = std::move(t);
  return s;
}

template <typename T>
StepStats UNetTrainer<T>::Step(const TrainingBatch& batch, uint64_t homography_seed) {
  const BatchTargets t = ForwardAndTargets(batch, homography_seed, true);
  StepStats s = Backward(t, true);
  s.forward_seconds = timings_.forward;
  s.targets_seconds = timings_.targets;
  s.update_seconds = timings_.backward;
  return s;
}

template <typename T>
StepStats UNetTrainer<T>::EvaluateLoss(const TrainingBatch& batch, uint64_t homography_seed) {
  BatchTargets t = ForwardAndTargets(batch, homography_seed, false);
  const int n = t.images, k = t.keypoints_per_image, h = batch.height, w = batch.width;
  StepStats s;
  double total = 0;
  for (int i = 0; i < n; ++i) {
    double num = 0, den = 0;
    for (int j = 0; j < k; ++j) {
      const size_t o = size_t(i) * k + j;
      if (t.mask[o] == 0) continue;
      // Keypoints sit on pixel centres (x + 0.5, y + 0.5): the bilinear sample is that pixel.
      const int x = static_cast<int>(t.keypoints[2 * o]),
                y = static_cast<int>(t.keypoints[2 * o + 1]);
      const double v = last_map_[(size_t(i) * h + y) * w + x];
      const double d = v - t.targets[o];
      num += t.mask[o] * d * d;
      den += t.mask[o];
    }
    if (den > 0) {
      total += 0.5 * num / den;
      ++s.images_counted;
    }
  }
  s.loss = s.images_counted > 0 ? total / s.images_counted : 0.0;
  s.masked_keypoints = t.masked;
  return s;
}

template <typename T>
void UNetTrainer<T>::Save(TrainingState* state) const {
  host::nn::TensorFile weights = engine_->GetWeights();
  state->model = std::move(weights.tensors);
  std::vector<T> m, v;
  engine_->GetAdamState(&m, &v);
  state->optimizer.clear();
  for (const auto& spec : host::nn::ParamSpecs(engine_->arch())) {
    if (!spec.trainable()) continue;
    const size_t off = engine_->ParameterOffset(spec.name);
    const size_t count = static_cast<size_t>(host::nn::HostTensor::F32(spec.shape).NumElements());
    state->optimizer[kAdamM + spec.name] = host::nn::HostTensor::F32(
        spec.shape, std::vector<float>(m.begin() + off, m.begin() + off + count));
    state->optimizer[kAdamV + spec.name] = host::nn::HostTensor::F32(
        spec.shape, std::vector<float>(v.begin() + off, v.begin() + off + count));
  }
  state->adam_step = engine_->adam_steps();
}

template <typename T>
void UNetTrainer<T>::Load(const TrainingState& state) {
  host::nn::TensorFile weights;
  weights.tensors = state.model;
  engine_->SetWeights(weights, "checkpoint");  // validates names and shapes (IoError)
  const size_t n = engine_->GetParameterArray().size();
  std::vector<T> m(n, T(0)), v(n, T(0));
  for (const auto& spec : host::nn::ParamSpecs(engine_->arch())) {
    if (!spec.trainable()) continue;
    const size_t off = engine_->ParameterOffset(spec.name);
    for (const char* prefix : {kAdamM, kAdamV}) {
      auto it = state.optimizer.find(prefix + spec.name);
      const int64_t count = host::nn::HostTensor::F32(spec.shape).NumElements();
      if (it == state.optimizer.end() || it->second.dtype != host::nn::DType::kF32 ||
          it->second.shape != spec.shape || int64_t(it->second.f32.size()) != count)
        throw IoError("checkpoint: optimiser tensor 'train." + std::string(prefix) + spec.name +
                      "' is missing or not F32 " +
                      host::nn::HostTensor::F32(spec.shape).ShapeString());
      std::vector<T>& dst = prefix == kAdamM ? m : v;
      for (int64_t i = 0; i < count; ++i) dst[off + i] = static_cast<T>(it->second.f32[i]);
    }
  }
  if (state.adam_step < 0) throw IoError("checkpoint: negative adam_step");
  engine_->SetAdamState(m, v, state.adam_step);
}

template class UNetTrainer<float>;
template class UNetTrainer<double>;

}  // namespace ness::training

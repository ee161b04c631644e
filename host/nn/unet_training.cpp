// SPDX-License-Identifier: MIT
// The U-Net engine's training step (docs/algorithm.md section 7): the masked keypoint loss on the
// sampled output and its backward, the Adam update, and TrainStep, which chains them with one
// synchronisation.
#include "ness/error.hpp"

#include "host/launch/nn/loss.hpp"
#include "host/launch/nn/sampling.hpp"
#include "host/nn/unet_engine_state.hpp"

namespace ness::host::nn {

template <typename T>
SpanView UNetEngine<T>::LossAndBackward(const std::vector<T>& keypoints,
                                        const std::vector<T>& targets,
                                        const std::vector<T>& mask,
                                        int keypoints_per_image) {
  Impl& m = *impl_;
  if (!m.have_training_forward)
    throw InvalidArgument("UNetEngine::LossAndBackward: needs a training Forward first");
  if (arch_.out_channels() != 1)
    throw InvalidArgument("UNetEngine::LossAndBackward: the loss needs a 1-channel output");
  const size_t nk = size_t(m.batch) * keypoints_per_image;
  if (keypoints_per_image < 1 || keypoints.size() != 2 * nk || targets.size() != nk ||
      mask.size() != nk)
    throw InvalidArgument(
        "UNetEngine::LossAndBackward: need K >= 1, N*K*2 keypoint values and "
        "N*K targets and mask values");
  const cl::Context& cx = ctx_.rt().context();
  cl::CommandQueue& q = ctx_.queue();
  if (m.keypoints.size() != 2 * nk) {
    m.keypoints = DeviceArray<T>(cx, 2 * nk);
    m.targets = DeviceArray<T>(cx, nk);
    m.mask = DeviceArray<T>(cx, nk);
    m.values = DeviceArray<T>(cx, nk);
    m.dvalues = DeviceArray<T>(cx, nk);
  }
  if (m.loss.size() != size_t(m.batch) + 2) m.loss = DeviceArray<T>(cx, size_t(m.batch) + 2);
  m.keypoints.buffer().Write(q, keypoints);
  m.targets.buffer().Write(q, targets);
  m.mask.buffer().Write(q, mask);
  SampleBilinear(ctx_, m.output.view(), m.keypoints.span(), keypoints_per_image, m.values.span());
  const MaskedLossSpans loss{
      m.values.span(), m.targets.span(), m.mask.span(), m.loss.span(), m.dvalues.span()};
  int counted_all = 0;
  if (m.collective) {
    int counted = 0;
    for (int n = 0; n < m.batch; ++n) {
      bool any = false;
      for (int k = 0; k < keypoints_per_image; ++k)
        any = any || mask[size_t(n) * keypoints_per_image + k] > T(0);
      counted += any;
    }
    counted_all = SumOverRanks(*m.collective, counted);
  }
  MaskedRegressionLoss(ctx_, loss, m.batch, keypoints_per_image, counted_all);
  Tensor<T> dmap = m.pool.Acquire(m.batch, 1, m.height, m.width);
  SampleBilinearTranspose(
      ctx_, m.dvalues.span(), m.keypoints.span(), keypoints_per_image, dmap.view());
  Backward(dmap.view());
  m.pool.Release(dmap);
  return m.loss.span();
}

template <typename T>
void UNetEngine<T>::AdamUpdate(const AdamOptions& options) {
  Impl& m = *impl_;
  if (m.collective && m.collective->size() > 1) {
    // The whole batch's gradient: the ranks' shares summed in rank order (docs/training.md).
    std::vector<T> mine(m.grads.size());
    m.grads.buffer().Read(ctx_.queue(), mine.data(), mine.size());
    m.grads.buffer().Write(ctx_.queue(), SumInRankOrder(*m.collective, mine));
  }
  ++adam_steps_;
  const AdamSpans spans{m.params.span(), m.grads.span(), m.adam_m.span(), m.adam_v.span()};
  AdamStep(ctx_, spans, adam_steps_, options);
  Repack();
}

template <typename T>
typename UNetEngine<T>::StepResult UNetEngine<T>::TrainStep(const std::vector<T>& nchw,
                                                            int n,
                                                            int h,
                                                            int w,
                                                            const std::vector<T>& keypoints,
                                                            const std::vector<T>& targets,
                                                            const std::vector<T>& mask,
                                                            int keypoints_per_image,
                                                            const AdamOptions& options) {
  Impl& m = *impl_;
  // The queue is idle here: the upload does not wait for compute.
  m.UploadInput(ctx_, arch_, nchw, n, h, w, "UNetEngine::TrainStep");
  Forward(m.input.view(), true);
  LossAndBackward(keypoints, targets, mask, keypoints_per_image);
  AdamUpdate(options);
  T result[2];
  m.loss.buffer().Read(ctx_.queue(), result, 2);  // the step's one synchronisation
  StepResult r;
  r.loss = static_cast<double>(result[0]);
  r.images_counted = static_cast<int>(result[1]);
  if (m.collective) r.loss = SumOverRanks(*m.collective, r.loss);
  return r;
}

template <typename T>
void UNetEngine<T>::SetCollective(Collective* ranks) {
  impl_->collective = ranks;
}

template <typename T>
Collective* UNetEngine<T>::collective() const {
  return impl_->collective;
}

// The members of this file for the engine's two element types.
#define NESS_UNET_TRAINING(T)                                                                 \
  template SpanView UNetEngine<T>::LossAndBackward(                                           \
      const std::vector<T>&, const std::vector<T>&, const std::vector<T>&, int);              \
  template void UNetEngine<T>::AdamUpdate(const AdamOptions&);                                \
  template void UNetEngine<T>::SetCollective(Collective*);                                    \
  template Collective* UNetEngine<T>::collective() const;                                     \
  template typename UNetEngine<T>::StepResult UNetEngine<T>::TrainStep(const std::vector<T>&, \
                                                                       int,                   \
                                                                       int,                   \
                                                                       int,                   \
                                                                       const std::vector<T>&, \
                                                                       const std::vector<T>&, \
                                                                       const std::vector<T>&, \
                                                                       int,                   \
                                                                       const AdamOptions&);
NESS_UNET_TRAINING(float)
NESS_UNET_TRAINING(double)
#undef NESS_UNET_TRAINING

}  // namespace ness::host::nn

// SPDX-License-Identifier: MIT
// The U-Net engine's forward graph (docs/algorithm.md section 6) in inference mode (activations
// released as soon as they are dead) or training mode (every activation kept for Backward),
// and the host-vector convenience Run.
#include <algorithm>

#include "ness/error.hpp"

#include "host/launch/nn/conv3x3.hpp"
#include "host/launch/nn/conv_transpose2x2.hpp"
#include "host/launch/nn/elementwise.hpp"
#include "host/launch/nn/maxpool.hpp"
#include "host/nn/unet_engine_state.hpp"

namespace ness::host::nn {

using unet_internal::BnLayer;
using unet_internal::ConvLayer;

template <typename T>
TensorView UNetEngine<T>::Forward(const TensorView& input, bool training) {
  Impl& m = *impl_;
  const int levels = arch_.levels();
  const int mult = arch_.size_multiple();
  if (input.c != arch_.in_channels || input.h % mult != 0 || input.w % mult != 0 ||
      input.real != RealOf<T>())
    throw InvalidArgument("UNetEngine::Forward: input " + input.ShapeString() + " must have " +
                          std::to_string(arch_.in_channels) + " channels, H and W multiples of " +
                          std::to_string(mult) + " and the engine's element type");
  if (training && size_t(input.n) * (input.h / mult) * (input.w / mult) < 2)
    throw InvalidArgument("UNetEngine::Forward: training needs N*H*W >= 2 at the coarsest level (" +
                          input.ShapeString() + ")");
  if (m.batch != input.n || m.height != input.h || m.width != input.w) {
    // New size: drop the activations of the old one (pending kernels keep their buffers alive).
    m.pool.Clear();
    m.first_conv = m.bottleneck = m.output = Tensor<T>();
    m.argmax.clear();
    m.batch = input.n;
    m.height = input.h;
    m.width = input.w;
  }
  m.pool.ReleaseAll();
  m.have_training_forward = false;
  BatchNormOptions bn_options;
  bn_options.relu = true;
  const auto& down_channels = arch_.down_channels;
  size_t scratch_needed = 0;
  // Inference frees an activation as soon as the next layer has read it (and drops its own
  // copy, so that the pool can free the buffer).
  auto release_if_inference = [&](Tensor<T>& t) {
    if (training) return;
    m.pool.Release(t);
    t = Tensor<T>();
  };

  auto conv = [&](const ConvLayer& c, const TensorView& x, const TensorView& out) {
    Conv3x3Forward(ctx_, x, m.PackedForward(c), m.Bias(c), out, training);
    if (training)
      scratch_needed =
          std::max(scratch_needed, Conv3x3BackwardWeightsScratchCount(ctx_, x, c.out_channels));
  };
  auto batchnorm = [&](BnLayer& l, const TensorView& x, const TensorView& out) {
    if (training) {
      const size_t need = BatchNormScratchCount(x);
      if (m.scratch.size() < need) m.scratch = DeviceArray<T>(ctx_.rt().context(), need);
      scratch_needed = std::max(scratch_needed, need);
      BatchNormTrainForward(ctx_, x, m.BatchNorm(l, need), out, bn_options, m.Gather(ctx_));
      ++l.batches_tracked;
    } else {
      BatchNormInferenceForward(ctx_, x, m.BatchNorm(l, 0), out, bn_options);
    }
  };

  m.input_view = input;
  m.concat.assign(levels - 1, Tensor<T>());
  m.pooled.assign(levels, Tensor<T>());
  m.down_conv1.assign(levels, Tensor<T>());
  m.up_bn.assign(levels - 1, Tensor<T>());
  m.up_conv1.assign(levels - 1, Tensor<T>());
  m.up_out.assign(levels - 1, Tensor<T>());
  if (m.argmax.size() != size_t(levels)) m.argmax.resize(levels);
  // The output of down block l: a channel slice of the concatenation of up block levels-2-l, or
  // the bottleneck tensor for the last down block. skip_slot acquires it, skip_view reads it.
  auto skip_slot = [&](int l) -> TensorView {
    if (l == levels - 1) {
      m.bottleneck = m.Acquire(down_channels[l], l);
      return m.bottleneck.view();
    }
    const int i = levels - 2 - l;
    m.concat[i] = m.Acquire(arch_.UpIn(i) + arch_.UpSkip(i), l);
    return m.concat[i].Channels(arch_.UpIn(i), down_channels[l]);
  };
  auto skip_view = [&](int l) -> TensorView {
    if (l == levels - 1) return m.bottleneck.view();
    const int i = levels - 2 - l;
    return m.concat[i].Channels(arch_.UpIn(i), down_channels[l]);
  };

  // Down block 0.
  m.first_conv = m.Acquire(down_channels[0], 0);
  conv(m.down[0].conv1, input, m.first_conv.view());
  conv(m.down[0].conv2, m.first_conv.view(), skip_slot(0));
  release_if_inference(m.first_conv);
  // Down blocks 1..levels-1.
  for (int l = 1; l < levels; ++l) {
    auto& block = m.down[l];
    Tensor<T> bn_out = m.Acquire(down_channels[l - 1], l - 1);
    batchnorm(block.bn, skip_view(l - 1), bn_out.view());
    m.pooled[l] = m.Acquire(down_channels[l - 1], l);
    const size_t argmax_count = MaxPoolArgmaxCount(m.pooled[l].view());
    if (m.argmax[l].size() != argmax_count)
      m.argmax[l] = DeviceBuffer<cl_uchar>(ctx_.rt().context(), argmax_count);
    MaxPool2x2Forward(ctx_, bn_out.view(), m.pooled[l].view(), m.Argmax(l));
    m.pool.Release(bn_out);
    bn_out = Tensor<T>();
    m.down_conv1[l] = m.Acquire(down_channels[l], l);
    conv(block.conv1, m.pooled[l].view(), m.down_conv1[l].view());
    release_if_inference(m.pooled[l]);
    conv(block.conv2, m.down_conv1[l].view(), skip_slot(l));
    release_if_inference(m.down_conv1[l]);
  }
  // Up blocks.
  for (int i = 0; i + 1 < levels; ++i) {
    auto& block = m.up[i];
    const int level = levels - 2 - i;
    const int in = arch_.UpIn(i), cat = in + arch_.UpSkip(i);
    Tensor<T>& up_in = i == 0 ? m.bottleneck : m.up_out[i - 1];
    m.up_bn[i] = m.Acquire(in, level + 1);
    batchnorm(block.bn, up_in.view(), m.up_bn[i].view());
    release_if_inference(up_in);
    ConvTranspose2x2Forward(ctx_,
                            m.up_bn[i].view(),
                            m.PackedForward(block.up_conv),
                            m.Bias(block.up_conv),
                            m.concat[i].Channels(0, in));
    if (training)
      scratch_needed = std::max(
          scratch_needed, ConvTranspose2x2BackwardWeightsScratchCount(ctx_, m.up_bn[i].view(), in));
    release_if_inference(m.up_bn[i]);
    m.up_conv1[i] = m.Acquire(cat, level);
    conv(block.conv1, m.concat[i].view(), m.up_conv1[i].view());
    release_if_inference(m.concat[i]);
    m.up_out[i] = m.Acquire(arch_.UpOut(i), level);
    conv(block.conv2, m.up_conv1[i].view(), m.up_out[i].view());
    release_if_inference(m.up_conv1[i]);
  }
  const Tensor<T>& raw = m.up_out[levels - 2];
  if (training) {
    m.output = m.Acquire(arch_.out_channels(), 0);
    ClampForward(ctx_, raw.view(), m.output.view(), arch_.min_output, arch_.max_output);
    if (m.scratch.size() < scratch_needed)
      m.scratch = DeviceArray<T>(ctx_.rt().context(), scratch_needed);
    m.have_training_forward = true;
  } else {
    m.output = raw;
    ClampForward(ctx_, raw.view(), raw.view(), arch_.min_output, arch_.max_output);
  }
  m.peak = std::max(m.peak, memory().total());
  return m.output.view();
}

template <typename T>
std::vector<T> UNetEngine<T>::Run(const std::vector<T>& nchw, int n, int h, int w, bool training) {
  Impl& m = *impl_;
  m.UploadInput(ctx_, arch_, nchw, n, h, w, "UNetEngine::Run");
  Forward(m.input.view(), training);
  return m.output.Download(ctx_.queue());
}

template <typename T>
std::vector<T> UNetEngine<T>::DownloadOutput() {
  if (impl_->output.n() == 0) throw InvalidArgument("UNetEngine::DownloadOutput: no Forward yet");
  return impl_->output.Download(ctx_.queue());
}

// The members of this file for the engine's two element types.
#define NESS_UNET_FORWARD(T)                                                              \
  template TensorView UNetEngine<T>::Forward(const TensorView&, bool);                    \
  template std::vector<T> UNetEngine<T>::Run(const std::vector<T>&, int, int, int, bool); \
  template std::vector<T> UNetEngine<T>::DownloadOutput();
NESS_UNET_FORWARD(float)
NESS_UNET_FORWARD(double)
#undef NESS_UNET_FORWARD

}  // namespace ness::host::nn

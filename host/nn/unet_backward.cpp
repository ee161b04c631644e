// SPDX-License-Identifier: MIT
// The U-Net engine's backward pass: from the gradient of the clamped output through every layer
// of the last training Forward, last layer first, into the gradient array; each activation and
// activation gradient goes back to the pool as soon as it is dead.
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
void UNetEngine<T>::Backward(const TensorView& d_output) {
  Impl& m = *impl_;
  if (!m.have_training_forward)
    throw InvalidArgument("UNetEngine::Backward: needs a training Forward first");
  const int levels = arch_.levels();
  if (d_output.n != m.batch || d_output.c != arch_.out_channels() || d_output.h != m.height ||
      d_output.w != m.width || d_output.real != RealOf<T>())
    throw InvalidArgument("UNetEngine::Backward: d_output " + d_output.ShapeString() +
                          " does not match the forward output " + m.output.view().ShapeString());
  const auto& down_channels = arch_.down_channels;
  BatchNormOptions bn_options;
  bn_options.relu = true;

  // Weight gradients of a conv3x3 layer, then (dx given) the gradient w.r.t. its input.
  auto conv_back = [&](const ConvLayer& c,
                       const TensorView& x,
                       const TensorView& dy,
                       const TensorView* dx) {
    Conv3x3BackwardWeights(
        ctx_, x, dy, m.Gradients(c, Conv3x3BackwardWeightsScratchCount(ctx_, x, c.out_channels)));
    if (dx) Conv3x3BackwardData(ctx_, dy, m.PackedBackward(c), *dx);
  };
  auto bn_back = [&](const BnLayer& l,
                     const TensorView& x,
                     const TensorView& dy,
                     const TensorView& dx,
                     bool accumulate) {
    BatchNormBackward(ctx_,
                      x,
                      dy,
                      m.BatchNorm(l, BatchNormScratchCount(x)),
                      dx,
                      bn_options,
                      accumulate,
                      m.Gather(ctx_));
  };

  // Through the clamp.
  Tensor<T> d_out = m.Acquire(arch_.out_channels(), 0);
  ClampBackward(ctx_,
                m.up_out[levels - 2].view(),
                d_output,
                d_out.view(),
                arch_.min_output,
                arch_.max_output);
  m.pool.Release(m.output);
  std::vector<Tensor<T>> d_concat(levels - 1);
  Tensor<T> d_bottleneck;
  // Up blocks, last first.
  for (int i = levels - 2; i >= 0; --i) {
    const auto& block = m.up[i];
    const int level = levels - 2 - i;
    const int in = arch_.UpIn(i), cat = in + arch_.UpSkip(i);
    Tensor<T> d_conv1 = m.Acquire(cat, level);
    const TensorView d_conv1_view = d_conv1.view();
    conv_back(block.conv2, m.up_conv1[i].view(), d_out.view(), &d_conv1_view);
    m.pool.Release(d_out);
    m.pool.Release(m.up_out[i]);
    m.pool.Release(m.up_conv1[i]);
    d_concat[i] = m.Acquire(cat, level);
    const TensorView d_concat_view = d_concat[i].view();
    conv_back(block.conv1, m.concat[i].view(), d_conv1.view(), &d_concat_view);
    m.pool.Release(d_conv1);
    const TensorView d_up = d_concat[i].Channels(0, in);
    const TensorView up_bn = m.up_bn[i].view();
    ConvTranspose2x2BackwardWeights(
        ctx_,
        up_bn,
        d_up,
        m.Gradients(block.up_conv, ConvTranspose2x2BackwardWeightsScratchCount(ctx_, up_bn, in)));
    Tensor<T> d_up_bn = m.Acquire(in, level + 1);
    ConvTranspose2x2BackwardData(ctx_, d_up, m.PackedBackward(block.up_conv), d_up_bn.view());
    m.pool.Release(m.up_bn[i]);
    const Tensor<T>& up_in = i == 0 ? m.bottleneck : m.up_out[i - 1];
    bn_back(block.bn, up_in.view(), d_up_bn.view(), d_up_bn.view(), false);  // in place
    if (i == 0)
      d_bottleneck = d_up_bn;
    else
      d_out = d_up_bn;  // gradient w.r.t. up_out[i-1], consumed by up block i-1
  }
  // Down blocks, deepest first. d_skip(l) is the gradient w.r.t. the output of down block l,
  // skip_view(l) that output.
  auto d_skip = [&](int l) -> TensorView {
    if (l == levels - 1) return d_bottleneck.view();
    const int i = levels - 2 - l;
    return d_concat[i].Channels(arch_.UpIn(i), down_channels[l]);
  };
  auto skip_view = [&](int l) -> TensorView {
    if (l == levels - 1) return m.bottleneck.view();
    const int i = levels - 2 - l;
    return m.concat[i].Channels(arch_.UpIn(i), down_channels[l]);
  };
  auto release_skip = [&](int l) {
    if (l == levels - 1) {
      m.pool.Release(d_bottleneck);
      m.pool.Release(m.bottleneck);
    } else {
      m.pool.Release(d_concat[levels - 2 - l]);
      m.pool.Release(m.concat[levels - 2 - l]);
    }
  };
  for (int l = levels - 1; l >= 1; --l) {
    const auto& block = m.down[l];
    Tensor<T> d_conv1 = m.Acquire(down_channels[l], l);
    const TensorView d_conv1_view = d_conv1.view();
    conv_back(block.conv2, m.down_conv1[l].view(), d_skip(l), &d_conv1_view);
    release_skip(l);
    m.pool.Release(m.down_conv1[l]);
    Tensor<T> d_pooled = m.Acquire(down_channels[l - 1], l);
    const TensorView d_pooled_view = d_pooled.view();
    conv_back(block.conv1, m.pooled[l].view(), d_conv1.view(), &d_pooled_view);
    m.pool.Release(d_conv1);
    m.pool.Release(m.pooled[l]);
    Tensor<T> d_bn_out = m.Acquire(down_channels[l - 1], l - 1);
    MaxPool2x2Backward(ctx_, d_pooled.view(), m.Argmax(l), d_bn_out.view());
    m.pool.Release(d_pooled);
    // The skip gradient already holds the up path's part: accumulate the down path's.
    bn_back(block.bn, skip_view(l - 1), d_bn_out.view(), d_skip(l - 1), true);
    m.pool.Release(d_bn_out);
  }
  Tensor<T> d_first_conv = m.Acquire(down_channels[0], 0);
  const TensorView d_first_conv_view = d_first_conv.view();
  conv_back(m.down[0].conv2, m.first_conv.view(), d_skip(0), &d_first_conv_view);
  release_skip(0);
  conv_back(m.down[0].conv1, m.input_view, d_first_conv.view(), nullptr);
  m.pool.Release(d_first_conv);
  m.pool.Release(m.first_conv);
  m.have_training_forward = false;
  m.peak = std::max(m.peak, memory().total());
}

// The members of this file for the engine's two element types.
#define NESS_UNET_BACKWARD(T) template void UNetEngine<T>::Backward(const TensorView&);
NESS_UNET_BACKWARD(float)
NESS_UNET_BACKWARD(double)
#undef NESS_UNET_BACKWARD

}  // namespace ness::host::nn

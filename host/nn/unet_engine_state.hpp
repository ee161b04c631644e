// SPDX-License-Identifier: MIT
// The U-Net engine's private state, shared by its source files (unet_engine.cpp, unet_weights.cpp,
// unet_forward.cpp, unet_backward.cpp, unet_training.cpp): where each layer's tensors lie in the
// device arrays, the arrays themselves and the activations of the last Forward.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ness/error.hpp"

#include "host/cl/opencl.hpp"
#include "host/launch/nn/batchnorm.hpp"
#include "host/nn/collective.hpp"
#include "host/nn/unet.hpp"

namespace ness::host::nn::unet_internal {

// A 3x3 convolution or a 2x2 transposed convolution: offsets of its weight and bias in the
// parameter array (canonical layouts; the gradient array has the same layout) and of its
// packed copies.
struct ConvLayer {
  int in_channels = 0, out_channels = 0;
  bool transposed = false;
  size_t weight = 0, bias = 0;
  size_t weight_count = 0;
  size_t packed_forward = 0, packed_forward_count = 0;
  size_t packed_backward = 0, packed_backward_count = 0;
};

// A BatchNorm layer: gamma and beta in the parameter array, the running statistics in the
// statistics array, the saved [mean, invstd] of the training forward, num_batches_tracked.
struct BnLayer {
  int channels = 0;
  size_t gamma = 0, beta = 0;
  size_t running_mean = 0, running_var = 0;
  size_t saved = 0;  // 2*channels values in the saved array
  int64_t batches_tracked = 0;
};

// Down block 0 has no BatchNorm (has_bn false); see UNetArch for the block structure.
struct DownBlock {
  bool has_bn = false;
  BnLayer bn;
  ConvLayer conv1, conv2;
};

struct UpBlock {
  BnLayer bn;
  ConvLayer up_conv;  // the transposed convolution
  ConvLayer conv1, conv2;
};

// Where one named tensor of ParamSpecs lives.
struct Slot {
  enum Array { kParams, kStats, kCount } array;
  size_t offset;
  size_t count;
  BnLayer* bn;  // for kCount: the layer whose batches_tracked it is
};

}  // namespace ness::host::nn::unet_internal

namespace ness::host::nn {

template <typename T>
struct UNetEngine<T>::Impl {
  using ConvLayer = unet_internal::ConvLayer;
  using BnLayer = unet_internal::BnLayer;

  explicit Impl(Runtime& rt) : pool(rt.context(), rt.queue()) {}

  TensorPool<T> pool;
  std::vector<ParamSpec> specs;  // ParamSpecs(arch), the order of slots and of the arrays
  std::vector<unet_internal::DownBlock> down;
  std::vector<unet_internal::UpBlock> up;
  std::map<std::string, unet_internal::Slot> slots;
  size_t param_count = 0, stats_count = 0, saved_count = 0;
  size_t packed_forward_count = 0, packed_backward_count = 0;
  DeviceArray<T> params, grads, adam_m, adam_v, stats, packed_forward, packed_backward, saved;
  DeviceArray<T> scratch;  // reduction partials of the launchers (grows to the largest need)
  DeviceArray<T> keypoints, targets, mask, values, dvalues, loss;
  std::vector<DeviceBuffer<cl_uchar>> argmax;  // per down block l >= 1
  Tensor<T> input;                             // owned input of Run / TrainStep
  Collective* collective = nullptr;            // data-parallel ranks (SetCollective), or none
  DeviceArray<T> gathered;                     // every rank's BatchNorm row partials

  // Activations of the last Forward (training keeps all of them), by block: down block 0's
  // first convolution; per down block l >= 1 the pooled input and the first convolution's
  // output; the bottleneck (output of the last down block); per up block the BN+ReLU output
  // (input of the transposed convolution), the concatenation [up, skip], the first
  // convolution's output and the block's output; the clamped output.
  TensorView input_view;
  Tensor<T> first_conv, bottleneck, output;
  std::vector<Tensor<T>> pooled, down_conv1;
  std::vector<Tensor<T>> up_bn, concat, up_conv1, up_out;
  bool have_training_forward = false;
  int batch = 0, height = 0, width = 0;
  size_t peak = 0;

  SpanView Param(size_t offset, size_t count) const { return params.Span(offset, count); }
  SpanView Grad(size_t offset, size_t count) const { return grads.Span(offset, count); }
  SpanView Bias(const ConvLayer& c) const { return Param(c.bias, c.out_channels); }
  SpanView PackedForward(const ConvLayer& c) const {
    return packed_forward.Span(c.packed_forward, c.packed_forward_count);
  }
  SpanView PackedBackward(const ConvLayer& c) const {
    return packed_backward.Span(c.packed_backward, c.packed_backward_count);
  }
  // The layer's gradients and the first scratch_count elements of the scratch array.
  WeightGradients Gradients(const ConvLayer& c, size_t scratch_count) const {
    return {Grad(c.weight, c.weight_count),
            Grad(c.bias, c.out_channels),
            scratch.Span(0, scratch_count)};
  }
  // The layer's spans for the BatchNorm launchers, with the first scratch_count elements of
  // the scratch array.
  BatchNormSpans BatchNorm(const BnLayer& l, size_t scratch_count) const {
    BatchNormSpans bn;
    bn.gamma = Param(l.gamma, l.channels);
    bn.beta = Param(l.beta, l.channels);
    bn.running_mean = stats.Span(l.running_mean, l.channels);
    bn.running_var = stats.Span(l.running_var, l.channels);
    bn.saved = saved.Span(l.saved, 2 * size_t(l.channels));
    if (scratch_count > 0) bn.scratch = scratch.Span(0, scratch_count);
    bn.dgamma = Grad(l.gamma, l.channels);
    bn.dbeta = Grad(l.beta, l.channels);
    return bn;
  }
  SpanView Argmax(int level) const {
    return SpanView{argmax[level].buffer(), 0, argmax[level].size(), RealOf<T>()};
  }
  // Checks nchw against (n, in_channels, h, w) (InvalidArgument naming `where`) and uploads it
  // into the owned input tensor, reallocated when the size changes.
  void UploadInput(NnContext& ctx,
                   const UNetArch& arch,
                   const std::vector<T>& nchw,
                   int n,
                   int h,
                   int w,
                   const char* where) {
    if (nchw.size() != size_t(n) * arch.in_channels * h * w)
      throw InvalidArgument(std::string(where) + ": input size does not match N*C*H*W");
    if (input.n() != n || input.h() != h || input.w() != w)
      input = Tensor<T>(ctx.rt().context(), ctx.queue(), n, arch.in_channels, h, w);
    input.Upload(ctx.queue(), nchw);
  }
  // The BatchNorm exchange of a data-parallel run (empty without a collective): downloads this
  // rank's row partials, gathers every rank's in rank order and uploads them.
  BatchNormGather Gather(NnContext& ctx) {
    if (!collective) return {};
    return [this, &ctx](const SpanView& local, size_t per_image, int* images) {
      std::vector<T> mine(local.count);
      NESS_CL_CHECK(ctx.queue().enqueueReadBuffer(local.buffer,
                                                  CL_TRUE,
                                                  local.offset * sizeof(T),
                                                  local.count * sizeof(T),
                                                  mine.data()),
                    "clEnqueueReadBuffer",
                    "BatchNorm partials");
      const std::vector<T> all = GatherValues(*collective, mine.data(), mine.size());
      if (per_image == 0 || all.size() % per_image != 0)
        throw CollectiveError("UNetEngine: the ranks' BatchNorm partials are of different shapes");
      *images = static_cast<int>(all.size() / per_image);
      if (gathered.size() < all.size()) gathered = DeviceArray<T>(ctx.rt().context(), all.size());
      gathered.buffer().Write(ctx.queue(), all);
      return gathered.Span(0, all.size());
    };
  }
  // A pooled tensor of `channels` at `level` (resolution 1/2^level) for the current batch.
  Tensor<T> Acquire(int channels, int level) {
    return pool.Acquire(batch, channels, height >> level, width >> level);
  }
};

}  // namespace ness::host::nn

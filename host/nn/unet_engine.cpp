// SPDX-License-Identifier: MIT
// The U-Net engine's construction: the parameter layout, laid out from the one parameter table
// of unet_arch.cpp (ParamSpecs), the device arrays, repacking of the kernel weight copies,
// memory accounting and release of the activations.
#include <algorithm>

#include "ness/error.hpp"

#include "host/launch/nn/conv3x3.hpp"
#include "host/launch/nn/conv_transpose2x2.hpp"
#include "host/nn/unet_engine_state.hpp"

namespace ness::host::nn {
namespace {

using unet_internal::BnLayer;
using unet_internal::ConvLayer;
using unet_internal::Slot;

int64_t Elements(const ParamSpec& spec) {
  int64_t count = 1;
  for (int64_t d : spec.shape) count *= d;
  return count;
}

// Takes the tensors of ParamSpecs one layer at a time, in the table's order, and gives each
// its place in the parameter, statistics, saved and packed arrays (in that same order).
class LayoutBuilder {
 public:
  LayoutBuilder(const std::vector<ParamSpec>& specs, std::map<std::string, Slot>* slots)
      : specs_(specs), slots_(slots) {}

  // A conv3x3 (weight [out, in, 3, 3]) or, transposed, a convT 2x2 (weight [in, out, 2, 2]).
  ConvLayer Conv(bool transposed) {
    const ParamSpec& weight = Take(transposed ? ParamKind::kConvTWeight : ParamKind::kConvWeight);
    ConvLayer c;
    c.transposed = transposed;
    c.in_channels = static_cast<int>(weight.shape[transposed ? 0 : 1]);
    c.out_channels = static_cast<int>(weight.shape[transposed ? 1 : 0]);
    c.weight = Place(weight, Slot::kParams, &params_);
    c.weight_count = size_t(Elements(weight));
    c.bias = Place(
        Take(transposed ? ParamKind::kConvTBias : ParamKind::kConvBias), Slot::kParams, &params_);
    const int in = c.in_channels, out = c.out_channels;
    c.packed_forward_count = transposed ? ConvTranspose2x2PackedForwardCount(in, out)
                                        : Conv3x3PackedForwardCount(in, out);
    c.packed_backward_count = transposed ? ConvTranspose2x2PackedBackwardCount(in, out)
                                         : Conv3x3PackedBackwardCount(in, out);
    c.packed_forward = packed_forward_;
    packed_forward_ += c.packed_forward_count;
    c.packed_backward = packed_backward_;
    packed_backward_ += c.packed_backward_count;
    return c;
  }

  // Fills *bn (which must stay where it is: its num_batches_tracked slot points to it).
  void BatchNorm(BnLayer* bn) {
    const ParamSpec& gamma = Take(ParamKind::kBnWeight);
    bn->channels = static_cast<int>(gamma.shape[0]);
    bn->gamma = Place(gamma, Slot::kParams, &params_);
    bn->beta = Place(Take(ParamKind::kBnBias), Slot::kParams, &params_);
    bn->running_mean = Place(Take(ParamKind::kBnMean), Slot::kStats, &stats_);
    bn->running_var = Place(Take(ParamKind::kBnVar), Slot::kStats, &stats_);
    (*slots_)[Take(ParamKind::kBnCount).name] = {Slot::kCount, 0, 1, bn};
    bn->saved = saved_;
    saved_ += 2 * size_t(bn->channels);
  }

  // Throws unless every tensor of the table has been placed.
  void Finish() const {
    if (next_ != specs_.size())
      throw InvalidArgument("UNetEngine: the layers do not use every tensor of ParamSpecs");
  }
  size_t params() const { return params_; }
  size_t stats() const { return stats_; }
  size_t saved() const { return saved_; }
  size_t packed_forward() const { return packed_forward_; }
  size_t packed_backward() const { return packed_backward_; }

 private:
  const ParamSpec& Take(ParamKind kind) {
    if (next_ >= specs_.size() || specs_[next_].kind != kind)
      throw InvalidArgument("UNetEngine: the layers do not follow the order of ParamSpecs");
    return specs_[next_++];
  }
  size_t Place(const ParamSpec& spec, Slot::Array array, size_t* end) {
    const size_t offset = *end;
    const size_t count = size_t(Elements(spec));
    (*slots_)[spec.name] = {array, offset, count, nullptr};
    *end += count;
    return offset;
  }

  const std::vector<ParamSpec>& specs_;
  std::map<std::string, Slot>* slots_;
  size_t next_ = 0;
  size_t params_ = 0, stats_ = 0, saved_ = 0, packed_forward_ = 0, packed_backward_ = 0;
};

}  // namespace

template <typename T>
UNetEngine<T>::UNetEngine(Runtime& rt, const UNetArch& arch, uint64_t seed, KernelTimer* timer)
    : arch_(arch), ctx_(rt, timer), impl_(std::make_unique<Impl>(rt)) {
  std::string error;
  if (!arch.Check(&error)) throw InvalidArgument(error);
  for (int i = 0; i + 1 < arch.levels(); ++i) {
    if (arch.UpIn(i) % kChannelBlock != 0)
      throw InvalidArgument("UNetEngine: up block " + std::to_string(i) + " input width " +
                            std::to_string(arch.UpIn(i)) +
                            " is not a multiple of 16 (needed to concatenate by channel slices)");
  }
  Impl& m = *impl_;
  m.specs = ParamSpecs(arch);
  // The blocks in the order of the table (docs/algorithm.md section 6, UNetArch).
  LayoutBuilder layout(m.specs, &m.slots);
  m.down.resize(arch.levels());
  for (int l = 0; l < arch.levels(); ++l) {
    m.down[l].has_bn = l > 0;
    if (l > 0) layout.BatchNorm(&m.down[l].bn);
    m.down[l].conv1 = layout.Conv(false);
    m.down[l].conv2 = layout.Conv(false);
  }
  m.up.resize(arch.levels() - 1);
  for (auto& block : m.up) {
    layout.BatchNorm(&block.bn);
    block.up_conv = layout.Conv(true);
    block.conv1 = layout.Conv(false);
    block.conv2 = layout.Conv(false);
  }
  layout.Finish();
  m.param_count = layout.params();
  m.stats_count = layout.stats();
  m.saved_count = layout.saved();
  m.packed_forward_count = layout.packed_forward();
  m.packed_backward_count = layout.packed_backward();
  const cl::Context& cx = rt.context();
  m.params = DeviceArray<T>(cx, m.param_count);
  m.grads = DeviceArray<T>(cx, m.param_count);
  m.adam_m = DeviceArray<T>(cx, m.param_count);
  m.adam_v = DeviceArray<T>(cx, m.param_count);
  m.stats = DeviceArray<T>(cx, m.stats_count);
  m.packed_forward = DeviceArray<T>(cx, m.packed_forward_count);
  m.packed_backward = DeviceArray<T>(cx, m.packed_backward_count);
  m.saved = DeviceArray<T>(cx, m.saved_count);
  m.grads.buffer().Fill(rt.queue(), T(0));
  SetWeights(InitialWeights(arch, seed), "initial weights");
}

template <typename T>
UNetEngine<T>::~UNetEngine() = default;

template <typename T>
void UNetEngine<T>::Repack() {
  Impl& m = *impl_;
  auto pack = [&](const ConvLayer& c) {
    const SpanView weights = m.Param(c.weight, c.weight_count);
    const int in = c.in_channels, out = c.out_channels;
    if (c.transposed) {
      ConvTranspose2x2PackForwardWeights(ctx_, weights, in, out, m.PackedForward(c));
      ConvTranspose2x2PackBackwardWeights(ctx_, weights, in, out, m.PackedBackward(c));
    } else {
      Conv3x3PackForwardWeights(ctx_, weights, in, out, m.PackedForward(c));
      Conv3x3PackBackwardWeights(ctx_, weights, in, out, m.PackedBackward(c));
    }
  };
  for (const auto& block : m.down) {
    pack(block.conv1);
    pack(block.conv2);
  }
  for (const auto& block : m.up) {
    pack(block.up_conv);
    pack(block.conv1);
    pack(block.conv2);
  }
}

template <typename T>
UNetMemory UNetEngine<T>::memory() const {
  const Impl& m = *impl_;
  UNetMemory mem;
  mem.parameters =
      (m.params.size() + m.stats.size() + m.packed_forward.size() + m.packed_backward.size()) *
      sizeof(T);
  mem.training =
      (m.grads.size() + m.adam_m.size() + m.adam_v.size() + m.keypoints.size() + m.targets.size() +
       m.mask.size() + m.values.size() + m.dvalues.size() + m.loss.size()) *
      sizeof(T);
  mem.activations = m.pool.bytes() + m.input.elements() * sizeof(T);
  mem.scratch = (m.scratch.size() + m.saved.size()) * sizeof(T) + ctx_.scratch_bytes();
  for (const auto& a : m.argmax) mem.scratch += a.size();
  // The pool may have held more within a pass than it holds now.
  mem.peak = std::max(m.peak, mem.total() - m.pool.bytes() + m.pool.peak_bytes());
  return mem;
}

template <typename T>
void UNetEngine<T>::ReleaseActivations() {
  Impl& m = *impl_;
  m.pool.Clear();
  m.first_conv = m.bottleneck = m.output = Tensor<T>();
  for (auto* v : {&m.pooled, &m.down_conv1, &m.up_bn, &m.concat, &m.up_conv1, &m.up_out})
    v->clear();
  m.have_training_forward = false;
  m.batch = m.height = m.width = 0;
}

// The members of this file and the header's inline ones (the header declares the
// instantiations extern) for the engine's two element types.
#define NESS_UNET_ENGINE(T)                                                              \
  template UNetEngine<T>::UNetEngine(Runtime&, const UNetArch&, uint64_t, KernelTimer*); \
  template UNetEngine<T>::~UNetEngine();                                                 \
  template void UNetEngine<T>::Repack();                                                 \
  template UNetMemory UNetEngine<T>::memory() const;                                     \
  template void UNetEngine<T>::ReleaseActivations();                                     \
  template const UNetArch& UNetEngine<T>::arch() const;                                  \
  template NnContext& UNetEngine<T>::context();                                          \
  template long long UNetEngine<T>::adam_steps() const;
NESS_UNET_ENGINE(float)
NESS_UNET_ENGINE(double)
#undef NESS_UNET_ENGINE

}  // namespace ness::host::nn

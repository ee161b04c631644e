// SPDX-License-Identifier: MIT
// The U-Net engine's weight I/O: named tensors in and out (SetWeights, GetWeights,
// GetGradients, through the slots of the parameter table), the parameter array and the Adam
// state of training checkpoints.
#include "ness/error.hpp"

#include "host/nn/unet_engine_state.hpp"

namespace ness::host::nn {
namespace {

using unet_internal::Slot;

template <typename T>
std::vector<float> ToFloat(const std::vector<T>& v, size_t offset, size_t count) {
  std::vector<float> out(count);
  for (size_t i = 0; i < count; ++i) out[i] = static_cast<float>(v[offset + i]);
  return out;
}

}  // namespace

template <typename T>
void UNetEngine<T>::SetWeights(const TensorFile& weights, const std::string& source) {
  ValidateWeights(arch_, weights, source);
  Impl& m = *impl_;
  std::vector<T> params(m.param_count), stats(m.stats_count);
  for (auto& [name, slot] : m.slots) {
    const HostTensor& t = weights.tensors.at(name);
    if (slot.array == Slot::kCount) {
      slot.bn->batches_tracked = t.i64.at(0);
      continue;
    }
    std::vector<T>& dst = slot.array == Slot::kParams ? params : stats;
    for (size_t i = 0; i < slot.count; ++i) dst[slot.offset + i] = static_cast<T>(t.f32[i]);
  }
  cl::CommandQueue& q = ctx_.queue();
  m.params.buffer().Write(q, params);
  m.stats.buffer().Write(q, stats);
  // A new set of weights restarts the optimiser.
  m.adam_m.buffer().Fill(q, T(0));
  m.adam_v.buffer().Fill(q, T(0));
  adam_steps_ = 0;
  Repack();
}

template <typename T>
TensorFile UNetEngine<T>::GetWeights() {
  Impl& m = *impl_;
  cl::CommandQueue& q = ctx_.queue();
  const std::vector<T> params = m.params.buffer().ToHost(q);
  const std::vector<T> stats = m.stats.buffer().ToHost(q);
  TensorFile file;
  for (const auto& spec : m.specs) {
    const Slot& slot = m.slots.at(spec.name);
    if (slot.array == Slot::kCount) {
      file.tensors[spec.name] = HostTensor::I64({}, {slot.bn->batches_tracked});
    } else {
      file.tensors[spec.name] = HostTensor::F32(
          spec.shape,
          ToFloat(slot.array == Slot::kParams ? params : stats, slot.offset, slot.count));
    }
  }
  file.metadata["ness.arch"] = arch_.ToString();
  return file;
}

template <typename T>
TensorFile UNetEngine<T>::GetGradients() {
  Impl& m = *impl_;
  const std::vector<T> grads = m.grads.buffer().ToHost(ctx_.queue());
  TensorFile file;
  for (const auto& spec : m.specs) {
    if (!spec.trainable()) continue;
    const Slot& slot = m.slots.at(spec.name);
    file.tensors[spec.name] = HostTensor::F32(spec.shape, ToFloat(grads, slot.offset, slot.count));
  }
  return file;
}

template <typename T>
size_t UNetEngine<T>::ParameterOffset(const std::string& name) const {
  auto it = impl_->slots.find(name);
  if (it == impl_->slots.end() || it->second.array != Slot::kParams)
    throw InvalidArgument("UNetEngine::ParameterOffset: '" + name + "' is not a trainable tensor");
  return it->second.offset;
}

template <typename T>
std::vector<T> UNetEngine<T>::GetParameterArray() {
  return impl_->params.buffer().ToHost(ctx_.queue());
}

template <typename T>
void UNetEngine<T>::SetParameterArray(const std::vector<T>& values) {
  if (values.size() != impl_->param_count)
    throw InvalidArgument("UNetEngine::SetParameterArray: " + std::to_string(values.size()) +
                          " values, expected " + std::to_string(impl_->param_count));
  impl_->params.buffer().Write(ctx_.queue(), values);
  Repack();
}

template <typename T>
void UNetEngine<T>::GetAdamState(std::vector<T>* m, std::vector<T>* v) {
  if (m) *m = impl_->adam_m.buffer().ToHost(ctx_.queue());
  if (v) *v = impl_->adam_v.buffer().ToHost(ctx_.queue());
}

template <typename T>
void UNetEngine<T>::SetAdamState(const std::vector<T>& m, const std::vector<T>& v, long long step) {
  const size_t count = impl_->param_count;
  if (m.size() != count || v.size() != count || step < 0)
    throw InvalidArgument("UNetEngine::SetAdamState: " + std::to_string(m.size()) + " / " +
                          std::to_string(v.size()) + " moment values and step " +
                          std::to_string(step) + ", expected " + std::to_string(count) +
                          " each and step >= 0");
  impl_->adam_m.buffer().Write(ctx_.queue(), m);
  impl_->adam_v.buffer().Write(ctx_.queue(), v);
  adam_steps_ = step;
}

// The members of this file for the engine's two element types.
#define NESS_UNET_WEIGHTS(T)                                                      \
  template void UNetEngine<T>::SetWeights(const TensorFile&, const std::string&); \
  template TensorFile UNetEngine<T>::GetWeights();                                \
  template TensorFile UNetEngine<T>::GetGradients();                              \
  template size_t UNetEngine<T>::ParameterOffset(const std::string&) const;       \
  template std::vector<T> UNetEngine<T>::GetParameterArray();                     \
  template void UNetEngine<T>::SetParameterArray(const std::vector<T>&);          \
  template void UNetEngine<T>::GetAdamState(std::vector<T>*, std::vector<T>*);    \
  template void UNetEngine<T>::SetAdamState(                                      \
      const std::vector<T>&, const std::vector<T>&, long long);
NESS_UNET_WEIGHTS(float)
NESS_UNET_WEIGHTS(double)
#undef NESS_UNET_WEIGHTS

}  // namespace ness::host::nn

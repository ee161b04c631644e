// SPDX-License-Identifier: MIT
// The U-Net graph on the nn launchers: parameter layout, forward (inference / training),
// backward with activation lifetimes managed through the TensorPool, loss and Adam.
#include "host/nn/unet.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "ness/error.hpp"

#include "host/launch/nn/batchnorm.hpp"
#include "host/launch/nn/conv3x3.hpp"
#include "host/launch/nn/conv_transpose2x2.hpp"
#include "host/launch/nn/elementwise.hpp"
#include "host/launch/nn/loss.hpp"
#include "host/launch/nn/maxpool.hpp"
#include "host/launch/nn/sampling.hpp"

namespace ness::host::nn {
namespace {

struct ConvLayer {
  int in = 0, out = 0;
  bool transposed = false;
  size_t w = 0, b = 0;    // offsets in params / grads (canonical layouts)
  size_t pf = 0, pb = 0;  // offsets in packed_f / packed_b
  size_t weight_count() const { return size_t(in) * out * (transposed ? 4 : 9); }
};

struct BnLayer {
  int c = 0;
  size_t gamma = 0, beta = 0;  // in params / grads
  size_t mean = 0, var = 0;    // in stats
  size_t saved = 0;            // 2*c values in saved
  int64_t batches = 0;         // num_batches_tracked
};

struct DownBlock {
  bool has_bn = false;
  BnLayer bn;
  ConvLayer c1, c2;
};

struct UpBlock {
  BnLayer bn;
  ConvLayer t, c1, c2;
};

// Where one named tensor lives.
struct Slot {
  enum Array { kParams, kStats, kCount } array;
  size_t offset;
  size_t count;
  BnLayer* bn;  // for kCount
};

}  // namespace

template <typename T>
struct UNetEngine<T>::Impl {
  Impl(Runtime& rt) : pool(rt.context(), rt.queue()) {}

  TensorPool<T> pool;
  std::vector<DownBlock> down;
  std::vector<UpBlock> up;
  std::map<std::string, Slot> slots;
  size_t n_params = 0, n_stats = 0, n_pf = 0, n_pb = 0, n_saved = 0;
  DeviceArray<T> params, grads, adam_m, adam_v, stats, packed_f, packed_b, saved, scratch;
  DeviceArray<T> keypoints, targets, mask, values, dvalues, loss;
  std::vector<DeviceBuffer<cl_uchar>> argmax;  // per down block l >= 1
  Tensor<T> input;                             // owned input of Run / TrainStep

  // Activations of the last Forward (training keeps all of them).
  TensorView x_in;
  Tensor<T> c00, bottleneck, y;
  std::vector<Tensor<T>> cat, p, a, ru, b, out;
  bool have_training_forward = false;
  int n = 0, h = 0, w = 0;
  size_t peak = 0;

  SpanView P(size_t off, size_t count) const { return params.Span(off, count); }
  SpanView G(size_t off, size_t count) const { return grads.Span(off, count); }
  SpanView Argmax(int l) const {
    return SpanView{argmax[l].buffer(), 0, argmax[l].size(), RealOf<T>()};
  }
};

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
  auto conv = [&](int in, int out, bool transposed) {
    ConvLayer c;
    c.in = in;
    c.out = out;
    c.transposed = transposed;
    c.w = m.n_params;
    m.n_params += c.weight_count();
    c.b = m.n_params;
    m.n_params += out;
    c.pf = m.n_pf;
    m.n_pf += transposed ? ConvTranspose2x2PackedForwardCount(in, out)
                         : Conv3x3PackedForwardCount(in, out);
    c.pb = m.n_pb;
    m.n_pb += transposed ? ConvTranspose2x2PackedBackwardCount(in, out)
                         : Conv3x3PackedBackwardCount(in, out);
    return c;
  };
  auto bn = [&](int c) {
    BnLayer l;
    l.c = c;
    l.gamma = m.n_params;
    l.beta = m.n_params + c;
    m.n_params += 2 * size_t(c);
    l.mean = m.n_stats;
    l.var = m.n_stats + c;
    m.n_stats += 2 * size_t(c);
    l.saved = m.n_saved;
    m.n_saved += 2 * size_t(c);
    return l;
  };
  const auto& d = arch.down_channels;
  m.down.resize(arch.levels());
  m.down[0].c1 = conv(arch.in_channels, d[0], false);
  m.down[0].c2 = conv(d[0], d[0], false);
  for (int l = 1; l < arch.levels(); ++l) {
    m.down[l].has_bn = true;
    m.down[l].bn = bn(d[l - 1]);
    m.down[l].c1 = conv(d[l - 1], d[l], false);
    m.down[l].c2 = conv(d[l], d[l], false);
  }
  m.up.resize(arch.levels() - 1);
  for (int i = 0; i + 1 < arch.levels(); ++i) {
    const int in = arch.UpIn(i), cat = in + arch.UpSkip(i);
    m.up[i].bn = bn(in);
    m.up[i].t = conv(in, in, true);
    m.up[i].c1 = conv(cat, cat, false);
    m.up[i].c2 = conv(cat, arch.UpOut(i), false);
  }
  // Names -> slots, in the order of ParamSpecs (which follows the same block structure).
  auto add_conv = [&](const std::string& prefix, const ConvLayer& c) {
    m.slots[prefix + ".weight"] = {Slot::kParams, c.w, c.weight_count(), nullptr};
    m.slots[prefix + ".bias"] = {Slot::kParams, c.b, size_t(c.out), nullptr};
  };
  auto add_bn = [&](const std::string& prefix, BnLayer& l) {
    m.slots[prefix + ".weight"] = {Slot::kParams, l.gamma, size_t(l.c), nullptr};
    m.slots[prefix + ".bias"] = {Slot::kParams, l.beta, size_t(l.c), nullptr};
    m.slots[prefix + ".running_mean"] = {Slot::kStats, l.mean, size_t(l.c), nullptr};
    m.slots[prefix + ".running_var"] = {Slot::kStats, l.var, size_t(l.c), nullptr};
    m.slots[prefix + ".num_batches_tracked"] = {Slot::kCount, 0, 1, &l};
  };
  add_conv("unet.down_layers.0.0.0", m.down[0].c1);
  add_conv("unet.down_layers.0.1.0", m.down[0].c2);
  for (int l = 1; l < arch.levels(); ++l) {
    const std::string p = "unet.down_layers." + std::to_string(l);
    add_bn(p + ".0", m.down[l].bn);
    add_conv(p + ".3.0", m.down[l].c1);
    add_conv(p + ".4.0", m.down[l].c2);
  }
  for (int i = 0; i + 1 < arch.levels(); ++i) {
    const std::string p = "unet.up_layers." + std::to_string(i);
    add_bn(p + ".up_conv.0", m.up[i].bn);
    add_conv(p + ".up_conv.2", m.up[i].t);
    add_conv(p + ".conv.0.0", m.up[i].c1);
    add_conv(p + ".conv.1.0", m.up[i].c2);
  }
  if (m.slots.size() != ParamSpecs(arch).size())
    throw InvalidArgument("UNetEngine: internal parameter table does not match ParamSpecs");
  const cl::Context& cx = rt.context();
  m.params = DeviceArray<T>(cx, m.n_params);
  m.grads = DeviceArray<T>(cx, m.n_params);
  m.adam_m = DeviceArray<T>(cx, m.n_params);
  m.adam_v = DeviceArray<T>(cx, m.n_params);
  m.stats = DeviceArray<T>(cx, m.n_stats);
  m.packed_f = DeviceArray<T>(cx, m.n_pf);
  m.packed_b = DeviceArray<T>(cx, m.n_pb);
  m.saved = DeviceArray<T>(cx, m.n_saved);
  m.grads.buffer().Fill(rt.queue(), T(0));
  SetWeights(InitialWeights(arch, seed), "initial weights");
}

template <typename T>
UNetEngine<T>::~UNetEngine() = default;

template <typename T>
void UNetEngine<T>::SetWeights(const TensorFile& weights, const std::string& source) {
  ValidateWeights(arch_, weights, source);
  Impl& m = *impl_;
  std::vector<T> params(m.n_params), stats(m.n_stats);
  for (auto& [name, slot] : m.slots) {
    const HostTensor& t = weights.tensors.at(name);
    if (slot.array == Slot::kCount) {
      slot.bn->batches = t.i64.at(0);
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

namespace {
template <typename T>
std::vector<float> ToFloat(const std::vector<T>& v, size_t offset, size_t count) {
  std::vector<float> out(count);
  for (size_t i = 0; i < count; ++i) out[i] = static_cast<float>(v[offset + i]);
  return out;
}
}  // namespace

template <typename T>
TensorFile UNetEngine<T>::GetWeights() {
  Impl& m = *impl_;
  cl::CommandQueue& q = ctx_.queue();
  const std::vector<T> params = m.params.buffer().ToHost(q);
  const std::vector<T> stats = m.stats.buffer().ToHost(q);
  TensorFile file;
  for (const auto& spec : ParamSpecs(arch_)) {
    const Slot& slot = m.slots.at(spec.name);
    if (slot.array == Slot::kCount) {
      file.tensors[spec.name] = HostTensor::I64({}, {slot.bn->batches});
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
  for (const auto& spec : ParamSpecs(arch_)) {
    if (!spec.trainable()) continue;
    const Slot& slot = m.slots.at(spec.name);
    file.tensors[spec.name] = HostTensor::F32(spec.shape, ToFloat(grads, slot.offset, slot.count));
  }
  return file;
}

template <typename T>
TensorView UNetEngine<T>::Forward(const TensorView& input, bool training) {
  Impl& m = *impl_;
  const int L = arch_.levels();
  const int mult = arch_.size_multiple();
  if (input.c != arch_.in_channels || input.h % mult != 0 || input.w % mult != 0 ||
      input.real != RealOf<T>())
    throw InvalidArgument("UNetEngine::Forward: input " + input.ShapeString() + " must have " +
                          std::to_string(arch_.in_channels) + " channels, H and W multiples of " +
                          std::to_string(mult) + " and the engine's element type");
  if (training && size_t(input.n) * (input.h / mult) * (input.w / mult) < 2)
    throw InvalidArgument("UNetEngine::Forward: training needs N*H*W >= 2 at the coarsest level (" +
                          input.ShapeString() + ")");
  if (m.n != input.n || m.h != input.h || m.w != input.w) {
    // New size: drop the activations of the old one (pending kernels keep their buffers alive).
    m.pool.Clear();
    m.argmax.clear();
    m.n = input.n;
    m.h = input.h;
    m.w = input.w;
  }
  m.pool.ReleaseAll();
  m.have_training_forward = false;
  const int N = input.n;
  auto H = [&](int level) { return input.h >> level; };
  auto W = [&](int level) { return input.w >> level; };
  auto acquire = [&](int c, int level) { return m.pool.Acquire(N, c, H(level), W(level)); };
  BatchNormOptions bn_opts;
  bn_opts.relu = true;
  const auto& d = arch_.down_channels;
  size_t scratch_needed = 0;

  auto conv = [&](const ConvLayer& c, const TensorView& x, const TensorView& out) {
    Conv3x3Forward(ctx_,
                   x,
                   m.packed_f.Span(c.pf, Conv3x3PackedForwardCount(c.in, c.out)),
                   m.P(c.b, c.out),
                   out);
    if (training)
      scratch_needed = std::max(scratch_needed, Conv3x3BackwardWeightsScratchCount(ctx_, x, c.out));
  };
  auto batchnorm = [&](BnLayer& l, const TensorView& x, const TensorView& out) {
    if (training) {
      const size_t need = BatchNormScratchCount(x);
      if (m.scratch.size() < need) m.scratch = DeviceArray<T>(ctx_.rt().context(), need);
      scratch_needed = std::max(scratch_needed, need);
      BatchNormTrainForward(ctx_,
                            x,
                            m.P(l.gamma, l.c),
                            m.P(l.beta, l.c),
                            m.stats.Span(l.mean, l.c),
                            m.stats.Span(l.var, l.c),
                            m.saved.Span(l.saved, 2 * size_t(l.c)),
                            out,
                            m.scratch.Span(0, need),
                            bn_opts);
      ++l.batches;
    } else {
      BatchNormInferenceForward(ctx_,
                                x,
                                m.P(l.gamma, l.c),
                                m.P(l.beta, l.c),
                                m.stats.Span(l.mean, l.c),
                                m.stats.Span(l.var, l.c),
                                out,
                                bn_opts);
    }
  };

  m.x_in = input;
  m.cat.assign(L - 1, Tensor<T>());
  m.p.assign(L, Tensor<T>());
  m.a.assign(L, Tensor<T>());
  m.ru.assign(L - 1, Tensor<T>());
  m.b.assign(L - 1, Tensor<T>());
  m.out.assign(L - 1, Tensor<T>());
  if (m.argmax.size() != size_t(L)) m.argmax.resize(L);
  // s_l, the output of down block l: a channel slice of the concatenation of up block L-2-l, or
  // the bottleneck tensor for l = L-1.
  auto skip_slot = [&](int l) -> TensorView {
    if (l == L - 1) {
      m.bottleneck = acquire(d[l], l);
      return m.bottleneck.view();
    }
    const int i = L - 2 - l;
    m.cat[i] = acquire(arch_.UpIn(i) + arch_.UpSkip(i), l);
    return m.cat[i].Channels(arch_.UpIn(i), d[l]);
  };
  auto skip_view = [&](int l) -> TensorView {
    if (l == L - 1) return m.bottleneck.view();
    const int i = L - 2 - l;
    return m.cat[i].Channels(arch_.UpIn(i), d[l]);
  };

  // Down block 0.
  m.c00 = acquire(d[0], 0);
  conv(m.down[0].c1, input, m.c00.view());
  conv(m.down[0].c2, m.c00.view(), skip_slot(0));
  if (!training) m.pool.Release(m.c00);
  // Down blocks 1..L-1.
  for (int l = 1; l < L; ++l) {
    DownBlock& blk = m.down[l];
    Tensor<T> r = acquire(d[l - 1], l - 1);
    batchnorm(blk.bn, skip_view(l - 1), r.view());
    m.p[l] = acquire(d[l - 1], l);
    const size_t am = MaxPoolArgmaxCount(m.p[l].view());
    if (m.argmax[l].size() != am) m.argmax[l] = DeviceBuffer<cl_uchar>(ctx_.rt().context(), am);
    MaxPool2x2Forward(ctx_, r.view(), m.p[l].view(), m.Argmax(l));
    m.pool.Release(r);
    m.a[l] = acquire(d[l], l);
    conv(blk.c1, m.p[l].view(), m.a[l].view());
    if (!training) m.pool.Release(m.p[l]);
    conv(blk.c2, m.a[l].view(), skip_slot(l));
    if (!training) m.pool.Release(m.a[l]);
  }
  // Up blocks.
  for (int i = 0; i + 1 < L; ++i) {
    UpBlock& blk = m.up[i];
    const int lv = L - 2 - i;
    const int in = arch_.UpIn(i), cat = in + arch_.UpSkip(i);
    const Tensor<T>& u = i == 0 ? m.bottleneck : m.out[i - 1];
    m.ru[i] = acquire(in, lv + 1);
    batchnorm(blk.bn, u.view(), m.ru[i].view());
    if (!training) m.pool.Release(u);
    ConvTranspose2x2Forward(ctx_,
                            m.ru[i].view(),
                            m.packed_f.Span(blk.t.pf, ConvTranspose2x2PackedForwardCount(in, in)),
                            m.P(blk.t.b, in),
                            m.cat[i].Channels(0, in));
    if (training)
      scratch_needed = std::max(
          scratch_needed, ConvTranspose2x2BackwardWeightsScratchCount(ctx_, m.ru[i].view(), in));
    if (!training) m.pool.Release(m.ru[i]);
    m.b[i] = acquire(cat, lv);
    conv(blk.c1, m.cat[i].view(), m.b[i].view());
    if (!training) m.pool.Release(m.cat[i]);
    m.out[i] = acquire(arch_.UpOut(i), lv);
    conv(blk.c2, m.b[i].view(), m.out[i].view());
    if (!training) m.pool.Release(m.b[i]);
  }
  const Tensor<T>& raw = m.out[L - 2];
  if (training) {
    m.y = acquire(arch_.out_channels(), 0);
    ClampForward(ctx_, raw.view(), m.y.view(), arch_.min_output, arch_.max_output);
    if (m.scratch.size() < scratch_needed)
      m.scratch = DeviceArray<T>(ctx_.rt().context(), scratch_needed);
    m.have_training_forward = true;
  } else {
    m.y = raw;
    ClampForward(ctx_, raw.view(), raw.view(), arch_.min_output, arch_.max_output);
  }
  m.peak = std::max(m.peak, memory().total());
  return m.y.view();
}

template <typename T>
void UNetEngine<T>::Backward(const TensorView& d_output) {
  Impl& m = *impl_;
  if (!m.have_training_forward)
    throw InvalidArgument("UNetEngine::Backward: needs a training Forward first");
  const int L = arch_.levels();
  const int N = m.n;
  if (d_output.n != N || d_output.c != arch_.out_channels() || d_output.h != m.h ||
      d_output.w != m.w || d_output.real != RealOf<T>())
    throw InvalidArgument("UNetEngine::Backward: d_output " + d_output.ShapeString() +
                          " does not match the forward output " + m.y.view().ShapeString());
  auto acquire = [&](int c, int level) { return m.pool.Acquire(N, c, m.h >> level, m.w >> level); };
  const auto& d = arch_.down_channels;
  BatchNormOptions bn_opts;
  bn_opts.relu = true;
  SpanView scratch = m.scratch.span();

  auto conv_back = [&](const ConvLayer& c,
                       const TensorView& x,
                       const TensorView& dy,
                       const TensorView* dx,
                       bool accumulate) {
    Conv3x3BackwardWeights(ctx_,
                           x,
                           dy,
                           m.G(c.w, c.weight_count()),
                           m.G(c.b, c.out),
                           m.scratch.Span(0, Conv3x3BackwardWeightsScratchCount(ctx_, x, c.out)));
    if (dx)
      Conv3x3BackwardData(ctx_,
                          dy,
                          m.packed_b.Span(c.pb, Conv3x3PackedBackwardCount(c.in, c.out)),
                          *dx,
                          accumulate);
  };
  auto bn_back = [&](const BnLayer& l,
                     const TensorView& x,
                     const TensorView& dy,
                     const TensorView& dx,
                     bool accumulate) {
    BatchNormBackward(ctx_,
                      x,
                      dy,
                      m.P(l.gamma, l.c),
                      m.P(l.beta, l.c),
                      m.saved.Span(l.saved, 2 * size_t(l.c)),
                      dx,
                      m.G(l.gamma, l.c),
                      m.G(l.beta, l.c),
                      m.scratch.Span(0, BatchNormScratchCount(x)),
                      bn_opts,
                      accumulate);
  };
  (void)scratch;

  // Through the clamp.
  Tensor<T> d_out = acquire(arch_.out_channels(), 0);
  ClampBackward(
      ctx_, m.out[L - 2].view(), d_output, d_out.view(), arch_.min_output, arch_.max_output);
  m.pool.Release(m.y);
  std::vector<Tensor<T>> d_cat(L - 1);
  Tensor<T> d_bottleneck;
  // Up blocks, last first.
  for (int i = L - 2; i >= 0; --i) {
    UpBlock& blk = m.up[i];
    const int lv = L - 2 - i;
    const int in = arch_.UpIn(i), cat = in + arch_.UpSkip(i);
    Tensor<T> d_b = acquire(cat, lv);
    const TensorView d_b_view = d_b.view();
    conv_back(blk.c2, m.b[i].view(), d_out.view(), &d_b_view, false);
    m.pool.Release(d_out);
    m.pool.Release(m.out[i]);
    m.pool.Release(m.b[i]);
    d_cat[i] = acquire(cat, lv);
    const TensorView d_cat_view = d_cat[i].view();
    conv_back(blk.c1, m.cat[i].view(), d_b.view(), &d_cat_view, false);
    m.pool.Release(d_b);
    const TensorView d_up = d_cat[i].Channels(0, in);
    ConvTranspose2x2BackwardWeights(
        ctx_,
        m.ru[i].view(),
        d_up,
        m.G(blk.t.w, blk.t.weight_count()),
        m.G(blk.t.b, in),
        m.scratch.Span(0, ConvTranspose2x2BackwardWeightsScratchCount(ctx_, m.ru[i].view(), in)));
    Tensor<T> d_ru = acquire(in, lv + 1);
    ConvTranspose2x2BackwardData(
        ctx_,
        d_up,
        m.packed_b.Span(blk.t.pb, ConvTranspose2x2PackedBackwardCount(in, in)),
        d_ru.view());
    m.pool.Release(m.ru[i]);
    const Tensor<T>& u = i == 0 ? m.bottleneck : m.out[i - 1];
    bn_back(blk.bn, u.view(), d_ru.view(), d_ru.view(), false);  // in place
    if (i == 0)
      d_bottleneck = d_ru;
    else
      d_out = d_ru;  // gradient w.r.t. out[i-1], consumed by up block i-1
  }
  // Down blocks, deepest first. d_s(l) is the gradient w.r.t. the output of down block l.
  auto d_skip = [&](int l) -> TensorView {
    if (l == L - 1) return d_bottleneck.view();
    const int i = L - 2 - l;
    return d_cat[i].Channels(arch_.UpIn(i), d[l]);
  };
  auto skip_view = [&](int l) -> TensorView {
    if (l == L - 1) return m.bottleneck.view();
    const int i = L - 2 - l;
    return m.cat[i].Channels(arch_.UpIn(i), d[l]);
  };
  auto release_skip = [&](int l) {
    if (l == L - 1) {
      m.pool.Release(d_bottleneck);
      m.pool.Release(m.bottleneck);
    } else {
      m.pool.Release(d_cat[L - 2 - l]);
      m.pool.Release(m.cat[L - 2 - l]);
    }
  };
  for (int l = L - 1; l >= 1; --l) {
    DownBlock& blk = m.down[l];
    Tensor<T> d_a = acquire(d[l], l);
    const TensorView d_a_view = d_a.view();
    conv_back(blk.c2, m.a[l].view(), d_skip(l), &d_a_view, false);
    release_skip(l);
    m.pool.Release(m.a[l]);
    Tensor<T> d_p = acquire(d[l - 1], l);
    const TensorView d_p_view = d_p.view();
    conv_back(blk.c1, m.p[l].view(), d_a.view(), &d_p_view, false);
    m.pool.Release(d_a);
    m.pool.Release(m.p[l]);
    Tensor<T> d_r = acquire(d[l - 1], l - 1);
    MaxPool2x2Backward(ctx_, d_p.view(), m.Argmax(l), d_r.view());
    m.pool.Release(d_p);
    // The skip gradient already holds the up path's part: accumulate the down path's.
    bn_back(blk.bn, skip_view(l - 1), d_r.view(), d_skip(l - 1), true);
    m.pool.Release(d_r);
  }
  Tensor<T> d_c00 = acquire(d[0], 0);
  const TensorView d_c00_view = d_c00.view();
  conv_back(m.down[0].c2, m.c00.view(), d_skip(0), &d_c00_view, false);
  release_skip(0);
  conv_back(m.down[0].c1, m.x_in, d_c00.view(), nullptr, false);
  m.pool.Release(d_c00);
  m.pool.Release(m.c00);
  m.have_training_forward = false;
  m.peak = std::max(m.peak, memory().total());
}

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
  const size_t nk = size_t(m.n) * keypoints_per_image;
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
  if (m.loss.size() != size_t(m.n) + 2) m.loss = DeviceArray<T>(cx, size_t(m.n) + 2);
  m.keypoints.buffer().Write(q, keypoints);
  m.targets.buffer().Write(q, targets);
  m.mask.buffer().Write(q, mask);
  SampleBilinear(ctx_, m.y.view(), m.keypoints.span(), keypoints_per_image, m.values.span());
  MaskedRegressionLoss(ctx_,
                       m.values.span(),
                       m.targets.span(),
                       m.mask.span(),
                       m.n,
                       keypoints_per_image,
                       m.loss.span(),
                       m.dvalues.span());
  Tensor<T> dmap = m.pool.Acquire(m.n, 1, m.h, m.w);
  SampleBilinearTranspose(
      ctx_, m.dvalues.span(), m.keypoints.span(), keypoints_per_image, dmap.view());
  Backward(dmap.view());
  m.pool.Release(dmap);
  return m.loss.span();
}

template <typename T>
void UNetEngine<T>::AdamUpdate(const AdamOptions& options) {
  Impl& m = *impl_;
  ++adam_steps_;
  AdamStep(ctx_,
           m.params.span(),
           m.grads.span(),
           m.adam_m.span(),
           m.adam_v.span(),
           adam_steps_,
           options);
  Repack();
}

template <typename T>
void UNetEngine<T>::Repack() {
  Impl& m = *impl_;
  auto pack = [&](const ConvLayer& c) {
    const SpanView w = m.P(c.w, c.weight_count());
    if (c.transposed) {
      ConvTranspose2x2PackForwardWeights(
          ctx_,
          w,
          c.in,
          c.out,
          m.packed_f.Span(c.pf, ConvTranspose2x2PackedForwardCount(c.in, c.out)));
      ConvTranspose2x2PackBackwardWeights(
          ctx_,
          w,
          c.in,
          c.out,
          m.packed_b.Span(c.pb, ConvTranspose2x2PackedBackwardCount(c.in, c.out)));
    } else {
      Conv3x3PackForwardWeights(
          ctx_, w, c.in, c.out, m.packed_f.Span(c.pf, Conv3x3PackedForwardCount(c.in, c.out)));
      Conv3x3PackBackwardWeights(
          ctx_, w, c.in, c.out, m.packed_b.Span(c.pb, Conv3x3PackedBackwardCount(c.in, c.out)));
    }
  };
  for (const auto& blk : m.down) {
    pack(blk.c1);
    pack(blk.c2);
  }
  for (const auto& blk : m.up) {
    pack(blk.t);
    pack(blk.c1);
    pack(blk.c2);
  }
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
  if (values.size() != impl_->n_params)
    throw InvalidArgument("UNetEngine::SetParameterArray: " + std::to_string(values.size()) +
                          " values, expected " + std::to_string(impl_->n_params));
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
  if (m.size() != impl_->n_params || v.size() != impl_->n_params || step < 0)
    throw InvalidArgument("UNetEngine::SetAdamState: " + std::to_string(m.size()) + " / " +
                          std::to_string(v.size()) + " moment values and step " +
                          std::to_string(step) + ", expected " + std::to_string(impl_->n_params) +
                          " each and step >= 0");
  impl_->adam_m.buffer().Write(ctx_.queue(), m);
  impl_->adam_v.buffer().Write(ctx_.queue(), v);
  adam_steps_ = step;
}

template <typename T>
std::vector<T> UNetEngine<T>::DownloadOutput() {
  if (impl_->y.n() == 0) throw InvalidArgument("UNetEngine::DownloadOutput: no Forward yet");
  return impl_->y.Download(ctx_.queue());
}

template <typename T>
std::vector<T> UNetEngine<T>::Run(const std::vector<T>& nchw, int n, int h, int w, bool training) {
  Impl& m = *impl_;
  if (nchw.size() != size_t(n) * arch_.in_channels * h * w)
    throw InvalidArgument("UNetEngine::Run: input size does not match N*C*H*W");
  if (m.input.n() != n || m.input.h() != h || m.input.w() != w)
    m.input = Tensor<T>(ctx_.rt().context(), ctx_.queue(), n, arch_.in_channels, h, w);
  m.input.Upload(ctx_.queue(), nchw);
  Forward(m.input.view(), training);
  return m.y.Download(ctx_.queue());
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
  if (nchw.size() != size_t(n) * arch_.in_channels * h * w)
    throw InvalidArgument("UNetEngine::TrainStep: input size does not match N*C*H*W");
  if (m.input.n() != n || m.input.h() != h || m.input.w() != w)
    m.input = Tensor<T>(ctx_.rt().context(), ctx_.queue(), n, arch_.in_channels, h, w);
  m.input.Upload(ctx_.queue(), nchw);  // the queue is idle here: no synchronisation with compute
  Forward(m.input.view(), true);
  const SpanView loss = LossAndBackward(keypoints, targets, mask, keypoints_per_image);
  AdamUpdate(options);
  T result[2];
  m.loss.buffer().Read(ctx_.queue(), result, 2);  // the step's one synchronisation
  (void)loss;
  StepResult r;
  r.loss = static_cast<double>(result[0]);
  r.images_counted = static_cast<int>(result[1]);
  return r;
}

template <typename T>
UNetMemory UNetEngine<T>::memory() const {
  const Impl& m = *impl_;
  UNetMemory mem;
  mem.parameters =
      (m.params.size() + m.stats.size() + m.packed_f.size() + m.packed_b.size()) * sizeof(T);
  mem.training =
      (m.grads.size() + m.adam_m.size() + m.adam_v.size() + m.keypoints.size() + m.targets.size() +
       m.mask.size() + m.values.size() + m.dvalues.size() + m.loss.size()) *
      sizeof(T);
  mem.activations = m.pool.bytes() + m.input.elements() * sizeof(T);
  mem.scratch = (m.scratch.size() + m.saved.size()) * sizeof(T) + ctx_.scratch_bytes();
  for (const auto& a : m.argmax) mem.scratch += a.size();
  mem.peak = std::max(m.peak, mem.total());
  return mem;
}

template <typename T>
void UNetEngine<T>::ReleaseActivations() {
  Impl& m = *impl_;
  m.pool.Clear();
  m.c00 = m.bottleneck = m.y = Tensor<T>();
  for (auto* v : {&m.cat, &m.p, &m.a, &m.ru, &m.b, &m.out}) v->clear();
  m.have_training_forward = false;
  m.n = m.h = m.w = 0;
}

template class UNetEngine<float>;
template class UNetEngine<double>;

}  // namespace ness::host::nn

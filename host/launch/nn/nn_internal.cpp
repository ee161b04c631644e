// SPDX-License-Identifier: MIT
// Checks, packing and the shared weight-gradient reduction of the nn launchers.
#include "host/launch/nn/nn_internal.hpp"

#include <algorithm>
#include <limits>

#include "ness/error.hpp"

namespace ness::host::nn::internal {

void Require(bool ok, const char* where, const std::string& what) {
  if (!ok) throw InvalidArgument(std::string(where) + ": " + what);
}

int ToInt(size_t value, const char* where) {
  Require(value <= size_t(std::numeric_limits<int>::max()),
          where,
          "index " + std::to_string(value) + " exceeds the kernels' int range");
  return static_cast<int>(value);
}

void RequireShape(const TensorView& t,
                  int n,
                  int c,
                  int h,
                  int w,
                  Real real,
                  const char* where,
                  const char* name) {
  const bool ok = (n < 0 || t.n == n) && (c < 0 || t.c == c) && (h < 0 || t.h == h) &&
                  (w < 0 || t.w == w) && t.real == real && t.n >= 1 && t.c >= 1 && t.h >= 1 &&
                  t.w >= 1 && t.buffer() != nullptr;
  if (!ok) {
    auto d = [](int v) { return v < 0 ? std::string("*") : std::to_string(v); };
    Require(false,
            where,
            std::string(name) + " is " + t.ShapeString() + ", expected (" + d(n) + ", " + d(c) +
                ", " + d(h) + ", " + d(w) + ") " + RealName(real));
  }
  ToInt(t.offset + size_t(t.n) * t.image_stride, where);
}

bool Disjoint(const TensorView& a, const TensorView& b) {
  return a.buffer() != b.buffer() || a.offset + size_t(a.n) * a.image_stride <= b.offset ||
         b.offset + size_t(b.n) * b.image_stride <= a.offset;
}

void RequireSpan(const SpanView& s, size_t count, Real real, const char* where, const char* name) {
  Require(s.buffer() != nullptr && s.count >= count && s.real == real,
          where,
          std::string(name) + " holds " + std::to_string(s.count) + " " + RealName(s.real) +
              " values, needs " + std::to_string(count) + " " + RealName(real));
  ToInt(s.offset + s.count, where);
}

void PackWeights(NnContext& ctx,
                 const SpanView& weights,
                 const WeightPacking& packing,
                 const SpanView& packed,
                 const char* where) {
  const int c_in = packing.c_in, c_out = packing.c_out, taps = packing.taps;
  Require(c_in >= 1 && c_out >= 1, where, "channel counts must be >= 1");
  const size_t canonical = size_t(c_in) * c_out * taps;
  const int blocks = ((packing.backward ? c_in : c_out) + kChannelBlock - 1) / kChannelBlock;
  const size_t count = size_t(blocks) * kChannelBlock * (packing.backward ? c_out : c_in) * taps;
  RequireSpan(weights, canonical, weights.real, where, "weights");
  RequireSpan(packed, count, weights.real, where, "packed");
  cl::Kernel& k = ctx.Kernel("weights.cl", "nn_pack_weights", weights.real);
  SetArgs(k,
          weights,
          c_in,
          c_out,
          taps,
          int(packing.oc_major),
          int(packing.backward),
          int(packing.flip),
          packed,
          ToInt(count, where));
  ctx.Run(k, cl::NDRange(RoundUp(count, 64)));
}

RowSplit ChooseRowSplit(int rows,
                        int groups,
                        const NnTiles& tiles,
                        int chunk_bytes,
                        size_t row_bytes,
                        size_t partials_per_chunk) {
  rows = std::max(rows, 1);
  long long chunks = (tiles.bwdw_min_items + groups - 1) / std::max(groups, 1);
  if (chunk_bytes > 0) {
    const long long rows_fit = std::max<long long>(
        1, static_cast<long long>(size_t(chunk_bytes) / std::max<size_t>(row_bytes, 1)));
    const long long by_cache = (rows + rows_fit - 1) / rows_fit;
    const long long by_memory = std::max<long long>(
        1,
        static_cast<long long>(tiles.bwdw_max_partials / std::max<size_t>(partials_per_chunk, 1)));
    chunks = std::max(chunks, std::min(by_cache, by_memory));
  }
  RowSplit split;
  split.chunks = static_cast<int>(std::clamp<long long>(chunks, 1, rows));
  split.rows_per_chunk = (rows + split.chunks - 1) / split.chunks;
  split.chunks = (rows + split.rows_per_chunk - 1) / split.rows_per_chunk;
  return split;
}

void CheckWeightGradients(const TensorView& x,
                          const TensorView& dy,
                          int scale,
                          const WeightGradientPlan& plan,
                          const WeightGradients& grads,
                          const char* where) {
  RequireShape(x, -1, -1, -1, -1, x.real, where, "x");
  RequireShape(dy, x.n, -1, scale * x.h, scale * x.w, x.real, where, "dy");
  RequireSpan(grads.dweights, size_t(dy.c) * x.c * plan.taps, x.real, where, "dweights");
  RequireSpan(grads.dbias, size_t(dy.c), x.real, where, "dbias");
  RequireSpan(grads.scratch, plan.scratch_count(), x.real, where, "scratch");
}

void SetWeightPartialArgs(cl::Kernel& kernel,
                          const TensorView& x,
                          const TensorView& dy,
                          const WeightGradientPlan& plan,
                          const SpanView& scratch) {
  SetArgs(kernel,
          x,
          x.c,
          dy,
          plan.ocbs,
          x.n,
          x.h,
          x.w,
          plan.split.rows_per_chunk,
          scratch,
          OffsetAfter(scratch, plan.part_count));
}

void ReduceWeightPartials(NnContext& ctx,
                          const WeightGradientPlan& plan,
                          const WeightGradients& grads) {
  const size_t total = size_t(plan.c_out) * plan.c_in * plan.taps + plan.c_out;
  cl::Kernel& k = ctx.Kernel("weights.cl", "nn_reduce_weight_partials", grads.scratch.real);
  SetArgs(k,
          grads.scratch,
          OffsetAfter(grads.scratch, plan.part_count),
          plan.split.chunks,
          plan.c_in,
          plan.c_padded,
          plan.c_out,
          plan.taps,
          int(plan.oc_major),
          grads.dweights,
          grads.dbias);
  ctx.Run(k, cl::NDRange(RoundUp(total, 64)));
}

}  // namespace ness::host::nn::internal

namespace ness::host::nn {
namespace {
// The int kernel argument for an element offset or stride; names the kernel when it does not
// fit (the kernel's name is looked up only then).
int KernelInt(cl::Kernel& kernel, size_t value) {
  if (value <= size_t(std::numeric_limits<int>::max())) return static_cast<int>(value);
  return internal::ToInt(value, KernelName(kernel).c_str());
}
}  // namespace

void SetArg(cl::Kernel& kernel, cl_uint* index, const TensorView& tensor) {
  host::internal::SetOne(kernel, (*index)++, tensor.buffer);
  host::internal::SetOne(kernel, (*index)++, KernelInt(kernel, tensor.offset));
  host::internal::SetOne(kernel, (*index)++, KernelInt(kernel, tensor.image_stride));
}

void SetArg(cl::Kernel& kernel, cl_uint* index, const SpanView& span) {
  host::internal::SetOne(kernel, (*index)++, span.buffer);
  host::internal::SetOne(kernel, (*index)++, KernelInt(kernel, span.offset));
}

}  // namespace ness::host::nn

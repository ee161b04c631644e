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

void RequireSpan(const SpanView& s, size_t count, Real real, const char* where, const char* name) {
  Require(s.buffer() != nullptr && s.count >= count && s.real == real,
          where,
          std::string(name) + " holds " + std::to_string(s.count) + " " + RealName(s.real) +
              " values, needs " + std::to_string(count) + " " + RealName(real));
  ToInt(s.offset + s.count, where);
}

void PackWeights(NnContext& ctx,
                 const SpanView& weights,
                 int c_in,
                 int c_out,
                 int taps,
                 bool oc_major,
                 bool backward,
                 bool flip,
                 const SpanView& packed,
                 const char* where) {
  Require(c_in >= 1 && c_out >= 1, where, "channel counts must be >= 1");
  const size_t canonical = size_t(c_in) * c_out * taps;
  const int blocks = ((backward ? c_in : c_out) + kChannelBlock - 1) / kChannelBlock;
  const size_t count = size_t(blocks) * kChannelBlock * (backward ? c_out : c_in) * taps;
  RequireSpan(weights, canonical, weights.real, where, "weights");
  RequireSpan(packed, count, weights.real, where, "packed");
  cl::Kernel& k = ctx.Kernel("weights.cl", "nn_pack_weights", weights.real);
  SetArgs(k,
          weights.buffer,
          ToInt(weights.offset, where),
          c_in,
          c_out,
          taps,
          int(oc_major),
          int(backward),
          int(flip),
          packed.buffer,
          ToInt(packed.offset, where),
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

void ReduceWeightPartials(NnContext& ctx,
                          const SpanView& scratch,
                          size_t bpart_offset,
                          int chunks,
                          int c_in,
                          int c_padded,
                          int c_out,
                          int taps,
                          bool oc_major,
                          const SpanView& dweights,
                          const SpanView& dbias) {
  const char* where = "ReduceWeightPartials";
  const size_t total = size_t(c_out) * c_in * taps + c_out;
  cl::Kernel& k = ctx.Kernel("weights.cl", "nn_reduce_weight_partials", scratch.real);
  SetArgs(k,
          scratch.buffer,
          ToInt(scratch.offset, where),
          ToInt(scratch.offset + bpart_offset, where),
          chunks,
          c_in,
          c_padded,
          c_out,
          taps,
          int(oc_major),
          dweights.buffer,
          ToInt(dweights.offset, where),
          dbias.buffer,
          ToInt(dbias.offset, where));
  ctx.Run(k, cl::NDRange(RoundUp(total, 64)));
}

}  // namespace ness::host::nn::internal

namespace ness::host::nn {

void SetArg(cl::Kernel& kernel, cl_uint* index, const TensorView& tensor) {
  const std::string where = KernelName(kernel);
  host::internal::SetOne(kernel, (*index)++, tensor.buffer);
  host::internal::SetOne(kernel, (*index)++, internal::ToInt(tensor.offset, where.c_str()));
  host::internal::SetOne(kernel, (*index)++, internal::ToInt(tensor.image_stride, where.c_str()));
}

}  // namespace ness::host::nn

// SPDX-License-Identifier: MIT
// Internal helpers of the nn launchers: precondition checks with clear messages, int argument
// conversion, weight packing and the shared weight-gradient reduction (kernels/nn/weights.cl).
#pragma once

#include <cstddef>
#include <string>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {
// A floating-point kernel argument of the tensor's Real type (float or double).
struct RealArg {
  double value;
  Real real;
};
}  // namespace ness::host::nn

namespace ness::host::internal {
template <>
inline void SetOne(cl::Kernel& kernel, cl_uint index, const nn::RealArg& value) {
  if (value.real == nn::Real::kFloat) {
    SetOne(kernel, index, static_cast<float>(value.value));
  } else {
    SetOne(kernel, index, value.value);
  }
}
}  // namespace ness::host::internal

namespace ness::host::nn::internal {

// Throws InvalidArgument("<where>: <what>") when !ok.
void Require(bool ok, const char* where, const std::string& what);
// The value as a kernel int; throws when it does not fit.
int ToInt(size_t value, const char* where);
// Tensor has shape (n, c, h, w) (any of them -1: not checked) and the given element type.
void RequireShape(const TensorView& t,
                  int n,
                  int c,
                  int h,
                  int w,
                  Real real,
                  const char* where,
                  const char* name);
// The two tensors' storage does not overlap (different buffers or disjoint element ranges).
bool Disjoint(const TensorView& a, const TensorView& b);
// Span holds at least `count` elements of `real`.
void RequireSpan(const SpanView& s, size_t count, Real real, const char* where, const char* name);

// How canonical weights (taps per channel pair) map to a packed layout of weights.cl.
struct WeightPacking {
  int c_in = 0, c_out = 0, taps = 0;
  bool oc_major = false;  // canonical [OC][C][taps] (conv3x3) instead of [C][OC][taps] (convT)
  bool backward = false;  // the bwd-data layout (blocks over input channels)
  bool flip = false;      // taps reversed (the 180-degree rotation of conv3x3's bwd-data)
};
// Packs `weights` into `packed` as `packing` says.
void PackWeights(NnContext& ctx,
                 const SpanView& weights,
                 const WeightPacking& packing,
                 const SpanView& packed,
                 const char* where);

// Row chunks for a row-split reduction with `groups` work-items per chunk over `rows` rows.
struct RowSplit {
  int chunks = 1;
  int rows_per_chunk = 1;
};
// Also keeps a chunk's data (row_bytes per row) within chunk_bytes (0: no limit; the kernel's
// tile, e.g. tiles.bwdw_chunk_bytes), unless that would need more than tiles.bwdw_max_partials
// partial elements (partials_per_chunk each).
RowSplit ChooseRowSplit(int rows,
                        int groups,
                        const NnTiles& tiles,
                        int chunk_bytes,
                        size_t row_bytes,
                        size_t partials_per_chunk);

// The row split of a weight-gradient reduction and where its partials lie in the scratch
// span: [part: chunks*ocbs*Cp*T*16][bpart: chunks*ocbs*16] (conv3x3 OC == 1: its own layout).
struct WeightGradientPlan {
  int c_in = 0, c_out = 0, taps = 0;
  bool oc_major = false;  // canonical weight layout, as in WeightPacking
  int groups = 0;         // work-items (or work-groups) per chunk and output block
  int c_padded = 0;       // input channels rounded up to the work-items' channel groups
  int ocbs = 0;           // output channel blocks
  RowSplit split;
  size_t part_count = 0, bpart_count = 0;
  size_t scratch_count() const { return part_count + bpart_count; }
};

// The checks every backward-weights launcher makes: x (N, C, H, W), dy (N, OC, H*scale,
// W*scale), dweights, dbias and scratch large enough for `plan`.
void CheckWeightGradients(const TensorView& x,
                          const TensorView& dy,
                          int scale,
                          const WeightGradientPlan& plan,
                          const WeightGradients& grads,
                          const char* where);

// The arguments every *_bwd_weights_partial kernel takes: x, C, dy, OC blocks, N, H, W, rows per
// chunk, then the partials and bias partials in grads.scratch.
void SetWeightPartialArgs(cl::Kernel& kernel,
                          const TensorView& x,
                          const TensorView& dy,
                          const WeightGradientPlan& plan,
                          const SpanView& scratch);

// Sums the partials in grads.scratch into the canonical grads.dweights and grads.dbias.
void ReduceWeightPartials(NnContext& ctx,
                          const WeightGradientPlan& plan,
                          const WeightGradients& grads);

// Elements [shift, count) of a span (shift <= count).
inline SpanView Skip(const SpanView& span, size_t shift) {
  return SpanView{span.buffer, span.offset + shift, span.count - shift, span.real};
}

// The kernels' bpart_off: the element offset, in span's buffer, of element `shift` of the span
// (the bias partials follow the weight partials in one scratch buffer).
inline int OffsetAfter(const SpanView& span, size_t shift) {
  return ToInt(span.offset + shift, "bias partial offset");
}

}  // namespace ness::host::nn::internal

namespace ness::host::nn {

// A tensor as kernel arguments: its buffer, int element offset and int image stride, the order
// every nn kernel takes them in (SetArgs(kernel, x, ...) expands x; found by argument-dependent
// lookup).
void SetArg(cl::Kernel& kernel, cl_uint* index, const TensorView& tensor);
// A span as kernel arguments: its buffer and int element offset.
void SetArg(cl::Kernel& kernel, cl_uint* index, const SpanView& span);

}  // namespace ness::host::nn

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
// Span holds at least `count` elements of `real`.
void RequireSpan(const SpanView& s, size_t count, Real real, const char* where, const char* name);

// Packs canonical weights (T taps) into the forward or backward layout of weights.cl.
void PackWeights(NnContext& ctx,
                 const SpanView& weights,
                 int c_in,
                 int c_out,
                 int taps,
                 bool oc_major,
                 bool backward,
                 bool flip,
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

// Sums the partials in scratch [part: chunks*ocbs*Cp*T*16][bpart: chunks*ocbs*16] into the
// canonical dweights and dbias.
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
                          const SpanView& dbias);

}  // namespace ness::host::nn::internal

namespace ness::host::nn {

// A tensor as kernel arguments: its buffer, int element offset and int image stride, the order
// every nn kernel takes them in (SetArgs(kernel, x, ...) expands x; found by argument-dependent
// lookup).
void SetArg(cl::Kernel& kernel, cl_uint* index, const TensorView& tensor);

}  // namespace ness::host::nn

// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/conv_transpose2x2.cl.
#include "host/launch/nn/conv_transpose2x2.hpp"

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Disjoint;
using internal::Require;
using internal::RequireShape;
using internal::RequireSpan;

namespace {
int Blocks(int c) { return (c + kChannelBlock - 1) / kChannelBlock; }
constexpr int kIcbT = 4;  // channels per work-item of the weight-gradient kernel (ICBT)
}  // namespace

size_t ConvTranspose2x2PackedForwardCount(int c_in, int c_out) {
  return size_t(Blocks(c_out)) * kChannelBlock * c_in * 4;
}
size_t ConvTranspose2x2PackedBackwardCount(int c_in, int c_out) {
  return size_t(Blocks(c_in)) * kChannelBlock * c_out * 4;
}

void ConvTranspose2x2PackForwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed) {
  const internal::WeightPacking packing{c_in, c_out, 4, false, false, false};
  internal::PackWeights(ctx, weights, packing, packed, "ConvTranspose2x2PackForwardWeights");
}

void ConvTranspose2x2PackBackwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed) {
  const internal::WeightPacking packing{c_in, c_out, 4, false, true, false};
  internal::PackWeights(ctx, weights, packing, packed, "ConvTranspose2x2PackBackwardWeights");
}

void ConvTranspose2x2Forward(NnContext& ctx,
                             const TensorView& x,
                             const SpanView& packed_forward,
                             const SpanView& bias,
                             const TensorView& y) {
  const char* where = "ConvTranspose2x2Forward";
  RequireShape(x, -1, -1, -1, -1, x.real, where, "x");
  RequireShape(y, x.n, -1, 2 * x.h, 2 * x.w, x.real, where, "y");
  Require(Disjoint(x, y), where, "x and y must not share storage");
  RequireSpan(
      packed_forward, ConvTranspose2x2PackedForwardCount(x.c, y.c), x.real, where, "weights");
  RequireSpan(bias, size_t(y.c), x.real, where, "bias");
  const int owb = ctx.tiles().convt_owb;
  cl::Kernel& k =
      ctx.Kernel("conv_transpose2x2.cl", "convt2x2_fwd", x.real, "-DOWBT=" + std::to_string(owb));
  const int ocbs = y.blocks();
  SetArgs(k, x, x.c, packed_forward, bias, y.c, y, ocbs, x.h, x.w);
  ctx.Run(k, cl::NDRange((x.w + owb - 1) / owb, x.h, size_t(x.n) * ocbs));
}

void ConvTranspose2x2BackwardData(NnContext& ctx,
                                  const TensorView& dy,
                                  const SpanView& packed_backward,
                                  const TensorView& dx,
                                  bool accumulate) {
  const char* where = "ConvTranspose2x2BackwardData";
  RequireShape(dx, -1, -1, -1, -1, dy.real, where, "dx");
  RequireShape(dy, dx.n, -1, 2 * dx.h, 2 * dx.w, dx.real, where, "dy");
  Require(Disjoint(dx, dy), where, "dx and dy must not share storage");
  RequireSpan(
      packed_backward, ConvTranspose2x2PackedBackwardCount(dx.c, dy.c), dx.real, where, "weights");
  const int owb = ctx.tiles().convt_bwd_owb;
  cl::Kernel& k = ctx.Kernel(
      "conv_transpose2x2.cl", "convt2x2_bwd_data", dx.real, "-DOWBD=" + std::to_string(owb));
  const int cbs = dx.blocks();
  SetArgs(k, dy, dy.c, packed_backward, dx, cbs, int(accumulate), dx.h, dx.w);
  ctx.Run(k, cl::NDRange((dx.w + owb - 1) / owb, dx.h, size_t(dx.n) * cbs));
}

namespace {
internal::WeightGradientPlan MakePlan(NnContext& ctx, const TensorView& x, int c_out) {
  internal::WeightGradientPlan p;
  p.c_in = x.c;
  p.c_out = c_out;
  p.taps = 4;
  p.oc_major = false;
  p.groups = (x.c + kIcbT - 1) / kIcbT;
  p.c_padded = p.groups * kIcbT;
  p.ocbs = Blocks(c_out);
  // One input row pairs with two output rows of twice the width.
  const size_t row_bytes =
      size_t(x.pitch()) * kChannelBlock * RealBytes(x.real) * (x.blocks() + 4 * size_t(p.ocbs));
  p.split = internal::ChooseRowSplit(x.n * x.h,
                                     p.groups * p.ocbs,
                                     ctx.tiles(),
                                     ctx.tiles().bwdw_chunk_bytes,
                                     row_bytes,
                                     size_t(p.ocbs) * p.c_padded * 4 * kChannelBlock);
  p.part_count = size_t(p.split.chunks) * p.ocbs * p.c_padded * 4 * kChannelBlock;
  p.bpart_count = size_t(p.split.chunks) * p.ocbs * kChannelBlock;
  return p;
}
}  // namespace

size_t ConvTranspose2x2BackwardWeightsScratchCount(NnContext& ctx, const TensorView& x, int c_out) {
  return MakePlan(ctx, x, c_out).scratch_count();
}

void ConvTranspose2x2BackwardWeights(NnContext& ctx,
                                     const TensorView& x,
                                     const TensorView& dy,
                                     const WeightGradients& grads) {
  const internal::WeightGradientPlan p = MakePlan(ctx, x, dy.c);
  internal::CheckWeightGradients(x, dy, 2, p, grads, "ConvTranspose2x2BackwardWeights");
  cl::Kernel& k = ctx.Kernel("conv_transpose2x2.cl", "convt2x2_bwd_weights_partial", x.real);
  internal::SetWeightPartialArgs(k, x, dy, p, grads.scratch);
  ctx.Run(k, cl::NDRange(size_t(p.groups) * p.ocbs, p.split.chunks));
  internal::ReduceWeightPartials(ctx, p, grads);
}

}  // namespace ness::host::nn

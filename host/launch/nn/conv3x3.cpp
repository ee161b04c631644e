// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/conv3x3.cl: validate shapes, choose tiles, set arguments, launch.
#include "host/launch/nn/conv3x3.hpp"

#include <array>

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireShape;
using internal::RequireSpan;
using internal::ToInt;

namespace {

int Blocks(int c) { return (c + kChannelBlock - 1) / kChannelBlock; }

void RequireDisjoint(const TensorView& in, const TensorView& out, const char* where) {
  Require(internal::Disjoint(in, out), where, "input and output must not share storage");
}

// Winograd for this layer's fwd / bwd-data (F(2x2, 3x3) or F(4x4, 3x3) by wino_m) and
// bwd-weights (F(3x3, 2x2))? CPU profile only; kernels/nn/conv3x3_winograd.cl and
// conv3x3_winograd4.cl.
bool UseWinograd(const NnTiles& tiles, int c_in) {
  return tiles.profile == NnProfile::kCpu && tiles.wino_min_channels > 0 &&
         c_in >= tiles.wino_min_channels;
}

// One fwd / bwd-data launch: out = conv(in, packed) (+ bias) (+ out when accumulate), by
// Winograd F(wino_m x wino_m, 3x3) where UseWinograd.
struct ConvCall {
  TensorView in;
  SpanView packed;
  const SpanView* bias;  // nullptr: no bias (bwd-data)
  TensorView out;
  bool accumulate;
  int wino_m;  // NnTiles::wino_m or wino_train_m
  const char* where;
  // The kernels' bias arguments: the bias span and its count, or an empty span and 0.
  SpanView bias_span() const { return bias ? *bias : SpanView{packed.buffer, 0, 0, packed.real}; }
  int bias_count() const { return bias ? out.c : 0; }
};

// The Winograd path of LaunchConv: transform the packed weights into the context's scratch,
// then the tiled convolution; F(m x m, 3x3) with m = call.wino_m (2 or 4), whose transformed
// tiles have (m + 2)^2 positions.
void LaunchWinograd(NnContext& ctx, const ConvCall& call) {
  const TensorView& in = call.in;
  const TensorView& out = call.out;
  const NnTiles& tiles = ctx.tiles();
  const bool f4 = call.wino_m == 4;
  const char* file = f4 ? "conv3x3_winograd4.cl" : "conv3x3_winograd.cl";
  const size_t m = f4 ? 4 : 2, positions = (m + 2) * (m + 2);
  const int ocbs = out.blocks();
  const int cp = in.blocks() * kChannelBlock;
  const size_t u_count = size_t(ocbs) * cp * positions * kChannelBlock;
  const cl::Buffer& u = ctx.Scratch(u_count * RealBytes(in.real));
  cl::Kernel& pack = ctx.Kernel(file, f4 ? "conv3x3_wino4_pack" : "conv3x3_wino_pack", in.real);
  // conv3x3_wino_pack: a work-item per lane; conv3x3_wino4_pack: per 16 lanes.
  const size_t items = size_t(ocbs) * cp * (f4 ? 1 : kChannelBlock);
  SetArgs(pack, call.packed, in.c, cp, ToInt(items, call.where), u, 0);
  ctx.Run(pack, cl::NDRange(RoundUp(items, 64)));
  // Pairs of output blocks (WOB = 2) where wino_pairs is on, then an odd last block alone.
  const int pairs = tiles.wino_pairs ? ocbs / 2 : 0;
  const int singles = ocbs - 2 * pairs;
  const size_t tiles_x = (size_t(in.w) + m - 1) / m, tiles_y = (size_t(in.h) + m - 1) / m;
  const size_t wr = size_t(tiles.wino_tiles);
  for (const auto& [wob, first, groups] :
       {std::array<int, 3>{2, 0, pairs}, std::array<int, 3>{1, 2 * pairs, singles}}) {
    if (groups == 0) continue;
    const std::string options =
        "-DWR=" + std::to_string(tiles.wino_tiles) + " -DWOB=" + std::to_string(wob);
    cl::Kernel& k =
        ctx.Kernel(file, f4 ? "conv3x3_wino4_fwd" : "conv3x3_wino_fwd", in.real, options);
    SetArgs(k,
            in,
            in.c,
            u,
            0,
            call.bias_span(),
            call.bias_count(),
            out,
            first,
            groups,
            int(call.accumulate),
            in.h,
            in.w);
    // One work-item per work-group: PoCL otherwise lays out the private tile arrays of every
    // work-item of its chosen group on the stack (tens of MiB), and a work-item is long.
    ctx.Run(k,
            cl::NDRange((tiles_x + wr - 1) / wr, tiles_y, size_t(in.n) * groups),
            cl::NDRange(1, 1, 1),
            call.where);
  }
}

// The shared fwd / bwd-data launch.
void LaunchConv(NnContext& ctx, const ConvCall& call) {
  const TensorView& in = call.in;
  const TensorView& out = call.out;
  RequireDisjoint(in, out, call.where);
  RequireSpan(
      call.packed, size_t(out.blocks()) * kChannelBlock * in.c * 9, in.real, call.where, "weights");
  const NnTiles& tiles = ctx.tiles();
  if (UseWinograd(tiles, in.c)) {
    LaunchWinograd(ctx, call);
    return;
  }
  cl::Kernel& k = ctx.Kernel("conv3x3.cl", "conv3x3_fwd", in.real, tiles.ConvOptions());
  const int ocbs = out.blocks();
  SetArgs(k,
          in,
          in.c,
          call.packed,
          call.bias_span(),
          call.bias_count(),
          out,
          ocbs,
          int(call.accumulate),
          in.h,
          in.w);
  if (tiles.profile == NnProfile::kGpu) {
    const size_t lx = tiles.gpu_tile_w / tiles.gpu_wpx, lq = kChannelBlock / tiles.gpu_woc;
    const size_t tiles_x = (in.w + tiles.gpu_tile_w - 1) / tiles.gpu_tile_w;
    const size_t tiles_y = (in.h + tiles.gpu_tile_h - 1) / tiles.gpu_tile_h;
    ctx.Run(k,
            cl::NDRange(tiles_x * lx, tiles_y * tiles.gpu_tile_h, size_t(in.n) * ocbs * lq),
            cl::NDRange(lx, tiles.gpu_tile_h, lq),
            call.where);
    return;
  }
  const int owb = tiles.conv_owb;
  ctx.Run(k, cl::NDRange((in.w + owb - 1) / owb, in.h, size_t(in.n) * ocbs));
}

}  // namespace

size_t Conv3x3PackedForwardCount(int c_in, int c_out) {
  if (c_out == 1) return size_t(Blocks(c_in)) * kChannelBlock * 9;
  return size_t(Blocks(c_out)) * kChannelBlock * c_in * 9;
}
size_t Conv3x3PackedBackwardCount(int c_in, int c_out) {
  return size_t(Blocks(c_in)) * kChannelBlock * c_out * 9;
}

void Conv3x3PackForwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed) {
  // OC == 1 uses the lanes-over-input-channels packing of conv3x3_fwd_oc1 (= the backward
  // layout without the flip).
  const internal::WeightPacking packing{c_in, c_out, 9, true, c_out == 1, false};
  internal::PackWeights(ctx, weights, packing, packed, "Conv3x3PackForwardWeights");
}

void Conv3x3PackBackwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed) {
  const internal::WeightPacking packing{c_in, c_out, 9, true, true, true};
  internal::PackWeights(ctx, weights, packing, packed, "Conv3x3PackBackwardWeights");
}

void Conv3x3Forward(NnContext& ctx,
                    const TensorView& x,
                    const SpanView& packed_forward,
                    const SpanView& bias,
                    const TensorView& y,
                    bool training) {
  const char* where = "Conv3x3Forward";
  RequireShape(x, -1, -1, -1, -1, x.real, where, "x");
  RequireShape(y, x.n, -1, x.h, x.w, x.real, where, "y");
  RequireSpan(bias, size_t(y.c), x.real, where, "bias");
  if (y.c == 1) {
    RequireDisjoint(x, y, where);
    RequireSpan(packed_forward, Conv3x3PackedForwardCount(x.c, 1), x.real, where, "weights");
    cl::Kernel& k = ctx.Kernel("conv3x3.cl", "conv3x3_fwd_oc1", x.real);
    SetArgs(k, x, x.c, packed_forward, bias, y, 0, x.h, x.w);
    ctx.Run(k, cl::NDRange((x.w + 7) / 8, x.h, x.n));
    return;
  }
  const NnTiles& tiles = ctx.tiles();
  const int wino_m = training ? tiles.wino_train_m : tiles.wino_m;
  LaunchConv(ctx, ConvCall{x, packed_forward, &bias, y, false, wino_m, where});
}

void Conv3x3BackwardData(NnContext& ctx,
                         const TensorView& dy,
                         const SpanView& packed_backward,
                         const TensorView& dx,
                         bool accumulate) {
  const char* where = "Conv3x3BackwardData";
  RequireShape(dy, -1, -1, -1, -1, dy.real, where, "dy");
  RequireShape(dx, dy.n, -1, dy.h, dy.w, dy.real, where, "dx");
  LaunchConv(
      ctx, ConvCall{dy, packed_backward, nullptr, dx, accumulate, ctx.tiles().wino_train_m, where});
}

namespace {
// Bytes of one row of x (all blocks) plus one row of dy (all blocks).
size_t RowBytes(const TensorView& x, int c_out) {
  return size_t(x.pitch()) * kChannelBlock * RealBytes(x.real) * (x.blocks() + Blocks(c_out));
}
// The row split and partial counts of a plan whose work-items cover `groups` channel groups of
// `channels_per_group` input channels for each of ocbs output blocks, over `rows` rows of
// `row_bytes` each (chunk_bytes: the kernel's tile).
void SplitRows(NnContext& ctx,
               int channels_per_group,
               int rows,
               int chunk_bytes,
               size_t row_bytes,
               internal::WeightGradientPlan* p) {
  p->c_padded = p->groups * channels_per_group;
  const size_t partials_per_chunk = size_t(p->ocbs) * p->c_padded * 9 * kChannelBlock;
  p->split = internal::ChooseRowSplit(
      rows, p->groups * p->ocbs, ctx.tiles(), chunk_bytes, row_bytes, partials_per_chunk);
  p->part_count = size_t(p->split.chunks) * partials_per_chunk;
  p->bpart_count = size_t(p->split.chunks) * p->ocbs * kChannelBlock;
}
// winograd: conv3x3_wino_bwd_weights_partial (rows are tile rows, 2 rows each).
struct BwdWeightsPlan : internal::WeightGradientPlan {
  bool winograd = false;
};
BwdWeightsPlan PlanBwdWeights(NnContext& ctx, const TensorView& x, int c_out) {
  BwdWeightsPlan p;
  p.c_in = x.c;
  p.c_out = c_out;
  p.taps = 9;
  p.oc_major = true;
  p.ocbs = Blocks(c_out);
  const NnTiles& tiles = ctx.tiles();
  if (c_out == 1) {  // conv3x3_bwd_weights_oc1_partial: one channel block per work-item
    p.groups = x.blocks();
    p.c_padded = p.groups * kChannelBlock;
    p.ocbs = 1;
    const size_t partials_per_chunk = size_t(p.c_padded) * 9;
    p.split = internal::ChooseRowSplit(
        x.n * x.h, p.groups, tiles, tiles.bwdw_chunk_bytes, RowBytes(x, 1), partials_per_chunk);
    p.part_count = size_t(p.split.chunks) * partials_per_chunk;
    p.bpart_count = size_t(p.split.chunks);
    return p;
  }
  if (UseWinograd(tiles, x.c)) {  // a work-item per (input block, output block)
    p.winograd = true;
    p.groups = x.blocks();
    SplitRows(ctx,
              kChannelBlock,
              x.n * ((x.h + 1) / 2),
              tiles.wino_bwdw_chunk_bytes,
              2 * RowBytes(x, c_out),
              &p);
    return p;
  }
  // CPU profile: a work-item per (ICB channels, output block); GPU profile: a work-group per
  // (gpu_bwdw_kc channels, output block). Both write the same partial layout.
  const int icb = tiles.profile == NnProfile::kGpu ? tiles.gpu_bwdw_kc : tiles.bwdw_icb;
  p.groups = (x.c + icb - 1) / icb;
  SplitRows(ctx, icb, x.n * x.h, tiles.bwdw_chunk_bytes, RowBytes(x, c_out), &p);
  return p;
}

void BackwardWeightsOc1(NnContext& ctx,
                        const TensorView& x,
                        const TensorView& dy,
                        const WeightGradients& grads,
                        const BwdWeightsPlan& p) {
  cl::Kernel& k = ctx.Kernel("conv3x3.cl", "conv3x3_bwd_weights_oc1_partial", x.real);
  const int bias_partials = internal::OffsetAfter(grads.scratch, p.part_count);
  SetArgs(k, x, x.c, dy, x.n, x.h, x.w, p.split.rows_per_chunk, grads.scratch, bias_partials);
  ctx.Run(k, cl::NDRange(p.groups, p.split.chunks));
  cl::Kernel& r = ctx.Kernel("conv3x3.cl", "conv3x3_reduce_oc1", x.real);
  SetArgs(r, grads.scratch, bias_partials, p.split.chunks, x.c, grads.dweights, grads.dbias);
  ctx.Run(r, cl::NDRange(RoundUp(size_t(x.c) * 9 + 1, 64)));
}
}  // namespace

size_t Conv3x3BackwardWeightsScratchCount(NnContext& ctx, const TensorView& x, int c_out) {
  return PlanBwdWeights(ctx, x, c_out).scratch_count();
}

void Conv3x3BackwardWeights(NnContext& ctx,
                            const TensorView& x,
                            const TensorView& dy,
                            const WeightGradients& grads) {
  const BwdWeightsPlan p = PlanBwdWeights(ctx, x, dy.c);
  internal::CheckWeightGradients(x, dy, 1, p, grads, "Conv3x3BackwardWeights");
  if (dy.c == 1) {
    BackwardWeightsOc1(ctx, x, dy, grads, p);
    return;
  }
  const NnTiles& tiles = ctx.tiles();
  cl::Kernel& k =
      p.winograd
          ? ctx.Kernel("conv3x3_winograd.cl",
                       "conv3x3_wino_bwd_weights_partial",
                       x.real,
                       "-DWRW=" + std::to_string(tiles.wino_bwdw_tiles))
          : ctx.Kernel(
                "conv3x3.cl", "conv3x3_bwd_weights_partial", x.real, tiles.BwdWeightsOptions());
  internal::SetWeightPartialArgs(k, x, dy, p, grads.scratch);
  if (p.winograd) {  // one work-item per group: see LaunchWinograd
    ctx.Run(k,
            cl::NDRange(size_t(p.groups) * p.ocbs, p.split.chunks),
            cl::NDRange(1, 1),
            "Conv3x3BackwardWeights");
  } else if (tiles.profile == NnProfile::kGpu) {
    const size_t pxg = tiles.gpu_bwdw_pxg, lq = kChannelBlock / tiles.gpu_woc;
    const size_t kc = tiles.gpu_bwdw_kc;
    ctx.Run(k,
            cl::NDRange(pxg * p.groups, lq * p.ocbs, kc * p.split.chunks),
            cl::NDRange(pxg, lq, kc),
            "Conv3x3BackwardWeights");
  } else {
    ctx.Run(k, cl::NDRange(size_t(p.groups) * p.ocbs, p.split.chunks));
  }
  internal::ReduceWeightPartials(ctx, p, grads);
}

}  // namespace ness::host::nn

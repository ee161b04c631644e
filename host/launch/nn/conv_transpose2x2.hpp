// SPDX-License-Identifier: MIT
// Transposed convolution 2x2, stride 2, with bias (the U-Net's up-sampling, docs/algorithm.md
// section 6): y[n][oc][2i+a][2j+b] = bias[oc] + sum_c x[n][c][i][j] * w[c][oc][a][b].
// Forward, backward-data, backward-weights/bias on blocked tensors. Kernels:
// kernels/nn/conv_transpose2x2.cl. Asynchronous.
//
// Weight layouts:
//   canonical (PyTorch ConvTranspose2d): w[((c*OC + oc)*2 + a)*2 + b], bias b[oc]
//   packed forward:  wf[(((ocb*C + c)*2 + a)*2 + b)*16 + l] = w[c][16*ocb + l][a][b] (0 past OC)
//   packed bwd-data: wb[(((cb*OC + oc)*2 + a)*2 + b)*16 + l] = w[16*cb + l][oc][a][b] (0 past C)
#pragma once

#include <cstddef>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

size_t ConvTranspose2x2PackedForwardCount(int c_in, int c_out);   // ceil(OC/16)*16*C*4
size_t ConvTranspose2x2PackedBackwardCount(int c_in, int c_out);  // ceil(C/16)*16*OC*4

void ConvTranspose2x2PackForwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed);
void ConvTranspose2x2PackBackwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed);

// x: (N, C, H, W); y: (N, OC, 2H, 2W), may be a channel slice (the up-sampled half of a
// concatenation, channels [0, OC)). Writes every interior element of y's channel blocks.
void ConvTranspose2x2Forward(NnContext& ctx,
                             const TensorView& x,
                             const SpanView& packed_forward,
                             const SpanView& bias,
                             const TensorView& y);

// dx (=|+=) the adjoint of the forward (without bias). dy: (N, OC, 2H, 2W); dx: (N, C, H, W).
void ConvTranspose2x2BackwardData(NnContext& ctx,
                                  const TensorView& dy,
                                  const SpanView& packed_backward,
                                  const TensorView& dx,
                                  bool accumulate = false);

size_t ConvTranspose2x2BackwardWeightsScratchCount(NnContext& ctx, const TensorView& x, int c_out);

// grads.dweights canonical [C][OC][2][2] and grads.dbias [OC] (overwritten), deterministic row
// split.
void ConvTranspose2x2BackwardWeights(NnContext& ctx,
                                     const TensorView& x,
                                     const TensorView& dy,
                                     const WeightGradients& grads);

}  // namespace ness::host::nn

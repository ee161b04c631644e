// SPDX-License-Identifier: MIT
// 3x3 convolution, stride 1, zero padding 1, with bias (the U-Net's "conv", docs/algorithm.md
// section 6): forward, backward-data and backward-weights/bias, on blocked tensors
// (host/nn/tensor.hpp). Kernels: kernels/nn/conv3x3.cl. All launches are asynchronous.
//
// Weight layouts (element indices; all spans hold the tensor's Real type):
//   canonical (PyTorch, what Adam updates):  w[((oc*C + c)*3 + ky)*3 + kx], bias b[oc]
//   packed forward:   wf[(((ocb*C + c)*3 + ky)*3 + kx)*16 + l] = w[16*ocb + l][c][ky][kx]
//                     (0 for 16*ocb + l >= OC); count Conv3x3PackedForwardCount(C, OC)
//                     except OC == 1 (the last layer): wf[((cb*3 + ky)*3 + kx)*16 + l] =
//                     w[0][16*cb + l][ky][kx] (lanes over input channels, no 16x padding)
//   packed bwd-data:  wb[(((cb*OC + oc)*3 + ky)*3 + kx)*16 + l] = w[oc][16*cb + l][2-ky][2-kx]
//                     (0 for 16*cb + l >= C); count Conv3x3PackedBackwardCount(C, OC)
// Repack after every weight update (cheap: one pass over the weights).
#pragma once

#include <cstddef>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

size_t Conv3x3PackedForwardCount(int c_in, int c_out);   // ceil(OC/16)*16*C*9
size_t Conv3x3PackedBackwardCount(int c_in, int c_out);  // ceil(C/16)*16*OC*9

// weights: canonical [OC][C][3][3] (C*OC*9 elements); packed: the layout named above.
void Conv3x3PackForwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed);
void Conv3x3PackBackwardWeights(
    NnContext& ctx, const SpanView& weights, int c_in, int c_out, const SpanView& packed);

// y = conv3x3(x, w) + b. x: (N, C, H, W); y: (N, OC, H, W), may be a channel slice of a larger
// tensor (concatenation); bias: OC values. x and y must not share storage. Writes every
// interior element of y's channel blocks (zeros in channels >= OC of its last block: so a slice
// with OC % 16 != 0 must be the last channels of its tensor). training: a forward of a training
// pass (Winograd output tile wino_train_m instead of wino_m).
void Conv3x3Forward(NnContext& ctx,
                    const TensorView& x,
                    const SpanView& packed_forward,
                    const SpanView& bias,
                    const TensorView& y,
                    bool training = false);

// dx (=|+=) conv3x3^T(dy): the gradient w.r.t. the input. dy: (N, OC, H, W); dx: (N, C, H, W);
// packed_backward from Conv3x3PackBackwardWeights. accumulate: add into dx instead of
// overwriting it. dy and dx must not share storage. A pass of training: Winograd output tile
// wino_train_m.
void Conv3x3BackwardData(NnContext& ctx,
                         const TensorView& dy,
                         const SpanView& packed_backward,
                         const TensorView& dx,
                         bool accumulate = false);

// Scratch elements needed by Conv3x3BackwardWeights for this x and OC (row-split partials).
size_t Conv3x3BackwardWeightsScratchCount(NnContext& ctx, const TensorView& x, int c_out);

// grads.dweights = sum over n, y, x of dy * shifted x, in canonical layout [OC][C][3][3];
// grads.dbias[oc] = sum of dy (overwritten, not accumulated). x: (N, C, H, W); dy: (N, OC, H, W).
// Rows are split into chunks whose partials go to grads.scratch and are summed in a fixed
// order: deterministic.
void Conv3x3BackwardWeights(NnContext& ctx,
                            const TensorView& x,
                            const TensorView& dy,
                            const WeightGradients& grads);

}  // namespace ness::host::nn

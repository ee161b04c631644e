// SPDX-License-Identifier: MIT
// Max-pool 2x2, stride 2 (floor: an odd last row/column is dropped, as PyTorch), forward with
// the argmax of each window (first maximum in the order (0,0), (0,1), (1,0), (1,1) on ties;
// NaN never wins) and backward. Kernels: kernels/nn/maxpool.cl.
#pragma once

#include <cstddef>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

// Elements of the argmax array for the output y (uchar, dense [n][cb][yo][xo][16], no halo).
size_t MaxPoolArgmaxCount(const TensorView& y);

// x: (N, C, H, W) with H, W >= 2; y: (N, C, H/2, W/2). argmax: a uchar buffer of
// MaxPoolArgmaxCount(y) bytes (argmax.offset in bytes, argmax.real ignored).
void MaxPool2x2Forward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& y,
                       const SpanView& argmax);

// dx[window pixel] = dy if it was the window's argmax, else 0; pixels dropped by the floor get
// 0. Writes every interior element of dx (=|+= when accumulate).
void MaxPool2x2Backward(NnContext& ctx,
                        const TensorView& dy,
                        const SpanView& argmax,
                        const TensorView& dx,
                        bool accumulate = false);

}  // namespace ness::host::nn

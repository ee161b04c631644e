// SPDX-License-Identifier: MIT
// Elementwise operations on blocked tensors of equal shape (interior elements only, halo and
// padded channels stay 0): ReLU, clamp to [lo, hi] (the NeSS output clamp [0, 32],
// docs/algorithm.md section 6) with their backward passes, accumulation and zeroing. Kernels:
// kernels/nn/elementwise.cl. Outputs may alias inputs.
#pragma once

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

void ReluForward(NnContext& ctx, const TensorView& x, const TensorView& y);  // max(x, 0)
// dx = x > 0 ? dy : 0
void ReluBackward(NnContext& ctx, const TensorView& x, const TensorView& dy, const TensorView& dx);

// y = min(max(x, lo), hi); requires lo <= hi.
void ClampForward(NnContext& ctx, const TensorView& x, const TensorView& y, double lo, double hi);
// dx = (lo <= x <= hi) ? dy : 0 (PyTorch's clamp gradient: passes at the bounds).
void ClampBackward(NnContext& ctx,
                   const TensorView& x,
                   const TensorView& dy,
                   const TensorView& dx,
                   double lo,
                   double hi);

void TensorAccumulate(NnContext& ctx, const TensorView& x, const TensorView& y);  // y += x
void TensorZero(NnContext& ctx, const TensorView& y);  // interior (real channels) = 0

}  // namespace ness::host::nn

// SPDX-License-Identifier: MIT
// BatchNorm2d (PyTorch semantics, docs/algorithm.md section 6) with an optional fused ReLU after
// it, on blocked tensors: training forward (batch statistics over N*H*W per channel, biased
// variance for normalisation, unbiased variance into the running variance, momentum 0.1,
// eps 1e-5), inference forward (running statistics) and backward. Kernels:
// kernels/nn/batchnorm.cl. Statistics are reduced per row then in a fixed order (Chan's
// pairwise mean/M2 combination): deterministic and without fp32 cancellation.
#pragma once

#include <cstddef>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

struct BatchNormOptions {
  double momentum = 0.1;  // running = (1 - momentum) * running + momentum * batch
  double eps = 1e-5;      // added to the variance before the square root
  bool relu = false;      // y = max(BN(x), 0) (the U-Net always follows BN by ReLU)
  bool Check(std::string* error) const;
};

// Scratch elements the training forward and the backward need for x.
size_t BatchNormScratchCount(const TensorView& x);

// One layer's device vectors (C values each unless said). Each launcher names the ones it uses.
struct BatchNormSpans {
  SpanView gamma, beta;                // the affine parameters
  SpanView running_mean, running_var;  // updated in place by the training forward
  SpanView saved;          // 2*C values [mean[0..C), invstd[0..C)] of the training forward
  SpanView scratch;        // BatchNormScratchCount(x) elements of per-row partial sums
  SpanView dgamma, dbeta;  // written (overwritten) by the backward
};

// y = [relu](gamma * (x - mean) * invstd + beta) with the batch mean and biased variance; uses
// every span but dgamma and dbeta, writes saved for the backward. x: (N, C, H, W) with
// N*H*W >= 2 (InvalidArgument otherwise, as PyTorch); y: same shape, may be a channel slice,
// and may be x itself only when no backward follows (the backward needs x).
void BatchNormTrainForward(NnContext& ctx,
                           const TensorView& x,
                           const BatchNormSpans& bn,
                           const TensorView& y,
                           const BatchNormOptions& options = {});

// y = [relu](gamma * (x - running_mean) / sqrt(running_var + eps) + beta). y may be x. Uses
// gamma, beta and the running statistics.
void BatchNormInferenceForward(NnContext& ctx,
                               const TensorView& x,
                               const BatchNormSpans& bn,
                               const TensorView& y,
                               const BatchNormOptions& options = {});

// Backward of the training forward. x: the forward's input (not overwritten in between);
// dy: gradient w.r.t. the output (after the ReLU when options.relu: the ReLU mask is recomputed
// from x). Uses gamma, beta, saved and scratch; writes dgamma, dbeta and dx (=|+= when
// accumulate). dx may alias dy (in place) but not x.
void BatchNormBackward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& dy,
                       const BatchNormSpans& bn,
                       const TensorView& dx,
                       const BatchNormOptions& options = {},
                       bool accumulate = false);

}  // namespace ness::host::nn

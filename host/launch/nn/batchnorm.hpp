// SPDX-License-Identifier: MIT
// BatchNorm2d (PyTorch semantics, docs/algorithm.md section 6) with an optional fused ReLU after
// it, on blocked tensors: training forward (batch statistics over N*H*W per channel, biased
// variance for normalisation, unbiased variance into the running variance, momentum 0.1,
// eps 1e-5), inference forward (running statistics) and backward. Kernels:
// kernels/nn/batchnorm.cl. Statistics are reduced per row then in a fixed order (Chan's
// pairwise mean/M2 combination): deterministic and without fp32 cancellation.
#pragma once

#include <cstddef>
#include <functional>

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

// Data-parallel BatchNorm (docs/training.md, section "Data-parallel training"): given this rank's
// row partials (`local`: BatchNormScratchCount(x) values, x.n images of `per_image` values each,
// on the device), returns a device span with every rank's partials in rank order and sets
// *images to the images of all ranks. The launchers then combine the rows of the whole batch in
// the single-process order, so the statistics are bit for bit those of one process holding the
// whole batch. Empty: this process holds the whole batch.
using BatchNormGather =
    std::function<SpanView(const SpanView& local, size_t per_image, int* images)>;

// y = [relu](gamma * (x - mean) * invstd + beta) with the batch mean and biased variance; uses
// every span but dgamma and dbeta, writes saved for the backward. x: (N, C, H, W) with
// N*H*W >= 2 (InvalidArgument otherwise, as PyTorch); y: same shape, may be a channel slice,
// and may be x itself only when no backward follows (the backward needs x).
void BatchNormTrainForward(NnContext& ctx,
                           const TensorView& x,
                           const BatchNormSpans& bn,
                           const TensorView& y,
                           const BatchNormOptions& options = {},
                           const BatchNormGather& gather = {});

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
// accumulate). dx may alias dy (in place) but not x. With gather, dx is the gradient of the
// whole batch's loss through the whole batch's statistics, while dgamma and dbeta are this
// rank's images' share (summed over the ranks they give the whole batch's).
void BatchNormBackward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& dy,
                       const BatchNormSpans& bn,
                       const TensorView& dx,
                       const BatchNormOptions& options = {},
                       bool accumulate = false,
                       const BatchNormGather& gather = {});

}  // namespace ness::host::nn

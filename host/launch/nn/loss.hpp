// SPDX-License-Identifier: MIT
// The masked regression loss of docs/algorithm.md section 7 and its gradient:
//   L_n = 0.5 * sum_i m_i (v_i - t_i)^2 / sum_i m_i for images n with sum_i m_i > 0,
//   L = mean of L_n over those images (0 when there is none, with zero gradient).
// Kernel: kernels/nn/loss.cl (one work-item, fixed order: deterministic).
#pragma once

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

// The loss's inputs and outputs. values, targets, mask: N*K values [n][k] (mask 0 or 1; any
// m >= 0 is a weight). loss: N + 2 values written [L, number of images counted, L_0, ...,
// L_{N-1}] (L_n = 0 for an image without masked keypoints). dvalues: N*K values, dL/dv
// (overwritten).
struct MaskedLossSpans {
  SpanView values, targets, mask;
  SpanView loss, dvalues;
};

// counted_all > 0 (data-parallel training, docs/training.md): the images counted in the whole
// batch of all ranks, used in place of this batch's count as the divisor of the loss and of the
// gradient, so that this rank's L is its share of the whole batch's L and the ranks' gradients
// sum to the whole batch's.
void MaskedRegressionLoss(NnContext& ctx,
                          const MaskedLossSpans& spans,
                          int images,
                          int keypoints_per_image,
                          int counted_all = 0);

}  // namespace ness::host::nn

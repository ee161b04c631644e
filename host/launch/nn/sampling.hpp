// SPDX-License-Identifier: MIT
// Bilinear sampling of a 1-channel map at keypoints (NeSS(k_i), docs/algorithm.md sections 1 and 7)
// and its transpose. Pixel-centre convention: pixel (col i, row j) is the point
// (i + 0.5, j + 0.5); outside the image the map is 0. Kernels: kernels/nn/sampling.cl.
#pragma once

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

// map: (N, 1, H, W). keypoints: N*K*2 values [n][k][{x, y}] in pixels. values: N*K values
// [n][k] = sum over the 4 neighbouring pixel centres of the bilinear weight times the map
// value (0 for neighbours outside the image). K >= 1.
void SampleBilinear(NnContext& ctx,
                    const TensorView& map,
                    const SpanView& keypoints,
                    int keypoints_per_image,
                    const SpanView& values);

// The transpose: dmap (N, 1, H, W) interior = sum_k weight * dvalues[n][k] (overwritten).
// Deterministic without atomics: one work-item per image adds its keypoints in order k = 0..K-1.
void SampleBilinearTranspose(NnContext& ctx,
                             const SpanView& dvalues,
                             const SpanView& keypoints,
                             int keypoints_per_image,
                             const TensorView& dmap);

}  // namespace ness::host::nn

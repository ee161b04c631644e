// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/sampling.cl.
#include "host/launch/nn/sampling.hpp"

#include "host/launch/nn/elementwise.hpp"
#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireShape;
using internal::RequireSpan;
using internal::ToInt;

namespace {
// The checks of both directions: map (N, 1, H, W), K >= 1, N*K keypoint pairs and N*K values;
// returns N*K.
size_t CheckSampling(const TensorView& map,
                     const SpanView& keypoints,
                     int keypoints_per_image,
                     const SpanView& values,
                     const char* where,
                     const char* map_name,
                     const char* values_name) {
  RequireShape(map, -1, 1, -1, -1, map.real, where, map_name);
  Require(keypoints_per_image >= 1, where, "keypoints_per_image must be >= 1");
  const size_t total = size_t(map.n) * keypoints_per_image;
  RequireSpan(keypoints, 2 * total, map.real, where, "keypoints");
  RequireSpan(values, total, map.real, where, values_name);
  return total;
}
}  // namespace

void SampleBilinear(NnContext& ctx,
                    const TensorView& map,
                    const SpanView& keypoints,
                    int keypoints_per_image,
                    const SpanView& values) {
  const char* where = "SampleBilinear";
  const size_t total =
      CheckSampling(map, keypoints, keypoints_per_image, values, where, "map", "values");
  cl::Kernel& k = ctx.Kernel("sampling.cl", "nn_sample_bilinear", map.real);
  SetArgs(k, map, map.h, map.w, keypoints, keypoints_per_image, ToInt(total, where), values);
  ctx.Run(k, cl::NDRange(RoundUp(total, 64)));
}

void SampleBilinearTranspose(NnContext& ctx,
                             const SpanView& dvalues,
                             const SpanView& keypoints,
                             int keypoints_per_image,
                             const TensorView& dmap) {
  CheckSampling(
      dmap, keypoints, keypoints_per_image, dvalues, "SampleBilinearTranspose", "dmap", "dvalues");
  TensorZero(ctx, dmap);
  cl::Kernel& k = ctx.Kernel("sampling.cl", "nn_sample_bilinear_transpose", dmap.real);
  SetArgs(k, dvalues, keypoints, keypoints_per_image, dmap.n, dmap, dmap.h, dmap.w);
  ctx.Run(k, cl::NDRange(dmap.n));
}

}  // namespace ness::host::nn

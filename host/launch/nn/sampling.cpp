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

void SampleBilinear(NnContext& ctx,
                    const TensorView& map,
                    const SpanView& keypoints,
                    int keypoints_per_image,
                    const SpanView& values) {
  const char* where = "SampleBilinear";
  RequireShape(map, -1, 1, -1, -1, map.real, where, "map");
  Require(keypoints_per_image >= 1, where, "keypoints_per_image must be >= 1");
  const size_t total = size_t(map.n) * keypoints_per_image;
  RequireSpan(keypoints, 2 * total, map.real, where, "keypoints");
  RequireSpan(values, total, map.real, where, "values");
  cl::Kernel& k = ctx.Kernel("sampling.cl", "nn_sample_bilinear", map.real);
  SetArgs(k,
          map,
          map.h,
          map.w,
          keypoints.buffer,
          ToInt(keypoints.offset, where),
          keypoints_per_image,
          ToInt(total, where),
          values.buffer,
          ToInt(values.offset, where));
  ctx.Run(k, cl::NDRange(RoundUp(total, 64)));
}

void SampleBilinearTranspose(NnContext& ctx,
                             const SpanView& dvalues,
                             const SpanView& keypoints,
                             int keypoints_per_image,
                             const TensorView& dmap) {
  const char* where = "SampleBilinearTranspose";
  RequireShape(dmap, -1, 1, -1, -1, dmap.real, where, "dmap");
  Require(keypoints_per_image >= 1, where, "keypoints_per_image must be >= 1");
  const size_t total = size_t(dmap.n) * keypoints_per_image;
  RequireSpan(keypoints, 2 * total, dmap.real, where, "keypoints");
  RequireSpan(dvalues, total, dmap.real, where, "dvalues");
  TensorZero(ctx, dmap);
  cl::Kernel& k = ctx.Kernel("sampling.cl", "nn_sample_bilinear_transpose", dmap.real);
  SetArgs(k,
          dvalues.buffer,
          ToInt(dvalues.offset, where),
          keypoints.buffer,
          ToInt(keypoints.offset, where),
          keypoints_per_image,
          dmap.n,
          dmap,
          dmap.h,
          dmap.w);
  ctx.Run(k, cl::NDRange(dmap.n));
}

}  // namespace ness::host::nn

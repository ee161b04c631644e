// SPDX-License-Identifier: MIT
// Launcher of kernels/nn/loss.cl.
#include "host/launch/nn/loss.hpp"

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireSpan;
using internal::ToInt;

void MaskedRegressionLoss(NnContext& ctx,
                          const SpanView& values,
                          const SpanView& targets,
                          const SpanView& mask,
                          int images,
                          int keypoints_per_image,
                          const SpanView& loss,
                          const SpanView& dvalues) {
  const char* where = "MaskedRegressionLoss";
  Require(images >= 1 && keypoints_per_image >= 1, where, "images and keypoints must be >= 1");
  const Real real = values.real;
  const size_t total = size_t(images) * keypoints_per_image;
  RequireSpan(values, total, real, where, "values");
  RequireSpan(targets, total, real, where, "targets");
  RequireSpan(mask, total, real, where, "mask");
  RequireSpan(dvalues, total, real, where, "dvalues");
  RequireSpan(loss, size_t(images) + 2, real, where, "loss");
  cl::Kernel& k = ctx.Kernel("loss.cl", "nn_masked_loss", real);
  SetArgs(k,
          values.buffer,
          ToInt(values.offset, where),
          targets.buffer,
          ToInt(targets.offset, where),
          mask.buffer,
          ToInt(mask.offset, where),
          images,
          keypoints_per_image,
          loss.buffer,
          ToInt(loss.offset, where),
          dvalues.buffer,
          ToInt(dvalues.offset, where));
  ctx.Run(k, cl::NDRange(1));
}

}  // namespace ness::host::nn

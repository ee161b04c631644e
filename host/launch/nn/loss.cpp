// SPDX-License-Identifier: MIT
// Launcher of kernels/nn/loss.cl.
#include "host/launch/nn/loss.hpp"

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireSpan;

void MaskedRegressionLoss(NnContext& ctx,
                          const MaskedLossSpans& spans,
                          int images,
                          int keypoints_per_image,
                          int counted_all) {
  const char* where = "MaskedRegressionLoss";
  Require(counted_all >= 0, where, "counted_all must be >= 0");
  Require(images >= 1 && keypoints_per_image >= 1, where, "images and keypoints must be >= 1");
  const Real real = spans.values.real;
  const size_t total = size_t(images) * keypoints_per_image;
  RequireSpan(spans.values, total, real, where, "values");
  RequireSpan(spans.targets, total, real, where, "targets");
  RequireSpan(spans.mask, total, real, where, "mask");
  RequireSpan(spans.dvalues, total, real, where, "dvalues");
  RequireSpan(spans.loss, size_t(images) + 2, real, where, "loss");
  cl::Kernel& k = ctx.Kernel("loss.cl", "nn_masked_loss", real);
  SetArgs(k,
          spans.values,
          spans.targets,
          spans.mask,
          images,
          keypoints_per_image,
          counted_all,
          spans.loss,
          spans.dvalues);
  ctx.Run(k, cl::NDRange(1));
}

}  // namespace ness::host::nn

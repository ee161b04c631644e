// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/batchnorm.cl: training forward (row stats, finalize, apply),
// inference forward (apply with running statistics) and backward (row sums, finalize, apply).
#include "host/launch/nn/batchnorm.hpp"

#include <cmath>
#include <utility>

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireShape;
using internal::RequireSpan;

bool BatchNormOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid BatchNormOptions::" + what;
    return false;
  };
  if (!(momentum >= 0 && momentum <= 1)) return fail("momentum: violated 0 <= momentum <= 1");
  if (!(eps > 0 && std::isfinite(eps))) return fail("eps: violated eps > 0");
  return true;
}

size_t BatchNormScratchCount(const TensorView& x) {
  return size_t(x.n) * x.blocks() * x.h * 2 * kChannelBlock;
}

namespace {

// The checks of every launcher: options, x and y of equal shape, and the named C-value spans.
void CheckCommon(const TensorView& x,
                 const TensorView& y,
                 std::initializer_list<std::pair<const SpanView*, const char*>> spans,
                 const BatchNormOptions& options,
                 const char* where) {
  std::string error;
  Require(options.Check(&error), where, error);
  RequireShape(x, -1, -1, -1, -1, x.real, where, "x");
  RequireShape(y, x.n, x.c, x.h, x.w, x.real, where, "y");
  for (const auto& [span, name] : spans) RequireSpan(*span, size_t(x.c), x.real, where, name);
}

// The checks of both forward launchers: gamma, beta and the running statistics.
void CheckForward(const TensorView& x,
                  const TensorView& y,
                  const BatchNormSpans& bn,
                  const BatchNormOptions& options,
                  const char* where) {
  CheckCommon(x,
              y,
              {{&bn.gamma, "gamma"},
               {&bn.beta, "beta"},
               {&bn.running_mean, "running_mean"},
               {&bn.running_var, "running_var"}},
              options,
              where);
}

// saved and scratch, which the training forward and the backward both need.
void CheckSavedAndScratch(const TensorView& x, const BatchNormSpans& bn, const char* where) {
  RequireSpan(bn.saved, 2 * size_t(x.c), x.real, where, "saved");
  RequireSpan(bn.scratch, BatchNormScratchCount(x), x.real, where, "scratch");
}

cl::NDRange ElementwiseRange(const TensorView& x) {
  return cl::NDRange((x.w + 15) / 16, x.h, size_t(x.n) * x.blocks());
}
cl::NDRange RowRange(const TensorView& x) { return cl::NDRange(x.h, x.blocks(), x.n); }
cl::NDRange ChannelRange(const TensorView& x) { return cl::NDRange(RoundUp(x.c, 16)); }

// y = [relu](x * scale + shift), scale/shift from (stat1, stat2) (see bn_apply): the saved
// [mean, invstd] or, from_var, the running mean and variance.
void Apply(NnContext& ctx,
           const TensorView& x,
           const BatchNormSpans& bn,
           bool from_var,
           const BatchNormOptions& options,
           const TensorView& y) {
  const SpanView& stat1 = from_var ? bn.running_mean : bn.saved;
  const SpanView stat2 = from_var ? bn.running_var : internal::Skip(bn.saved, size_t(x.c));
  cl::Kernel& k = ctx.Kernel("batchnorm.cl", "bn_apply", x.real);
  SetArgs(k,
          x,
          bn.gamma,
          bn.beta,
          stat1,
          stat2,
          int(from_var),
          RealArg{options.eps, x.real},
          int(options.relu),
          y,
          x.c,
          x.h,
          x.w);
  ctx.Run(k, ElementwiseRange(x));
}

// The row partials the statistics combine, and the images they cover: this process's own, or
// every rank's through gather.
std::pair<SpanView, int> Gathered(const TensorView& x,
                                  const SpanView& local,
                                  const BatchNormGather& gather) {
  if (!gather) return {local, x.n};
  int images = 0;
  SpanView own = local;
  own.count = BatchNormScratchCount(x);
  const SpanView all = gather(own, own.count / x.n, &images);
  Require(images >= x.n && all.count >= BatchNormScratchCount(x) / x.n * images,
          "BatchNorm",
          "the gathered partials do not cover the batch");
  return {all, images};
}

}  // namespace

void BatchNormTrainForward(NnContext& ctx,
                           const TensorView& x,
                           const BatchNormSpans& bn,
                           const TensorView& y,
                           const BatchNormOptions& options,
                           const BatchNormGather& gather) {
  const char* where = "BatchNormTrainForward";
  CheckForward(x, y, bn, options, where);
  CheckSavedAndScratch(x, bn, where);
  Require(size_t(x.n) * x.h * x.w >= 2,
          where,
          "training statistics need more than one value per channel, got " + x.ShapeString());
  cl::Kernel& stats = ctx.Kernel("batchnorm.cl", "bn_row_stats", x.real);
  SetArgs(stats, x, x.h, x.w, bn.scratch);
  ctx.Run(stats, RowRange(x));
  const auto [partials, images] = Gathered(x, bn.scratch, gather);
  cl::Kernel& fin = ctx.Kernel("batchnorm.cl", "bn_finalize_stats", x.real);
  SetArgs(fin,
          partials,
          images,
          x.h,
          x.w,
          x.c,
          RealArg{options.momentum, x.real},
          RealArg{options.eps, x.real},
          bn.running_mean,
          bn.running_var,
          bn.saved);
  ctx.Run(fin, ChannelRange(x));
  Apply(ctx, x, bn, false, options, y);
}

void BatchNormInferenceForward(NnContext& ctx,
                               const TensorView& x,
                               const BatchNormSpans& bn,
                               const TensorView& y,
                               const BatchNormOptions& options) {
  CheckForward(x, y, bn, options, "BatchNormInferenceForward");
  Apply(ctx, x, bn, true, options, y);
}

void BatchNormBackward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& dy,
                       const BatchNormSpans& bn,
                       const TensorView& dx,
                       const BatchNormOptions& options,
                       bool accumulate,
                       const BatchNormGather& gather) {
  const char* where = "BatchNormBackward";
  CheckCommon(
      x,
      dy,
      {{&bn.gamma, "gamma"}, {&bn.beta, "beta"}, {&bn.dgamma, "dgamma"}, {&bn.dbeta, "dbeta"}},
      options,
      where);
  RequireShape(dx, x.n, x.c, x.h, x.w, x.real, where, "dx");
  CheckSavedAndScratch(x, bn, where);
  Require(!(dx.buffer() == x.buffer() && dx.offset == x.offset), where, "dx must not alias x");
  cl::Kernel& row = ctx.Kernel("batchnorm.cl", "bn_bwd_row", x.real);
  SetArgs(row, x, dy, bn.gamma, bn.beta, bn.saved, int(options.relu), x.c, x.h, x.w, bn.scratch);
  ctx.Run(row, RowRange(x));
  const auto [partials, images] = Gathered(x, bn.scratch, gather);
  cl::Kernel& fin = ctx.Kernel("batchnorm.cl", "bn_bwd_finalize", x.real);
  SetArgs(fin, partials, x.h, images, x.c, bn.dgamma, bn.dbeta);
  ctx.Run(fin, ChannelRange(x));
  cl::Kernel& app = ctx.Kernel("batchnorm.cl", "bn_bwd_apply", x.real);
  SetArgs(app,
          x,
          dy,
          bn.gamma,
          bn.beta,
          bn.saved,
          bn.dgamma,
          bn.dbeta,
          int(options.relu),
          int(accumulate),
          dx,
          images,
          x.c,
          x.h,
          x.w);
  ctx.Run(app, ElementwiseRange(x));
  if (gather) {
    // dgamma and dbeta back to this rank's share: the sums over its own rows.
    SetArgs(fin, bn.scratch, x.h, x.n, x.c, bn.dgamma, bn.dbeta);
    ctx.Run(fin, ChannelRange(x));
  }
}

}  // namespace ness::host::nn

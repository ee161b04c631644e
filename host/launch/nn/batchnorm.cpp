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
using internal::ToInt;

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

cl::NDRange ElementwiseRange(const TensorView& x) {
  return cl::NDRange((x.w + 15) / 16, x.h, size_t(x.n) * x.blocks());
}

// y = [relu](x * scale + shift), scale/shift from (stat1, stat2) (see bn_apply).
void Apply(NnContext& ctx,
           const TensorView& x,
           const SpanView& gamma,
           const SpanView& beta,
           const SpanView& stat1,
           const SpanView& stat2,
           size_t stat2_shift,
           bool from_var,
           const BatchNormOptions& options,
           const TensorView& y,
           const char* where) {
  cl::Kernel& k = ctx.Kernel("batchnorm.cl", "bn_apply", x.real);
  SetArgs(k,
          x,
          gamma.buffer,
          ToInt(gamma.offset, where),
          beta.buffer,
          ToInt(beta.offset, where),
          stat1.buffer,
          ToInt(stat1.offset, where),
          stat2.buffer,
          ToInt(stat2.offset + stat2_shift, where),
          int(from_var),
          RealArg{options.eps, x.real},
          int(options.relu),
          y,
          x.c,
          x.h,
          x.w);
  ctx.Run(k, ElementwiseRange(x));
}

}  // namespace

void BatchNormTrainForward(NnContext& ctx,
                           const TensorView& x,
                           const SpanView& gamma,
                           const SpanView& beta,
                           const SpanView& running_mean,
                           const SpanView& running_var,
                           const SpanView& saved,
                           const TensorView& y,
                           const SpanView& scratch,
                           const BatchNormOptions& options) {
  const char* where = "BatchNormTrainForward";
  CheckCommon(x,
              y,
              {{&gamma, "gamma"},
               {&beta, "beta"},
               {&running_mean, "running_mean"},
               {&running_var, "running_var"}},
              options,
              where);
  RequireSpan(saved, 2 * size_t(x.c), x.real, where, "saved");
  RequireSpan(scratch, BatchNormScratchCount(x), x.real, where, "scratch");
  Require(size_t(x.n) * x.h * x.w >= 2,
          where,
          "training statistics need more than one value per channel, got " + x.ShapeString());
  cl::Kernel& stats = ctx.Kernel("batchnorm.cl", "bn_row_stats", x.real);
  SetArgs(stats, x, x.h, x.w, scratch.buffer, ToInt(scratch.offset, where));
  ctx.Run(stats, cl::NDRange(x.h, x.blocks(), x.n));
  cl::Kernel& fin = ctx.Kernel("batchnorm.cl", "bn_finalize_stats", x.real);
  SetArgs(fin,
          scratch.buffer,
          ToInt(scratch.offset, where),
          x.n,
          x.h,
          x.w,
          x.c,
          RealArg{options.momentum, x.real},
          RealArg{options.eps, x.real},
          running_mean.buffer,
          ToInt(running_mean.offset, where),
          running_var.buffer,
          ToInt(running_var.offset, where),
          saved.buffer,
          ToInt(saved.offset, where));
  ctx.Run(fin, cl::NDRange(RoundUp(x.c, 16)));
  Apply(ctx, x, gamma, beta, saved, saved, x.c, false, options, y, where);
}

void BatchNormInferenceForward(NnContext& ctx,
                               const TensorView& x,
                               const SpanView& gamma,
                               const SpanView& beta,
                               const SpanView& running_mean,
                               const SpanView& running_var,
                               const TensorView& y,
                               const BatchNormOptions& options) {
  const char* where = "BatchNormInferenceForward";
  CheckCommon(x,
              y,
              {{&gamma, "gamma"},
               {&beta, "beta"},
               {&running_mean, "running_mean"},
               {&running_var, "running_var"}},
              options,
              where);
  Apply(ctx, x, gamma, beta, running_mean, running_var, 0, true, options, y, where);
}

void BatchNormBackward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& dy,
                       const SpanView& gamma,
                       const SpanView& beta,
                       const SpanView& saved,
                       const TensorView& dx,
                       const SpanView& dgamma,
                       const SpanView& dbeta,
                       const SpanView& scratch,
                       const BatchNormOptions& options,
                       bool accumulate) {
  const char* where = "BatchNormBackward";
  CheckCommon(x,
              dy,
              {{&gamma, "gamma"}, {&beta, "beta"}, {&dgamma, "dgamma"}, {&dbeta, "dbeta"}},
              options,
              where);
  RequireShape(dx, x.n, x.c, x.h, x.w, x.real, where, "dx");
  RequireSpan(saved, 2 * size_t(x.c), x.real, where, "saved");
  RequireSpan(scratch, BatchNormScratchCount(x), x.real, where, "scratch");
  Require(!(dx.buffer() == x.buffer() && dx.offset == x.offset), where, "dx must not alias x");
  cl::Kernel& row = ctx.Kernel("batchnorm.cl", "bn_bwd_row", x.real);
  SetArgs(row,
          x,
          dy,
          gamma.buffer,
          ToInt(gamma.offset, where),
          beta.buffer,
          ToInt(beta.offset, where),
          saved.buffer,
          ToInt(saved.offset, where),
          int(options.relu),
          x.c,
          x.h,
          x.w,
          scratch.buffer,
          ToInt(scratch.offset, where));
  ctx.Run(row, cl::NDRange(x.h, x.blocks(), x.n));
  cl::Kernel& fin = ctx.Kernel("batchnorm.cl", "bn_bwd_finalize", x.real);
  SetArgs(fin,
          scratch.buffer,
          ToInt(scratch.offset, where),
          x.h,
          x.n,
          x.c,
          dgamma.buffer,
          ToInt(dgamma.offset, where),
          dbeta.buffer,
          ToInt(dbeta.offset, where));
  ctx.Run(fin, cl::NDRange(RoundUp(x.c, 16)));
  cl::Kernel& app = ctx.Kernel("batchnorm.cl", "bn_bwd_apply", x.real);
  SetArgs(app,
          x,
          dy,
          gamma.buffer,
          ToInt(gamma.offset, where),
          beta.buffer,
          ToInt(beta.offset, where),
          saved.buffer,
          ToInt(saved.offset, where),
          dgamma.buffer,
          ToInt(dgamma.offset, where),
          dbeta.buffer,
          ToInt(dbeta.offset, where),
          int(options.relu),
          int(accumulate),
          dx,
          x.n,
          x.c,
          x.h,
          x.w);
  ctx.Run(app, ElementwiseRange(x));
}

}  // namespace ness::host::nn

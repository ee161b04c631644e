// SPDX-License-Identifier: MIT
// Launcher of kernels/nn/adam.cl; bias corrections computed here in double.
#include "host/launch/nn/adam.hpp"

#include <cmath>

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireSpan;
using internal::ToInt;

bool AdamOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid AdamOptions::" + what;
    return false;
  };
  if (!(lr > 0)) return fail("lr: violated lr > 0");
  if (!(beta1 >= 0 && beta1 < 1)) return fail("beta1: violated 0 <= beta1 < 1");
  if (!(beta2 >= 0 && beta2 < 1)) return fail("beta2: violated 0 <= beta2 < 1");
  if (!(eps > 0)) return fail("eps: violated eps > 0");
  if (!(weight_decay >= 0)) return fail("weight_decay: violated weight_decay >= 0");
  return true;
}

void AdamStep(NnContext& ctx, const AdamSpans& spans, long long step, const AdamOptions& options) {
  const char* where = "AdamStep";
  std::string error;
  Require(options.Check(&error), where, error);
  Require(step >= 1, where, "step must be >= 1 (1-based), got " + std::to_string(step));
  const Real real = spans.params.real;
  const size_t count = spans.params.count;
  RequireSpan(spans.params, count, real, where, "params");
  RequireSpan(spans.grads, count, real, where, "grads");
  RequireSpan(spans.m, count, real, where, "m");
  RequireSpan(spans.v, count, real, where, "v");
  if (count == 0) return;
  const double bc1 = 1.0 - std::pow(options.beta1, double(step));
  const double bc2 = 1.0 - std::pow(options.beta2, double(step));
  cl::Kernel& k = ctx.Kernel("adam.cl", "nn_adam", real);
  SetArgs(k,
          spans.params,
          spans.grads,
          spans.m,
          spans.v,
          ToInt(count, where),
          RealArg{options.beta1, real},
          RealArg{options.beta2, real},
          RealArg{1.0 - options.beta1, real},
          RealArg{1.0 - options.beta2, real},
          RealArg{options.lr / bc1, real},
          RealArg{std::sqrt(bc2), real},
          RealArg{options.eps, real},
          RealArg{options.weight_decay, real});
  ctx.Run(k, cl::NDRange(RoundUp(count, 64)));
}

}  // namespace ness::host::nn

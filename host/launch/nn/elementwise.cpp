// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/elementwise.cl.
#include "host/launch/nn/elementwise.hpp"

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireShape;

namespace {
enum Op { kRelu = 0, kReluBwd = 1, kClamp = 2, kClampBwd = 3, kAccumulate = 4, kZero = 5 };

void Elementwise(NnContext& ctx,
                 Op op,
                 const TensorView& a,
                 const TensorView& b,
                 const TensorView& out,
                 double lo,
                 double hi,
                 const char* where) {
  RequireShape(out, -1, -1, -1, -1, out.real, where, "output");
  RequireShape(a, out.n, out.c, out.h, out.w, out.real, where, "input");
  RequireShape(b, out.n, out.c, out.h, out.w, out.real, where, "input");
  cl::Kernel& k = ctx.Kernel("elementwise.cl", "nn_elementwise", out.real);
  SetArgs(k, int(op), a, b, out, RealArg{lo, out.real}, RealArg{hi, out.real}, out.c, out.h, out.w);
  ctx.Run(k, cl::NDRange((out.w + 15) / 16, out.h, size_t(out.n) * out.blocks()));
}
}  // namespace

void ReluForward(NnContext& ctx, const TensorView& x, const TensorView& y) {
  Elementwise(ctx, kRelu, x, x, y, 0, 0, "ReluForward");
}
void ReluBackward(NnContext& ctx, const TensorView& x, const TensorView& dy, const TensorView& dx) {
  Elementwise(ctx, kReluBwd, x, dy, dx, 0, 0, "ReluBackward");
}
void ClampForward(NnContext& ctx, const TensorView& x, const TensorView& y, double lo, double hi) {
  Require(lo <= hi, "ClampForward", "lo must be <= hi");
  Elementwise(ctx, kClamp, x, x, y, lo, hi, "ClampForward");
}
void ClampBackward(NnContext& ctx,
                   const TensorView& x,
                   const TensorView& dy,
                   const TensorView& dx,
                   double lo,
                   double hi) {
  Require(lo <= hi, "ClampBackward", "lo must be <= hi");
  Elementwise(ctx, kClampBwd, x, dy, dx, lo, hi, "ClampBackward");
}
void TensorAccumulate(NnContext& ctx, const TensorView& x, const TensorView& y) {
  Elementwise(ctx, kAccumulate, x, x, y, 0, 0, "TensorAccumulate");
}
void TensorZero(NnContext& ctx, const TensorView& y) {
  Elementwise(ctx, kZero, y, y, y, 0, 0, "TensorZero");
}

}  // namespace ness::host::nn

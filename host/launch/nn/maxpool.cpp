// SPDX-License-Identifier: MIT
// Launchers of kernels/nn/maxpool.cl.
#include "host/launch/nn/maxpool.hpp"

#include "host/launch/nn/nn_internal.hpp"

namespace ness::host::nn {

using internal::Require;
using internal::RequireShape;
using internal::ToInt;

size_t MaxPoolArgmaxCount(const TensorView& y) {
  return size_t(y.n) * y.blocks() * y.h * y.w * kChannelBlock;
}

namespace {
void CheckArgmax(const SpanView& argmax, const TensorView& y, const char* where) {
  Require(argmax.buffer() != nullptr && argmax.count >= MaxPoolArgmaxCount(y),
          where,
          "argmax holds " + std::to_string(argmax.count) + " bytes, needs " +
              std::to_string(MaxPoolArgmaxCount(y)));
  ToInt(argmax.offset + argmax.count, where);
}
}  // namespace

void MaxPool2x2Forward(NnContext& ctx,
                       const TensorView& x,
                       const TensorView& y,
                       const SpanView& argmax) {
  const char* where = "MaxPool2x2Forward";
  RequireShape(x, -1, -1, -1, -1, x.real, where, "x");
  Require(x.h >= 2 && x.w >= 2, where, "x must be at least 2 x 2, got " + x.ShapeString());
  RequireShape(y, x.n, x.c, x.h / 2, x.w / 2, x.real, where, "y");
  CheckArgmax(argmax, y, where);
  cl::Kernel& k = ctx.Kernel("maxpool.cl", "maxpool2x2_fwd", x.real);
  SetArgs(k, x, y, argmax, x.blocks(), x.h, x.w);
  ctx.Run(k, cl::NDRange((y.w + 7) / 8, y.h, size_t(x.n) * x.blocks()));
}

void MaxPool2x2Backward(NnContext& ctx,
                        const TensorView& dy,
                        const SpanView& argmax,
                        const TensorView& dx,
                        bool accumulate) {
  const char* where = "MaxPool2x2Backward";
  RequireShape(dx, -1, -1, -1, -1, dy.real, where, "dx");
  Require(dx.h >= 2 && dx.w >= 2, where, "dx must be at least 2 x 2, got " + dx.ShapeString());
  RequireShape(dy, dx.n, dx.c, dx.h / 2, dx.w / 2, dx.real, where, "dy");
  CheckArgmax(argmax, dy, where);
  cl::Kernel& k = ctx.Kernel("maxpool.cl", "maxpool2x2_bwd", dx.real);
  SetArgs(k, dy, argmax, dx, dx.blocks(), int(accumulate), dx.h, dx.w);
  ctx.Run(k, cl::NDRange((dx.w + 15) / 16, dx.h, size_t(dx.n) * dx.blocks()));
}

}  // namespace ness::host::nn

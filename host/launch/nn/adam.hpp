// SPDX-License-Identifier: MIT
// Adam (PyTorch torch.optim.Adam semantics, docs/algorithm.md section 7: lr 1e-4): for step t >= 1,
//   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;
//   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)   (eps after the square root)
// with optional L2 weight decay g += wd * p (PyTorch's Adam, not AdamW). Kernel:
// kernels/nn/adam.cl.
#pragma once

#include <string>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

struct AdamOptions {
  double lr = 1e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
  bool Check(std::string* error) const;
};

// What one Adam step reads and updates: equal counts (m, v start at 0 for t = 1).
struct AdamSpans {
  SpanView params;  // updated in place
  SpanView grads;
  SpanView m, v;  // first and second moments, updated in place
};

// One step of the optimiser; step: t, 1-based.
void AdamStep(NnContext& ctx,
              const AdamSpans& spans,
              long long step,
              const AdamOptions& options = {});

}  // namespace ness::host::nn

// SPDX-License-Identifier: MIT
// A naive double-precision reference of the whole NeSS U-Net (docs/algorithm.md sections 6-7) on
// plain NCHW arrays: forward in training or inference mode, backward of every parameter, the
// masked keypoint loss with bilinear sampling, and Adam. Written from docs/algorithm.md sections
// 6-7, independent of the device engine and of its per-op kernels; used to test host/nn/unet.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "host/nn/safetensors.hpp"
#include "host/nn/unet_arch.hpp"

namespace ness::reference {

struct Nchw {
  int n = 0, c = 0, h = 0, w = 0;
  std::vector<double> v;
  Nchw() = default;
  Nchw(int n_, int c_, int h_, int w_) : n(n_), c(c_), h(h_), w(w_), v(size_t(n_) * c_ * h_ * w_) {}
  double& at(int in, int ic, int y, int x) { return v[((size_t(in) * c + ic) * h + y) * w + x]; }
  double at(int in, int ic, int y, int x) const {
    return v[((size_t(in) * c + ic) * h + y) * w + x];
  }
};

class UNetReference {
 public:
  // Float tensors of `weights` become doubles; num_batches_tracked is kept as an integer.
  UNetReference(const host::nn::UNetArch& arch, const host::nn::TensorFile& weights);

  // The clamped output. training: batch statistics, running statistics updated, activations
  // kept for Backward.
  Nchw Forward(const Nchw& x, bool training);
  // Gradients of every trainable tensor from dL/d(clamped output). Overwrites grads.
  void Backward(const Nchw& d_output);

  // Masked loss of docs/algorithm.md section 7 of `map` (N, 1, H, W) sampled bilinearly at
  // keypoints
  // ([n][k][{x, y}], pixel centres at i + 0.5); fills dmap = dL/dmap.
  static double Loss(const Nchw& map,
                     const std::vector<double>& keypoints,
                     const std::vector<double>& targets,
                     const std::vector<double>& mask,
                     int k,
                     Nchw* dmap);
  // Bilinear sample with zero outside (the transposition is done inside Loss).
  static double Sample(const Nchw& map, int n, double x, double y);

  // PyTorch Adam on every trainable tensor (step counter kept here).
  void AdamStep(double lr, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8);

  std::map<std::string, std::vector<double>> params;  // every float tensor, by name
  std::map<std::string, std::vector<double>> grads;   // trainable tensors, by name
  std::map<std::string, long long> batches;           // num_batches_tracked

  host::nn::TensorFile ToFile() const;

 private:
  host::nn::UNetArch arch_;
  std::map<std::string, std::vector<double>> adam_m_, adam_v_;
  long long step_ = 0;
  std::shared_ptr<void> tape_;  // the tape of the last training forward
};

}  // namespace ness::reference
